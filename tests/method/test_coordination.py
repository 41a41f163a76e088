"""Contact order of the coordination solution, checked with an independent FK (Eqs. 12-16, 39).

Order p coordination makes the generated paths r_i(θ(λ)) and the desired paths R_i(s_i(λ))
agree to order p, so their gap is O(λ^(p+1)) and halves by 2^(p+1) when λ halves.
"""

import numpy as np
import pytest
from helpers import (
    THETA0,
    fk_points,
    fk_tip,
    halving_ratios,
    joint_curve,
    random_configuration,
    random_unit,
    rotation,
    skew,
    taylor,
    well_conditioned,
)

from speedratio_pin import Circle, Helix, Line, PathGeometry, Robot, coordinate

ORDERS = (1, 2, 3)
RATIO_TOLERANCE = 0.1  # relative, on the last halving (h = 0.01 -> 0.005)


def _well_conditioned(robot, rng):
    """A random configuration whose stacked point Jacobian is far from singular, and it."""
    q = well_conditioned(robot, rng, lambda r: random_configuration(robot, r))
    return q, robot.state(q).jacobians.reshape(-1, robot.nv)


def _screw_task(points, rng):
    """Every point turns about a random screw axis: P_i(σ) = c + Rot(ω, σ)(p_i - c) + h σ ω."""
    omega, pitch = random_unit(rng), rng.uniform(-0.3, 0.3)
    center = points.mean(axis=0) + rng.normal(scale=0.3, size=3)
    k = skew(omega)
    rows = np.array([[d, k @ d + pitch * omega, k @ k @ d, k @ k @ k @ d] for d in points - center])
    rows[:, 0] += center

    def desired(i, sigma):
        return center + rotation(omega, sigma) @ (points[i] - center) + pitch * sigma * omega

    geometries = [PathGeometry.from_derivatives(r) for r in rows]
    return geometries, np.linalg.norm(rows[:, 1], axis=1), desired, rows[:, 1]


def _lead(jac, velocity):
    """The joint that moves most for the desired point velocities (a non-dwelling lead)."""
    rates = np.linalg.lstsq(jac, velocity.reshape(-1), rcond=None)[0]
    return int(np.argmax(np.abs(rates)))


def _gap(robot, q, coordination, desired):
    """h -> max_i |r_i(θ(h)) - R_i(s_i(h))|, r by yourdfpy, R by the desired paths."""

    def gap(h):
        generated = fk_points(robot, joint_curve(q, coordination.n, h))
        return max(
            np.linalg.norm(generated[i] - desired(i, taylor(coordination.s[:, i], h)))
            for i in range(robot.num_points)
        )

    return gap


def _assert_contact_order(ratios, p):
    np.testing.assert_allclose(ratios[-1], 2.0 ** (p + 1), rtol=RATIO_TOLERANCE)


def _screw_cases(name, seed, count=3):
    robot = Robot.from_example(name)
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, jac = _well_conditioned(robot, rng)
        geometries, speeds, desired, velocity = _screw_task(robot.positions(q), rng)
        arc = lambda i, s, desired=desired, speeds=speeds: desired(i, s / speeds[i])  # noqa: E731
        yield robot, q, geometries, _lead(jac, velocity), arc


@pytest.mark.parametrize(("name", "seed"), [("sixr", 40), ("ur5", 41), ("panda", 42)])
@pytest.mark.parametrize("p", ORDERS)
def test_contact_order_of_rigid_screw_motions(name, seed, p):
    for robot, q, geometries, lead, desired in _screw_cases(name, seed):
        coordination = coordinate(robot, q, geometries, lead, p)
        assert not coordination.singular
        np.testing.assert_allclose(coordination.residual, 0.0, atol=1e-10)
        _assert_contact_order(halving_ratios(_gap(robot, q, coordination, desired)), p)


@pytest.mark.parametrize(("name", "seed"), [("spatial3r", 50), ("panda", 51)])
@pytest.mark.parametrize("p", ORDERS)
def test_contact_order_of_helices_through_one_point(name, seed, p):
    # spatial3r: the 3x3 system of Sec. 2.3; panda: redundant, minimum-norm speed ratios
    robot = Robot.from_example(name, points=[[0.0, 0.0, 0.0]])
    rng = np.random.default_rng(seed)
    for case in range(4):
        q, jac = _well_conditioned(robot, rng)
        radius, pitch = rng.uniform(0.2, 1.0), rng.uniform(-0.4, 0.4)
        axis, q0, direction = random_unit(rng), rng.uniform(-np.pi, np.pi), (-1) ** case
        shift = Helix(np.zeros(3), radius, axis, pitch).derivatives(q0, 0)[0]
        helix = Helix(robot.positions(q)[0] - shift, radius, axis, pitch)
        geometry = PathGeometry.from_derivatives(helix.derivatives(q0, 3), direction)
        speed = np.hypot(radius, pitch)  # |dR/dq| of a helix: arc length is linear in q

        def desired(i, s, helix=helix, q0=q0, direction=direction, speed=speed):
            return helix.derivatives(q0 + direction * s / speed, 0)[0]

        coordination = coordinate(robot, q, [geometry], _lead(jac, geometry.T), p)
        assert not coordination.singular
        np.testing.assert_allclose(coordination.residual, 0.0, atol=1e-10)
        _assert_contact_order(halving_ratios(_gap(robot, q, coordination, desired)), p)


def _lamina(theta):
    """The paper's Sec. 4 task at ``theta``: three points translating along equal circles."""
    pose = fk_tip(Robot.from_example("sixr"), theta)
    offsets = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, -0.25], [0.5, 0.0, 0.25]])
    robot = Robot.from_example("sixr", points=offsets @ pose[:3, :3])  # rows R0^T offset
    q0, radius = 3.7068, 0.94
    center = pose[:3, 3] - radius * np.array([np.cos(q0), np.sin(q0), 0.0])
    circles = [Circle(center + offset, radius) for offset in offsets]
    for circle, point in zip(circles, robot.positions(theta)):
        np.testing.assert_allclose(circle.derivatives(q0, 0)[0], point, atol=1e-12)
    geometries = [
        PathGeometry.from_derivatives(c.derivatives(q0, 3), direction=-1) for c in circles
    ]

    def desired(i, s):
        return circles[i].derivatives(q0 - s / radius, 0)[0]

    return robot, geometries, desired


def test_singular_start_of_the_paper():
    robot, geometries, desired = _lamina(THETA0)
    coordination = coordinate(robot, THETA0, geometries, "theta2", 3)
    assert coordination.singular
    jac_scale = np.max(np.linalg.norm(robot.state(THETA0).jacobians, axis=1))
    assert np.max(np.abs(coordination.u[0])) < 1e-12 * jac_scale
    np.testing.assert_allclose(coordination.residual, 0.0, atol=1e-10)
    # the null-space motion of the straight elbow: θ3' = -(l1 + l2) / l2 θ2', θ1' = 0 (Eq. 28)
    np.testing.assert_allclose(coordination.n[0, :3], [0.0, 1.0, -2.7 / 1.5], atol=1e-12)
    for i, geometry in enumerate(geometries):
        np.testing.assert_allclose(coordination.curve[0, i], 0.0, atol=1e-12)
        for k in (1, 2):  # r_λλ and r_λλλ are parallel to T (Sec. 2.5)
            derivative = coordination.curve[k, i]
            assert np.linalg.norm(derivative) > 0.1
            cross = np.linalg.norm(np.cross(derivative, geometry.T))
            assert cross < 1e-12 * np.linalg.norm(derivative)
    # geometric contact of order 3 still holds: R(s(λ)) with s_λ = 0 (Eqs. 29-30)
    _assert_contact_order(halving_ratios(_gap(robot, THETA0, coordination, desired)), 3)


def test_the_same_task_off_the_singularity_is_not_singular():
    theta = THETA0 + np.deg2rad([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
    robot, geometries, desired = _lamina(theta)
    coordination = coordinate(robot, theta, geometries, "theta2", 3)
    assert not coordination.singular
    assert np.min(np.abs(coordination.u[0])) > 1e-3
    np.testing.assert_allclose(coordination.residual, 0.0, atol=1e-10)
    _assert_contact_order(halving_ratios(_gap(robot, theta, coordination, desired)), 3)


def test_residual_flags_a_task_no_rigid_body_can_follow():
    robot = Robot.from_example("sixr")
    rng = np.random.default_rng(60)
    for _ in range(3):
        q, _ = _well_conditioned(robot, rng)
        geometries = [
            PathGeometry.from_derivatives(Line(p, random_unit(rng)).derivatives(0.0, 3))
            for p in robot.positions(q)
        ]
        coordination = coordinate(robot, q, geometries, 0, 3)
        assert coordination.residual[0] > 1e-3 * np.max(np.abs(robot.state(q).jacobians))


def test_solution_structure_and_consistency():
    robot, q, geometries, lead, _ = next(_screw_cases("ur5", 70, count=1))
    state = robot.state(q)
    full = coordinate(robot, state, geometries, robot.joint_names[lead], 3)
    assert full.order == 3 and full.lead == lead
    assert full.n.shape == (3, robot.nv)
    assert full.u.shape == full.s.shape == (3, robot.num_points)
    assert full.curve.shape == (3, robot.num_points, 3)
    np.testing.assert_array_equal(full.n[:, lead], [1.0, 0.0, 0.0])
    for p in (1, 2):  # lower orders do not depend on the requested order
        lower = coordinate(robot, q, geometries, lead, p)
        np.testing.assert_allclose(lower.n, full.n[:p], atol=1e-12)
        np.testing.assert_allclose(lower.s, full.s[:p], atol=1e-12)
    for k in range(1, 4):  # curve is the generated path's derivative (Eq. 9)
        np.testing.assert_allclose(
            full.curve[k - 1], state.curve_derivative(full.n[:k]), atol=1e-10
        )
    for i, geometry in enumerate(geometries):
        r1, u = full.curve[0, i], full.u[:, i]
        np.testing.assert_allclose(r1, full.s[0, i] * geometry.T, atol=1e-12)  # Eq. 14
        # Eq. 19: r_λ · r_λ = u1², r_λλ · r_λ = u1 u2, r_λλλ · r_λ = u1 u3
        np.testing.assert_allclose(full.curve[:, i] @ r1, u[0] * u, atol=1e-10)
