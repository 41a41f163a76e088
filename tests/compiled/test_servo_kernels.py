"""The compiled step on the velocity and position servos (issue 23): the kernel's targets, held
velocity, balanced aim and lag set-point against the general path, step by step (commands to
1e-10 relative, or within the step's own rounding sensitivity where it is ill-conditioned), its
state kept the same as the tracker's both ways, and the forward kinematics of the aim against
Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import compare_clocks, kinova_line, panda_line

from speedratio_pin import (
    paper_example,
    simulate,
)
from speedratio_pin.compiled import CompiledTracker
from speedratio_pin.compiled.servo_terms import screw_points
from speedratio_pin.control.servo import lag_speed_factor
from speedratio_pin.control.tracker import Tracker
from speedratio_pin.sim import scenarios

TIGHT = 1e-10  # relative agreement asked for (as tests/compiled/test_compiled.py)
SENSITIVITY_FACTOR = 10.0  # where looser: at most this many times the step's own sensitivity


SCENARIOS = {
    "lamina": paper_example,
    "ur5_singular_start": lambda: scenarios.singular_start("ur5"),
    "panda_line": panda_line,
    "kinova_line": kinova_line,  # continuous joints: nq 9, nv 6
}
#: (servo, time constant in periods, balance)
SERVOS = {
    "acceleration": ("acceleration", None, True),
    "velocity": ("velocity", None, True),
    "velocity_unbalanced": ("velocity", None, False),
    "position_ideal": ("position", 0.0, True),
    "position_lag": ("position", 2.0, True),
    "position_lag_unbalanced": ("position", 2.0, False),
}


def _settings(scenario, order, servo):
    kind, lag, balance = SERVOS[servo]
    h = 1.0 / scenario.rate
    return dict(
        lead=scenario.lead, order=order, kp=scenario.kp, kv=scenario.kv, limits=scenario.limits,
        period=h, servo=kind, servo_balance=balance,
        servo_time_constant=None if lag is None else lag * h,
    )  # fmt: skip


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _parts(command, order):
    parts = [command.dq, command.ddq] + ([command.dddq] if order == 3 else [])
    return parts + [command.q_next, command.dq_hold]


def _state(tracker):
    return (tracker.clock._last, tracker._last_rate, tracker.lead, getattr(tracker, "_point", 0),
            tracker._aim, tracker._last_hold, list(tracker._unseen._steps))  # fmt: skip


def _restore(tracker, state):
    (tracker.clock._last, tracker._last_rate, tracker.lead, tracker._point, tracker._aim,
     tracker._last_hold, unseen) = state  # fmt: skip
    tracker._unseen._steps.clear()
    tracker._unseen._steps.extend(unseen)  # the commands a delayed measurement has not seen


def _sensitivity(tracker, saved, t, q, dq, reference, order, rng) -> np.ndarray:
    """How much the general step's command moves for 2-ulp changes of q and dq (8 draws).

    Twice the draws of test_compiled.py's: at the lamina's order-3 steps after the dwell, 4
    draws can give half of what 32 give.
    """
    after = _state(tracker)
    worst = np.zeros(len(_parts(reference, order)))
    for _ in range(8):
        _restore(tracker, saved)
        qp = q + rng.choice([-2.0, 2.0], q.size) * np.spacing(q)
        dqp = dq + rng.choice([-2.0, 2.0], dq.size) * np.spacing(dq)
        other = Tracker.general_step(tracker, t, qp, dqp)
        moved = [_rel(a, b) for a, b in zip(_parts(reference, order), _parts(other, order))]
        worst = np.maximum(worst, moved)
    _restore(tracker, after)
    return worst


def _compare_state(plain, fast, a, b, h):
    """The clock, lead and the servo's memory the two trackers keep are the same.

    The held velocity is the command's dq_hold (as the general path keeps it); the aim moves
    with it by about the step's difference times the motion over the period (FK rounding:
    1e-16 m).
    """
    compare_clocks(plain, fast, a.info.saturated, TIGHT)
    assert plain.lead == fast.lead and plain._point == fast._point
    assert (plain._last_hold is None) == (fast._last_hold is None)
    if plain._last_hold is not None:
        assert np.array_equal(plain._last_hold, a.dq_hold)
        assert np.array_equal(fast._last_hold, b.dq_hold)
    motion = 2.0 * np.abs(a.dq_hold).max() * h  # 2 m: longer than the arms' reach
    tolerance = 1e-13 + 10 * _rel(a.dq_hold, b.dq_hold) * motion
    assert np.abs(plain._aim - fast._aim).max() <= tolerance


def _lockstep(scenario, order, servo, general_every=0, same_state=True, delay=0, **given):
    """Step a Tracker and a CompiledTracker on the measured states of one run; compare.

    ``same_state``: each step starts the compiled tracker from copies of the general one's aim
    and held velocity (the servo's memory carries a step's rounding into the next ones, and
    the lamina's θ2 dwell amplifies it a thousandfold); False lets both run on their own.
    ``general_every``: every so many steps the compiled tracker takes its general path
    (its state then comes from the general path, and the next compiled step starts from it).
    ``delay``: the measurement is this many periods old (the run's and both trackers').
    ``given``: more Tracker settings.
    """
    settings = dict(_settings(scenario, order, servo), **given)
    if delay:
        settings["measurement_delay"] = delay
    robot, task = scenario.robot, scenario.task
    lagged = dict(settings, servo_time_constant=settings["servo_time_constant"] or None)
    run = simulate(Tracker(robot, task, compiled=False, **lagged), scenario.q0,
                   rate=scenario.rate, delay=delay)  # the ideal position servo's: with a lag
    plain = Tracker(robot, task, compiled=False, **settings)
    fast = CompiledTracker(robot, task, **settings)
    rng = np.random.default_rng(0)
    report = {"steps": 0, "tight": 0, "worst": 0.0, "worst_over_sensitivity": 0.0, "scaled": 0}
    for k in range(len(run.lead)):
        seen = max(k - delay, 0)  # the measurement the sensor gives (simulate's Sensor)
        t, q, dq = run.times[k], run.q[seen], run.dq[seen]
        saved = _state(plain)
        if same_state:
            fast._aim = plain._aim.copy()
            fast._last_hold = None if plain._last_hold is None else plain._last_hold.copy()
        a = plain.step(t, q, dq)
        general = general_every and k % general_every == 1
        b = fast.general_step(t, q, dq) if general else fast.step(t, q, dq)
        assert (a.info.lead, a.info.temporal_point, a.info.saturated, a.info.dwell) == (
            b.info.lead, b.info.temporal_point, b.info.saturated, b.info.dwell,
        )  # fmt: skip
        _compare_state(plain, fast, a, b, 1.0 / scenario.rate)
        report["scaled"] += bool(a.info.saturated)
        diffs = np.array([_rel(x, y) for x, y in zip(_parts(a, order), _parts(b, order))])
        report["steps"] += 1
        report["worst"] = max(report["worst"], float(diffs.max()))
        if diffs.max() <= TIGHT:
            report["tight"] += 1
            continue
        sensitivity = _sensitivity(plain, saved, t, q, dq, a, order, rng)
        loose = diffs > TIGHT
        ratio = float((diffs[loose] / np.maximum(sensitivity[loose], 1e-300)).max())
        report["worst_over_sensitivity"] = max(report["worst_over_sensitivity"], ratio)
        assert ratio <= SENSITIVITY_FACTOR, (k, diffs, sensitivity)
    report["compiled"] = int(fast._fast.counts[0])
    return report, fast._fast


@pytest.mark.parametrize("servo", sorted(SERVOS))
@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_servo_commands_equal_general(name, order, servo):
    """q̇, q̈ (, q⃛), q_next, dq_hold, the aim and the held velocity as the general path's."""
    report, fast = _lockstep(SCENARIOS[name](), order, servo)
    assert report["compiled"] >= 0.9 * report["steps"], fast.summary
    if order == 2:  # as on the acceleration servo: the rest are ill-conditioned steps
        assert report["tight"] >= 0.9 * report["steps"], report


def _near_limits(scenario, servo):
    """``scenario`` with every joint's velocity and acceleration limit 1.25 times what its
    commands on ``servo`` use (at least 0.05 rad/s and 0.5 rad/s²), jumps counted: more than
    half used on many steps, so the time scaler's fast exit fails there, and none binding.

    Used: |q̇| at the period's start and end and |dq_hold| (times a lag's peak-to-mean speed),
    |q̈|, and the jump from the last held velocity, which may take half of a_max h.
    """
    from dataclasses import replace

    from speedratio_pin import Limits

    settings = _settings(scenario, 2, servo)
    settings["servo_time_constant"] = settings["servo_time_constant"] or None
    tracker = Tracker(scenario.robot, scenario.task, compiled=False, **settings)
    h, commands = 1.0 / scenario.rate, []
    step = tracker.step
    tracker.step = lambda t, q, dq: commands.append(step(t, q, dq)) or commands[-1]
    simulate(tracker, scenario.q0, rate=scenario.rate)
    factor = lag_speed_factor(h, settings["servo_time_constant"] or 0.0)
    speed = np.max([np.maximum.reduce([np.abs(c.dq), np.abs(c.dq + c.ddq * h),
                                       np.abs(c.dq_hold) * factor]) for c in commands], axis=0)
    holds = np.array([c.dq_hold for c in commands])
    starts = np.array([c.dq for c in commands])
    jumps = np.abs(starts[1:] - holds[:-1]) * (2 / h) if servo != "acceleration" else 0.0 * holds
    accel = np.maximum(np.abs([c.ddq for c in commands]).max(axis=0), np.max(jumps, axis=0))
    limits = Limits(velocity=np.maximum(1.25 * speed, 0.05),
                    acceleration=np.maximum(1.25 * accel, 0.5), count_jumps=True)  # fmt: skip
    return replace(scenario, limits=limits), speed


@pytest.mark.parametrize("servo", ["acceleration", "velocity", "position_lag"])
def test_limits_more_than_half_used_are_compiled_with_the_same_commands(servo):
    """The Panda's line with limits 1.25 times what it uses (compiled/limit_terms.py): the
    kernel compiles the steps the time scaler leaves unscaled, with the general path's
    commands; the only steps it leaves as "limits near" are ones the time scaler scales."""
    scenario, speed = _near_limits(SCENARIOS["panda_line"](), servo)
    report, fast = _lockstep(scenario, 2, servo)
    assert report["tight"] >= 0.9 * report["steps"], report
    assert fast.counts[12] <= report["scaled"], (fast.summary, report)
    assert report["compiled"] >= 0.9 * report["steps"], fast.summary


def test_a_lagging_servo_near_its_range_end_is_compiled_with_the_same_commands():
    """The lamina on a lagging position servo, joint 1 ranged to 0.4 rad (it reaches 0.348):
    the braking bound with the set-point lead of the kernel and of the general path agree."""
    from dataclasses import replace

    from speedratio_pin import Limits

    scenario = SCENARIOS["lamina"]()
    upper = np.full(6, np.pi)
    upper[0] = 0.4
    limits = Limits(velocity=15.0, acceleration=15.0, lower=-np.full(6, np.pi), upper=upper)
    report, fast = _lockstep(replace(scenario, limits=limits), 2, "position_lag")
    assert report["tight"] >= 0.9 * report["steps"], report
    assert fast.counts[12] <= report["scaled"], (fast.summary, report)


@pytest.mark.parametrize("delay", [1, 3])
@pytest.mark.parametrize("servo", ["acceleration", "velocity", "position_lag"])
@pytest.mark.parametrize("name", ["panda_line", "kinova_line"])
def test_a_measurement_delay_is_predicted_in_the_kernel(name, servo, delay):
    """The prediction from the commands a delayed measurement has not seen (UnseenCommands):
    compiled, with the same commands and the same remembered steps as the general path."""
    report, fast = _lockstep(SCENARIOS[name](), 2, servo, delay=delay)
    assert report["compiled"] >= 0.9 * report["steps"], fast.summary
    assert report["tight"] >= 0.9 * report["steps"], report


@pytest.mark.parametrize("servo", ["velocity", "position_lag"])
def test_state_follows_the_general_path_both_ways(servo):
    """Every third step general: the kernel takes the aim and the hold it left, and back."""
    report, fast = _lockstep(SCENARIOS["panda_line"](), 2, servo, 3, same_state=False)
    assert report["compiled"] >= 0.6 * report["steps"], fast.summary
    assert report["tight"] >= 0.9 * report["steps"], report


@pytest.mark.parametrize("servo", ["velocity", "position_lag"])
def test_reset_and_copies_start_the_servo_memory_again(servo):
    """After reset(), the compiled tracker's first steps agree with a fresh general one."""
    import copy

    scenario = SCENARIOS["panda_line"]()
    settings = _settings(scenario, 2, servo)
    run = simulate(Tracker(scenario.robot, scenario.task, compiled=False, **settings),
                   scenario.q0, rate=scenario.rate)  # fmt: skip
    fast = CompiledTracker(scenario.robot, scenario.task, **settings)
    for k in range(40):
        fast.step(run.times[k], run.q[k], run.dq[k])
    twin = copy.deepcopy(fast)
    fast.reset()
    twin.reset()
    plain = Tracker(scenario.robot, scenario.task, compiled=False, **settings)
    for k in range(40):
        a = plain.step(run.times[k], run.q[k], run.dq[k])
        for other in (fast, twin):
            b = other.step(run.times[k], run.q[k], run.dq[k])
            assert max(_rel(x, y) for x, y in zip(_parts(a, 2), _parts(b, 2))) <= 1e-9
            _compare_state(plain, other, a, b, 1.0 / scenario.rate)
    assert fast._fast.counts[0] >= 30


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_screw_points_are_the_forward_kinematics(name):
    """Π exp([S_j] δ_j) of data.J's twists at q moves the points to r(q ⊕ δ) (Pinocchio)."""
    robot = SCENARIOS[name]().robot
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(5):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
        hold = rng.normal(size=robot.nv)
        S = pin.computeJointJacobians(robot.model, data, q).copy()
        points = robot.positions(q)
        for scale in (1e-3, 0.05, 0.7):
            moved = points.copy()
            screw_points(S, hold, scale, moved)
            expected = robot.positions(pin.integrate(robot.model, q, hold * scale))
            assert np.abs(moved - expected).max() <= 1e-14 * (1 + np.abs(expected).max())


@pytest.mark.parametrize("servo", ["velocity", "position_lag"])
@pytest.mark.parametrize("delay", [0, 2])
def test_simulate_takes_the_compiled_path_on_the_servo(servo, delay):
    """A run on the servo's own plant (a measurement 2 periods old too): at least 95 % of the
    steps compiled, and the run is the general path's."""
    scenario = SCENARIOS["panda_line"]()
    settings = _settings(scenario, 2, servo)
    kind = SERVOS[servo][0]
    runs = []
    for compiled in (True, False):
        tracker = Tracker(scenario.robot, scenario.task, compiled=compiled, **settings)
        runs.append(simulate(tracker, scenario.q0, rate=scenario.rate, plant=kind, delay=delay))
        if compiled:
            assert tracker._fast.counts[0] >= 0.95 * len(runs[0].lead), tracker._fast.summary
    assert tracker.measurement_delay is None  # simulate told it the delay for the run only
    assert np.abs(runs[0].positions - runs[1].positions).max() <= 1e-8  # as test_compiled.py


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("servo", ["acceleration", "velocity", "position_lag"])
@pytest.mark.parametrize("name", ["lamina", "ur5_singular_start"])
def test_a_ramped_start_is_time_scaled_in_the_kernel(name, servo, order):
    """Δq̇/h counted against 15 rad/s² (the benchmark's ramped scenes): the singular start ramps
    along the path, the time scaler slowing the clock for its first steps. The kernel's time
    scaler (compiled/timing_terms.py) takes those steps with the general path's commands, binding
    limit, clock (helpers.compare_clocks) and aim (the UR5's task is evaluated in Python: its
    P(τ*) is taken again at the slowed clock); a step whose clock would stop stays general.
    The path kept (``max_lag=None``): with it, a rest start on a servo that holds a velocity
    leaves by timed holds on the general path instead (tests/control/test_timed.py)."""
    from dataclasses import replace

    scenario = SCENARIOS[name]()
    scenario = replace(scenario, limits=replace(scenario.limits, count_jumps=True))
    report, fast = _lockstep(scenario, order, servo, max_lag=None)
    assert report["scaled"] >= 3, report  # the ramp is time-scaled
    assert fast.counts[12] <= 2, (fast.summary, report)
    assert report["compiled"] >= 0.95 * report["steps"], fast.summary
