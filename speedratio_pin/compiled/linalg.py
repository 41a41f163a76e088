"""Small dense linear algebra of the compiled step: Cholesky, and 𝕁⁺ or J'⁺ by their factors.

The general path solves Eq. 39 by the pseudoinverse (``coordination._StackedSolver``); here
a full-column-rank 𝕁 is solved by the Cholesky factor of 𝕁ᵀ𝕁, and a rank-deficient one (d
self-motions) by the factor of :func:`truncated_factor`, applied per right-hand side by
:func:`pinv_apply`: no pseudoinverse matrix is formed. Every routine works on preallocated
blocks (no allocation) and leaves the conditioning product trace(M) trace(M⁻¹) (>= the
condition number of M) for the general path's conditioning test.
"""

from __future__ import annotations

import math

import numpy as np

from .layout import entry, jit

__all__ = [
    "cholesky", "cholesky_solve", "deflated_solve", "gram", "inverse", "inverse_trace",
    "pinv_apply",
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


@entry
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
def _orthonormalize(basis):
    """Modified Gram-Schmidt on the rows of ``basis`` (in place)."""
    d, n = basis.shape
    for a in range(d):
        for b in range(a):
            along = 0.0
            for i in range(n):
                along += basis[a, i] * basis[b, i]
            for i in range(n):
                basis[a, i] -= along * basis[b, i]
        acc = 0.0
        for i in range(n):
            acc += basis[a, i] * basis[a, i]
        norm = math.sqrt(acc)
        for i in range(n):
            basis[a, i] /= norm


@jit
def _moved(basis, previous, e):
    """The largest |v - P v| of a row v of ``basis``, P the projector on ``previous``'s rows."""
    d, n = basis.shape
    change = 0.0
    for a in range(d):
        for i in range(n):
            e[i] = basis[a, i]
        for b in range(d):
            along = 0.0
            for i in range(n):
                along += basis[a, i] * previous[b, i]
            for i in range(n):
                e[i] -= along * previous[b, i]
        for i in range(n):
            change = max(change, abs(e[i]))
    return change


@jit
def _null_basis(lower, inv, basis, previous, e):
    """The d smallest eigenvectors of G, by subspace inverse iteration on the factor of G + δI.

    The rows of ``basis`` (d, n) end as an orthonormal basis of that subspace; they converge
    by the factor δ / (λ + δ) per iteration, λ the smallest eigenvalue of G off the subspace,
    and stop when no row moves off the last iterate's subspace by more than 1e-15.
    """
    d, n = basis.shape
    for a in range(d):  # a fixed start, not orthogonal to the null space in practice
        for i in range(n):
            first = 1.0 + 0.37 * i - 0.11 * i * i
            basis[a, i] = first if a == 0 else math.cos(0.7 * a * (i + 1))
    _orthonormalize(basis)
    for _ in range(12):
        for a in range(d):
            for i in range(n):
                previous[a, i] = basis[a, i]
            cholesky_solve(lower, inv, basis[a], basis[a])
        _orthonormalize(basis)
        if _moved(basis, previous, e) < 1e-15:
            break


@entry
def truncated_factor(g, trace, shifted, lower, inv, basis, previous, e):
    """The factor of a⁺ (a: m × n of rank n - d) truncated at rank n - d, and null a.

    ``g`` = G = aᵀa and ``trace`` its trace (:func:`gram`); d = the rows of ``basis``. The d
    smallest right singular vectors V of ``a`` are the smallest eigenvectors of G, found by
    :func:`_null_basis`; then a⁺ = (I - VᵀV)(G + s VᵀV)⁻¹ aᵀ, the truncated SVD pseudoinverse
    (G + s VᵀV has the eigenvalues σ_1², ..., σ_{n-d}², s + σ_{n-d+1}², ...): ``lower`` and
    ``inv`` are left holding the factor of M = G + s VᵀV for :func:`deflated_solve`. Returns
    trace(M) trace(M⁻¹) (>= its condition number), or inf when a factorization fails.
    ``previous`` (d, n) and ``e`` (n) are scratch.
    """
    n, d = g.shape[0], basis.shape[0]
    if not trace > 0.0:
        return np.inf
    for i in range(n):
        for j in range(n):
            shifted[i, j] = g[i, j]
        shifted[i, i] += 1e-12 * trace
    if not cholesky(shifted, lower, inv):
        return np.inf
    _null_basis(lower, inv, basis, previous, e)
    s = trace / n
    for i in range(n):
        for j in range(n):
            acc = g[i, j]
            for a in range(d):
                acc += s * basis[a, i] * basis[a, j]
            shifted[i, j] = acc
    if not cholesky(shifted, lower, inv):
        return np.inf
    return (trace + d * s) * inverse_trace(lower, inv, e)


@jit
def deflated_solve(lower, inv, basis, x):
    """Set x = (I - VᵀV)(G + s VᵀV)⁻¹ x with the factor of :func:`truncated_factor`."""
    cholesky_solve(lower, inv, x, x)
    for a in range(basis.shape[0]):
        along = 0.0
        for i in range(x.shape[0]):
            along += basis[a, i] * x[i]
        for i in range(x.shape[0]):
            x[i] -= along * basis[a, i]


@entry
def pinv_apply(a, lower, inv, basis, y, x):
    """Set x = a⁺ y with the factor of :func:`truncated_factor`: (I - VᵀV)(G + s VᵀV)⁻¹ aᵀ y."""
    m, n = a.shape
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += a[r, i] * y[r]
        x[i] = acc
    deflated_solve(lower, inv, basis, x)


@entry
def inverse(a, out):
    """Set out = a⁻¹ (a: d × d, overwritten) by Gauss-Jordan with partial pivoting.

    Returns |a|_F |a⁻¹|_F (>= the condition number of a), or inf where a pivot vanishes.
    """
    d = a.shape[0]
    size = 0.0
    for i in range(d):
        for j in range(d):
            size += a[i, j] * a[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(d):
        pivot = c
        for r in range(c + 1, d):
            if abs(a[r, c]) > abs(a[pivot, c]):
                pivot = r
        if not abs(a[pivot, c]) > 0.0:
            return np.inf
        for j in range(d):
            a[c, j], a[pivot, j] = a[pivot, j], a[c, j]
            out[c, j], out[pivot, j] = out[pivot, j], out[c, j]
        scale = 1.0 / a[c, c]
        for j in range(d):
            a[c, j] *= scale
            out[c, j] *= scale
        for r in range(d):
            if r != c and a[r, c] != 0.0:
                f = a[r, c]
                for j in range(d):
                    a[r, j] -= f * a[c, j]
                    out[r, j] -= f * out[c, j]
    inverse_size = 0.0
    for i in range(d):
        for j in range(d):
            inverse_size += out[i, j] * out[i, j]
    return math.sqrt(size * inverse_size)


@entry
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


@entry
def stacked_t_apply(M, y, x, nv):
    """Set x = 𝕁ᵀ y (the sums of aᵀ y without the zero terms of 𝕁's T columns)."""
    split = nv - 1
    for a in range(M.shape[1]):
        lo, hi = (0, M.shape[0]) if a < split else (3 * (a - split), 3 * (a - split) + 3)
        acc = 0.0
        for r in range(lo, hi):
            acc += M[r, a] * y[r]
        x[a] = acc
