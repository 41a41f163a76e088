"""Singular start and end scenarios on the UR5 and the Panda (scenarios.py), at 100 Hz."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import run_is_finite

from speedratio_pin import ModelError, simulate
from speedratio_pin.sim.scenarios import SINGULAR_POSES, singular_end, singular_start
from speedratio_pin.tolerances import MAX_DEVIATION, RECOVERED_ERROR

CASES = [("ur5", "start"), ("ur5", "end"), ("panda", "start"), ("panda", "end")]
#: Slack on the limits for floating-point round-off only.
ROUND_OFF = 1e-9


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(name, which, count_jumps=False):
        """The paper's ideal servo (a velocity jump allowed at t = 0), or jumps counted."""
        key = name, which, count_jumps
        if key not in cache:
            scenario = (singular_start if which == "start" else singular_end)(name)
            assert scenario.rate == 100.0
            limits = replace(scenario.limits, count_jumps=count_jumps)
            run = simulate(
                scenario.tracker(limits=limits), scenario.q0, scenario.duration, rate=100
            )
            cache[key] = scenario, run
        return cache[key]

    return get


def _smallest_singular_value(robot, q):
    values = np.linalg.svd(robot.state(q).jacobians.reshape(9, robot.nv), compute_uv=False)
    return values[5] / values[0]


@pytest.mark.parametrize(("name", "which"), CASES)
def test_scenario_tracks_accurately_and_finitely(runs, name, which):
    scenario, run = runs(name, which)
    assert run_is_finite(run)
    summary = run.summary()
    assert summary["max_position_error"] <= 1e-4
    assert summary["singular_at_start"] is (which == "start")
    robot = scenario.robot
    singular_q = SINGULAR_POSES.get(name).q
    if which == "start":
        np.testing.assert_array_equal(scenario.q0, singular_q)
        assert _smallest_singular_value(robot, scenario.q0) < 1e-8
        np.testing.assert_allclose(run.dq[0], 0.0)
    else:  # the end scenario comes back to the singular pose
        assert _smallest_singular_value(robot, scenario.q0) > 1e-3
        assert _smallest_singular_value(robot, run.q[-1]) < 1e-2
    # the task moves the points: this is not a trivial run
    travel = np.linalg.norm(run.desired[-1] - run.desired[0], axis=1).max()
    assert travel > 0.02


@pytest.mark.parametrize(("name", "which"), CASES)
def test_scenario_commands_respect_the_limits(runs, name, which):
    scenario, run = runs(name, which)
    velocity = np.broadcast_to(np.asarray(scenario.limits.velocity, float), scenario.robot.nv)
    acceleration = np.broadcast_to(
        np.asarray(scenario.limits.acceleration, float), scenario.robot.nv
    )
    assert np.all(np.abs(run.commands[:, 0]) <= velocity * (1 + ROUND_OFF))
    assert np.all(np.abs(run.commands[:, 1]) <= acceleration * (1 + ROUND_OFF))
    # with a second-order hold the acceleration is constant over each interval
    assert np.all(np.abs(run.sample_ddq) <= acceleration * (1 + ROUND_OFF))


@pytest.mark.parametrize(("name", "which"), CASES)
def test_joint_velocity_stays_within_the_limit_between_feedback_instants(runs, name, which):
    """Sampled along the plant, not only at the feedback instants."""
    scenario, run = runs(name, which)
    if name == "panda":  # the Panda runs reach the limits, so the check is not vacuous
        assert run.saturated.any()
    velocity = np.broadcast_to(np.asarray(scenario.limits.velocity, float), scenario.robot.nv)
    assert np.all(np.abs(run.sample_dq) <= velocity * (1 + ROUND_OFF)), (
        np.abs(run.sample_dq) / velocity
    ).max()


@pytest.mark.parametrize(("name", "which"), CASES[:2])
def test_counting_jumps_keeps_the_path_and_every_limit(runs, name, which):
    """With Δq̇/h counted, the singular start ramps up along the path: the clock slips."""
    scenario, run = runs(name, which, count_jumps=True)
    assert run.status == "succeeded", run.failure
    assert run.max_path_error <= 1e-4
    assert run.meta["violations"] == {"velocity": 0, "acceleration": 0, "jump": 0, "position": 0}
    jumps = np.abs(run.commands[:, 0] - run.dq[:-1]) * scenario.rate
    assert np.all(jumps <= np.asarray(scenario.limits.acceleration) * (1 + ROUND_OFF) + 1e-9)
    if which == "start":
        assert run.max_delay > 0.0  # leaving the singular rest pose takes a ramp


def test_panda_start_counting_jumps_finishes_within_the_limits(runs):
    """The Panda leaves along a motion whose Eq. 32 rate is far above its limits: the exact
    step cannot start within them (a LimitsError before issue 22). The least-deviation steps
    start it within them, deviating at most ``max_deviation`` (1 cm), and the run ends back on
    the task (no baseline does better here: DLS 1.2 mm, pink 4.9 mm and a jump limit left)."""
    _, run = runs("panda", "start", count_jumps=True)
    assert run.meta["violations"] == {"velocity": 0, "acceleration": 0, "jump": 0, "position": 0}
    assert run.error is None and "degraded" in run.status_counts()
    assert run.max_path_error <= MAX_DEVIATION
    assert run.final_position_error <= RECOVERED_ERROR


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_singular_start_does_not_hang_on_the_last_bits(name):
    """q0 + encoder-size noise succeeds, and q0 + 1e-12 rad noise changes the error by at most
    1e-3 of itself: a well-conditioned run moves by about (noise) x (its sensitivity, below
    1e5 here) where the Panda's start once hung on the sign of |r_λλ| ≈ 1e-15 (refused at
    q0 + 1e-15, 0.05 m off at q0)."""
    scenario = singular_start(name)
    rng = np.random.default_rng(20)
    errors = []
    for noise in (0.0, 1e-12, 1e-6):
        q0 = scenario.q0 + noise * rng.standard_normal(scenario.q0.shape)
        run = simulate(scenario.tracker(), q0, scenario.duration, rate=scenario.rate)
        assert run.status == "succeeded", (noise, run.failure)
        errors.append(run.max_position_error)
    assert abs(errors[1] - errors[0]) <= 1e-3 * errors[0], errors


def test_unknown_scenario_robot_lists_the_choices():
    with pytest.raises(ModelError, match="valid choices") as info:
        singular_start("xarm7")
    assert sorted(info.value.choices) == ["panda", "ur5"]
