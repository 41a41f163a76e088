"""A redundant arm keeps its joints inside their ranges (issue 22; redundancy.RangeMetric).

The case: a planar 5R (links 0.3 m, joints j1..j5 within ±1 rad, 3 rad/s), one control point
(3 self-motions), from q0 = [0.4, -0.7, 0.9, -0.5, 0.6] (j3 0.1 rad from its upper end), a
15 cm rest-to-rest line in 2 s at 100 Hz, lead "auto". Without the range term of the metric
the least-motion choice drives j3 onto its end (JointRangeError at 0.87 s and 0.98 s for the
two directions here); with it, j3 slows inside its zone and the others take the motion.

Bounds: the paper's figure of merit, 1e-5 m, for the noise-free runs (10x below the sensor
noise's bar for σ = 1e-6 rad, as tests/control/test_guarantees.py); range margin: strictly
inside, by at least 10% of the zone (the rule's (δ/d)⁴ growth leaves the joint far from d = 0).

The brief's own line, along (0.6, 0.8), leaves the arm's reach (1.5 m) 11.7 cm along: no joint
motion tracks it, so it is not a case here (see test_the_outward_line_leaves_the_reach).
"""

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin import Limits, Line, PolynomialTiming, Robot, Task, Tracker, simulate
from speedratio_pin.maths.redundancy import range_metric
from speedratio_pin.paths import ConstantOrientation

Q0 = np.array([0.4, -0.7, 0.9, -0.5, 0.6])
LINKS = [0.3] * 5
DIRECTIONS = {"inward": [-0.6, -0.8, 0.0], "across": [-0.8, 0.6, 0.0]}
NO_VIOLATIONS = {"velocity": 0, "acceleration": 0, "jump": 0, "position": 0}


def _urdf(path, lower=-1.0, upper=1.0):
    links = "".join(f'<link name="l{i}"/>' for i in range(7))
    joints = []
    for i in range(5):
        x = 0.0 if i == 0 else LINKS[i - 1]
        joints.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/>'
            f'<child link="l{i + 1}"/><origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lower}" upper="{upper}" effort="10" velocity="3"/></joint>'
        )
    joints.append(
        f'<joint name="tool" type="fixed"><parent link="l5"/><child link="l6"/>'
        f'<origin xyz="{LINKS[-1]} 0 0"/></joint>'
    )
    path.write_text(f'<?xml version="1.0"?><robot name="p5">{links}{"".join(joints)}</robot>')
    return path


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = _urdf(tmp_path_factory.mktemp("p5") / "p5.urdf")
    arm = Robot.from_urdf(path, points=[[0.0, 0.0, 0.0]])
    assert arm.nv - arm.task_rank == 3
    return arm


def _task(robot, direction, length=0.15):
    start = robot.positions(Q0)[0]
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    return Task(Line(start, unit), PolynomialTiming.rest_to_rest(2.0, 0.0, length), [[0, 0, 0]])


def _run(robot, direction, limits, **kwargs):
    tracker = Tracker(robot, _task(robot, direction), lead="auto", limits=limits)
    return simulate(tracker, Q0, rate=100.0, **kwargs)


def _margin(robot, run) -> float:
    return float(np.min(np.minimum(run.q - robot.lower, robot.upper - run.q)))


@pytest.mark.parametrize("direction", DIRECTIONS)
@pytest.mark.parametrize("limited", [True, False], ids=["limits", "no-limits"])
def test_planar_5r_tracks_inside_its_ranges(robot, direction, limited):
    limits = Limits(3, 15) if limited else None
    run = _run(robot, DIRECTIONS[direction], limits)
    assert run.status == "succeeded", run.failure
    assert run.max_position_error <= 1e-5
    assert run.meta["violations"] == NO_VIOLATIONS
    zone = range_metric(robot).zone.min()
    assert _margin(robot, run) >= 0.1 * zone
    assert len(run.lead_switches()) <= 2  # see test_lead_switches_need_the_ratio_squared


@pytest.mark.parametrize("seed", [0, 1])
def test_planar_5r_with_encoder_noise(robot, seed):
    """σ = 1e-6 rad on every joint: within 1e-5 m (the bar of the noisy singular start)."""
    run = _run(robot, DIRECTIONS["inward"], Limits(3, 15), noise=1e-6, seed=seed)
    assert run.status == "succeeded", run.failure
    assert run.max_position_error <= 1e-5
    assert run.meta["violations"] == NO_VIOLATIONS
    assert _margin(robot, run) >= 0.1 * range_metric(robot).zone.min()


def test_the_outward_line_leaves_the_reach(robot):
    """Along (0.6, 0.8) the line leaves the 1.5 m reach before its end: no joint motion is on it."""
    start = robot.positions(Q0)[0, :2]
    unit = np.array([0.6, 0.8])
    half, c = start @ unit, start @ start - sum(LINKS) ** 2
    leaves = -half + np.sqrt(half * half - c)
    assert 0.1 < leaves < 0.15  # 11.7 cm of the 15 cm


# --- the Panda (one self-motion: the compiled kernel's case) --------------------------------

#: A start 0.05 rad from panda_joint7's upper end, a 15 cm line: a JointRangeError at 1.1 s
#: (joint 7 stopped on its end) without the range term.
PANDA_Q0 = [0.006385, -1.048806, -0.485464, -1.922776, -0.414174, 1.915927, 2.8473]
PANDA_DIRECTION = [-0.475209, 0.819122, 0.321271]


def _panda_run(q0, compiled: bool):
    robot = Robot.from_example("panda")
    q0 = np.array(q0)
    pose = robot.tip_pose(q0)
    task = Task(
        Line(pose.translation, PANDA_DIRECTION), PolynomialTiming.rest_to_rest(2.0, 0.0, 0.15),
        robot.points, ConstantOrientation(pose.rotation),
    )  # fmt: skip
    limits = Limits(velocity=robot.velocity_limit, acceleration=15.0)
    tracker = Tracker(robot, task, lead="auto", limits=limits, compiled=compiled)
    return robot, tracker, simulate(tracker, q0, rate=100.0)


def test_panda_near_a_range_end_completes():
    robot, _, run = _panda_run(PANDA_Q0, compiled=True)
    assert run.status == "succeeded", run.failure
    assert run.max_position_error <= 1e-5
    assert run.meta["violations"] == NO_VIOLATIONS
    assert _margin(robot, run) > 0.0


def test_the_compiled_step_in_a_zone_agrees():
    """Joint 7 0.6 rad from its end: the steps in its zone are compiled (compiled/metric_terms)
    with the general path's commands."""
    q0 = [*PANDA_Q0[:6], PANDA_Q0[6] - 0.55]
    robot, tracker, fast = _panda_run(q0, compiled=True)
    metric = range_metric(robot)
    lower, upper, zone = metric.ends()
    inside = np.minimum(fast.q - lower, upper - fast.q) < zone
    assert inside.any(axis=1).sum() > 10  # steps with a joint in its zone
    counts = tracker._fast.counts
    assert counts[14] == 0 and counts[0] >= len(fast.q) - 3, tracker._fast.summary
    _, _, plain = _panda_run(q0, compiled=False)
    for flags in ("lead", "dwell", "singular", "saturated"):
        assert np.array_equal(getattr(plain, flags), getattr(fast, flags)), flags
    for part, tolerance in ((0, 1e-10), (1, 1e-9)):
        scale = np.abs(plain.commands[:, part]).max()
        assert np.abs(plain.commands[:, part] - fast.commands[:, part]).max() <= tolerance * scale


def test_the_outward_line_ends_in_a_typed_error_not_a_silent_miss(robot):
    """Out of reach, the degraded steps cannot bring the error back: a LimitsError says so."""
    tracker = Tracker(robot, _task(robot, [0.6, 0.8, 0.0]), lead="auto", limits=Limits(3, 15))
    run = simulate(tracker, Q0, rate=100.0)
    assert run.status == "failed" and isinstance(run.error, srp.LimitsError)
    assert "brings the error back" in run.failure and "degraded" in run.status_counts()
    assert run.meta["violations"] == NO_VIOLATIONS
