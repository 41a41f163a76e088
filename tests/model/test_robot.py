"""Finite-difference and independent-FK oracles for Robot and KinematicState (Eqs. 8-9)."""

import numpy as np
import pytest
from helpers import curve_derivatives, fk_points, joint_curve, random_configuration

from speedratio_pin import Robot, StateError

ROBOTS = {
    "sixr": {},
    "ur5": {},
    "panda": {},
    "spatial3r": {"points": [[0.0, 0.0, 0.0]]},
}
CONFIGURATIONS = 3


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return Robot.from_example(request.param, **ROBOTS[request.param])


def _cases(robot, seed):
    rng = np.random.default_rng(seed)
    for _ in range(CONFIGURATIONS):
        q = random_configuration(robot, rng)
        jet = [rng.normal(scale=0.5, size=robot.nv) for _ in range(3)]
        yield q, jet


def _third_derivative(f, h):
    """O(h^4) central stencil for f'''(0)."""
    return (-f(3 * h) + 8 * f(2 * h) - 13 * f(h) + 13 * f(-h) - 8 * f(-2 * h) + f(-3 * h)) / (
        8 * h**3
    )


def _second_derivative(f, h):
    """O(h^4) central stencil for f''(0)."""
    return (-f(2 * h) + 16 * f(h) - 30 * f(0.0) + 16 * f(-h) - f(-2 * h)) / (12 * h**2)


def _first_derivative(f, h):
    """O(h^4) central stencil for f'(0)."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def test_positions_match_an_independent_forward_kinematics(robot):
    for q, _ in _cases(robot, 1):
        expected = fk_points(robot, q)
        np.testing.assert_allclose(robot.positions(q), expected, atol=1e-12)
        np.testing.assert_allclose(robot.state(q).positions, expected, atol=1e-12)


def test_jacobians_match_central_differences(robot):
    h = 1e-3
    for q, _ in _cases(robot, 2):
        jacobians = robot.state(q).jacobians
        assert jacobians.shape == (robot.num_points, 3, robot.nv)
        for j in range(robot.nv):
            step = np.eye(robot.nv)[j]
            column = _first_derivative(lambda t, step=step: robot.positions(q + t * step), h)
            # truncation ~ h^4 |r^(5)| / 30 ~ 1e-13 m, rounding ~ 1e-16 / h
            np.testing.assert_allclose(jacobians[:, :, j], column, atol=1e-10)


def test_first_curve_derivative_is_jacobian_times_velocity(robot):
    for q, jet in _cases(robot, 3):
        state = robot.state(q)
        np.testing.assert_allclose(
            state.curve_derivative(jet[:1]), state.jacobians @ jet[0], atol=1e-14
        )


@pytest.mark.parametrize("order", [2, 3])
def test_curve_derivative_matches_finite_differences_along_the_joint_curve(robot, order):
    stencil = {2: _second_derivative, 3: _third_derivative}[order]
    h = 2e-2
    for q, jet in _cases(robot, 10 + order):
        state = robot.state(q)

        def curve(lam, q=q, jet=jet):
            return fk_points(robot, joint_curve(q, jet[:order], lam))

        # Richardson on the O(h^4) stencil: O(h^6) truncation, ~1e-10 m here; rounding of the
        # third-derivative stencil ~ 1e-16 m / h^3 ~ 1e-9 m at h/2
        expected = (16 * stencil(curve, h / 2) - stencil(curve, h)) / 15
        atol = {2: 1e-9, 3: 1e-8}[order]
        np.testing.assert_allclose(state.curve_derivative(jet[:order]), expected, atol=atol)
        # the top entry of the jet enters linearly through the Jacobian (Eq. 9)
        bumped = [*jet[: order - 1], jet[order - 1] + np.ones(robot.nv)]
        np.testing.assert_allclose(
            state.curve_derivative(bumped) - state.curve_derivative(jet[:order]),
            state.jacobians @ np.ones(robot.nv),
            atol=1e-12,
        )


def test_states_stay_valid_while_the_robot_computes_other_configurations(robot):
    (qa, jet_a), (qb, jet_b), (qc, _) = _cases(robot, 5)
    alone = []
    for q, jet in ((qa, jet_a), (qb, jet_b)):
        state = robot.state(q)
        curve = curve_derivatives(state, jet)
        alone.append((state.positions.copy(), state.jacobians.copy(), curve))
    a, b = robot.state(qa), robot.state(qb)
    robot.positions(qc)
    for _ in range(2):  # interleave every kind of call between the two states
        for state, jet, (positions, jacobians, curve) in (
            (a, jet_a, alone[0]),
            (b, jet_b, alone[1]),
        ):
            np.testing.assert_allclose(state.curve_derivative(jet[:2]), curve[1], atol=1e-14)
            robot.positions(qc)
            np.testing.assert_allclose(state.curve_derivative(jet), curve[2], atol=1e-14)
            np.testing.assert_allclose(state.jacobians, jacobians, atol=1e-14)
            np.testing.assert_allclose(state.positions, positions, atol=1e-14)
    np.testing.assert_allclose(curve_derivatives(a, jet_a), alone[0][2], atol=1e-14)


def test_state_configuration_is_read_only_and_a_copy():
    robot = Robot.from_example("sixr")
    q = np.zeros(6)
    state = robot.state(q)
    with pytest.raises(ValueError):
        state.q[0] = 1.0
    q[0] = 1.0
    assert state.q[0] == 0.0


@pytest.mark.parametrize("name", ["sixr", "spatial3r", "ur5", "panda", "xarm7"])
def test_default_points_are_three_non_collinear_points(name):
    robot = Robot.from_example(name)
    assert robot.num_points == 3
    assert robot.points.shape == (3, 3)
    np.testing.assert_array_equal(robot.points[0], 0.0)
    edges = robot.points[1:] - robot.points[0]
    area = np.linalg.norm(np.cross(edges[0], edges[1]))
    assert area > 1e-3 * np.linalg.norm(edges[0]) * np.linalg.norm(edges[1])
    assert np.min(np.linalg.norm(edges, axis=1)) > 1e-3


@pytest.mark.parametrize(
    ("name", "nv", "tip"),
    [
        ("ur5", 6, "tool0"),
        ("panda", 7, "panda_hand_tcp"),
        ("xarm7", 7, "link_eef"),
    ],
)
def test_example_robots(name, nv, tip):
    robot = Robot.from_example(name)
    assert (robot.nq, robot.nv) == (nv, nv)
    assert len(robot.joint_names) == nv
    assert robot.tip == tip
    assert robot.urdf_path.is_file()
    assert robot.model.nv == nv
    q = random_configuration(robot, np.random.default_rng(6))
    np.testing.assert_allclose(robot.positions(q), fk_points(robot, q), atol=1e-12)


def test_explicit_points_are_kept_in_the_tip_frame():
    points = [[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]]
    robot = Robot.from_example("ur5", points=points)
    np.testing.assert_array_equal(robot.points, points)
    q = random_configuration(robot, np.random.default_rng(7))
    np.testing.assert_allclose(robot.positions(q), fk_points(robot, q), atol=1e-12)


@pytest.mark.parametrize("q", [np.zeros(5), np.full(6, np.nan)])
def test_positions_validates_the_configuration(q):
    robot = Robot.from_example("sixr")
    with pytest.raises(StateError):
        robot.positions(q)
