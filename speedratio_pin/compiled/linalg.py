"""Small dense linear algebra of the compiled step: Cholesky, and 𝕁⁺ or J'⁺ by their factors.

The general path solves Eq. 39 by the pseudoinverse (``coordination._StackedSolver``); here
a full-column-rank 𝕁 is solved by the Cholesky factor of 𝕁ᵀ𝕁, and a rank-deficient one (one
self-motion) by the factor of :func:`truncated_factor`, applied per right-hand side by
:func:`pinv_apply`: no pseudoinverse matrix is formed. Every routine works on preallocated
blocks (no allocation) and leaves the conditioning product trace(M) trace(M⁻¹) (>= the
condition number of M) for the general path's conditioning test.
"""

from __future__ import annotations

import math

import numpy as np

from .layout import jit

__all__ = [
    "cholesky", "cholesky_solve", "gram", "inverse_trace", "pinv_apply", "truncated_factor",
]  # fmt: skip


@jit
def cholesky(a, lower):
    """Lower-triangular L with L Lᵀ = a (a symmetric); False when a is not positive definite."""
    n = a.shape[0]
    for i in range(n):
        for j in range(i + 1):
            acc = a[i, j]
            for k in range(j):
                acc -= lower[i, k] * lower[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                lower[i, i] = math.sqrt(acc)
            else:
                lower[i, j] = acc / lower[j, j]
        for j in range(i + 1, n):
            lower[i, j] = 0.0
    return True


@jit
def cholesky_solve(lower, b, x):
    """Solve L Lᵀ x = b (x may be b)."""
    n = lower.shape[0]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= lower[i, k] * x[k]
        x[i] = acc / lower[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= lower[k, i] * x[k]
        x[i] = acc / lower[i, i]


@jit
def gram(a, out):
    """Set out = aᵀa (both triangles); returns its trace."""
    m, n = a.shape
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for r in range(m):
                acc += a[r, i] * a[r, j]
            out[i, j] = acc
            out[j, i] = acc
    trace = 0.0
    for i in range(n):
        trace += out[i, i]
    return trace


@jit
def inverse_trace(lower, e):
    """trace(M⁻¹) = |L⁻¹|_F² of M = L Lᵀ, column by column of L⁻¹ (``e``: scratch, n)."""
    n = lower.shape[0]
    total = 0.0
    for col in range(n):
        for i in range(col, n):
            acc = 1.0 if i == col else 0.0
            for k in range(col, i):
                acc -= lower[i, k] * e[k]
            e[i] = acc / lower[i, i]
            total += e[i] * e[i]
    return total


@jit
def _unit(v):
    """Scale v to unit length (in place)."""
    acc = 0.0
    for i in range(v.shape[0]):
        acc += v[i] * v[i]
    norm = math.sqrt(acc)
    for i in range(v.shape[0]):
        v[i] /= norm


@jit
def _null_vector(lower, v, previous):
    """The smallest eigenvector of G by inverse iteration on the factor of G + δI: into v."""
    n = v.shape[0]
    for i in range(n):
        v[i] = 1.0 + 0.37 * i - 0.11 * i * i  # a fixed start, not orthogonal to v in practice
    _unit(v)
    for _ in range(8):
        for i in range(n):
            previous[i] = v[i]
        cholesky_solve(lower, v, v)
        _unit(v)
        change = 0.0
        for i in range(n):
            change = max(change, abs(v[i] - previous[i]))
        if change < 1e-15:
            break


@jit
def truncated_factor(a, g, shifted, lower, v, previous, e):
    """The factor of a⁺ (a: m × n of rank n - 1) truncated at rank n - 1, and its null vector.

    The smallest right singular vector v of ``a`` is the smallest eigenvector of G = aᵀa, found
    by inverse iteration on G + δI; then a⁺ = (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ, which is the truncated
    SVD pseudoinverse (G + s vvᵀ has the eigenvalues σ_1², ..., σ_{n-1}², s + σ_n²): ``lower``
    is left holding the factor of M = G + s vvᵀ for :func:`pinv_apply`. Returns
    trace(M) trace(M⁻¹) (>= its condition number), or inf when a factorization fails.
    """
    n = a.shape[1]
    trace = gram(a, g)
    if not trace > 0.0:
        return np.inf
    for i in range(n):
        for j in range(n):
            shifted[i, j] = g[i, j]
        shifted[i, i] += 1e-12 * trace
    if not cholesky(shifted, lower):
        return np.inf
    _null_vector(lower, v, previous)
    s = trace / n
    for i in range(n):
        for j in range(n):
            shifted[i, j] = g[i, j] + s * v[i] * v[j]
    if not cholesky(shifted, lower):
        return np.inf
    return (trace + s) * inverse_trace(lower, e)


@jit
def pinv_apply(a, lower, v, y, x):
    """Set x = a⁺ y with the factor of :func:`truncated_factor`: (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ y."""
    m, n = a.shape
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += a[r, i] * y[r]
        x[i] = acc
    cholesky_solve(lower, x, x)
    along = 0.0
    for i in range(n):
        along += v[i] * x[i]
    for i in range(n):
        x[i] -= along * v[i]
