"""The rigid-body singularity test of Eq. 37 (issue 22): one shared rate for all points.

At a rank-deficient stacked point Jacobian J' (3K × nv), the desired motion is ordinary when
P' (the body's velocity field at the points, one shared parameter) leaves col J', i.e.
rank [J' P'] = rank J' + 1, and non-ordinary (App. C) when P' ∈ col J'. The UR5 with the wrist
straight (wrist_2_joint = 0) loses the twist whose translation is along the tool axis: lines
along the tool axis and a screw about it with a pitch leave col J' (ordinary); lines across the
tool axis stay in it (non-ordinary). A test with a free rate per point found all of them
non-ordinary.
"""

import numpy as np
import pinocchio as pin
import pytest

import speedratio_pin as srp
from speedratio_pin.method.coordination import solve
from speedratio_pin.method.singular import (
    Singularity,
    body_motion,
    check_leavable,
    classify,
)

#: UR5 with the wrist straight (wrist_2_joint = 0), the pose of tests/control/test_guarantees.
Q_WRIST = np.array([0.0, -1.2, 1.5, -1.0, 0.0, 0.3])
#: spatial3r with the elbow straight (θ3 = 0): rank J = 2 (tests/method/test_singular.py).
Q_ELBOW = np.array([0.2, 0.3, 0.0])
#: the oracle's numerical rank: singular values above this fraction of the largest
RELATIVE_RANK = 1e-8


def _rank(matrix):
    values = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(values > RELATIVE_RANK * values[0]))


def _oracle(jac, motion):
    """Eq. 37 by SVD: ORDINARY iff rank [J' V] = rank J' + 1 (V scaled to |J'|)."""
    column = motion.reshape(-1)
    column = column * np.linalg.norm(jac, 2) / np.linalg.norm(column)
    rank_j, rank_a = _rank(jac), _rank(np.column_stack([jac, column]))
    assert rank_a in (rank_j, rank_j + 1)
    return Singularity.ORDINARY if rank_a == rank_j + 1 else Singularity.NON_ORDINARY


def _per_point_rates_in_range(jac, tangents, nv):
    """The old test: [J' | -T_1 ⊕ ... ⊕ -T_K] has a null motion with some u_i ≠ 0."""
    k = len(tangents)
    blocks = np.zeros((3 * k, k))
    for i, tangent in enumerate(tangents):
        blocks[3 * i : 3 * i + 3, i] = -tangent
    augmented = np.hstack([jac, blocks])
    _, values, right_t = np.linalg.svd(augmented)
    null = right_t[int(np.sum(values > RELATIVE_RANK * values[0])) :]
    return bool(np.abs(null[:, nv:]).max(initial=0.0) > 1e-6)


def _tasks(robot, q):
    """Lines of 0.1 m along ± each tool axis, and a screw about the tool axis, from rest."""
    pose = robot.tip_pose(q)
    axes = pose.rotation  # columns: the tool's x, y, z (the tool axis) in world axes
    tasks = {}
    for k, name in enumerate("xyz"):
        for sign, tag in ((1.0, "+"), (-1.0, "-")):
            tasks[f"{tag}{name}"] = srp.Task.line(pose, 0.1 * sign * axes[:, k], 2.0,
                                                  robot.points, degree=3)  # fmt: skip
    twist = np.concatenate([0.05 * axes[:, 2], 0.5 * axes[:, 2]])  # 0.05 m and 0.5 rad
    tasks["screw"] = srp.Task.screw(pose, twist, 2.0, robot.points, degree=3)
    return tasks


#: the expected class of each task at Q_WRIST (the oracle decides; these pin it down)
EXPECTED = {"+x": Singularity.NON_ORDINARY, "-x": Singularity.NON_ORDINARY,
            "+y": Singularity.NON_ORDINARY, "-y": Singularity.NON_ORDINARY,
            "+z": Singularity.ORDINARY, "-z": Singularity.ORDINARY,
            "screw": Singularity.ORDINARY}  # fmt: skip


@pytest.fixture(scope="module")
def wrist(ur5):
    q = ur5.configuration(Q_WRIST)
    return ur5, q, _tasks(ur5, q)


def test_the_pose_is_the_wrist_singularity(wrist):
    robot, q, _ = wrist
    assert q[robot.velocity_names.index("wrist_2_joint")] == 0.0
    model = robot.model
    tool = pin.computeFrameJacobian(model, model.createData(), q, robot.tip_frame_id,
                                    pin.LOCAL_WORLD_ALIGNED)  # fmt: skip
    values = np.linalg.svd(tool, compute_uv=False)
    assert values[-1] <= 1e-12 * values[0] and values[-2] >= 0.05 * values[0]
    assert abs(np.linalg.det(tool)) <= 1e-12
    assert _rank(robot.state(q).jacobians.reshape(9, 6)) == 5


@pytest.mark.parametrize("name", list(EXPECTED))
def test_three_points_classified_by_the_rigid_motion(wrist, name):
    robot, q, tasks = wrist
    derivatives = tasks[name].time_derivatives(0.0, 3)
    motion = body_motion(derivatives)
    jac = robot.state(q).jacobians.reshape(9, 6)
    assert classify(robot, q, motion) is _oracle(jac, motion) is EXPECTED[name]
    # the per-point-rate test called every one of them non-ordinary (issue 22)
    tangents = [g.T for g in tasks[name].path_geometries(0.0, 3)]
    assert _per_point_rates_in_range(jac, tangents, robot.nv)


@pytest.mark.parametrize("name", list(EXPECTED))
def test_the_start_check_refuses_only_the_non_ordinary(wrist, name):
    robot, q, tasks = wrist
    derivatives = tasks[name].time_derivatives(0.0, 3)
    if EXPECTED[name] is Singularity.ORDINARY:
        check_leavable(robot, robot.state(q), derivatives, 0.0)
    else:
        with pytest.raises(srp.SingularityError, match="non-ordinary"):
            check_leavable(robot, robot.state(q), derivatives, 0.0)


def test_body_motion_is_one_rigid_field_from_rest(wrist):
    """From rest P' = 0 and P'' = σ̈ dP/dσ: the field of Eq. 37, one rate for all points."""
    _, _, tasks = wrist
    task = tasks["screw"]
    derivatives = task.time_derivatives(0.0, 3)
    np.testing.assert_array_equal(derivatives[:, 1], 0.0)
    sigma_dd = task.timing.derivatives(0.0, 2)[2]
    shared = sigma_dd * task.path_derivatives(0.0, 1)[:, 1]  # dP_i/dσ, one σ for all points
    np.testing.assert_allclose(body_motion(derivatives), shared, atol=1e-15)
    moving = task.time_derivatives(1.0, 3)  # mid-run: P' itself
    np.testing.assert_array_equal(body_motion(moving), moving[:, 1])


def test_body_motion_of_a_quintic_start_is_the_jerk(wrist):
    robot, q, _ = wrist
    task = srp.Task.line(robot.tip_pose(q), [0.0, 0.0, 0.1], 2.0, robot.points, degree=5)
    derivatives = task.time_derivatives(0.0, 3)  # σ̇ = σ̈ = 0 at the start: P'''
    np.testing.assert_array_equal(body_motion(derivatives), derivatives[:, 3])
    np.testing.assert_array_equal(body_motion(derivatives[:, :3]), 0.0)  # at rest to order 2


@pytest.mark.parametrize("scale", [1e-9, 1.0, 1e9])
def test_the_class_does_not_depend_on_the_speed(wrist, scale):
    robot, q, tasks = wrist
    for name, task in tasks.items():
        motion = scale * body_motion(task.time_derivatives(0.0, 3))
        assert classify(robot, q, motion) is EXPECTED[name]


def test_the_residual_is_relative_to_the_motion(wrist):
    """A component outside col J' counts by its fraction of |P'|, not by its size."""
    robot, q, tasks = wrist
    jac = robot.state(q).jacobians.reshape(9, 6)
    lost = np.linalg.svd(jac)[0][:, 5]  # ⊥ col J'
    inside = body_motion(tasks["+x"].time_derivatives(0.0, 3)).reshape(9)
    size = np.linalg.norm(inside)
    for fraction, expected in ((1e-3, Singularity.ORDINARY), (1e-10, Singularity.NON_ORDINARY)):
        for scale in (1e-6, 1e6):
            motion = scale * (inside + fraction * size * lost)
            assert classify(robot, q, motion.reshape(3, 3)) is expected


def test_a_motion_at_rest_is_ordinary(wrist):
    robot, q, _ = wrist
    assert classify(robot, q, np.zeros((3, 3))) is Singularity.ORDINARY


def test_a_motion_of_the_wrong_shape_is_a_task_error(wrist):
    robot, q, _ = wrist
    with pytest.raises(srp.TaskError, match=r"\(3, 3\)"):
        classify(robot, q, np.zeros(9))
    with pytest.raises(srp.TaskError):
        classify(robot, q, np.full((3, 3), np.nan))


def test_away_from_the_wrist_singularity_it_is_nonsingular(ur5):
    q = ur5.configuration(Q_WRIST + np.array([0.0, 0.0, 0.0, 0.0, 0.3, 0.0]))
    for task in _tasks(ur5, q).values():
        motion = body_motion(task.time_derivatives(0.0, 3))
        assert classify(ur5, q, motion) is Singularity.NONSINGULAR


# -- App. C: one point on a 3-DOF arm stays non-ordinary ----------------------------------------


def test_one_point_app_c_start_stays_non_ordinary():
    arm3 = srp.Robot.from_example("spatial3r", points=[[0.0, 0.0, 0.0]])
    state = arm3.state(Q_ELBOW)
    jac, wrist = state.jacobians[0], state.positions[0]
    assert _rank(jac) == 2
    timing = srp.PolynomialTiming.rest_to_rest(1.0, 0.0, 0.1, degree=3)
    for tangent, expected in ((jac[:, 1], Singularity.NON_ORDINARY),
                              (np.cross(jac[:, 0], jac[:, 1]), Singularity.ORDINARY)):  # fmt: skip
        line = srp.Line(wrist, tangent / np.linalg.norm(tangent))
        motion = body_motion(srp.Task.point(line, timing).time_derivatives(0.0, 3))
        assert classify(arm3, Q_ELBOW, motion) is _oracle(jac, motion) is expected


# -- the stacked matrix at the wrist singularity: rank, and the still first-order motion --------


def _arcs(task):
    return np.array([g.arc_derivatives[:3] for g in task.path_geometries(0.0, 3)])


@pytest.mark.parametrize("seed", range(3))
def test_a_rank_deficient_stacked_matrix_is_found_deficient(ur5, seed):
    """With the wrist straight 𝕁 (Eq. 39) loses rank for every lead and task, and the solve says
    so (the SVD oracle decides), however the rounding of an inverse of its singular normal
    matrix comes out: a trace(M⁻¹) <= 0 is no condition number (issue 22: it was taken for
    one at half of these configurations, and the inverse's garbage for the ratios)."""
    rng = np.random.default_rng(seed)
    for _ in range(10):
        angles = rng.uniform(-2.0, 2.0, 6)
        angles[4] = rng.choice([0.0, -6.7e-17, 1e-16])  # wrist_2_joint straight, to rounding
        q = ur5.configuration(angles)
        state = ur5.state(q)
        for task in _tasks(ur5, q).values():
            arcs = _arcs(task)
            for lead in range(ur5.nv):
                c = solve(state, arcs, lead, 1)
                assert c.deficient is (_rank(c.stacked) < c.stacked.shape[1])


@pytest.mark.parametrize("name", ["+z", "-z", "screw"])
def test_the_still_solution_moves_no_point_at_first_order(wrist, name):
    """Led by a joint of null J', ``still=True`` takes the member of the solutions of Eq. 39 with
    u_1 = 0: r_λ = 0 at every point (the singular motion of Sec. 2.5), an exact solution."""
    robot, q, tasks = wrist
    state = robot.state(q)
    null = np.linalg.svd(state.jacobians.reshape(9, 6))[2][-1]
    scale = np.linalg.norm(state.jacobians.reshape(9, 6), 2)
    for lead in np.flatnonzero(np.abs(null) > 1e-3):
        c = solve(state, _arcs(tasks[name]), int(lead), 3, still=True)
        assert c.singular
        assert np.abs(c.u[0]).max() <= 1e-12 * scale
        assert np.linalg.norm(c.curve[0], axis=1).max() <= 1e-12 * scale
        assert c.residual[0] <= 1e-12 * scale


@pytest.mark.parametrize("limits", [None, srp.Limits(3.0, 15.0, count_jumps=True)])
@pytest.mark.parametrize("name", ["+z", "-z", "screw"])
def test_an_ordinary_wrist_start_from_rest_does_not_move_the_tool_at_first_order(
    wrist, name, limits
):
    """The task is at rest at t = 0, so the first command moves no control point at first order
    (J' q̇ = 0): it leaves along r_λλ (Eq. 32) or degrades. With the lead the points' own
    tangents chose (u_1 != 0, not the body's motion) the tool left at 0.5 m/s (issue 22)."""
    robot, q, tasks = wrist
    tracker = srp.Tracker(robot, tasks[name], period=0.01, limits=limits)
    command = tracker.step(0.0, q, np.zeros(robot.nv))
    jac = robot.state(q).jacobians
    speed = np.linalg.norm(jac @ command.dq, axis=1).max()
    scale = np.linalg.norm(jac.reshape(9, 6), 2) * (1.0 + np.linalg.norm(command.dq))
    assert speed <= 1e-12 * scale
