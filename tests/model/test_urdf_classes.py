"""Classes of real robots: mimic joints, multi-DOF and mobile-base joints, name clashes,
ambiguous default tips, continuous joints, 1-DOF and planar arms, malformed URDFs."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import fk_points

from speedratio_pin import (
    ModelError,
    PolynomialTiming,
    Robot,
    Task,
    Tracker,
    UnknownFrameError,
    simulate,
)
from speedratio_pin.exceptions import FrameTypeError, ModelTypeError, ModelWarning, StateError
from speedratio_pin.method.lead import resolve_lead
from speedratio_pin.model.named_robots import example_robot_data_dir
from speedratio_pin.paths import ConstantOrientation, Line

DATA = Path(__file__).resolve().parents[1] / "data"
ERD = example_robot_data_dir()


def _line_task(robot, q0, direction, length=0.15, duration=2.0):
    pose = robot.tip_pose(q0)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, length)
    return Task(Line(pose.translation, d), timing, robot.points, ConstantOrientation(pose.rotation))


def _urdf(tmp_path, body, name="t.urdf"):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="t">\n{body}\n</robot>\n')
    return path


def _arm(j2="", axis2="0 1 0", limit2='lower="-3" upper="3"', velocity2="2", extra=""):
    return f"""
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="2"/>
  </joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2"/><axis xyz="{axis2}"/>
    <limit {limit2} effort="1" velocity="{velocity2}"/>{j2}</joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="tool"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="2"/>
  </joint>{extra}"""


# --- mimic joints -------------------------------------------------------------------------


def test_panda_right_finger_follows_its_master_on_a_line():
    robot = Robot.from_example("panda", tip="panda_rightfinger")
    assert robot.nv == 7 and "panda_finger_joint2" not in robot.joint_names
    assert robot.locked["panda_finger_joint1"] == robot.locked["panda_finger_joint2"] == 0.0
    q0 = robot.configuration([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
    task = _line_task(robot, q0, [0.0, 1.0, 0.3])
    run = simulate(Tracker(robot, task, lead="auto", kp=250, kv=70), q0, rate=100)
    assert run.max_position_error <= 1e-5
    # the finger's placement on the hand is that of the held mimic: 0 m, inside [0, 0.04] m
    full = pin.buildModelFromUrdf(str(robot.urdf_path), mimic=True)
    full_data = full.createData()
    for q in run.q[::20]:
        finger = np.zeros(full.nq)
        finger[:7] = q
        pin.framesForwardKinematics(full, full_data, finger)
        tip = full_data.oMf[full.getFrameId("panda_rightfinger", pin.FrameType.BODY)]
        np.testing.assert_allclose(robot.tip_pose(q).homogeneous, tip.homogeneous, atol=1e-12)


def test_a_held_master_sets_its_mimic():
    robot = Robot.from_example(
        "panda", tip="panda_rightfinger", locked={"panda_finger_joint1": 0.03}
    )
    assert robot.locked["panda_finger_joint2"] == pytest.approx(0.03)
    with pytest.raises(ModelError, match="mimics 'panda_finger_joint1'") as info:
        Robot.from_example("panda", locked={"panda_finger_joint2": 0.01})
    assert info.value.choices == ["panda_finger_joint1"]
    with pytest.raises(ModelError, match=r"outside the joint's range \[0, 0.04\]"):
        Robot.from_example("panda", locked={"panda_finger_joint1": 0.05})


def test_a_mimic_on_the_chain_moves_with_its_master_to_third_order(tmp_path):
    mimic = '<mimic joint="j2" multiplier="0.5" offset="0.1"/>'
    body = _arm().replace(
        '<origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" '
        'velocity="2"/>\n  </joint>',
        '<origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" '
        f'velocity="2"/>{mimic}\n  </joint>',
    )
    robot = Robot.from_urdf(_urdf(tmp_path, body), points=[[0.05, 0.02, 0.01]])
    assert robot.nv == 2 and robot.mimic == {"j3": ("j2", 0.5, 0.1)}
    with pytest.raises(UnknownFrameError, match="mimics 'j2'"):
        robot.velocity_index("j3")
    rng = np.random.default_rng(3)
    q, jet = rng.normal(size=2), [rng.normal(size=2) for _ in range(3)]
    state = robot.state(q)

    def curve(lam):
        theta = q + jet[0] * lam + jet[1] * lam**2 / 2 + jet[2] * lam**3 / 6
        return _mimic_fk(robot, theta)

    h = 1e-2
    f = [curve(k * h) for k in (-2, -1, 0, 1, 2)]
    third = (f[4] - 2 * f[3] + 2 * f[1] - f[0]) / (2 * h**3)
    second = (f[3] - 2 * f[2] + f[1]) / h**2
    np.testing.assert_allclose(state.curve_derivative(jet[:2]), second, atol=1e-4)
    np.testing.assert_allclose(state.curve_derivative(jet), third, atol=1e-3)
    # the mimic really follows: j3 = 0.5 j2 + 0.1 in the pose
    np.testing.assert_allclose(robot.positions(q), _mimic_fk(robot, q), atol=1e-12)


def _mimic_fk(robot, theta):
    """Forward kinematics of the mimic arm by an independent model without mimics."""
    free = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = free.createData()
    pin.forwardKinematics(free, data, np.array([theta[0], theta[1], 0.5 * theta[1] + 0.1]))
    tool = data.oMi[3]
    return robot.points @ tool.rotation.T + tool.translation


# --- multi-DOF joints and mobile bases ------------------------------------------------------


def test_planar_root_names_every_velocity_coordinate():
    robot = Robot.from_example("spatial3r", root_joint="planar", points=[[0.0, 0.0, 0.0]])
    assert robot.joint_names == ["base", "theta1", "theta2", "theta3"]
    assert robot.velocity_names == ["base_x", "base_y", "base_theta", "theta1", "theta2", "theta3"]
    assert robot.velocity_joint.tolist() == [0, 0, 0, 1, 2, 3]
    assert (robot.nq, robot.nv) == (7, 6)
    assert resolve_lead(robot, "theta2") == 4 and resolve_lead(robot, "base_theta") == 2
    with pytest.raises(Exception, match="3 velocity coordinates") as info:
        resolve_lead(robot, "base")
    assert isinstance(info.value, ValueError)
    angles = np.array([0.3, -0.2, 2.5, 0.1, 0.4, -0.5])
    q = robot.configuration(angles)
    np.testing.assert_allclose(q[:4], [0.3, -0.2, np.cos(2.5), np.sin(2.5)])
    np.testing.assert_allclose(robot.angles(q), angles, atol=1e-15)
    assert np.isinf(robot.lower[:3]).all() and np.isinf(robot.upper[:3]).all()
    # base_x moves the arm along the base's own x axis (Pinocchio's local velocity)
    moved = robot.integrate(q, np.array([0.01, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(
        robot.positions(moved)[0] - robot.positions(q)[0],
        [0.01 * np.cos(2.5), 0.01 * np.sin(2.5), 0.0],
        atol=1e-12,
    )


def test_planar_root_3r_runs_with_an_automatic_lead():
    robot = Robot.from_example("spatial3r", root_joint="planar", points=[[0.0, 0.0, 0.0]])
    q0 = robot.configuration([0.1, 0.2, 0.3, 0.3, 0.8, -0.6])
    run = simulate(Tracker(robot, _line_task(robot, q0, [1, 0.5, 0.3]), lead="auto", kp=250,
                           kv=70), q0, rate=100)  # fmt: skip
    assert run.max_position_error <= 1e-5
    np.testing.assert_allclose(np.hypot(run.q[:, 2], run.q[:, 3]), 1.0, atol=1e-12)


def test_freeflyer_root_and_a_urdf_planar_joint(tmp_path):
    robot = Robot.from_example("ur5", root_joint="freeflyer")
    assert robot.velocity_names[:6] == [
        "base_x",
        "base_y",
        "base_z",
        "base_wx",
        "base_wy",
        "base_wz",
    ]
    angles = np.array([0.1, 0.2, 0.3, 0.4, -0.5, 0.6, 0.1, -1.2, 1.0, -1.0, 1.5, 0.2])
    np.testing.assert_allclose(robot.angles(robot.configuration(angles)), angles, atol=1e-12)
    body = _arm().replace('type="revolute"><parent link="l1"', 'type="planar"><parent link="l1"')
    planar = Robot.from_urdf(
        _urdf(
            tmp_path,
            body.replace('axis xyz="0 1 0"/>\n    <limit', 'axis xyz="0 0 1"/>\n    <limit', 1),
        )
    )
    assert planar.velocity_names == ["j1", "j2_x", "j2_y", "j2_theta", "j3"]
    with pytest.raises(ModelError, match="root_joint"):
        Robot.from_example("ur5", root_joint="wheels")
    with pytest.raises(ModelTypeError):
        Robot.from_example("ur5", root_joint=5)


# --- names, default tips ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("urdf", "tip", "nv"),
    [
        ("so_arm_description/urdf/so100.urdf", "gripper", 5),  # link and joint "gripper"
        ("so_arm_description/urdf/so100.urdf", None, 6),  # the one leaf: the jaw
        ("z1_description/urdf/z1.urdf", "gripperStator", 6),  # link and fixed joint
        ("z1_description/urdf/z1.urdf", "gripperMover", 7),
    ],
)
def test_so100_and_z1_load(urdf, tip, nv):
    robot = Robot.from_urdf(ERD / urdf, tip=tip)
    assert robot.nv == nv
    frame = robot.model.frames[robot.tip_frame_id]
    assert frame.type == pin.FrameType.BODY and frame.name == robot.tip
    q = robot.configuration(np.linspace(0.1, 0.4, nv))
    np.testing.assert_allclose(robot.positions(q), fk_points(robot, q), atol=1e-12)


@pytest.mark.parametrize(
    ("urdf", "candidates"),
    [
        (
            "kinova_description/robots/kinova.urdf",
            {"j2s6s200_end_effector", "j2s6s200_link_finger_tip_1", "j2s6s200_link_finger_tip_2"},
        ),
        ("z1_description/urdf/z1.urdf", {"gripperStator", "gripperMover"}),
        ("panda_description/urdf/panda.urdf", {"panda_hand_tcp", "panda_leftfinger"}),
    ],
)
def test_an_ambiguous_default_tip_lists_the_candidates(urdf, candidates):
    with pytest.raises(ModelError, match="possible tips") as info:
        Robot.from_urdf(ERD / urdf)
    assert candidates <= set(info.value.choices)


@pytest.mark.parametrize(
    ("path", "tip"),
    [
        (ERD / "ur_description/urdf/ur5_robot.urdf", "tool0"),  # ee_link and tool0: one point
        (ERD / "xarm_description/urdf/xarm7.urdf", "link_eef"),
        (Path(__file__).resolve().parents[2] / "robots/sixr.urdf", "wrist"),
        (Path(__file__).resolve().parents[2] / "robots/spatial3r.urdf", "wrist"),
    ],
)
def test_single_tip_arms_keep_their_default(path, tip):
    assert Robot.from_urdf(path).tip == tip


def test_panda_default_tip_is_unchanged():
    assert Robot.from_example("panda").tip == "panda_hand_tcp"


# --- continuous joints ----------------------------------------------------------------------


def test_kinova_angles_round_trip_through_cos_sin():
    robot = Robot.from_urdf(
        ERD / "kinova_description/robots/kinova.urdf", tip="j2s6s200_end_effector"
    )
    assert (robot.nq, robot.nv) == (9, 6)
    continuous = [n for n, lo in zip(robot.velocity_names, robot.lower) if lo == -np.inf]
    assert continuous == ["j2s6s200_joint_1", "j2s6s200_joint_4", "j2s6s200_joint_6"]
    assert np.all(np.isfinite(robot.lower[[1, 2, 4]]))
    angles = np.array([2.9, 2.6, 1.5, -3.0, 2.0, 0.4])
    q = robot.configuration(angles)
    assert q.shape == (9,)
    np.testing.assert_allclose(robot.angles(q), angles, atol=1e-15)
    with pytest.raises(StateError, match=r"robot.configuration\(angles\) converts 6 angles"):
        robot.check_configuration(angles)
    bad = q.copy()
    bad[0] = 2.0  # (cos, sin) of joint 1 no longer a unit vector
    with pytest.raises(StateError, match="cos, sin"):
        robot.state(bad)


# --- other robots -----------------------------------------------------------------------------


def test_a_one_dof_arm_has_a_3_by_1_jacobian(tmp_path):
    path = _urdf(
        tmp_path,
        '<link name="base"/><link name="l1"/><link name="tool"/>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="2"/></joint>'
        '<joint name="f" type="fixed"><parent link="l1"/><child link="tool"/>'
        '<origin xyz="0.5 0 0"/></joint>',
    )
    robot = Robot.from_urdf(path, points=[[0.0, 0.0, 0.0]])
    jacobians = robot.state(np.array([0.3])).jacobians
    assert jacobians.shape == (1, 3, 1)
    np.testing.assert_allclose(jacobians[0, :, 0], [-0.5 * np.sin(0.3), 0.5 * np.cos(0.3), 0])


def test_planar_5r_and_3r_load_with_planar_jacobians():
    points = [[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]]
    five = Robot.from_urdf(DATA / "planar5r.urdf", points=points)
    three = Robot.from_urdf(
        DATA / "planar5r.urdf", points=points, locked={"joint4": 0.6, "joint5": 0.2}
    )
    assert (five.nv, three.nv) == (5, 3)
    q = five.configuration([0.3, 0.5, -0.4, 0.6, 0.2])
    assert np.linalg.matrix_rank(five.state(q).jacobians.reshape(9, 5), 1e-9) == 3
    np.testing.assert_allclose(
        five.positions(q), three.positions(three.configuration([0.3, 0.5, -0.4])), atol=1e-12
    )


def test_a_planar_3r_tracks_a_planar_line():
    robot = Robot.from_urdf(DATA / "planar3r.urdf")
    q0 = robot.configuration([0.2, 1.3, 1.2])
    run = simulate(Tracker(robot, _line_task(robot, q0, [1, 1, 0], 0.1), lead="auto", kp=250,
                           kv=70), q0, rate=100)  # fmt: skip
    assert run.max_position_error <= 1e-5


def test_zero_velocity_limits_are_no_limit():
    with pytest.warns(ModelWarning, match="joint range empty"):  # its ranges are [0, 0] too
        robot = Robot.from_urdf(ERD / "double_pendulum_description/urdf/double_pendulum.urdf")
    assert robot.model.velocityLimit.tolist() == [0.0, 0.0]  # as the URDF writes it
    assert robot.velocity_limit.tolist() == [np.inf, np.inf]


# --- malformed URDFs ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "words"),
    [
        (_arm(axis2="0 0 0"), ["'j2'", "zero axis"]),
        (_arm(limit2='lower="1" upper="-1"'), ["'j2'", "lower limit 1 > upper limit -1"]),
        (
            _arm(
                extra='<joint name="loop" type="fixed"><parent link="l1"/><child link="tool"/>'
                "</joint>"
            ),  # fmt: skip
            ["'tool'", "two parents", "'j3'", "'loop'"],
        ),
        (_arm(axis2="nan 0 1"), ["'j2'", "nan"]),
        (_arm(j2='<mimic joint="nojoint"/>'), ["mimic"]),
        ("<link", ["not well-formed"]),
    ],
    ids=["zero-axis", "lower-above-upper", "closed-loop", "nan-axis", "bad-mimic", "garbage"],
)
def test_malformed_urdfs_give_a_model_error_and_print_nothing(tmp_path, capfd, body, words):
    with pytest.raises(ModelError) as info:
        Robot.from_urdf(_urdf(tmp_path, body))
    for word in words:
        assert word in str(info.value)
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""


def test_the_parser_output_goes_into_the_error(tmp_path, capfd):
    good = '<limit lower="-3" upper="3" effort="1" velocity="2"/>'
    body = _arm().replace(good, good.replace('"-3"', '"x"'), 1)
    with pytest.raises(ModelError, match="parser said: Error") as info:
        Robot.from_urdf(_urdf(tmp_path, body))
    assert "lower" in str(info.value)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"tip": 5}, FrameTypeError, ["tip must be a name", "tool0"]),
        ({"locked": [1, 2]}, ModelTypeError, ["locked must map joint names"]),
        ({"locked": {"elbow_joint": "x"}}, ModelTypeError, ["'elbow_joint'"]),
        ({"locked": {"elbow_joint": 7.0}}, ModelError, ["7.0", "outside", "[-3.14159, 3.14159]"]),
        ({"locked": {"nope": 0.0}}, UnknownFrameError, ["'nope'", "elbow_joint"]),
        ({"locked": {"elbow_joint": True}}, ModelTypeError, ["True"]),
        ({"points": "abc"}, TypeError, ["control points", "'abc'"]),
        ({"points": [[0, 0, 0], [1, 0]]}, ValueError, ["rectangular"]),
        ({"tip": "nowhere"}, UnknownFrameError, ["'nowhere'", "tool0"]),
    ],
)
def test_bad_robot_arguments_name_the_value_and_the_choices(kwargs, error, words):
    with pytest.raises(error) as info:
        Robot.from_example("ur5", **kwargs)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize(
    ("path", "points", "rank"),
    [
        (DATA / "planar5r.urdf", None, 3),
        (DATA / "planar5r.urdf", [[0.0, 0.0, 0.0]], 2),
        (DATA / "planar3r.urdf", None, 3),
        (Path(__file__).resolve().parents[2] / "robots/sixr.urdf", None, 6),
        (Path(__file__).resolve().parents[2] / "robots/sixr.urdf", [[0.0, 0.0, 0.0]], 3),
    ],
)
def test_task_rank_tells_planar_from_spatial_arms(path, points, rank):
    assert Robot.from_urdf(path, points=points).task_rank == rank


def test_an_unknown_lead_lists_the_velocity_coordinates():
    robot = Robot.from_example("spatial3r", root_joint="planar", points=[[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="'nope'") as info:
        resolve_lead(robot, "nope")
    assert info.value.choices == robot.velocity_names
    with pytest.raises(TypeError):
        resolve_lead(robot, 1.5)
