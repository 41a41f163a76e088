"""Truncated Taylor-series arithmetic and Faà di Bruno's formula (paper App. A, App. B).

``derivative``, ``sqrt`` and ``reciprocal`` work on series stored as *normalized*
coefficients c_k = f^(k)(0) / k! along axis 0 (products are then Cauchy products);
``bell``, ``chain_matrix`` and ``compose`` take plain derivatives f^(k)(0). Vector-valued
arrays carry the vector on the trailing axis.
"""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = ["bell", "chain_matrix", "compose", "derivative", "sqrt", "reciprocal", "timed"]


def bell(x: np.ndarray, p: int) -> np.ndarray:
    """Partial Bell polynomials B_{n,k}(x_1, ..., x_{n-k+1}) for 0 <= k <= n <= p.

    ``x[i-1]`` is the i-th derivative of the inner function; returns a (p+1, p+1) array B[n, k].
    With them, Faà di Bruno's formula reads d^n f(g)/dt^n = Σ_k f^(k)(g) B_{n,k}(g', g'', ...).
    """
    b = np.zeros((p + 1, p + 1) + np.shape(x)[1:])
    b[0, 0] = 1.0
    for n in range(1, p + 1):
        for k in range(1, n + 1):
            b[n, k] = sum(
                comb(n - 1, i - 1) * x[i - 1] * b[n - i, k - 1] for i in range(1, n - k + 2)
            )
    return b


def chain_matrix(inner) -> np.ndarray:
    """Faà di Bruno's formula as a matrix: F[n, k] = B_{n,k}(g', g'', ...), F[0, 0] = 1.

    With f^(k) the derivatives of the outer function at g(0), d^n f(g)/dt^n = Σ_k F[n, k]
    f^(k) (App. B, Eq. B1). ``inner`` holds g', ..., g^(m) along axis 0 (trailing axes: several
    inner functions at once); the result is (m+1, m+1, ...), lower triangular.

    This is the package's one hand-written copy of the low orders: closed forms for m <= 3
    (every step's hot path: the task's time derivatives, the arc-length terms of the
    coordination equation, the lead rates and the joint command), the Bell polynomials of
    :func:`bell` above.
    """
    m = len(inner)
    if m > 3:
        chain = bell(np.asarray(inner, dtype=float), m)
        chain[0, 0] = 1.0
        return chain
    chain = np.zeros((m + 1, m + 1) + (inner.shape[1:] if isinstance(inner, np.ndarray) else ()))
    chain[0, 0] = 1.0
    if m >= 1:
        g1 = inner[0]
        chain[1, 1] = g1
    if m >= 2:
        chain[2, 1], chain[2, 2] = inner[1], g1 * g1
    if m >= 3:
        chain[3, 1], chain[3, 2], chain[3, 3] = inner[2], 3 * g1 * inner[1], g1**3
    return chain


def compose(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Derivatives of f(g(t)) at t = 0, orders 1..p (Faà di Bruno, Eqs. 23-25 and B1).

    Args:
        outer: (p, ...) derivatives f^(k), k = 1..p, at g(0).
        inner: (p,) derivatives g^(k)(0), k = 1..p.

    Returns:
        (p, ...) array whose row n-1 is d^n f(g)/dt^n.
    """
    return np.tensordot(chain_matrix(inner)[1:, 1:], outer, axes=(1, 0))


def derivative(a: np.ndarray) -> np.ndarray:
    """Series of the derivative: one term shorter."""
    k = np.arange(1, len(a)).reshape((-1,) + (1,) * (np.ndim(a) - 1))
    return a[1:] * k


def sqrt(a: np.ndarray) -> np.ndarray:
    """Series of sqrt(a) for a[0] > 0."""
    s = np.zeros(len(a))
    s[0] = np.sqrt(a[0])
    for k in range(1, len(a)):
        s[k] = (a[k] - sum(s[j] * s[k - j] for j in range(1, k))) / (2 * s[0])
    return s


def reciprocal(a: np.ndarray) -> np.ndarray:
    """Series of 1/a for a[0] != 0."""
    r = np.zeros(len(a))
    r[0] = 1.0 / a[0]
    for k in range(1, len(a)):
        r[k] = -sum(a[j] * r[k - j] for j in range(1, k + 1)) / a[0]
    return r


def timed(base: np.ndarray, rate: float, acceleration: float) -> np.ndarray:
    """(K, 4, 3) time derivatives of P(τ(t)) from its τ-derivatives, τ̇ = ν, τ̈ = α."""
    return chain_matrix(np.array([rate, acceleration, 0.0])) @ base
