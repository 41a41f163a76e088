"""The least-deviation fallback (control/degraded.py) and the step status (issue 22)."""

from dataclasses import replace

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.control.degraded import acceleration_box, least_deviation
from speedratio_pin.sim import scenarios
from speedratio_pin.sim.plants import make_plant
from speedratio_pin.sweep.campaign import plan
from speedratio_pin.sweep.runner import task_text
from speedratio_pin.taskfiles.taskfile import load_task_text
from speedratio_pin.tolerances import MAX_LAG, TRACKING_TOLERANCE

LIMIT = 15.0  # rad/s and rad/s², the knock case of issue 22


def _state(seed):
    robot = srp.Robot.from_example("ur5")
    rng = np.random.default_rng(seed)
    q = robot.configuration(rng.uniform(-1.5, 1.5, 6))
    return robot, robot.state(q), rng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_without_binding_bounds_it_is_the_damped_least_squares_solution(seed):
    robot, state, rng = _state(seed)
    dq, target = rng.normal(size=6), rng.normal(size=(robot.num_points, 3))
    zero = np.zeros((robot.num_points, 3))
    box = (np.full(6, -np.inf), np.full(6, np.inf))
    got = least_deviation(state, dq, target, zero, zero, target, box, 0.0, 0.01)
    jac = state.jacobians.reshape(-1, 6)
    drift = np.asarray(state.curve_derivative([dq, np.zeros(6)]))
    mu = 1e-3 * np.linalg.norm(jac, 2)
    normal = jac.T @ jac + mu**2 * np.eye(6)
    oracle = np.linalg.solve(normal, jac.T @ (target - drift).reshape(-1))
    np.testing.assert_allclose(got.ddq, oracle, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("seed", [3, 4])
def test_the_box_holds_and_is_optimal_on_it(seed):
    robot, state, rng = _state(seed)
    dq, target = rng.normal(size=6), 50 * rng.normal(size=(robot.num_points, 3))
    zero = np.zeros((robot.num_points, 3))
    box = (np.full(6, -2.0), np.full(6, 2.0))
    got = least_deviation(state, dq, target, zero, zero, target, box, 0.0, 0.01).ddq
    assert np.all(got >= -2.0) and np.all(got <= 2.0)
    jac = state.jacobians.reshape(-1, 6)
    drift = np.asarray(state.curve_derivative([dq, np.zeros(6)]))
    mu = 1e-3 * np.linalg.norm(jac, 2)

    def cost(x):
        return np.sum((jac @ x - (target - drift).reshape(-1)) ** 2) + mu**2 * np.sum(x**2)

    for _ in range(200):  # no point of the box is better (a convex problem: the optimum)
        other = rng.uniform(-2.0, 2.0, 6)
        assert cost(got) <= cost(other) + 1e-9 * (1 + cost(other))


def test_a_knock_it_could_not_leave_is_recovered_within_the_limits():
    """Issue 22: θ4 knocked by -0.2 rad at t = 1 s with limits 15/15 froze the clock for 5 s
    and parked the tool 8.5 mm off the path. Now the least deviation brings it back."""
    example = scenarios.get("lamina")
    tracker = example.tracker(limits=srp.Limits(LIMIT, LIMIT))
    robot, h = example.robot, 1 / 90
    q, dq = example.q0.copy(), np.zeros(robot.nv)
    statuses, errors, back = [], [], None
    for k in range(int(round(example.task.timing.duration * 90))):
        if k == 90:
            q[3] -= 0.2
        command = tracker.step(k * h, q, dq)
        assert np.abs(command.ddq).max() <= LIMIT * (1 + 1e-9)
        assert np.abs(command.dq + command.ddq * h).max() <= LIMIT * (1 + 1e-9)
        statuses.append(str(command.info.status))
        errors.append(np.linalg.norm(command.info.errors, axis=1).max())
        if k > 90 and back is None and statuses[-1] == "exact":
            back = k * h
        q = robot.integrate(q, command.dq * h + command.ddq * h * h / 2)
        dq = command.dq + command.ddq * h
    assert "degraded" in statuses[90:]
    assert back is not None and back - 1.0 <= 1.0  # exact again within one second
    assert max(errors[int(round(2.0 * 90)) :]) <= 1e-5  # the bar after recovery


def _knocked_errors(servo: str, knock: float) -> np.ndarray:
    """The knock case on ``servo`` (a position servo lagging T = 2h): the tool's error against
    the task's timing at ten instants per period."""
    example, h = scenarios.get("lamina"), 1 / 90
    lag = 2 * h if servo == "position" else None
    tracker = example.tracker(limits=srp.Limits(LIMIT, LIMIT), servo=servo, period=h,
                              servo_time_constant=lag)  # fmt: skip
    robot, task, plant = example.robot, example.task, make_plant(servo, example.robot, h, 2, lag)
    q, dq, errors, taus = example.q0.copy(), np.zeros(robot.nv), [], h * np.arange(1, 11) / 10
    for k in range(int(round(task.timing.duration * 90))):
        if k == 90:
            q[3] -= knock
        motion = plant.advance(q, dq, tracker.step(k * h, q, dq), q, taus)
        for s, (x, *_) in zip(taus, motion):
            desired = task.positions(min(k * h + s, task.t_end))
            errors.append(np.linalg.norm(robot.positions(x) - desired, axis=1).max())
        q, dq = motion[-1][:2]
    return np.array(errors)


@pytest.mark.parametrize("servo", ["velocity", "position"])
def test_a_knock_is_recovered_on_a_servo_that_holds_a_velocity(servo):
    """The knock above on a velocity servo and on a position servo lagging T = 2h: one second
    after it the tool is on the motion of the run without it. A lag's joints end each period
    at (h/T) e^(-h/T) / (1 - e^(-h/T)) = 0.77 of their mean speed, so the measured error rate
    is far below the one a degraded step commands from: measured, it pushed every degraded
    step ahead, 8 mm off for the rest of the task. The degraded step now takes the rate of the
    held velocity it starts from (docs/design.md §14). Bound: after the episode (about 0.5 s)
    the exact step's correction decays the difference at k_e = 22.5 /s, e^(-11) of a
    millimetre by then."""
    knocked, clean = _knocked_errors(servo, 0.2), _knocked_errors(servo, 0.0)
    after = 2 * 90 * 10  # t = 2 s
    assert knocked[90 * 10 : after].max() > 1e-2  # the knock moved the tool
    np.testing.assert_allclose(knocked[after:], clean[after:], rtol=0, atol=1e-7)


def test_without_degrade_the_exact_step_raises():
    example = scenarios.get("lamina")
    tracker = example.tracker(limits=srp.Limits(LIMIT, LIMIT), degrade=False)
    q, h = example.q0.copy(), 1 / 90
    tracker.step(0.0, q, np.zeros(example.robot.nv))
    q[3] -= 0.2
    with pytest.raises((srp.LimitsError, srp.SingularityError)):  # the exact step's own error
        for k in range(1, 90):
            tracker.step(k * h, q, np.zeros(example.robot.nv))


def test_bad_fallback_settings_are_typed(example):
    with pytest.raises(srp.TaskError, match="degrade"):
        example.tracker(degrade="yes")
    with pytest.raises(srp.TaskError, match="max_stall"):
        example.tracker(max_stall=-1.0)
    with pytest.raises(srp.TaskError, match="max_deviation"):
        example.tracker(max_deviation=0.0)
    for bad in (0.0, -1e-3, float("nan")):
        with pytest.raises(srp.TaskError, match="max_lag"):
            example.tracker(max_lag=bad)
    with pytest.raises(srp.TaskTypeError, match="max_lag"):
        example.tracker(max_lag="1 mm")


def test_a_joint_held_to_one_value_is_solved():
    """A box that collapses to one value (a joint braking as hard as it may) is solvable."""
    robot, state, rng = _state(5)
    dq, target = rng.normal(size=6), rng.normal(size=(robot.num_points, 3))
    zero = np.zeros((robot.num_points, 3))
    lo, hi = np.full(6, -2.0), np.full(6, 2.0)
    lo[2] = hi[2] = -2.0
    got = least_deviation(state, dq, target, zero, zero, target, (lo, hi), 0.0, 0.01).ddq
    assert got[2] == -2.0 and np.all(got >= lo) and np.all(got <= hi)


def _campaign_task(robot: str, index: int):
    """Task ``index`` of the package's campaign, seed 0 (``speedratio-pin campaign``'s own)."""
    spec = plan([robot], index + 1, 0)[index]
    return load_task_text(task_text(spec["task"]), f"{robot}{index}")


@pytest.mark.parametrize("servo", ["velocity", "acceleration"])
def test_a_lagging_singular_start_keeps_the_timing(servo):
    """The campaign's panda#276, a singular rest start with Δq̇/h counted: keeping the path
    (``max_lag=None``) the clock ramps up over 0.4 s and the tool runs mm behind the task (a
    damped method cuts across within 1 mm); with ``max_lag`` the least-deviation step keeps
    the timing where the lag would pass it (docs/design.md §14). Both stay within the limits."""
    scenario = _campaign_task("panda", 276)
    limits = replace(scenario.limits, count_jumps=True)
    runs = {}
    for lag in (None, MAX_LAG):
        tracker = scenario.tracker(servo=servo, limits=limits, max_lag=lag)
        runs[lag] = srp.simulate(tracker, scenario.q0, rate=scenario.rate)
        assert not any(runs[lag].meta["violations"].values())
    kept, timed = runs[None], runs[MAX_LAG]
    assert kept.max_path_error <= 1e-5  # the path kept, as the exact step does
    assert kept.max_position_error > TRACKING_TOLERANCE  # and the timing lost
    assert timed.status_counts().get("degraded", 0) > 0
    assert timed.max_position_error <= 0.5 * kept.max_position_error


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("lag", [None, 0.02])
def test_a_held_velocity_can_always_brake_before_the_range_end(seed, lag):
    """On a servo that holds one velocity per period, the box of every step leaves a next box
    that is not empty, however hard each step drives towards a range end: the held velocity
    v <= sqrt((aLh)² + 2a·room) - aLh stops within room at decrements of a h, and a lagging
    position servo's set-point, L = 1/(1 - e^(-h/T)) steps ahead, stays within it too."""
    scenario, h = scenarios.get("lamina"), 0.01
    kind = {"servo": "velocity"}
    if lag is not None:
        kind = {"servo": "position", "servo_time_constant": lag}
    limiter = scenario.tracker(period=h, **kind).limiter
    lead = 1.0 if lag is None else 1.0 / -np.expm1(-h / lag)
    lower, upper = limiter.lower, limiter.upper
    rng = np.random.default_rng(seed)
    ranged = np.isfinite(lower) & np.isfinite(upper)
    assert ranged.any()
    for _ in range(20):
        q = np.where(ranged, upper - rng.uniform(0.0, 0.05, len(upper)), 0.0)
        dq = np.minimum(rng.uniform(0.0, 3.0, len(q)), limiter.velocity_bounds(q).high)
        for _ in range(200):  # always the held velocity the box allows nearest the range end
            lo, hi = acceleration_box(limiter, q, dq, h, holds=True)
            assert np.all(lo <= hi)
            dq = dq + hi * h
            assert np.all((q + dq * h * lead)[ranged] <= upper[ranged] + 1e-12)  # set-point
            q = q + dq * h


@pytest.mark.parametrize("servo", ["velocity", "position"])
def test_degraded_steps_on_a_holding_servo_keep_the_joint_ranges(servo):
    """The campaign's sixr#241, a singular start whose degraded steps drive theta6 at its range
    end -pi: on the servos that hold a velocity they brake within it and within a_max (they
    left it by 1 mm rad when the held velocity changed by only half the box's q̈ h)."""
    scenario = _campaign_task("sixr", 241)
    limits = replace(scenario.limits, count_jumps=True)
    tracker = scenario.tracker(servo=servo, limits=limits)
    run = srp.simulate(tracker, scenario.q0, rate=100.0)
    assert run.status_counts().get("degraded", 0) > 0
    assert not any(run.meta["violations"].values()), run.meta["violations"]
