"""A new singularity strategy is one class (plus its place in the tracker's chain).

``Pause`` lives in this file only. It claims the steps the package's chain would hand to the
singular branch (u_1 ≈ 0 or near-singular, Sec. 2.5), keeps their ratios, and times the lead
by holding it still; the registration is ``singularity_strategies=(Pause(), *DEFAULT_STRATEGIES)``.
"""

from __future__ import annotations

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.control.strategies import DEFAULT_STRATEGIES, Ordinary, Situation
from speedratio_pin.sim import scenarios


class Pause:
    """At a singular pose, stay at rest: λ̇ = λ̈ = 0 (the clock runs on; a user's choice)."""

    singularity = "paused"

    def __init__(self):
        self.claimed = 0

    def claims(self, situation: Situation) -> bool:
        claimed = situation.coordination.singular or situation.near
        self.claimed += int(claimed)
        return claimed

    def coordinate(self, situation: Situation):
        return Ordinary().coordinate(situation)

    def lead_rates(self, curve, targets, dq, situation: Situation) -> np.ndarray:
        return np.zeros(situation.order)


@pytest.fixture(scope="module")
def ur5_start():
    return scenarios.get("ur5-singular-start")


def test_the_new_strategy_handles_the_singular_start(ur5_start):
    pause = Pause()
    tracker = ur5_start.tracker(singularity_strategies=(pause, *DEFAULT_STRATEGIES))
    assert tracker._fast is None  # a stage of one's own: the general path at every step
    nv = ur5_start.robot.nv
    cmd = tracker.step(ur5_start.task.t_start, ur5_start.q0, np.zeros(nv))
    assert cmd.info.singularity == "paused" and cmd.info.singular
    assert pause.claimed == 1
    np.testing.assert_array_equal(cmd.dq, np.zeros(nv))
    np.testing.assert_array_equal(cmd.ddq, np.zeros(nv))


def test_without_it_the_package_chain_takes_the_singular_branch(ur5_start):
    tracker = ur5_start.tracker()
    nv = ur5_start.robot.nv
    cmd = tracker.step(ur5_start.task.t_start, ur5_start.q0, np.zeros(nv))
    assert cmd.info.singularity == srp.Singularity.ORDINARY
    assert np.abs(cmd.ddq).max() > 0.0  # Eq. 32 leaves the singular pose from rest


def test_later_in_the_chain_it_is_not_asked_for_regular_steps():
    lamina = scenarios.get("lamina")
    pause = Pause()
    tracker = lamina.tracker(singularity_strategies=(*DEFAULT_STRATEGIES[:-1], pause,
                                                     DEFAULT_STRATEGIES[-1]))  # fmt: skip
    run = srp.simulate(tracker, lamina.q0, duration=0.5, rate=lamina.rate)
    assert run.status == "succeeded", run.failure
    assert pause.claimed == 0  # the package's strategies claimed every step before it
