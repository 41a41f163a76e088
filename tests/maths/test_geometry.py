"""Frenet-Serret frame, curvature, torsion and κ_s of desired paths (Eqs. 3-6)."""

import numpy as np
import pytest
from helpers import random_unit, rotation

from speedratio_pin import Circle, Helix, Line, PathGeometry


def _helix(radius, pitch, frame, q):
    """Rows d^kR/dq^k, k = 0..3, of frame @ (r cos q, r sin q, c q), written out by hand."""
    c, s = np.cos(q), np.sin(q)
    rows = radius * np.array([[c, s, 0.0], [-s, c, 0.0], [-c, -s, 0.0], [s, -c, 0.0]])
    rows[0, 2] += pitch * q
    rows[1, 2] += pitch
    return rows @ frame.T


def _reparameterize(rows, t):
    """Derivatives in t of R(q(t)) with q = t^2 (chain rule by hand)."""
    d1, d2, d3 = 2 * t, 2.0, 0.0
    return np.array(
        [
            rows[0],
            rows[1] * d1,
            rows[2] * d1**2 + rows[1] * d2,
            rows[3] * d1**3 + 3 * rows[2] * d1 * d2 + rows[1] * d3,
        ]
    )


def _assert_frame_orthonormal(geometry):
    frame = np.array([geometry.T, geometry.N, geometry.B])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(frame), 1.0, atol=1e-12)


@pytest.mark.parametrize("direction", [1, -1])
def test_line_is_straight(direction):
    rng = np.random.default_rng(20)
    point, vector = rng.normal(size=3), 3.0 * rng.normal(size=3)
    geometry = PathGeometry.from_derivatives(Line(point, vector).derivatives(0.3, 3), direction)
    np.testing.assert_allclose(geometry.position, point + 0.3 * vector, atol=1e-15)
    np.testing.assert_allclose(geometry.T, direction * vector / np.linalg.norm(vector), atol=1e-15)
    assert geometry.kappa == 0.0
    assert geometry.tau == 0.0
    assert geometry.kappa_s == 0.0
    np.testing.assert_allclose(geometry.arc_derivatives[1:], 0.0, atol=1e-15)
    _assert_frame_orthonormal(geometry)


def test_circle_curvature_torsion_and_reversed_direction():
    rng = np.random.default_rng(21)
    for _ in range(3):
        center, radius, normal = rng.normal(size=3), rng.uniform(0.2, 2.0), random_unit(rng)
        circle, q = Circle(center, radius, normal), rng.uniform(-np.pi, np.pi)
        forward = PathGeometry.from_derivatives(circle.derivatives(q, 3), direction=1)
        backward = PathGeometry.from_derivatives(circle.derivatives(q, 3), direction=-1)
        for geometry in (forward, backward):
            np.testing.assert_allclose(geometry.kappa, 1.0 / radius, rtol=1e-12)
            assert abs(geometry.tau) < 1e-12
            assert abs(geometry.kappa_s) < 1e-12
            np.testing.assert_allclose(np.linalg.norm(geometry.position - center), radius)
            # the principal normal points to the center whatever the direction
            np.testing.assert_allclose(
                geometry.N, (center - geometry.position) / radius, atol=1e-12
            )
            _assert_frame_orthonormal(geometry)
        np.testing.assert_allclose(backward.T, -forward.T, atol=1e-15)
        np.testing.assert_allclose(backward.B, -forward.B, atol=1e-12)
        assert abs(forward.T @ normal) < 1e-12


def test_helix_curvature_and_torsion():
    rng = np.random.default_rng(22)
    for pitch in (0.3, -0.2, 1.5):
        radius, axis = rng.uniform(0.2, 2.0), random_unit(rng)
        helix, q = Helix(rng.normal(size=3), radius, axis, pitch), rng.uniform(-3, 3)
        scale = radius**2 + pitch**2
        for direction in (1, -1):
            geometry = PathGeometry.from_derivatives(helix.derivatives(q, 3), direction)
            np.testing.assert_allclose(geometry.kappa, radius / scale, rtol=1e-12)
            # torsion is a property of the curve, not of its orientation
            np.testing.assert_allclose(geometry.tau, pitch / scale, rtol=1e-12)
            assert abs(geometry.kappa_s) < 1e-12
            np.testing.assert_allclose(geometry.T @ axis, direction * pitch / np.sqrt(scale))
            _assert_frame_orthonormal(geometry)


def test_helix_and_line_derivatives_match_finite_differences():
    rng = np.random.default_rng(23)
    helix = Helix(rng.normal(size=3), 0.7, random_unit(rng), 0.25)
    line = Line(rng.normal(size=3), rng.normal(size=3))
    q, h = 0.4, 1e-4
    for path in (helix, line):
        rows = path.derivatives(q, 4)
        for k in range(1, 5):
            fd = path.derivatives(q + h, k - 1)[k - 1] - path.derivatives(q - h, k - 1)[k - 1]
            np.testing.assert_allclose(rows[k], fd / (2 * h), atol=1e-7)


def test_non_arc_length_parameter_gives_the_same_geometry():
    rng = np.random.default_rng(24)
    for _ in range(3):
        radius, pitch = rng.uniform(0.3, 1.5), rng.uniform(-0.5, 0.5)
        frame = rotation(random_unit(rng), rng.uniform(0, np.pi))
        t = rng.uniform(0.3, 1.5)
        direct = PathGeometry.from_derivatives(_helix(radius, pitch, frame, t**2))
        slow = PathGeometry.from_derivatives(_reparameterize(_helix(radius, pitch, frame, t**2), t))
        scale = radius**2 + pitch**2
        expected_t = _helix(radius, pitch, frame, t**2)[1] / np.sqrt(scale)
        for geometry in (direct, slow):
            np.testing.assert_allclose(geometry.T, expected_t, atol=1e-12)
            np.testing.assert_allclose(geometry.kappa, radius / scale, rtol=1e-12)
            np.testing.assert_allclose(geometry.tau, pitch / scale, rtol=1e-12, atol=1e-14)
            assert abs(geometry.kappa_s) < 1e-12
        np.testing.assert_allclose(slow.arc_derivatives, direct.arc_derivatives, atol=1e-12)


@pytest.mark.parametrize("direction", [1, -1])
def test_ellipse_curvature_derivative_is_analytic(direction):
    a, b = 1.3, 0.6
    for t in (0.2, 0.9, 2.5):
        c, s = np.cos(t), np.sin(t)
        rows = np.array(
            [[a * c, b * s, 0], [-a * s, b * c, 0], [-a * c, -b * s, 0], [a * s, -b * c, 0]]
        )
        geometry = PathGeometry.from_derivatives(rows, direction)
        g, dg = a**2 * s**2 + b**2 * c**2, 2 * (a**2 - b**2) * s * c
        np.testing.assert_allclose(geometry.T, direction * rows[1] / np.sqrt(g), atol=1e-12)
        np.testing.assert_allclose(geometry.kappa, a * b / g**1.5, rtol=1e-12)
        # dκ/ds = (dκ/dt) / |R'|, and s runs backwards when direction is -1
        kappa_s = direction * (-1.5 * a * b * g**-2.5 * dg) / np.sqrt(g)
        np.testing.assert_allclose(geometry.kappa_s, kappa_s, rtol=1e-10, atol=1e-13)
        assert abs(geometry.tau) < 1e-12
        assert geometry.N @ rows[0] < 0  # the normal points inward


def _cubic(t):
    """The twisted cubic (t, t^2, t^3): rows d^kR/dt^k, k = 0..3."""
    return np.array([[t, t**2, t**3], [1, 2 * t, 3 * t**2], [0, 2, 6 * t], [0, 0, 6.0]])


def _cubic_kappa(t):
    rows = _cubic(t)
    return np.linalg.norm(np.cross(rows[1], rows[2])) / np.linalg.norm(rows[1]) ** 3


def test_twisted_cubic_frenet_serret_against_finite_differences():
    for t in (-0.8, 0.1, 0.6):
        rows = _cubic(t)
        geometry = PathGeometry.from_derivatives(rows)
        speed = np.linalg.norm(rows[1])
        binormal = np.cross(rows[1], rows[2])
        tau = binormal @ rows[3] / (binormal @ binormal)
        h = 1e-3
        dkappa = (
            -_cubic_kappa(t + 2 * h)
            + 8 * _cubic_kappa(t + h)
            - 8 * _cubic_kappa(t - h)
            + _cubic_kappa(t - 2 * h)
        ) / (12 * h)
        np.testing.assert_allclose(geometry.kappa, _cubic_kappa(t), rtol=1e-12)
        np.testing.assert_allclose(geometry.tau, tau, rtol=1e-12)
        np.testing.assert_allclose(geometry.kappa_s, dkappa / speed, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(np.linalg.norm(geometry.arc_derivatives[0]), 1.0, rtol=1e-15)
        tangent = rows[1] / speed
        normal = rows[2] - (rows[2] @ tangent) * tangent  # Eq. 5
        normal /= np.linalg.norm(normal)
        np.testing.assert_allclose(geometry.N, normal, atol=1e-12)
        np.testing.assert_allclose(geometry.B, binormal / np.linalg.norm(binormal), atol=1e-12)
        kappa = _cubic_kappa(t)
        np.testing.assert_allclose(geometry.arc_derivatives[1], kappa * normal, atol=1e-12)
        sss = -(kappa**2) * tangent + dkappa / speed * normal + kappa * tau * geometry.B
        np.testing.assert_allclose(geometry.arc_derivatives[2], sss, atol=1e-8)


def test_higher_arc_derivatives_of_a_circle():
    radius = 0.8
    geometry = PathGeometry.from_derivatives(Circle([0.1, 0.2, 0.3], radius).derivatives(0.5, 5))
    assert geometry.order == 5
    for j in range(5):
        np.testing.assert_allclose(
            np.linalg.norm(geometry.arc_derivatives[j]), radius**-j, rtol=1e-12
        )
    np.testing.assert_allclose(
        geometry.arc_derivatives[2:], -geometry.arc_derivatives[:3] / radius**2, atol=1e-12
    )


def test_order_one_geometry_has_no_curvature():
    geometry = PathGeometry.from_derivatives(Circle([0, 0, 0], 1.0).derivatives(0.0, 1))
    assert geometry.order == 1
    assert geometry.kappa == 0.0 and geometry.tau == 0.0 and geometry.kappa_s == 0.0


def test_known_term_is_equation_3():
    rng = np.random.default_rng(25)
    rows = _cubic(0.4)
    geometry = PathGeometry.from_derivatives(rows)
    T, N, B = geometry.T, geometry.N, geometry.B  # noqa: N806
    k, tau, ks = geometry.kappa, geometry.tau, geometry.kappa_s
    s1, s2 = rng.normal(size=2)
    np.testing.assert_array_equal(geometry.known_term(np.array([]), 1), 0.0)
    np.testing.assert_allclose(geometry.known_term(np.array([s1]), 2), s1**2 * k * N, atol=1e-12)
    third = -(k**2) * s1**3 * T + (3 * s1 * s2 * k + ks * s1**3) * N + k * tau * s1**3 * B
    np.testing.assert_allclose(geometry.known_term(np.array([s1, s2]), 3), third, atol=1e-12)
