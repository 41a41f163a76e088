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
    "cholesky", "cholesky_solve", "deflated_solve", "gram", "inverse_trace", "pinv_apply",
    "stacked_gram", "stacked_t_apply", "truncated_factor",
]  # fmt: skip


@jit
def cholesky(a, lower, inv):
    """Lower-triangular L with L Lᵀ = a (a symmetric) and inv = 1 / diag(L), or False.

    False when a is not positive definite. The reciprocals take the divisions out of the
    solves' dependency chains.
    """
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
                inv[i] = 1.0 / lower[i, i]
            else:
                lower[i, j] = acc * inv[j]
        for j in range(i + 1, n):
            lower[i, j] = 0.0
    return True


@jit
def cholesky_solve(lower, inv, b, x):
    """Solve L Lᵀ x = b (x may be b; inv = 1 / diag(L))."""
    n = lower.shape[0]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= lower[i, k] * x[k]
        x[i] = acc * inv[i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= lower[k, i] * x[k]
        x[i] = acc * inv[i]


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
def inverse_trace(lower, inv, e):
    """trace(M⁻¹) = |L⁻¹|_F² of M = L Lᵀ, column by column of L⁻¹ (``e``: scratch, n)."""
    n = lower.shape[0]
    total = 0.0
    for col in range(n):
        for i in range(col, n):
            acc = 1.0 if i == col else 0.0
            for k in range(col, i):
                acc -= lower[i, k] * e[k]
            e[i] = acc * inv[i]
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
def _null_vector(lower, inv, v, previous):
    """The smallest eigenvector of G by inverse iteration on the factor of G + δI: into v."""
    n = v.shape[0]
    for i in range(n):
        v[i] = 1.0 + 0.37 * i - 0.11 * i * i  # a fixed start, not orthogonal to v in practice
    _unit(v)
    for _ in range(8):
        for i in range(n):
            previous[i] = v[i]
        cholesky_solve(lower, inv, v, v)
        _unit(v)
        change = 0.0
        for i in range(n):
            change = max(change, abs(v[i] - previous[i]))
        if change < 1e-15:
            break


@jit
def truncated_factor(g, trace, shifted, lower, inv, v, previous, e):
    """The factor of a⁺ (a: m × n of rank n - 1) truncated at rank n - 1, and its null vector.

    ``g`` = G = aᵀa and ``trace`` its trace (:func:`gram`). The smallest right singular vector
    v of ``a`` is the smallest eigenvector of G, found by inverse iteration on G + δI; then
    a⁺ = (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ, which is the truncated SVD pseudoinverse (G + s vvᵀ has the
    eigenvalues σ_1², ..., σ_{n-1}², s + σ_n²): ``lower`` and ``inv`` are left holding the
    factor of M = G + s vvᵀ for :func:`deflated_solve`. Returns trace(M) trace(M⁻¹) (>= its
    condition number), or inf when a factorization fails.
    """
    n = g.shape[0]
    if not trace > 0.0:
        return np.inf
    for i in range(n):
        for j in range(n):
            shifted[i, j] = g[i, j]
        shifted[i, i] += 1e-12 * trace
    if not cholesky(shifted, lower, inv):
        return np.inf
    _null_vector(lower, inv, v, previous)
    s = trace / n
    for i in range(n):
        for j in range(n):
            shifted[i, j] = g[i, j] + s * v[i] * v[j]
    if not cholesky(shifted, lower, inv):
        return np.inf
    return (trace + s) * inverse_trace(lower, inv, e)


@jit
def deflated_solve(lower, inv, v, x):
    """Set x = (I - vvᵀ)(G + s vvᵀ)⁻¹ x with the factor of :func:`truncated_factor`."""
    cholesky_solve(lower, inv, x, x)
    along = 0.0
    for i in range(x.shape[0]):
        along += v[i] * x[i]
    for i in range(x.shape[0]):
        x[i] -= along * v[i]


@jit
def pinv_apply(a, lower, inv, v, y, x):
    """Set x = a⁺ y with the factor of :func:`truncated_factor`: (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ y."""
    m, n = a.shape
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += a[r, i] * y[r]
        x[i] = acc
    deflated_solve(lower, inv, v, x)


@jit
def stacked_gram(M, out, nv):
    """Set out = 𝕁ᵀ𝕁 for 𝕁 = [J* | -T] (Eq. 39): column nv - 1 + i is zero but in rows 3i..3i+2.

    The same sums as :func:`gram`'s, without their zero terms; returns the trace.
    """
    split = nv - 1
    for i in range(M.shape[1]):
        for j in range(i + 1):
            lo, hi = 0, M.shape[0]
            if i >= split:  # a T column: its three rows (none in common with another T)
                lo, hi = 3 * (i - split), 3 * (i - split) + 3
                if j >= split and j != i:
                    lo = hi
            acc = 0.0
            for r in range(lo, hi):
                acc += M[r, i] * M[r, j]
            out[i, j] = acc
            out[j, i] = acc
    trace = 0.0
    for i in range(M.shape[1]):
        trace += out[i, i]
    return trace


@jit
def stacked_t_apply(M, y, x, nv):
    """Set x = 𝕁ᵀ y (the sums of aᵀ y without the zero terms of 𝕁's T columns)."""
    split = nv - 1
    for a in range(M.shape[1]):
        lo, hi = (0, M.shape[0]) if a < split else (3 * (a - split), 3 * (a - split) + 3)
        acc = 0.0
        for r in range(lo, hi):
            acc += M[r, a] * y[r]
        x[a] = acc
