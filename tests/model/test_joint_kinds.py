"""Closed-loop lines on redundant chains that mix joint kinds or have 8-10 joints (issue 11).

Every run: a 15 cm (planar arm: 10 cm) rest-to-rest line of the tool at constant orientation in
2 s, 100 Hz, the URDF velocity limits and 15 rad/s² (m/s²), velocity jumps counted against
the acceleration (Δq̇/h), lead "auto". "On time" means the task clock never fell behind
(max delay 0): the limits never had to slow the task down.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from speedratio_pin import Limits, PolynomialTiming, Robot, Task, Tracker, simulate
from speedratio_pin.model.named_robots import example_robot_data_dir
from speedratio_pin.paths import ConstantOrientation, Line

DATA = Path(__file__).resolve().parents[1] / "data"
ERD = example_robot_data_dir()
RATE, ACCELERATION = 100.0, 15.0
#: Largest change of the commanded q̇ between consecutive steps the acceleration allows.
STEP = ACCELERATION / RATE


def _robot(path, tip=None, points=None) -> Robot:
    return Robot.from_urdf(path, tip=tip, points=points)


def _line_run(robot, angles, direction, order=2, length=0.15, **settings):
    q0 = robot.configuration(angles)
    pose = robot.tip_pose(q0)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    timing = PolynomialTiming.rest_to_rest(2.0, 0.0, length)
    task = Task(Line(pose.translation, d), timing, robot.points, ConstantOrientation(pose.rotation))
    limits = Limits(velocity=robot.velocity_limit, acceleration=ACCELERATION)
    tracker = Tracker(robot, task, lead="auto", order=order, limits=limits, period=1 / RATE,
                      **settings)  # fmt: skip
    return simulate(tracker, q0, rate=RATE, hold=order)


def _largest_step(run) -> float:
    """max |q̇_c(k+1) - q̇_c(k)| over joints and consecutive steps [rad/s or m/s]."""
    return float(np.abs(np.diff(run.commands[:, 0], axis=0)).max())


def _continuation_gap(run) -> float:
    """max |q̇_c(k+1) - (q̇_c + q̈_c h + q⃛_c h²/2)(k)|: how far each command leaves the motion
    the previous one held (third-order hold) [rad/s or m/s]."""
    c, h = run.commands, 1.0 / RATE
    held = c[:-1, 0] + c[:-1, 1] * h + c[:-1, 2] * h * h / 2
    return float(np.abs(c[1:, 0] - held).max())


def _assert_tracked(run, error=1e-5):
    assert run.status == "succeeded", run.failure
    assert run.max_position_error <= error
    assert run.max_delay == 0.0  # on time: no slower than the task's timing
    assert sum(run.meta["violations"].values()) == 0


# --- prismatic torso + revolute arm --------------------------------------------------------

PR2 = (ERD / "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame")
PR2_ANGLES = [0.15, -0.5, 0.3, -1.0, -1.2, 0.5, -1.0, 0.3]  # torso [m], arm [rad]
TIAGO_PRO = (ERD / "tiago_pro_description/robots/tiago_pro.urdf", "arm_right_tool_link")
TIAGO_PRO_ANGLES = [0.18, -1.15, -1.16, 0.94, -0.92, 0.89, 1.2, -0.19]


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("direction", [[0, 0, 1], [0, 1, 0]])
def test_pr2_arm_on_its_torso_tracks_a_line_on_time(order, direction):
    robot = _robot(*PR2)
    assert robot.velocity_names[0] == "torso_lift_joint" and robot.nv == 8
    run = _line_run(robot, PR2_ANGLES, direction, order)
    _assert_tracked(run)
    torso = np.abs(run.commands[:, 0, 0]).max()
    assert torso <= robot.velocity_limit[0]  # 0.013 m/s: the torso helps, within its speed


def test_without_the_metric_the_pr2_torso_slows_the_task():
    """Unweighted speed ratios lean on the torso: the limits then slow the exact motion (the
    figure of issue 11: 0.13 m behind; ``max_lag=None``, the path kept however late); the
    speed-scale metric is what keeps it on time."""
    robot = _robot(*PR2)
    robot.speed_scale = np.ones(robot.nv)
    run = _line_run(robot, PR2_ANGLES, [0, 0, 1], max_lag=None)
    assert run.max_delay > 1.0 and run.max_position_error > 0.05


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("direction", [[0, 0, 1], [0, 1, 0]])
def test_tiago_pro_arm_on_its_torso_tracks_a_line_on_time(order, direction):
    robot = _robot(*TIAGO_PRO)
    assert robot.linear[0] and robot.speed_scale[0] == pytest.approx(0.035)
    run = _line_run(robot, TIAGO_PRO_ANGLES, direction, order)
    _assert_tracked(run)


# --- 9 and 10 joints: a continuous self-motion ---------------------------------------------

TALOS = (ERD / "talos_data/robots/talos_reduced.urdf", "arm_right_7_link")  # torso 2 + arm 7
TALOS_CASES = [
    ([-0.54, 0.12, 0.84, -1.32, -0.99, -1.26, -0.05, -0.48, 0.16], [0.99, 0.07, -0.11]),
    ([-0.09, 0.31, 0.77, -0.78, -0.53, -1.0, 0.5, -0.29, -0.35], [0.9, 0.32, -0.29]),
]
ICUB = (ERD / "icub_description/robots/icub_reduced.urdf", "r_hand")  # torso 3 + arm 7
ICUB_CASES = [
    ([0.16, -0.18, 0.31, -0.71, 0.83, 0.47, 0.95, -0.3, -0.33, -0.17], [0.45, -0.7, -0.56]),
    ([0.54, 0.0, 0.0, -0.79, 1.4, 0.55, 0.97, 0.0, -0.48, 0.0], [1.0, 0.0, 0.0]),  # mid-range
]


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize(
    ("urdf", "case"),
    [(TALOS, c) for c in TALOS_CASES] + [(ICUB, c) for c in ICUB_CASES],
    ids=["talos0", "talos1", "icub0", "icub1"],
)
def test_redundant_chains_command_a_continuous_self_motion(urdf, case, order):
    robot = _robot(*urdf)
    assert robot.nv in (9, 10) and robot.nv - robot.task_rank >= 3
    run = _line_run(robot, *case, order=order)
    _assert_tracked(run)
    assert _largest_step(run) <= STEP
    if order == 3:  # n_2, n_3 are the derivatives of the first-order rule: the self-motion
        assert _continuation_gap(run) <= 1e-5  # goes on as held (4e-4 to 2e-3 rad/s if not)


# --- planar arms with more joints than the plane needs -------------------------------------

PLANAR = DATA / "planar5r.urdf"
THREE_POINTS = [[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]]


@pytest.mark.parametrize("points", [THREE_POINTS, [[0.0, 0.0, 0.0]]], ids=["pose", "point"])
@pytest.mark.parametrize("direction", [[1, 1, 0], [-1, 0, 0], [0, 1, 0]])
def test_planar_5r_tracks_a_planar_line(points, direction):
    robot = _robot(PLANAR, points=points)
    assert robot.nv - robot.task_rank == (2 if len(points) == 3 else 3)
    run = _line_run(robot, [0.3, 0.8, 0.7, 0.6, 0.5], direction, length=0.1)
    _assert_tracked(run)
    assert _largest_step(run) <= STEP


def test_planar_5r_point_near_its_reach():
    """From the pose of the round-1 test (tool 0.95 m out of 1.0 m of reach), 5 cm outwards."""
    robot = _robot(PLANAR, points=[[0.0, 0.0, 0.0]])
    run = _line_run(robot, [0.3, 0.5, -0.4, 0.6, 0.2], [1, 1, 0], length=0.05)
    _assert_tracked(run)


# --- a mimic held with a kept master -------------------------------------------------------


def test_panda_left_finger_tip_holds_the_mimic_of_its_kept_master():
    """Tip on the left finger: its joint (the master) is on the chain, its mimic off it."""
    robot = Robot.from_example("panda", tip="panda_leftfinger")
    assert robot.velocity_names[-1] == "panda_finger_joint1" and robot.nv == 8
    assert robot.locked == {"panda_finger_joint2": 0.0}  # held at the master's neutral
    full = pin.buildModelFromUrdf(str(robot.urdf_path))  # no mimic: every joint free
    data = full.createData()
    angles = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.5, 0.03])
    q = np.zeros(full.nq)
    q[:8] = angles  # joints 1-7, finger 1; finger 2 held at 0
    pin.framesForwardKinematics(full, data, q)
    expected = data.oMf[full.getFrameId("panda_leftfinger")]
    np.testing.assert_allclose(
        robot.tip_pose(robot.configuration(angles)).homogeneous, expected.homogeneous, atol=1e-12
    )
