"""Stages of the compiled step that solve Eq. 39 for orders 1..p (coordination.py, Eqs. 9-16).

:func:`factor` factors 𝕁 once; :func:`rule_setup` prepares the self-motion rule of a redundant
arm, with any number d of self-motions (redundancy.SelfMotion); :func:`solve_orders` forms the
known terms Ψ_p (Eqs. 10-14), solves 𝕁 x = Ψ_p, moves x along null 𝕁 by the rule (R_p) and
keeps n̄_p, u_p, s_p and r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9) in their blocks of W.
"""

from __future__ import annotations

from ..tolerances import RANK_TOLERANCE
from .kinematics_terms import curve_rows, jacobian_rows
from .layout import (
    I_K,
    I_NV,
    I_ORDER,
    I_RANK,
    I_RED,
    V_CUR,
    V_E,
    V_INV,
    V_JINV,
    V_KT,
    V_STEP,
    V_TOT,
    V_WANT,
    V_X,
    V_ZERO,
    W_ARC,
    W_CURVE,
    W_GRAM,
    W_JAC,
    W_JGRAM,
    W_JLOW,
    W_JNULL,
    W_JSHIFT,
    W_JT,
    W_KNOWN,
    W_LOW,
    W_MAT,
    W_METRIC,
    W_N,
    W_NULL,
    W_PHI,
    W_PREV,
    W_PTS,
    W_RHS,
    W_RULE,
    W_S,
    W_SHIFT,
    W_TERMS,
    W_U,
    W_VEC,
    W_X,
    W_Z,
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
    inverse,
    inverse_trace,
    pinv_apply,
    stacked_gram,
    stacked_t_apply,
    truncated_factor,
)
from .metric_terms import weighted

__all__ = ["factor", "rule_setup", "solve_orders"]

#: The general path's conditioning bound on trace(M) trace(M⁻¹), with a margin.
_CONDITION = 1e8 * (1.0 - 1e-3)
#: Below this |C|_F |C⁻¹|_F of the rule's conditions C, the general path's pseudoinverse of C
#: (redundancy.SelfMotion, rcond RANK_TOLERANCE) is C⁻¹: cond(C) <= |C|_F |C⁻¹|_F.
_RULE_CONDITION = (1.0 - 1e-3) / RANK_TOLERANCE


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
    rounding). d = nv - task rank self-motions (rank cols - d): the truncated factor of
    :mod:`.linalg`, and null 𝕁 in its block.
    """
    nv, k = ip[I_NV], ip[I_K]
    rows3, cols = 3 * k, nv - 1 + k
    M, L = block(W, ip, W_MAT, rows3, cols), block(W, ip, W_LOW, cols, cols)
    G, e = block(W, ip, W_GRAM, cols, cols), _vec(W, ip, V_E, cols)
    inv = _vec(W, ip, V_INV, cols)
    trace = stacked_gram(M, G, nv)
    if ip[I_RED] == 0:
        if rows3 < cols or not cholesky(G, L, inv):
            return 6
        product = trace * inverse_trace(L, inv, e)
    else:
        d = nv - ip[I_RANK]
        shifted = block(W, ip, W_SHIFT, cols, cols)
        null, previous = block(W, ip, W_NULL, d, cols), block(W, ip, W_PREV, d, cols)
        product = truncated_factor(G, trace, shifted, L, inv, null, previous, e)
    if not product < _CONDITION:
        return 6
    return 0


@jit
def rule_setup(ip, fp, W, lead):
    """0 with J' factored, Z^(0) = null J' and the rule's d conditions Zᵀ W N inverted, or 14.

    redundancy.SelfMotion: 14 where the rule is off (J' near singular) or where its conditions
    are near singular (the general path's pseudoinverse would truncate them).
    """
    nv, k, rank = ip[I_NV], ip[I_K], ip[I_RANK]
    d, cols = nv - rank, nv - 1 + k
    if not 0 < rank < nv:
        return 14
    jac, z0 = block(W, ip, W_JAC, 3 * k, nv), block(W, ip, W_Z, d, nv)
    jgram = block(W, ip, W_JGRAM, nv, nv)
    product = truncated_factor(
        jgram, gram(jac, jgram), block(W, ip, W_JSHIFT, nv, nv), block(W, ip, W_JLOW, nv, nv),
        _vec(W, ip, V_JINV, nv), z0, block(W, ip, W_PREV, d, nv), _vec(W, ip, V_E, nv),
    )  # fmt: skip
    if not product < _CONDITION:
        return 14  # J' near singular: the rule is off there (general path)
    null, joint_null = block(W, ip, W_NULL, d, cols), block(W, ip, W_JNULL, d, nv)
    for a in range(d):
        c = 0
        for j in range(nv):
            if j == lead:
                joint_null[a, j] = 0.0
            else:
                joint_null[a, j] = null[a, c]
                c += 1
    weight, rule = block(W, ip, W_METRIC, 1, nv)[0], block(W, ip, W_RULE, 2 * d, d)
    for a in range(d):
        for b in range(d):
            acc = 0.0
            for j in range(nv):
                acc += z0[a, j] * weight[j] * joint_null[b, j]
            rule[a, b] = acc
    if not inverse(rule[:d], rule[d:]) < _RULE_CONDITION:
        return 14
    return 0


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
def _basis_next(jac, lower, inv, null, z0, jd, jd1, z1, second, total, x, out):
    """Set out = -J'⁺ (jd z0 + 2 jd1 z1) (the second term with ``second``) by its factor.

    z0, z1: one self-motion's Z^(0), Z^(1); ``null``: the rows of Z^(0) (J'⁺ deflates them).
    """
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
    pinv_apply(jac, lower, inv, null, total, x)
    for j in range(nv):
        out[j] = -x[j]


@jit
def _wanted(p, d, z, metric, N, current, wanted):
    """-Σ_k C(p-1, k) Z^(k)ᵀ (W n_1)^(p-1-k) of (R_p) per self-motion, n_p its minimum-norm part."""
    nv = z.shape[1]
    for a in range(d):
        total = 0.0
        for kk in range(p):
            coef = 1.0 if (kk == 0 or kk == p - 1) else float(p - 1)  # C(p-1, k), p <= 3
            acc = 0.0
            for j in range(nv):
                acc += z[kk * d + a, j] * weighted(metric, N, current, p - 1 - kk, p, j)
            total -= coef * acc
        wanted[a] = total


@jit
def _self_motion(p, S, fp, W, ip, lead, x):
    """(R_p): Σ_k C(p-1, k) Z^(k)ᵀ W n_{p-k} = 0, moving x along null 𝕁 (redundancy.py)."""
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    rows3, cols, d = 3 * k, nv - 1 + k, nv - ip[I_RANK]
    N, current = block(W, ip, W_N, order, nv), _vec(W, ip, V_CUR, nv)
    z = block(W, ip, W_Z, 3 * d, nv)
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
        for a in range(d):
            _basis_next(
                jac, block(W, ip, W_JLOW, nv, nv), _vec(W, ip, V_JINV, nv), z[:d], z[a],
                jt[(p - 2) * rows3 : (p - 1) * rows3], jt[:rows3], z[d + a], p == 3,
                _vec(W, ip, V_TOT, rows3), _vec(W, ip, V_X, nv), z[(p - 1) * d + a],
            )  # fmt: skip
    wanted, step = _vec(W, ip, V_WANT, d), _vec(W, ip, V_STEP, d)
    _wanted(p, d, z, block(W, ip, W_METRIC, 3, nv), N, current, wanted)
    rule, null = block(W, ip, W_RULE, 2 * d, d), block(W, ip, W_NULL, d, cols)
    for b in range(d):
        acc = 0.0
        for a in range(d):
            acc += rule[d + b, a] * wanted[a]
        step[b] = acc
    for b in range(d):
        for c in range(cols):
            x[c] += step[b] * null[b, c]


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
def solve_orders(ip, fp, S, W, lead):
    """Orders 1..p: Ψ_p, x = 𝕁⁺ Ψ_p (by the factor of :func:`factor`), the rule, n̄_p, u_p, s_p."""
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    cols = nv - 1 + k
    M, L = block(W, ip, W_MAT, 3 * k, cols), block(W, ip, W_LOW, cols, cols)
    X, rhs = block(W, ip, W_X, order, cols), block(W, ip, W_RHS, order, 3 * k)
    inv = _vec(W, ip, V_INV, cols)
    _first(W, ip, lead, k, nv, order)
    for p in range(1, order + 1):
        if p > 1:
            _rhs(p, S, W, ip, k, nv, order)
        x = X[p - 1]
        stacked_t_apply(M, rhs[p - 1], x, nv)
        if ip[I_RED] == 0:  # x = (𝕁ᵀ𝕁)⁻¹ 𝕁ᵀ Ψ by the Cholesky factor
            cholesky_solve(L, inv, x, x)
        else:  # x = 𝕁⁺ Ψ by the truncated factor
            deflated_solve(L, inv, block(W, ip, W_NULL, nv - ip[I_RANK], cols), x)
            _self_motion(p, S, fp, W, ip, lead, x)
        _store(p, W, ip, lead, x, k, nv, order)
