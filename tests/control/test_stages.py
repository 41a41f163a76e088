"""The stages a Tracker takes (speedratio_pin.control.stages): limiter, lead, plan/command."""

from __future__ import annotations

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.sim import scenarios


@pytest.fixture(scope="module")
def lamina():
    return scenarios.get("lamina")


def _commands(tracker, scenario, steps=40):
    """The commands of ``steps`` closed-loop steps on an ideal acceleration servo."""
    run = srp.simulate(tracker, scenario.q0, duration=steps / scenario.rate, rate=scenario.rate)
    assert run.status == "succeeded", run.failure
    return run


class Recording(srp.TimeScaler):
    """The package's limiter, counting its calls: a Limiter of the caller's."""

    calls = 0

    def apply(self, *args, **kwargs) -> srp.Scaling:
        type(self).calls += 1
        return super().apply(*args, **kwargs)


class HalfSpeed(srp.TimeScaler):
    """Runs the task clock at half its nominal rate: the path is kept, the task falls behind."""

    def apply(self, n, rates_at, clock, q, dq, nominal=None) -> srp.Scaling:
        nu, alpha = 0.5 * clock[0], 0.5 * clock[1]
        return srp.Scaling(np.asarray(rates_at(nu, alpha)), nu, alpha, True, "half speed")


def _scaler(cls, scenario):
    robot = scenario.robot
    return cls(scenario.limits, robot.velocity_names, robot.lower, robot.upper)


def test_a_limiter_of_ones_own_is_used_and_gives_the_same_commands(lamina):
    Recording.calls = 0
    mine = lamina.tracker(limits=None, limiter=_scaler(Recording, lamina))
    assert mine._fast is None and mine.limiter is not None
    ours = lamina.tracker(compiled=False)
    a, b = _commands(mine, lamina), _commands(ours, lamina)
    assert Recording.calls >= 40
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-12)


def test_a_slowing_limiter_keeps_the_path_and_reports_the_delay(lamina):
    tracker = lamina.tracker(limits=None, limiter=_scaler(HalfSpeed, lamina))
    run = srp.simulate(tracker, lamina.q0, duration=60 / lamina.rate, rate=lamina.rate)
    assert run.max_path_error < 1e-5  # the path is kept
    assert run.delay[-1] > 0.05  # the task clock fell behind t
    assert run.status == "failed" and "delay" in run.failure  # behind the trajectory: no success
    cmd = tracker.step(run.times[-1], run.q[-1], run.dq[-1])
    assert cmd.info.saturated and cmd.info.binding == "half speed"


class Third:
    """A lead policy of one's own: always the joint with index 3."""

    fixed = None
    checks_dwell = True

    def initial(self, state, geometries) -> int:
        return 3

    def switch(self, coordination):
        return None


def test_a_lead_policy_of_ones_own_equals_the_fixed_lead(lamina):
    mine = _commands(lamina.tracker(lead=Third()), lamina)
    fixed = _commands(lamina.tracker(lead=3, compiled=False), lamina)
    assert set(mine.lead) == {3}
    np.testing.assert_allclose(mine.dq, fixed.dq, rtol=0, atol=1e-12)


def test_the_policies_name_the_settings(lamina):
    assert isinstance(lamina.tracker(lead="auto").lead_policy, srp.AutoLead)
    fixed = lamina.tracker(lead="theta4").lead_policy
    assert isinstance(fixed, srp.FixedLead) and fixed.fixed == 3


def test_plan_commits_nothing_and_command_is_the_step(lamina):
    tracker, twin = lamina.tracker(compiled=False), lamina.tracker(compiled=False)
    run = _commands(lamina.tracker(), lamina, steps=10)
    for tr in (tracker, twin):
        for k in range(5):
            tr.step(run.times[k], run.q[k], run.dq[k])
    t, q, dq = run.times[5], run.q[5], run.dq[5]
    before = (tracker.clock._last, tracker.lead, tracker._last_rate)
    first, second = tracker.plan(t, q, dq), tracker.plan(t, q, dq)
    assert (tracker.clock._last, tracker.lead, tracker._last_rate) == before
    np.testing.assert_array_equal(first.scaling.rates, second.scaling.rates)
    assert isinstance(first.strategy, srp.Regular) and first.coordination.lead == tracker.lead
    cmd, reference = tracker.command(first), twin.step(t, q, dq)
    np.testing.assert_array_equal(cmd.dq, reference.dq)
    np.testing.assert_array_equal(cmd.ddq, reference.ddq)
    assert tracker.clock._last == twin.clock._last


def test_the_singular_start_plan_names_its_strategy():
    scenario = scenarios.get("ur5-singular-start")
    plan = scenario.tracker().plan(scenario.task.t_start, scenario.q0, np.zeros(6))
    assert isinstance(plan.strategy, srp.Ordinary)
    assert plan.coordination.order == 3  # Eq. 33 needs u_3


def test_bad_stages_get_typed_errors(lamina):
    scaler = _scaler(Recording, lamina)
    with pytest.raises(srp.LimitsError, match="not both"):
        lamina.tracker(limiter=scaler)  # the scenario gives limits too
    with pytest.raises(srp.LimitsError, match="not a Limiter"):
        lamina.tracker(limits=None, limiter=object())
    with pytest.raises(srp.SingularityError, match="non-empty"):
        lamina.tracker(singularity_strategies=())
    with pytest.raises(srp.SingularityError, match="SingularityStrategy"):
        lamina.tracker(singularity_strategies=[srp.Regular(), "regular"])
    only_ordinary = lamina.tracker(singularity_strategies=[srp.Ordinary()])
    run = _commands(lamina.tracker(), lamina, steps=3)
    only_ordinary.step(run.times[0], run.q[0], run.dq[0])  # the start is singular
    with pytest.raises(srp.SingularityError, match="no singularity strategy claims"):
        only_ordinary.step(run.times[2], run.q[2], run.dq[2])
