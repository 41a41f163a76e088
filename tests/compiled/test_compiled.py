"""The compiled hot path (issue 14): kernels against Pinocchio and finite differences, and
CompiledTracker against Tracker step by step (commands to 1e-10 relative, or within the step's
own rounding sensitivity where it is ill-conditioned; the clock the same, helpers.compare_clocks),
with every fallback case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    compare_clocks,
    kinova_line,
    line_scenario,
    panda_line,
    random_configuration,
)
from numba.core import config as numba_config

from speedratio_pin import (
    Limits,
    Line,
    PolynomialTiming,
    Robot,
    Task,
    paper_example,
    simulate,
)
from speedratio_pin.compiled import CompiledTracker, FastStep, unsupported
from speedratio_pin.compiled.kernels import curve_terms, jacobian_terms
from speedratio_pin.control.tracker import Tracker
from speedratio_pin.exceptions import StateError, TimeDomainError
from speedratio_pin.maths.redundancy import SelfMotion
from speedratio_pin.method.singular import Singularity
from speedratio_pin.paths.curves import Circle
from speedratio_pin.sim import scenarios

DATA = Path(__file__).resolve().parents[1] / "data"
TIGHT = 1e-10  # relative agreement asked for
SENSITIVITY_FACTOR = 10.0  # where looser: at most this many times the step's own sensitivity


def _robots():
    lamina = paper_example().robot
    ur5 = Robot.from_example("ur5")
    panda = Robot.from_example("panda")  # 7 joints, 3 points: one self-motion
    spatial = Robot.from_example("spatial3r", points=[[0.0, 0.0, 0.0]])
    return {"lamina": lamina, "ur5": ur5, "panda": panda, "spatial3r": spatial}


ROBOTS = _robots()


def _inputs(robot, q):
    data = robot.model.createData()
    S = pin.computeJointJacobians(robot.model, data, q).copy()
    H = data.oMi[robot.tip_joint].homogeneous
    points = robot.points_in_joint @ H[:3, :3].T + H[:3, 3]
    return S, points


# -- the analytic derivative terms ---------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_curve_terms_match_pinocchio(name):
    """Φ by Lie brackets = Pinocchio's classical acceleration and its derivatives (order 3)."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(14)
    for _ in range(5):
        q = random_configuration(robot, rng)
        t1, t2, t3 = (rng.normal(size=robot.nv) for _ in range(3))
        S, points = _inputs(robot, q)
        out = np.empty((3, robot.num_points, 3))
        curve_terms(S, points, t1, t2, t3, 3, out)
        state = robot.state(q)
        for k in range(1, 4):
            expected = state.curve_derivative([t1, t2, t3][:k])
            scale = np.abs(expected).max() + 1.0
            assert np.abs(out[k - 1] - expected).max() <= 1e-12 * scale, k


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_curve_terms_match_finite_differences(name):
    """r''' along θ(λ) = q + λθ' + λ²θ''/2 + λ³θ'''/6 by central differences of r'' (oracle)."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(41)
    for _ in range(3):
        q = random_configuration(robot, rng)
        t1, t2, t3 = (rng.normal(size=robot.nv) for _ in range(3))

        def second(lam):
            ql = robot.integrate(q, lam * t1 + lam**2 / 2 * t2 + lam**3 / 6 * t3)
            S, points = _inputs(robot, ql)
            out = np.empty((2, robot.num_points, 3))
            curve_terms(S, points, t1 + lam * t2 + lam**2 / 2 * t3, t2 + lam * t3, t3, 2, out)
            return out[1]

        h = 1e-4
        fd = (second(h) - second(-h)) / (2 * h)
        S, points = _inputs(robot, q)
        out = np.empty((3, robot.num_points, 3))
        curve_terms(S, points, t1, t2, t3, 3, out)
        assert np.abs(out[2] - fd).max() <= 1e-6 * (np.abs(fd).max() + 1.0)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_jacobian_terms_match_pinocchio_and_differences(name):
    """dJ'/dλ = Pinocchio's Jacobian time variation; d²J'/dλ² = central differences of J'."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(7)
    k3 = 3 * robot.num_points
    for _ in range(4):
        q = random_configuration(robot, rng)
        t1, t2 = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        S, points = _inputs(robot, q)
        curves = np.empty((3, robot.num_points, 3))
        curve_terms(S, points, t1, t2, np.zeros(robot.nv), 2, curves)
        out = np.empty((2, k3, robot.nv))
        jacobian_terms(S, points, t1, t2, curves[0], curves[1], 2, out)
        state = robot.state(q)
        rate = state.jacobian_rate(t1).reshape(k3, robot.nv)
        assert np.abs(out[0] - rate).max() <= 1e-12 * (np.abs(rate).max() + 1.0)

        def jac(lam):
            return robot.state(robot.integrate(q, lam * t1 + lam**2 / 2 * t2)).jacobians.reshape(
                k3, robot.nv
            )

        h = 1e-4
        fd = (jac(h) - 2 * jac(0.0) + jac(-h)) / h**2
        assert np.abs(out[1] - fd).max() <= 1e-5 * (np.abs(fd).max() + 1.0)


def test_second_jacobian_term_matches_self_motion_polarization():
    """J'^(2) w by brackets = redundancy.SelfMotion's exact polarization of Pinocchio's r'''."""
    robot = ROBOTS["panda"]
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = random_configuration(robot, rng)
        n = rng.normal(size=(2, robot.nv))
        w = rng.normal(size=(robot.nv, 2))
        state = robot.state(q)
        motion = SelfMotion.__new__(SelfMotion)
        motion.state, motion._rate = state, None
        expected = motion.jacobian_derivative(2, w, n)
        S, points = _inputs(robot, q)
        curves = np.empty((3, robot.num_points, 3))
        curve_terms(S, points, n[0], n[1], np.zeros(robot.nv), 2, curves)
        out = np.empty((2, 3 * robot.num_points, robot.nv))
        jacobian_terms(S, points, n[0], n[1], curves[0], curves[1], 2, out)
        assert np.abs(out[1] @ w - expected).max() <= 1e-10 * (np.abs(expected).max() + 1.0)


# -- the same commands ---------------------------------------------------------------------


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _parts(command, order):
    return [command.dq, command.ddq] + ([command.dddq] if order == 3 else [])


def _sensitivity(tracker, saved, t, q, dq, reference, order, rng) -> np.ndarray:
    """How much the general step's command moves for 2-ulp changes of q and dq (4 draws)."""
    after = (tracker.clock._last, tracker._last_rate, tracker.lead, tracker._point)
    worst = np.zeros(order)
    for _ in range(4):
        tracker.clock._last, tracker._last_rate, tracker.lead = saved
        qp = q + rng.choice([-2.0, 2.0], q.size) * np.spacing(q)
        dqp = dq + rng.choice([-2.0, 2.0], dq.size) * np.spacing(dq)
        other = Tracker.step(tracker, t, qp, dqp)
        moved = [_rel(a, b) for a, b in zip(_parts(reference, order), _parts(other, order))]
        worst = np.maximum(worst, moved)
    tracker.clock._last, tracker._last_rate, tracker.lead, tracker._point = after
    return worst


def _lockstep(scenario, order, **overrides):
    """Step a Tracker and a CompiledTracker on the measured states of one run; compare."""
    settings = dict(
        lead=scenario.lead, order=order, kp=scenario.kp, kv=scenario.kv,
        limits=scenario.limits, period=1.0 / scenario.rate,
    )  # fmt: skip
    settings.update(overrides)
    robot, task = scenario.robot, scenario.task
    run = simulate(Tracker(robot, task, **settings), scenario.q0, rate=scenario.rate, hold=order)
    plain = Tracker(robot, task, compiled=False, **settings)
    fast = CompiledTracker(robot, task, **settings)
    for tracker in (plain, fast):
        tracker.set_period(1.0 / scenario.rate, order)
        tracker.reset()
    rng = np.random.default_rng(0)
    report = {"steps": 0, "tight": 0, "worst": 0.0, "worst_over_sensitivity": 0.0, "scaled": 0}
    for k in range(len(run.lead)):
        t, q, dq = run.times[k], run.q[k], run.dq[k]
        saved = (plain.clock._last, plain._last_rate, plain.lead)
        a, b = plain.step(t, q, dq), fast.step(t, q, dq)
        assert (a.info.lead, a.info.temporal_point, a.info.saturated, a.info.dwell) == (
            b.info.lead, b.info.temporal_point, b.info.saturated, b.info.dwell,
        )  # fmt: skip
        assert (a.info.singularity, a.info.binding) == (b.info.singularity, b.info.binding)
        report["scaled"] += int(a.info.saturated)
        compare_clocks(plain, fast, a.info.saturated, TIGHT)
        assert plain._last_rate == pytest.approx(fast._last_rate, rel=1e-9, abs=1e-300)
        assert plain.lead == fast.lead and plain._point == fast._point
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


def _short_chain(n):
    """A 1-DOF (an arc) or 2-DOF (an in-plane line) chain: tests/data's planar 5R, joints locked."""
    locked = {f"joint{i}": 0.4 for i in range(n + 1, 6)}
    robot = Robot.from_urdf(DATA / "planar5r.urdf", points=[[0.0, 0.0, 0.0]], locked=locked)
    q0 = robot.configuration([0.3, -0.5][:n])
    start = robot.positions(q0)[0]
    if n == 1:  # the tool turns about joint1's axis: an arc of the circle through it
        center = np.array([0.0, 0.0, start[2]])
        curve = Circle(center, float(np.linalg.norm(start - center)))
        offset = start - center
        s0 = float(np.arctan2(offset @ curve.v, offset @ curve.u))  # σ is the angle
        lengths = (s0, s0 + 0.2)
    else:
        curve, lengths = Line(start, np.array([-0.6, -0.8, 0.0])), (0.0, 0.05)
    task = Task(curve, PolynomialTiming.rest_to_rest(1.0, *lengths), robot.points)
    scenario = paper_example()
    return type(scenario)(
        robot=robot, task=task, q0=q0, lead="joint1", kp=250.0, kv=70.0, rate=100.0,
        duration=1.0, limits=Limits(velocity=3.0, acceleration=15.0), name=f"chain{n}",
    )  # fmt: skip


def _tiago_line(in_zones=False):
    """TIAGo dual's left arm on its torso (8 joints, 3 points: 2 self-motions, 𝕁 9 × 10).

    ``in_zones``: the torso 0.03 m from its low end and arm joint 4 0.106 rad from its high end,
    both inside their range zones (the metric varies, redundancy.RangeMetric) all run long.
    """
    from speedratio_pin.model.named_robots import example_robot_data_dir

    urdf = example_robot_data_dir() / "tiago_description/robots/tiago_dual.urdf"
    robot = Robot.from_urdf(urdf, tip="arm_left_tool_link")
    torso, arm4 = (0.03, 2.25) if in_zones else (0.2, 1.64)
    q0 = robot.configuration([torso, -0.71, 0.65, 2.09, arm4, -0.6, 0.67, -0.92])
    return line_scenario(robot, q0, robot.joint_names[1], "tiago_line")


def _one_point_panda_line():
    """The Panda with one control point (7 joints, task rank 3: 4 self-motions, 𝕁 3 × 7)."""
    robot = Robot.from_example("panda", points=[[0.0, 0.0, 0.1]])
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    return line_scenario(robot, q0, "panda_joint1", "panda_one_point")


SCENARIOS = {
    "lamina": paper_example,
    "one_dof_arc": lambda: _short_chain(1),
    "two_dof_line": lambda: _short_chain(2),
    "ur5_singular_start": lambda: scenarios.singular_start("ur5"),
    "panda_singular_start": lambda: scenarios.singular_start("panda"),
    "panda_line": panda_line,
    "kinova_line": kinova_line,  # continuous joints: nq 9, nv 6
    "tiago_line": _tiago_line,
    "tiago_in_range_zones": lambda: _tiago_line(in_zones=True),
    "panda_one_point": _one_point_panda_line,
}


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_compiled_commands_equal_general(name, order):
    report, fast = _lockstep(SCENARIOS[name](), order)
    assert report["compiled"] >= 0.9 * report["steps"], fast.summary
    if order == 2:  # most steps agree within 1e-10 (0.95-1.0 of them here); the others are
        # ill-conditioned steps, each held to its own sensitivity in _lockstep
        assert report["tight"] >= 0.9 * report["steps"], report


@pytest.mark.parametrize("name", ["lamina", "ur5_singular_start", "panda_singular_start"])
def test_simulate_compiled_against_plain(name):
    """simulate() with each tracker: the same run, the per-step commands agree.

    In closed loop a difference of one step is carried into the next states; through the
    lamina's θ2 dwell (an ill-conditioned step, n up to 1e3) it reaches 1e-6 of the run's
    command scale, so there the runs are compared by their flags and errors.
    """
    scenario = SCENARIOS[name]()
    settings = dict(
        lead=scenario.lead, order=2, kp=scenario.kp, kv=scenario.kv, limits=scenario.limits,
        period=1.0 / scenario.rate,
    )  # fmt: skip
    plain, fast = (
        simulate(
            Tracker(scenario.robot, scenario.task, compiled=compiled, **settings), scenario.q0,
            rate=scenario.rate,
        )
        for compiled in (False, True)
    )
    assert plain.commands.shape == fast.commands.shape
    for flags in ("lead", "dwell", "singular", "saturated"):
        assert np.array_equal(getattr(plain, flags), getattr(fast, flags)), flags
    assert np.allclose(plain.task_time, fast.task_time, rtol=0, atol=1e-12)
    assert plain.max_position_error == pytest.approx(fast.max_position_error, rel=1e-6)
    assert np.abs(plain.positions - fast.positions).max() <= 1e-8
    if name != "lamina":
        for part, tolerance in ((0, TIGHT), (1, 10 * TIGHT)):
            scale = np.abs(plain.commands[:, part]).max()
            difference = np.abs(plain.commands[:, part] - fast.commands[:, part]).max()
            assert difference <= tolerance * scale, (part, difference / scale)


# -- fallbacks -----------------------------------------------------------------------------


def _fast_tracker(scenario, **overrides):
    settings = dict(
        lead=scenario.lead, order=2, kp=scenario.kp, kv=scenario.kv, limits=scenario.limits,
        period=1.0 / scenario.rate,
    )  # fmt: skip
    settings.update(overrides)
    return CompiledTracker(scenario.robot, scenario.task, **settings)


def test_singular_start_falls_back():
    """The first step (start check) and the singular rest pose take the general path."""
    scenario = paper_example()
    tracker = _fast_tracker(scenario)
    zero = np.zeros(scenario.robot.nv)
    assert tracker._fast.step(0.0, scenario.q0, zero) is None  # not started
    first = tracker.step(0.0, scenario.q0, zero)
    assert first.info.singular
    tracker.clock.reset()
    assert tracker._fast.step(0.0, scenario.q0, zero) is None  # u_1 = 0
    assert tracker._fast.counts[[4, 7, 8]].sum() == 1  # at rest, singular or near it


@pytest.mark.parametrize("order", [2, 3])
def test_binding_limits_slow_the_clock_in_the_kernel_and_agree(order):
    """Limits that bind slow the clock: the kernel's time scaler (compiled/timing_terms.py)
    gives the general path's commands, binding limit and clock on every time-scaled step."""
    scenario = paper_example()
    tight = Limits(velocity=0.6, acceleration=15.0, count_jumps=False)
    report, fast = _lockstep(scenario, order, limits=tight)
    assert report["scaled"] >= 20, report  # the run is time-scaled for a while
    assert fast.counts[12] == 0, fast.summary  # no step left as "limits near"
    assert report["compiled"] >= report["steps"] - 6, fast.summary


@pytest.mark.parametrize("order", [2, 3])
def test_limits_near_but_not_binding_take_the_compiled_path(order):
    """A velocity limit 1.25 times the run's peak joint speed: more than half of it used on many
    steps (the time scaler's fast exit fails there) and never binding (at most 80 % used). The
    kernel's exact fit (compiled/limit_terms.py) compiles those steps with the same commands:
    no step is left as "limits near"."""
    scenario = paper_example()
    free = simulate(scenario.tracker(order=order), scenario.q0, rate=scenario.rate, hold=order)
    peak = float(np.abs(free.dq).max())
    limits = Limits(velocity=1.25 * peak, count_jumps=False)
    report, fast = _lockstep(scenario, order, limits=limits)
    assert report["worst"] <= 1e-6
    assert fast.counts[12] == 0, fast.summary  # "limits near"
    assert np.sum(np.abs(free.dq).max(axis=1) > 0.5 * 1.25 * peak) > 0.2 * len(free.dq)
    assert report["compiled"] >= report["steps"] - 5  # the start's few general steps


def test_lead_switch_falls_back():
    scenario = scenarios.singular_end("ur5")
    report, fast = _lockstep(scenario, 2, lead="auto", switch_ratio=1.05)
    assert report["steps"] > 0


def test_bad_input_raises_like_the_general_path():
    scenario = paper_example()
    run = simulate(scenario.tracker(), scenario.q0, rate=scenario.rate, duration=0.2)
    tracker = _fast_tracker(scenario)
    tracker.step(run.times[0], run.q[0], run.dq[0])
    bad = run.q[5].copy()
    bad[2] = np.nan
    assert tracker._fast.step(run.times[5], bad, run.dq[5]) is None
    with pytest.raises(StateError):
        tracker.step(run.times[5], bad, run.dq[5])
    assert tracker._fast.step(run.times[5], list(run.q[5]), run.dq[5]) is None  # a list
    assert tracker.step(run.times[5], run.q[5], run.dq[5]) is not None
    assert tracker._fast.counts[0] == 1
    with pytest.raises(TimeDomainError):
        tracker.step(run.times[4], run.q[4], run.dq[4])  # time went backwards


@pytest.mark.parametrize("bad_value", [1.01, np.nan])
def test_a_cos_sin_pair_off_unit_norm_raises_like_the_general_path(bad_value):
    """Continuous joints: a (cos, sin) pair off unit norm (or NaN) is the general path's
    StateError, never a compiled command from atan2 of it."""
    scenario = kinova_line()
    tracker = _fast_tracker(scenario)
    assert tracker._fast.reason is None  # continuous joints take the compiled path
    q, dq = scenario.q0.copy(), np.zeros(scenario.robot.nv)
    tracker.step(0.0, q, dq)
    assert tracker.step(0.01, q, dq) is not None and tracker._fast.counts[0] == 1
    bad = q.copy()
    bad[0] *= bad_value  # joint 1's cos
    assert tracker._fast.step(0.02, bad, dq) is None
    assert tracker._fast.declined == "input types"
    with pytest.raises(StateError):
        tracker.step(0.02, bad, dq)


def test_unsupported_robots_never_take_the_compiled_path():
    scenario = scenarios.singular_start("panda")
    tracker = Tracker(scenario.robot, scenario.task, lead="auto", period=0.01)
    assert unsupported(tracker) is None
    fast = FastStep(tracker)
    fast.reason = "forced"
    assert fast.step(0.0, scenario.q0, np.zeros(scenario.robot.nv)) is None


def test_reset_and_period_change_resync():
    """After reset() or a new period the compiled path follows the tracker's state."""
    scenario = paper_example()
    report1, _ = _lockstep(scenario, 3)
    settings = dict(lead="auto", kp=None, kv=None)
    report2, _ = _lockstep(scenario, 3, **settings)  # default gains, set with the period
    assert report1["steps"] == report2["steps"]


def test_lazy_info_behaves_like_the_plain_named_tuples():
    """A compiled step's info is a StepInfo (lazy arrays); lazy_info=False gives plain ones."""
    import pickle

    from speedratio_pin import Coordination, StepInfo

    scenario = paper_example()
    run = simulate(scenario.tracker(order=3), scenario.q0, rate=scenario.rate, hold=3, duration=0.2)
    infos = []
    for lazy in (True, False):
        tracker = _fast_tracker(scenario, order=3)
        tracker._fast.lazy = lazy
        tracker.step(run.times[0], run.q[0], run.dq[0])
        infos.append(tracker.step(run.times[1], run.q[1], run.dq[1]).info)
    lazy, plain = infos
    assert type(plain) is StepInfo and type(plain.coordination) is Coordination
    assert isinstance(lazy, StepInfo) and isinstance(lazy.coordination, Coordination)
    assert lazy.lead == plain.lead and lazy.task_time == plain.task_time
    assert np.array_equal(lazy.errors, plain.errors)
    assert np.array_equal(lazy.coordination.n, plain.coordination.n)
    assert lazy.coordination.order == 3 and len(lazy) == len(plain)
    lead, singularity, *_ = lazy
    assert (lead, singularity) == (plain.lead, plain.singularity) == (lazy.lead, "nonsingular")
    assert lazy.singularity is plain.singularity is Singularity.NONSINGULAR  # typed, both paths
    again = pickle.loads(pickle.dumps(lazy))
    assert type(again) is StepInfo and np.array_equal(
        again.coordination.stacked, plain.coordination.stacked
    )
    assert lazy._replace(dwell=True).dwell and lazy._asdict()["lead"] == plain.lead


def test_refresh_follows_settings_changed_in_place():
    scenario = paper_example()
    run = simulate(scenario.tracker(), scenario.q0, rate=scenario.rate, duration=0.3)
    plain = Tracker(scenario.robot, scenario.task, lead="theta2", period=1 / 90, compiled=False)
    fast = CompiledTracker(scenario.robot, scenario.task, lead="theta2", period=1 / 90)
    for tracker in (plain, fast):
        tracker.temporal_point = 2
    fast._fast.refresh()
    for k in range(len(run.lead)):
        a = plain.step(run.times[k], run.q[k], run.dq[k])
        b = fast.step(run.times[k], run.q[k], run.dq[k])
        assert a.info.temporal_point == b.info.temporal_point
        assert np.abs(a.dq - b.dq).max() <= 1e-9 * np.abs(a.dq).max() + 1e-300
    assert fast._fast.counts[0] > 0


@pytest.mark.parametrize("order", [2, 3])
def test_paper_feedback_law_agrees(order):
    report, fast = _lockstep(paper_example(), order, feedback="paper")
    assert report["compiled"] >= 0.9 * report["steps"], fast.summary


# -- the linear algebra of the split kernel ------------------------------------------------


def _stacked(rng, nv, k):
    """A random 𝕁 = [J* | -T] of Eq. 39 (3K × nv - 1 + K)."""
    matrix = np.zeros((3 * k, nv - 1 + k))
    matrix[:, : nv - 1] = rng.normal(size=(3 * k, nv - 1))
    for i in range(k):
        tangent = rng.normal(size=3)
        matrix[3 * i : 3 * i + 3, nv - 1 + i] = -tangent / np.linalg.norm(tangent)
    return matrix


@pytest.mark.parametrize("nv, k", [(6, 3), (7, 3), (3, 1), (7, 4)])
def test_stacked_products_equal_the_dense_sums(nv, k):
    from speedratio_pin.compiled.linalg import gram, stacked_gram, stacked_t_apply

    rng = np.random.default_rng(nv * 10 + k)
    matrix = _stacked(rng, nv, k)
    cols = matrix.shape[1]
    dense, sparse = np.empty((cols, cols)), np.empty((cols, cols))
    assert gram(matrix, dense) == stacked_gram(matrix, sparse, nv)
    assert np.array_equal(dense, sparse)  # the same sums, bit for bit
    y = rng.normal(size=3 * k)
    x = np.empty(cols)
    stacked_t_apply(matrix, y, x, nv)
    assert np.allclose(x, matrix.T @ y, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("m, n, d", [(9, 7, 1), (9, 10, 2), (3, 5, 3), (9, 8, 1)])
def test_truncated_factor_applies_the_truncated_pseudoinverse(m, n, d):
    from speedratio_pin.compiled.linalg import gram, pinv_apply, truncated_factor

    rng = np.random.default_rng(3 + 10 * d + n)
    a = rng.normal(size=(m, n - d)) @ rng.normal(size=(n - d, n))  # rank n - d
    g, shifted, lower = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    inv, e = np.empty(n), np.empty(n)
    basis, previous = np.empty((d, n)), np.empty((d, n))
    product = truncated_factor(g, gram(a, g), shifted, lower, inv, basis, previous, e)
    assert np.isfinite(product) and product >= np.linalg.cond(lower @ lower.T) * (1 - 1e-9)
    assert np.abs(a @ basis.T).max() <= 1e-12 * np.abs(a).max()
    assert np.abs(basis @ basis.T - np.eye(d)).max() <= 1e-14
    y, x = rng.normal(size=m), np.empty(n)
    pinv_apply(a, lower, inv, basis, y, x)
    expected = np.linalg.pinv(a, rcond=1e-10) @ y
    assert np.abs(x - expected).max() <= 1e-10 * np.abs(expected).max()


def test_inverse_by_gauss_jordan_and_its_condition_bound():
    from speedratio_pin.compiled.linalg import inverse

    rng = np.random.default_rng(5)
    for d in (1, 2, 3, 5):
        a = rng.normal(size=(d, d))
        out = np.empty((d, d))
        bound = inverse(a.copy(), out)
        assert np.abs(out @ a - np.eye(d)).max() <= 1e-12 * np.linalg.cond(a)
        assert np.linalg.cond(a) * (1 - 1e-12) <= bound <= d * np.linalg.cond(a) * (1 + 1e-12)
    assert inverse(np.zeros((2, 2)), np.empty((2, 2))) == np.inf


def test_settings_changed_in_place_are_noticed_at_the_next_step():
    """No refresh() call: the step's settings key notices a new temporal point and order."""
    scenario = paper_example()
    run = simulate(scenario.tracker(), scenario.q0, rate=scenario.rate, duration=0.3)
    plain = Tracker(scenario.robot, scenario.task, lead="theta2", period=1 / 90, compiled=False)
    fast = CompiledTracker(scenario.robot, scenario.task, lead="theta2", period=1 / 90)
    for k in range(len(run.lead)):
        if k == 5:
            for tracker in (plain, fast):
                tracker.temporal_point, tracker.order = 2, 3
        a = plain.step(run.times[k], run.q[k], run.dq[k])
        b = fast.step(run.times[k], run.q[k], run.dq[k])
        assert a.info.temporal_point == b.info.temporal_point
        assert (a.dddq is None) == (b.dddq is None)
        assert np.abs(a.dq - b.dq).max() <= 1e-9 * np.abs(a.dq).max() + 1e-300
    assert fast._fast.counts[0] > 0 and fast._fast._order == 3


def test_a_changed_stage_source_drops_the_cached_kernels(tmp_path):
    """numba keys a cache on its own file only; the subpackage's hash of all sources does not."""
    from speedratio_pin.compiled.cache import HERE, drop_stale, sources_digest

    (tmp_path / "step.py").write_text("x = 1\n")
    (tmp_path / "solves.py").write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    stale = [cache / "step.step_kernel-1.py311.nbi", cache / "step.step_kernel-1.py311.1.nbc"]
    for path in stale:
        path.write_bytes(b"old")
    assert drop_stale(tmp_path) and not any(p.exists() for p in stale)  # no record: dropped
    for path in stale:
        path.write_bytes(b"new")
    assert not drop_stale(tmp_path) and all(p.exists() for p in stale)  # same sources: kept
    (tmp_path / "solves.py").write_text("y = 3\n")  # a callee's file only
    assert drop_stale(tmp_path) and not any(p.exists() for p in stale)
    assert sources_digest(HERE) != sources_digest(tmp_path)


@pytest.mark.skipif(numba_config.DISABLE_JIT, reason="without numba's JIT a stage is Python")
def test_a_stage_without_a_python_wrapper_refuses_a_python_call():
    """A stage has no Python entry point (less to compile): a Python call raises, not crashes."""
    from speedratio_pin.compiled.cache import StageDispatcher
    from speedratio_pin.compiled.layout import near
    from speedratio_pin.compiled.linalg import gram

    assert isinstance(near, StageDispatcher) and not isinstance(gram, StageDispatcher)
    with pytest.raises(TypeError, match="without a Python wrapper"):
        near(1.0, 1.0)
    assert near.py_func(1.0, 1.0)  # the plain function still runs
