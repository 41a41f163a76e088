"""The timed hold of a singular departure (control/timed.py, docs/design.md §14)."""

from dataclasses import replace

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.control.timed import (
    SAMPLES,
    TUBE,
    hold_jacobian,
    hold_residual,
    timed_hold,
    tube_box,
)
from speedratio_pin.sweep.campaign import plan
from speedratio_pin.sweep.runner import task_text
from speedratio_pin.taskfiles.taskfile import load_task_text
from speedratio_pin.tolerances import MAX_LAG, TRACKING_TOLERANCE


def _campaign_task(robot: str, index: int):
    """Task ``index`` of the package's campaign, seed 0 (``speedratio-pin campaign``'s own)."""
    spec = plan([robot], index + 1, 0)[index]
    return load_task_text(task_text(spec["task"]), f"{robot}{index}")


def _random_hold(name: str, seed: int):
    robot = srp.Robot.from_example(name)
    rng = np.random.default_rng(seed)
    q = robot.configuration(rng.uniform(-1.5, 1.5, robot.nv))
    h, reference = 0.01, rng.uniform(-1.0, 1.0, robot.nv)
    aimed = reference + rng.normal(scale=0.5, size=robot.nv)  # a motion outside the box
    timed = np.array([robot.positions(robot.integrate(q, s * h * aimed)) for s in SAMPLES])
    return robot, q, h, reference, timed, rng


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_hold_jacobian_is_the_residuals_derivative(name, seed):
    """Finite-difference oracle of d residual / dv (central differences, revolute joints)."""
    robot, q, h, reference, timed, rng = _random_hold(name, seed)
    v, mu, eps = rng.uniform(-1.0, 1.0, robot.nv), 1e-3, 1e-6
    got = hold_jacobian(robot, q, h, v, mu)
    columns = []
    for j in range(robot.nv):
        d = np.zeros(robot.nv)
        d[j] = eps
        plus = hold_residual(robot, q, h, v + d, timed, reference, mu)
        minus = hold_residual(robot, q, h, v - d, timed, reference, mu)
        columns.append((plus - minus) / (2 * eps))
    np.testing.assert_allclose(got, np.stack(columns, axis=1), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_hold_stays_in_its_box_and_is_no_worse_than_its_reference(name, seed):
    """The solver starts at the reference (inside the box) and never increases the cost."""
    robot, q, h, reference, timed, rng = _random_hold(name, seed)
    half = rng.uniform(0.05, 0.3, robot.nv)
    box = (reference - half, reference + half)
    task = _Timed(timed, h)
    hold = timed_hold(robot, task, q, 0.0, h, reference, box)
    assert np.all(hold.velocity >= box[0]) and np.all(hold.velocity <= box[1])
    mu = float(hold.weight)

    def cost(v):
        return float(np.sum(hold_residual(robot, q, h, v, timed, reference, mu) ** 2))

    assert cost(hold.velocity) <= cost(reference)


class _Timed:
    """A task whose timed positions at s h are given (``timed_hold`` reads only these)."""

    t_end = 1.0

    def __init__(self, timed, h):
        self.timed, self.h = timed, h

    def positions(self, tau):
        return self.timed[SAMPLES.index(round(tau / self.h, 9))]


@pytest.mark.parametrize("index", [23, 13])
def test_a_singular_departure_keeps_closer_to_the_timing(index):
    """The campaign's Panda singular rest starts on the velocity servo, Δq̇/h counted: keeping
    the path (``max_lag=None``) its lead ramps at a_max and the tool runs behind the task; the
    timed holds take up the lag's part in col J while the lead ramps (docs/design.md §14).
    Measured: 0.41 and 0.31 of the path kept's error; the bound leaves a margin of 1.5 over
    the larger. Within the limits, and exact again once the departure is over."""
    scenario = _campaign_task("panda", index)
    limits = replace(scenario.limits, count_jumps=True)
    runs = {}
    for lag in (None, MAX_LAG):
        tracker = scenario.tracker(servo="velocity", limits=limits, max_lag=lag)
        runs[lag] = srp.simulate(tracker, scenario.q0, rate=scenario.rate)
        assert not any(runs[lag].meta["violations"].values())
    kept, timed = runs[None], runs[MAX_LAG]
    assert "degraded" not in kept.status_counts()
    assert timed.status_counts().get("degraded", 0) > 0
    assert timed.max_position_error <= 0.62 * kept.max_position_error
    assert timed.final_position_error <= 1e-6 and timed.max_position_error <= TRACKING_TOLERANCE


def test_no_departure_on_the_acceleration_servo_with_a_branch_given_or_jumps_not_counted():
    """Timed holds need a servo that holds a velocity, the jumps counted (the ramp they take
    up) and the look-ahead's exact run."""
    scenario = _campaign_task("panda", 23)
    counted = replace(scenario.limits, count_jumps=True)
    free = replace(scenario.limits, count_jumps=False)
    for kind in ({"servo": "acceleration", "limits": counted},
                 {"servo": "velocity", "branch": 1, "limits": counted},
                 {"servo": "velocity", "limits": free}):  # fmt: skip
        tracker = scenario.tracker(period=1.0 / scenario.rate, **kind)
        tracker.step(scenario.task.t_start, scenario.q0, np.zeros(tracker.robot.nv))
        assert tracker._departure is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_tube_keeps_each_joint_near_the_exact_run_within_the_box(seed):
    """Every velocity of the tube box is in the box and ends its joint within the tube of the
    exact run's end; where the tube is out of reach it is the box's nearest velocity."""
    robot, q, h, reference, _, rng = _random_hold("ur5", seed)
    end = robot.integrate(q, h * (reference + rng.normal(scale=0.3, size=robot.nv)))
    box = (reference - 0.15, reference + 0.15)
    lo, hi = tube_box(robot, q, end, box, h)
    assert np.all(box[0] <= lo) and np.all(lo <= hi) and np.all(hi <= box[1])
    aim = (end - q) / h  # revolute joints: q ⊕ δ = q + δ
    inside = np.abs(aim - np.clip(aim, *box)) <= TUBE / h
    for v in (lo, hi):
        gap = np.abs(q + h * v - end)
        assert np.all(gap[inside] <= TUBE + 1e-12)
        np.testing.assert_allclose(v[~inside], np.clip(aim, *box)[~inside])


@pytest.mark.parametrize("noise", [1e-6])
@pytest.mark.parametrize("servo", ["velocity", "position"])
def test_a_departure_under_noise_and_on_the_position_servo(servo, noise):
    """The same departure (panda#23) with encoder noise and on the position servo with its lag
    (T = 2h): the holds follow the measured state, so they stay within the limits and end on
    the path; the error stays below the path kept's (here measured: 0.41 of it)."""
    scenario = _campaign_task("panda", 23)
    limits = replace(scenario.limits, count_jumps=True)
    lag = 2.0 / scenario.rate if servo == "position" else None
    runs = {}
    for max_lag in (None, MAX_LAG):
        tracker = scenario.tracker(servo=servo, limits=limits, max_lag=max_lag,
                                   servo_time_constant=lag)  # fmt: skip
        runs[max_lag] = srp.simulate(tracker, scenario.q0, rate=scenario.rate, noise=noise,
                                     time_constant=lag)  # fmt: skip
        assert not any(runs[max_lag].meta["violations"].values())
    timed = runs[MAX_LAG]
    assert timed.status_counts().get("degraded", 0) > 0
    assert timed.max_position_error < runs[None].max_position_error
    assert timed.final_position_error <= 1e-5
