"""Stages of the compiled step that solve Eq. 39 for orders 1..p (coordination.py, Eqs. 9-16).

:func:`factor` factors 𝕁 once; :func:`rule_setup` prepares the self-motion rule of a redundant
arm with one self-motion (redundancy.SelfMotion); :func:`solve_orders` forms the known terms
Ψ_p (Eqs. 10-14), solves 𝕁 x = Ψ_p, moves x along null 𝕁 by the rule (R_p) and keeps n̄_p,
u_p, s_p and r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9) in their blocks of W.
"""

from __future__ import annotations

import math

from .kinematics_terms import curve_rows, jacobian_rows
from .layout import (
    I_K,
    I_NV,
    I_ORDER,
    I_RANK,
    I_RED,
    P_O_W,
    V_CUR,
    V_E,
    V_INV,
    V_JINV,
    V_JNULL,
    V_KT,
    V_NULL,
    V_PREV,
    V_TOT,
    V_X,
    V_Z0,
    V_Z1,
    V_Z2,
    V_ZERO,
    W_ARC,
    W_CURVE,
    W_GRAM,
    W_JAC,
    W_JGRAM,
    W_JLOW,
    W_JSHIFT,
    W_JT,
    W_KNOWN,
    W_LOW,
    W_MAT,
    W_N,
    W_PHI,
    W_PTS,
    W_RHS,
    W_S,
    W_SHIFT,
    W_TERMS,
    W_U,
    W_VEC,
    W_X,
    accessor,
    block,
    jit,
    pipeline,
)  # fmt: skip
from .linalg import (
    cholesky,
    cholesky_solve,
    deflated_solve,
    gram,
    inverse_trace,
    pinv_apply,
    stacked_gram,
    stacked_t_apply,
    truncated_factor,
)

__all__ = ["factor", "rule_setup", "solve_orders"]

#: The general path's conditioning bound on trace(M) trace(M⁻¹), with a margin.
_CONDITION = 1e8 * (1.0 - 1e-3)


@accessor
def _vec(W, ip, row, n):
    """Row ``row`` of the vectors' block of W, first n entries.

    A strided view (numba's layout "A", as a row of a :func:`block` is): a callee given both a
    vector of this block and a block's row is then compiled once, not once per layout.
    """
    first = ip[W_VEC] + row
    return W[first : first + 1, :n][0]


@pipeline
def factor(ip, W):
    """𝕁 of Eq. 39 factored once: 0, or 6 when ill-conditioned (the general path decides).

    Full column rank: Cholesky of 𝕁ᵀ𝕁 (the general path inverts it: the same solution to
    rounding). One self-motion (rank cols - 1): the truncated factor of :mod:`.linalg`.
    """
    nv, k = ip[I_NV], ip[I_K]
    rows3, cols = 3 * k, nv - 1 + k
    M, L = block(W, ip, W_MAT, rows3, cols), block(W, ip, W_LOW, cols, cols)
    G, e = block(W, ip, W_GRAM, cols, cols), _vec(W, ip, V_E, cols)
    inv = _vec(W, ip, V_INV, cols)
    if rows3 < cols:
        return 6
    if ip[I_RED] == 0:
        trace = stacked_gram(M, G, nv)
        if not cholesky(G, L, inv):
            return 6
        product = trace * inverse_trace(L, inv, e)
    elif nv - ip[I_RANK] == 1:
        shifted = block(W, ip, W_SHIFT, cols, cols)
        null, previous = _vec(W, ip, V_NULL, cols), _vec(W, ip, V_PREV, cols)
        trace = stacked_gram(M, G, nv)
        product = truncated_factor(G, trace, shifted, L, inv, null, previous, e)
    else:
        return 6  # several self-motions: never compiled (fast.unsupported)
    if not product < _CONDITION:
        return 6
    return 0


@jit
def rule_setup(ip, fp, W, lead):
    """(status, 1 / (Z^(0)ᵀ W N)): J' factored, Z^(0) = null J', the rule's one condition.

    redundancy.SelfMotion with one self-motion: status 14 where the rule is off or degenerate.
    """
    nv, k = ip[I_NV], ip[I_K]
    rank = ip[I_RANK]
    if not (0 < rank < nv) or nv - rank != 1 or 3 * k < nv:
        return 14, 0.0
    jac, z0 = block(W, ip, W_JAC, 3 * k, nv), _vec(W, ip, V_Z0, nv)
    jgram = block(W, ip, W_JGRAM, nv, nv)
    product = truncated_factor(
        jgram, gram(jac, jgram), block(W, ip, W_JSHIFT, nv, nv), block(W, ip, W_JLOW, nv, nv),
        _vec(W, ip, V_JINV, nv), z0, _vec(W, ip, V_PREV, nv), _vec(W, ip, V_E, nv),
    )  # fmt: skip
    if not product < _CONDITION:
        return 14, 0.0  # J' near singular: the rule is off there (general path)
    null, joint_null = _vec(W, ip, V_NULL, nv - 1 + k), _vec(W, ip, V_JNULL, nv)
    c = 0
    for j in range(nv):
        if j == lead:
            joint_null[j] = 0.0
        else:
            joint_null[j] = null[c]
            c += 1
    weight = fp[ip[P_O_W] :]
    condition = 0.0
    for j in range(nv):
        condition += z0[j] * weight[j] * joint_null[j]
    if condition == 0.0 or not math.isfinite(condition):
        return 14, 0.0
    return 0, 1.0 / condition


@jit
def _first(W, ip, lead, k, nv, order):
    """Order 1: Φ_0 = J_lead, Ψ_1 = -Φ_0 (Eq. 14), n̄ = 0 but n_lead = 1."""
    jac, phi = block(W, ip, W_JAC, 3 * k, nv), block(W, ip, W_PHI, order * k, 3)
    rhs = block(W, ip, W_RHS, order, 3 * k)
    for i in range(k):
        for a in range(3):
            phi[i, a] = jac[3 * i + a, lead]
            rhs[0, 3 * i + a] = -jac[3 * i + a, lead]
    N = block(W, ip, W_N, order, nv)
    for row in range(order):
        for j in range(nv):
            N[row, j] = 0.0
    N[0, lead] = 1.0
    known_t, zeros = _vec(W, ip, V_KT, k), _vec(W, ip, V_ZERO, nv)
    known_t[:] = 0.0
    zeros[:] = 0.0


@jit
def _rhs(p, S, W, ip, k, nv, order):
    """Φ_{p-1} (Eq. 9) and Ψ_p = K_p - (K_p·T) T - Φ_{p-1} (Eqs. 10-13), p = 2, 3."""
    P, N, A = block(W, ip, W_PTS, k, 3), block(W, ip, W_N, order, nv), block(W, ip, W_ARC, 3 * k, 3)
    s, terms = block(W, ip, W_S, order, k), block(W, ip, W_TERMS, 3 * k, 3)
    phi, rhs = block(W, ip, W_PHI, order * k, 3), block(W, ip, W_RHS, order, 3 * k)
    known, known_t = block(W, ip, W_KNOWN, k, 3), _vec(W, ip, V_KT, k)
    zeros = _vec(W, ip, V_ZERO, nv)
    # the order passed as p, not as a constant: numba compiles a callee once per literal
    if p == 2:
        curve_rows(S, P, N[0], zeros, zeros, p, terms)
    else:
        curve_rows(S, P, N[0], N[1], zeros, p, terms)
    for i in range(k):
        s1, row = s[0, i], (p - 1) * k + i
        for a in range(3):
            phi[row, a] = terms[row, a]
            if p == 2:
                known[i, a] = A[3 * i + 1, a] * s1**2
            else:
                known[i, a] = A[3 * i + 2, a] * s1**3 + A[3 * i + 1, a] * (3 * s1 * s[1, i])
        known_t[i] = (
            known[i, 0] * A[3 * i, 0] + known[i, 1] * A[3 * i, 1] + known[i, 2] * A[3 * i, 2]
        )
        for a in range(3):
            rhs[p - 1, 3 * i + a] = known[i, a] - known_t[i] * A[3 * i, a] - phi[row, a]


@jit
def _basis_next(jac, lower, inv, z0, jd, jd1, z1, second, total, x, out):
    """Set out = -J'⁺ (jd Z^(0) + 2 jd1 Z^(1)) (the second term with ``second``) by its factor."""
    rows, nv = jac.shape
    for row in range(rows):
        acc = 0.0
        for j in range(nv):
            acc += jd[row, j] * z0[j]
        total[row] = 1.0 * acc
    if second:
        for row in range(rows):
            acc = 0.0
            for j in range(nv):
                acc += jd1[row, j] * z1[j]
            total[row] += 2.0 * acc
    pinv_apply(jac, lower, inv, z0, total, x)
    for j in range(nv):
        out[j] = -x[j]


@jit
def _self_motion(p, S, fp, W, ip, lead, solve, x):
    """(R_p): Σ_k C(p-1, k) Z^(k)ᵀ W n_{p-k} = 0, moving x along null 𝕁 (redundancy.py)."""
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    rows3, cols = 3 * k, nv - 1 + k
    N, current = block(W, ip, W_N, order, nv), _vec(W, ip, V_CUR, nv)
    z0, z1, z2 = _vec(W, ip, V_Z0, nv), _vec(W, ip, V_Z1, nv), _vec(W, ip, V_Z2, nv)
    c = 0
    for j in range(nv):
        if j == lead:
            current[j] = N[p - 1, j]
        else:
            current[j] = x[c]
            c += 1
    if p > 1:  # Z^(1) = -J'⁺ J'^(1) Z^(0); Z^(2) = -J'⁺ (J'^(2) Z^(0) + 2 J'^(1) Z^(1))
        P, curve = block(W, ip, W_PTS, k, 3), block(W, ip, W_CURVE, order * k, 3)
        jt, jac = block(W, ip, W_JT, 2 * rows3, nv), block(W, ip, W_JAC, rows3, nv)
        if p == 2:  # the order as p - 1, not a constant (one compile of jacobian_rows)
            jacobian_rows(S, P, N[0], _vec(W, ip, V_ZERO, nv), curve[:k], curve[:k], p - 1, jt)
        else:
            jacobian_rows(S, P, N[0], N[1], curve[:k], curve[k : 2 * k], p - 1, jt)
        _basis_next(
            jac, block(W, ip, W_JLOW, nv, nv), _vec(W, ip, V_JINV, nv), z0,
            jt[(p - 2) * rows3 : (p - 1) * rows3],
            jt[:rows3], z1, p == 3, _vec(W, ip, V_TOT, rows3), _vec(W, ip, V_X, nv),
            z1 if p == 2 else z2,
        )  # fmt: skip
    weight = fp[ip[P_O_W] :]
    wanted = 0.0
    for j in range(nv):
        wanted += z0[j] * (-weight[j] * current[j])
    for kk in range(1, p):
        coef = 1.0 if (kk == p - 1 or kk == 0) else float(p - 1)  # C(p-1, k), p <= 3
        zk = z1 if kk == 1 else z2
        acc = 0.0
        for j in range(nv):
            acc += zk[j] * (weight[j] * N[p - 1 - kk, j])
        wanted -= coef * acc
    step, null = 0.0 + solve * wanted, _vec(W, ip, V_NULL, cols)
    for c in range(cols):
        x[c] += step * null[c]


@jit
def _store(p, W, ip, lead, x, k, nv, order):
    """n̄_p, u_p, s_p from x, and r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9)."""
    N, u, s = block(W, ip, W_N, order, nv), block(W, ip, W_U, order, k), block(W, ip, W_S, order, k)
    phi, curve = block(W, ip, W_PHI, order * k, 3), block(W, ip, W_CURVE, order * k, 3)
    jac, known_t = block(W, ip, W_JAC, 3 * k, nv), _vec(W, ip, V_KT, k)
    c = 0
    for j in range(nv):
        if j != lead:
            N[p - 1, j] = x[c]
            c += 1
    for i in range(k):
        u[p - 1, i] = x[nv - 1 + i]
        s[p - 1, i] = x[nv - 1 + i] - (known_t[i] if p > 1 else 0.0)
    for i in range(k):
        row = (p - 1) * k + i
        for a in range(3):
            acc = phi[row, a]
            for j in range(nv):
                if not (p == 1 and j == lead):
                    acc += jac[3 * i + a, j] * N[p - 1, j]
            curve[row, a] = acc


@pipeline
def solve_orders(ip, fp, S, W, lead, solve):
    """Orders 1..p: Ψ_p, x = 𝕁⁺ Ψ_p (by the factor of :func:`factor`), the rule, n̄_p, u_p, s_p."""
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    cols = nv - 1 + k
    M, L = block(W, ip, W_MAT, 3 * k, cols), block(W, ip, W_LOW, cols, cols)
    X, rhs = block(W, ip, W_X, order, cols), block(W, ip, W_RHS, order, 3 * k)
    null, inv = _vec(W, ip, V_NULL, cols), _vec(W, ip, V_INV, cols)
    _first(W, ip, lead, k, nv, order)
    for p in range(1, order + 1):
        if p > 1:
            _rhs(p, S, W, ip, k, nv, order)
        x = X[p - 1]
        stacked_t_apply(M, rhs[p - 1], x, nv)
        if ip[I_RED] == 0:  # x = (𝕁ᵀ𝕁)⁻¹ 𝕁ᵀ Ψ by the Cholesky factor
            cholesky_solve(L, inv, x, x)
        else:  # x = 𝕁⁺ Ψ by the truncated factor
            deflated_solve(L, inv, null, x)
            _self_motion(p, S, fp, W, ip, lead, solve, x)
        _store(p, W, ip, lead, x, k, nv, order)
