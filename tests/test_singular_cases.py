"""tools/singular_cases.py: each case builds, starts as singular as it claims, leaves as it claims.

The oracle is a finite-difference Jacobian (central, of the tool pose or the points), not the
tool's own: its smallest singular value at q0, and its lost direction against the line's.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

singular_cases = pytest.importorskip("singular_cases")

EXPECTED = [
    "z1_near_line",
    "xarm6_near_line",
    "solo12_fl_knee_line",
    "b1z1_singular_line",
    "ur5_wrist_+x",
    "ur5_wrist_-x",
    "ur5_wrist_+y",
    "ur5_wrist_-y",
    "ur5_wrist_+z",
    "ur5_wrist_-z",
    "ur5_wrist_screw",
]
#: A clean start: σ_min / σ_max at most this.
CLEAN = 1e-8


def _build(name: str):
    if name.startswith("xarm6"):
        pytest.importorskip("pybullet_data")
    return singular_cases.build(name)


def _values(robot, angles) -> np.ndarray:
    """Tool (position, rotation vector) of a 6-DOF arm, else the stacked points."""
    q = robot.configuration(angles)
    if robot.nv != 6:
        return robot.positions(q).ravel()
    pose = robot.tip_pose(q)
    return np.concatenate([pose.translation, pin.log3(pose.rotation)])


def _fd_jacobian(robot, angles, eps: float = 1e-6) -> np.ndarray:
    """Central differences; rotations compared to the pose at ``angles`` (world axes)."""
    angles = np.asarray(angles, float)
    rot = robot.tip_pose(robot.configuration(angles)).rotation
    columns = []
    for j in range(robot.nv):
        step = np.zeros(robot.nv)
        step[j] = eps
        plus, minus = _values(robot, angles + step), _values(robot, angles - step)
        column = (plus - minus) / (2 * eps)
        if robot.nv == 6:
            turn = pin.log3(pin.exp3(plus[3:]) @ rot.T) - pin.log3(pin.exp3(minus[3:]) @ rot.T)
            column[3:] = turn / (2 * eps)
        columns.append(column)
    return np.array(columns).T


def robot_angles(case) -> np.ndarray:
    return case.robot.angles(case.q0)


@pytest.fixture(scope="module", params=EXPECTED)
def case(request):
    return _build(request.param)


def test_the_names_are_stable():
    assert singular_cases.names() == EXPECTED
    with pytest.raises(KeyError, match="known"):
        singular_cases.build("ur5_wrist_+w")


def test_a_case_is_a_benchmark_scene(case):
    from scenes import Scene

    assert isinstance(case, Scene)
    assert case.rate == 100.0 and case.reach_tolerance == 1e-3 and case.limits.count_jumps
    assert 1.0 <= case.duration <= 2.0
    np.testing.assert_allclose(case.limits.velocity, case.robot.velocity_limit)
    start = case.task.positions(case.task.t_start)
    np.testing.assert_allclose(start, case.robot.positions(case.q0), atol=1e-12)
    if case.direction is not None:
        travel = case.task.positions(case.task.t_end) - start
        np.testing.assert_allclose(travel, np.broadcast_to(0.03 * case.direction, travel.shape),
                                   atol=1e-12)  # fmt: skip


def test_the_start_is_as_singular_as_claimed(case):
    robot, angles = case.robot, robot_angles(case)
    shifted = case.singular_angles.copy()
    shifted[case.joint] += case.offset
    np.testing.assert_allclose(angles, shifted, atol=1e-15)
    values = np.linalg.svd(_fd_jacobian(robot, angles), compute_uv=False)
    ratio = values[-1] / values[0]
    if case.offset == 0.0:
        assert ratio <= CLEAN
        return
    # near: σ_min grows at first order with the offset, at the rate |uᵀ (∂J/∂θ_j) v|
    left, _, right_t = np.linalg.svd(_fd_jacobian(robot, case.singular_angles))
    step = np.zeros(robot.nv)
    step[case.joint] = 1e-4
    slope = (_fd_jacobian(robot, case.singular_angles + step)
             - _fd_jacobian(robot, case.singular_angles - step)) / 2e-4  # fmt: skip
    rate = abs(left[:, -1] @ slope @ right_t[-1])
    low, high = 0.5 * rate * case.offset / values[0], 2.0 * rate * case.offset / values[0]
    assert 1e-6 < low <= ratio <= high < 1e-2


def test_the_line_leaves_along_the_lost_direction(case):
    if not case.along_lost:
        pytest.skip("a fixed direction (the UR5 wrist cases)")
    lost = np.linalg.svd(_fd_jacobian(case.robot, case.singular_angles))[0][:, -1]
    translation = lost[:3]
    assert np.linalg.norm(translation) >= 0.3
    assert abs(translation / np.linalg.norm(translation) @ case.direction) == pytest.approx(
        1, abs=1e-6
    )
    # the fixed-orientation line's tool twist (d, 0) is not in col J at the start
    twist = np.concatenate([case.direction, np.zeros(3)])[: len(lost)]
    assert abs(lost @ twist) >= 0.3


def test_the_ur5_wrist_is_straight_and_the_motions_as_named(case):
    if not case.name.startswith("ur5_wrist_"):
        pytest.skip("not a UR5 wrist case")
    angles = robot_angles(case)
    assert case.joint == 4 and abs(angles[4]) <= 1e-9
    motion = case.name.removeprefix("ur5_wrist_")
    if motion != "screw":
        axis = np.eye(3)["xyz".index(motion[1])] * (1.0 if motion[0] == "+" else -1.0)
        np.testing.assert_array_equal(case.direction, axis)
        return
    start = case.robot.tip_pose(case.q0)
    positions = case.task.positions(case.task.t_end)
    rotation = pin.exp3(0.5 * start.rotation[:, 2]) @ start.rotation
    expected = (case.robot.points @ rotation.T) + start.translation
    np.testing.assert_allclose(positions, expected, atol=1e-12)
