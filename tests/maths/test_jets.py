"""Control-point derivatives above order 3 (Taylor-mode jets) and higher-order contact."""

from math import factorial

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    curve_derivatives,
    fk_points,
    halving_ratios,
    joint_curve,
    random_configuration,
    random_unit,
)

from speedratio_pin import MAX_ORDER, PathGeometry, Robot, coordinate
from speedratio_pin.maths.jets import point_jets

ROBOTS = [("sixr", None), ("ur5", None), ("panda", None), ("spatial3r", [[0.0, 0.0, 0.0]])]


@pytest.mark.parametrize(("name", "points"), ROBOTS)
def test_jets_agree_with_pinocchio_up_to_order_3(name, points):
    robot = Robot.from_example(name, points=points)
    rng = np.random.default_rng(41)
    for _ in range(3):
        q = random_configuration(robot, rng)
        jet = rng.normal(size=(3, robot.nv))
        expected = curve_derivatives(robot.state(q), jet)  # Pinocchio, orders 1-3
        got = point_jets(robot.model, robot.model.createData(), q, robot.points_in_joint, jet)
        np.testing.assert_allclose(got, expected, atol=1e-10)


@pytest.mark.parametrize(("name", "points"), ROBOTS[:3])
def test_jets_are_the_taylor_coefficients_of_the_forward_kinematics(name, points):
    """r(θ(h)) - Σ_k r^(k) h^k/k! = O(h^(p+1)), with r from yourdfpy, for p = 5."""
    robot = Robot.from_example(name, points=points)
    rng = np.random.default_rng(42)
    q = random_configuration(robot, rng)
    jet = 0.5 * rng.normal(size=(5, robot.nv))
    derivs = curve_derivatives(robot.state(q), jet)  # orders 4 and 5 from the jets
    start = fk_points(robot, q)

    def error(h):
        predicted = start + sum(derivs[k] * h ** (k + 1) / factorial(k + 1) for k in range(5))
        return np.abs(fk_points(robot, joint_curve(q, jet, h)) - predicted).max()

    ratios = halving_ratios(error, steps=(0.16, 0.08, 0.04, 0.02))
    assert ratios[-1] == pytest.approx(2**6, rel=0.15), ratios


def _screw_geometries(points, rng, order):
    """A random rigid screw through ``points``: geometries and the desired point paths."""
    omega, pitch = random_unit(rng), rng.uniform(-0.3, 0.3)
    center = points.mean(axis=0) + rng.normal(scale=0.3, size=3)
    twist = np.concatenate([pitch * omega - np.cross(omega, center), omega])
    hat = np.zeros((4, 4))
    hat[:3, :3] = pin.skew(omega)
    hat[:3, 3] = twist[:3]
    geometries, paths = [], []
    for p in points:
        derivs = [(np.linalg.matrix_power(hat, k) @ np.append(p, 1))[:3] for k in range(order + 1)]
        geometries.append(PathGeometry.from_derivatives(np.array(derivs)))
        speed = np.linalg.norm(derivs[1])  # a screw moves every point at a constant speed
        paths.append(lambda s, p=p, v=speed: pin.exp6(s / v * twist).act(p))
    return geometries, paths


@pytest.mark.parametrize("p", [4, 5])
def test_coordination_has_contact_of_order_p_plus_one_above_order_3(p):
    assert MAX_ORDER >= p
    robot = Robot.from_example("sixr")
    rng = np.random.default_rng(43)
    q = np.deg2rad([10.0, 30.0, -60.0, 20.0, 40.0, 10.0])
    geometries, paths = _screw_geometries(robot.positions(q), rng, p)
    result = coordinate(robot, q, geometries, 1, p)
    scale = np.linalg.norm(result.curve.reshape(p, -1), axis=1)  # |d^k r/dλ^k| per order
    assert np.all(result.residual <= 1e-12 * np.maximum(1.0, scale)), (
        result.residual,
        scale,
    )

    def error(h):
        generated = fk_points(robot, joint_curve(q, result.n, h))
        s = [
            sum(result.s[k, i] * h ** (k + 1) / factorial(k + 1) for k in range(p))
            for i in range(3)
        ]
        return max(np.linalg.norm(generated[i] - paths[i](s[i])) for i in range(3))

    ratios = halving_ratios(error, steps=(0.16, 0.08, 0.04, 0.02))
    assert ratios[-1] == pytest.approx(2 ** (p + 1), rel=0.2), ratios
