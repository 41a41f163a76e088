"""Any URDF: a hand-written arm with a continuous joint and side branches (Robot.from_urdf)."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from helpers import (
    TOY_CHAIN,
    TOY_LIMITS,
    angles_to_q,
    run_is_finite,
    tip_pose,
    toy_reach,
    toy_urdf_text,
    twist_about,
)

from speedratio_pin import (
    ModelError,
    PolynomialTiming,
    Robot,
    Task,
    Tracker,
    UnknownFrameError,
    simulate,
)
from speedratio_pin.model import named_robots
from speedratio_pin.paths import ScrewMotion

#: A well-conditioned start of the toy arm (one angle per joint; the pan is past 90°).
ANGLES = [2.5, 0.4, 1.2, -0.5, -1.3, 0.2]


@pytest.fixture(scope="module")
def toy_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "toy6.urdf"
    path.write_text(toy_urdf_text())
    return path


@pytest.fixture(scope="module")
def toy(toy_path):
    return Robot.from_urdf(toy_path, tip="hand")


def _yourdfpy(path):
    return yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)


def _fk(urdf, cfg, frame):
    full = {name: 0.0 for name in urdf.actuated_joint_names}
    full.update(cfg)
    urdf.update_cfg(full)
    return urdf.get_transform(frame_to=frame, frame_from=urdf.base_link)


def _frame_pose(robot, q, frame):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(frame)].homogeneous


def test_chain_is_kept_and_branches_are_locked(toy):
    assert toy.joint_names == TOY_CHAIN
    assert (toy.nq, toy.nv) == (7, 6)  # the continuous pan has nq = 2, nv = 1
    assert "finger_joint" not in toy.model.names and "cam_tilt" not in toy.model.names
    assert toy.model.existFrame("finger")  # the branch links stay as fixed frames
    assert toy.state(angles_to_q(toy, ANGLES)).jacobians.shape == (3, 3, 6)


def test_forward_kinematics_matches_yourdfpy_with_a_continuous_joint(toy, toy_path):
    urdf = _yourdfpy(toy_path)
    rng = np.random.default_rng(11)
    for _ in range(4):
        angles = rng.uniform(-2.5, 2.5, size=6)
        q = angles_to_q(toy, angles)
        assert q.shape == (7,)
        expected = _fk(urdf, dict(zip(TOY_CHAIN, angles)), "hand")
        np.testing.assert_allclose(_frame_pose(toy, q, "hand"), expected, atol=1e-12)
        points = toy.points @ expected[:3, :3].T + expected[:3, 3]
        np.testing.assert_allclose(toy.positions(q), points, atol=1e-12)


def test_joint_limits_come_from_the_urdf(toy, toy_path):
    assert toy.lower.shape == toy.upper.shape == (toy.nv,)  # per velocity coordinate
    written = {
        j.get("name"): (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
        for j in ET.parse(toy_path).getroot().iter("joint")
        if j.find("limit") is not None
    }
    assert {k: written[k] for k in TOY_LIMITS} == TOY_LIMITS  # the oracle reads the file
    for name, (low, high) in TOY_LIMITS.items():
        index = toy.velocity_names.index(name)
        assert (toy.lower[index], toy.upper[index]) == (low, high)
    assert np.all(toy.lower <= toy.upper)
    pan = toy.velocity_names.index("shoulder_pan")  # continuous: an angle without limits
    assert (toy.lower[pan], toy.upper[pan]) == (-np.inf, np.inf)


def test_default_points_are_on_the_tip_axes_and_scale_with_the_reach(tmp_path):
    sizes = []
    for scale in (1.0, 10.0):
        path = tmp_path / f"toy{scale:g}.urdf"
        path.write_text(toy_urdf_text(scale))
        points = Robot.from_urdf(path, tip="hand").points
        assert points.shape == (3, 3)
        np.testing.assert_array_equal(points[0], 0.0)  # the tip origin
        size = points[1, 0]
        np.testing.assert_allclose(points[1], [size, 0, 0], atol=0)  # on the tip x axis
        np.testing.assert_allclose(points[2], [0, size, 0], atol=0)  # on the tip y axis
        area = np.linalg.norm(np.cross(points[1] - points[0], points[2] - points[0]))
        assert area > 0.1 * size**2  # not collinear
        assert 0.02 * toy_reach(scale) <= size <= 0.3 * toy_reach(scale)
        sizes.append(size)
    assert sizes[1] == pytest.approx(10 * sizes[0], rel=1e-12)


def test_locking_a_chain_joint_reduces_nv_and_keeps_its_value(toy_path):
    locked = Robot.from_urdf(toy_path, tip="hand", locked={"elbow": 0.7, "finger_joint": 0.03})
    assert locked.nv == 5 and "elbow" not in locked.joint_names
    urdf = _yourdfpy(toy_path)
    rng = np.random.default_rng(12)
    for _ in range(3):
        angles = rng.uniform(-2.0, 2.0, size=5)
        q = angles_to_q(locked, angles)
        cfg = dict(zip(locked.joint_names, angles), elbow=0.7, finger_joint=0.03)
        np.testing.assert_allclose(
            _frame_pose(locked, q, "hand"), _fk(urdf, cfg, "hand"), atol=1e-12
        )
        # an off-chain joint is held at the given value too
        np.testing.assert_allclose(
            _frame_pose(locked, q, "finger"), _fk(urdf, cfg, "finger"), atol=1e-12
        )


def test_locking_the_continuous_joint_by_angle(toy_path):
    """A continuous joint is locked by its angle [rad], not by its (cos, sin) pair."""
    locked = Robot.from_urdf(toy_path, tip="hand", locked={"shoulder_pan": 0.4})
    assert locked.nv == 5
    angles = [0.3, -0.5, 0.2, 0.4, -0.3]
    pose = _frame_pose(locked, angles_to_q(locked, angles), "hand")
    cfg = dict(zip(locked.joint_names, angles), shoulder_pan=0.4)
    np.testing.assert_allclose(pose, _fk(_yourdfpy(toy_path), cfg, "hand"), atol=1e-12)


def test_unknown_locked_joint_is_a_typed_error(toy_path):
    with pytest.raises(UnknownFrameError, match="gripper") as info:
        Robot.from_urdf(toy_path, tip="hand", locked={"gripper": 0.0})
    assert "finger_joint" in info.value.choices


@pytest.mark.parametrize(
    "twist_at_tool",
    [
        [0.05, 0.02, -0.03, 0.0, 0.0, 0.0],  # a straight line
        [0.03, 0.0, 0.02, 0.1, -0.2, 0.3],  # a screw
    ],
)
def test_tracking_a_rigid_motion_on_the_toy_arm(toy, twist_at_tool):
    q0 = angles_to_q(toy, ANGLES)
    pose = tip_pose(toy, q0)
    v, w = np.array(twist_at_tool[:3]), np.array(twist_at_tool[3:])
    screw = ScrewMotion(twist_about(w, pose.translation, translation=v), pose)
    timing = PolynomialTiming.rest_to_rest(1.0, 0.0, 1.0)
    task = Task(screw.position, timing, toy.points, screw.orientation)
    np.testing.assert_allclose(task.positions(0.0), toy.positions(q0), atol=1e-12)
    run = simulate(Tracker(toy, task, lead="auto", kp=250, kv=70), q0, rate=100)
    assert run_is_finite(run)
    assert run.q.shape == (101, 7) and run.dq.shape == (101, 6)
    np.testing.assert_allclose(np.hypot(run.q[:, 0], run.q[:, 1]), 1.0, atol=1e-12)
    assert run.max_position_error <= 1e-4
    # the motion stays away from singular configurations, so the bar is meaningful
    rank6 = [
        np.linalg.svd(toy.state(q).jacobians.reshape(9, 6), compute_uv=False)[5] for q in run.q
    ]
    assert min(rank6) > 0.05
    # the generated end pose is the desired one (the tip moved the whole screw)
    end = tip_pose(toy, run.q[-1])
    target = pin.exp6(screw.twist) * pose
    np.testing.assert_allclose(end.translation, target.translation, atol=1e-4)


@pytest.mark.parametrize("name", ["ur5", "panda", "xarm7", "sixr", "spatial3r"])
def test_from_example_loads_every_named_robot(name):
    points = [[0.0, 0.0, 0.0]] if name == "spatial3r" else None
    robot = Robot.from_example(name, points=points)
    expected_nv = {"ur5": 6, "panda": 7, "xarm7": 7, "sixr": 6, "spatial3r": 3}[name]
    assert robot.nv == expected_nv
    assert robot.tip == named_robots.get(name).tip
    q = pin.neutral(robot.model)
    assert np.all(np.isfinite(robot.positions(q)))


def test_unknown_example_lists_the_choices():
    with pytest.raises(ModelError, match="valid choices") as info:
        Robot.from_example("r2d2")
    assert info.value.value == "r2d2"
    for name in ("ur5", "panda", "xarm7", "sixr", "spatial3r"):
        assert name in info.value.choices
        assert name in str(info.value)


def test_missing_and_broken_urdf_files(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        Robot.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(ModelError):
        Robot.from_urdf(broken)


def test_locked_values_are_kept_for_the_viewer():
    robot = Robot.from_example("panda", locked={"panda_finger_joint1": 0.02})
    assert robot.locked["panda_finger_joint1"] == 0.02
    assert robot.locked["panda_finger_joint2"] == 0.02  # a mimic: it follows finger_joint1
    assert robot.with_points(robot.points).locked == robot.locked
