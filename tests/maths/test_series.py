"""Faà di Bruno's formula and truncated series arithmetic (App. A, App. B)."""

from math import factorial

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from speedratio_pin.maths import series


def _explicit_bell(x):
    """Partial Bell polynomials B_{n,k} for n <= 4, written out."""
    x1, x2, x3, x4 = x
    b = np.zeros((5, 5))
    b[0, 0] = 1.0
    b[1, 1] = x1
    b[2, 1], b[2, 2] = x2, x1**2
    b[3, 1], b[3, 2], b[3, 3] = x3, 3 * x1 * x2, x1**3
    b[4, 1], b[4, 2], b[4, 3], b[4, 4] = x4, 4 * x1 * x3 + 3 * x2**2, 6 * x1**2 * x2, x1**4
    return b


def test_bell_matches_the_explicit_polynomials():
    rng = np.random.default_rng(30)
    for _ in range(5):
        x = rng.normal(size=4)
        np.testing.assert_allclose(series.bell(x, 4), _explicit_bell(x), rtol=1e-14, atol=1e-15)


def test_bell_row_sums_are_bell_numbers():
    # with all x_i = 1, Σ_k B_{n,k} counts the partitions of an n-set
    b = series.bell(np.ones(6), 6)
    np.testing.assert_array_equal(b.sum(axis=1), [1, 1, 2, 5, 15, 52, 203])


def test_bell_with_vector_arguments_is_elementwise():
    rng = np.random.default_rng(31)
    x = rng.normal(size=(4, 3))
    b = series.bell(x, 4)
    assert b.shape == (5, 5, 3)
    for c in range(3):
        np.testing.assert_allclose(b[..., c], _explicit_bell(x[:, c]), rtol=1e-14, atol=1e-15)


def _exp_sin_derivatives(t):
    """d^n/dt^n exp(sin t), n = 1..4, derived by hand."""
    c, s = np.cos(t), np.sin(t)
    f = np.exp(s)
    return f * np.array(
        [
            c,
            c**2 - s,
            c**3 - 3 * c * s - c,
            c**4 - 6 * c**2 * s - 4 * c**2 + 3 * s**2 + s,
        ]
    )


@pytest.mark.parametrize("t", [0.0, 0.7, -2.1])
def test_compose_exp_of_sin(t):
    c, s = np.cos(t), np.sin(t)
    inner = np.array([c, -s, -c, s])
    outer = np.full(4, np.exp(s))
    np.testing.assert_allclose(series.compose(outer, inner), _exp_sin_derivatives(t), rtol=1e-13)


def test_hand_derivatives_of_exp_sin_match_finite_differences():
    # guards the oracle above
    h, t = 1e-2, 0.7
    f = [np.exp(np.sin(t + k * h)) for k in range(-3, 4)]
    d1 = (f[1] - 8 * f[2] + 8 * f[4] - f[5]) / (12 * h)
    d2 = (-f[1] + 16 * f[2] - 30 * f[3] + 16 * f[4] - f[5]) / (12 * h**2)
    d3 = (f[0] - 8 * f[1] + 13 * f[2] - 13 * f[4] + 8 * f[5] - f[6]) / (8 * h**3)
    np.testing.assert_allclose(_exp_sin_derivatives(t)[:3], [d1, d2, d3], rtol=1e-6)


def test_compose_matches_exact_polynomial_composition():
    rng = np.random.default_rng(32)
    for p in (1, 2, 3, 4, 5):
        inner_poly = Polynomial(rng.normal(size=p + 2))
        outer_polys = [Polynomial(rng.normal(size=6)) for _ in range(3)]  # vector outer
        g0 = inner_poly(0.0)
        inner = np.array([inner_poly.deriv(k)(0.0) for k in range(1, p + 1)])
        outer = np.array([[f.deriv(k)(g0) for f in outer_polys] for k in range(1, p + 1)])
        expected = np.array(
            [[f(inner_poly).deriv(n)(0.0) for f in outer_polys] for n in range(1, p + 1)]
        )
        result = series.compose(outer, inner)
        assert result.shape == (p, 3)
        np.testing.assert_allclose(result, expected, rtol=1e-10, atol=1e-10)


def _cauchy(a, b) -> np.ndarray:
    """The product of two normalized series, truncated to the length of ``a``."""
    return np.convolve(a, b)[: len(a)]


def test_derivative():
    exp_series = np.array([1 / factorial(k) for k in range(6)])
    np.testing.assert_allclose(series.derivative(exp_series), exp_series[:5])
    vector = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    np.testing.assert_array_equal(series.derivative(vector), [[3.0, 4.0], [10.0, 12.0]])


def test_sqrt_and_reciprocal_are_binomial_series():
    k = np.arange(6)
    binom_half = np.array([np.prod([0.5 - j for j in range(i)]) / factorial(i) for i in k])
    one_plus_t = np.array([1.0, 1.0, 0, 0, 0, 0])
    np.testing.assert_allclose(series.sqrt(one_plus_t), binom_half, rtol=1e-14)
    np.testing.assert_allclose(series.reciprocal(one_plus_t), (-1.0) ** k, rtol=1e-14)
    rng = np.random.default_rng(33)
    a = np.concatenate([[rng.uniform(0.5, 2.0)], rng.normal(size=5)])
    np.testing.assert_allclose(_cauchy(series.sqrt(a), series.sqrt(a)), a, atol=1e-12)
    np.testing.assert_allclose(_cauchy(a, series.reciprocal(a)), np.eye(6)[0], atol=1e-12)
