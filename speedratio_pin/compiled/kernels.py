"""Compiled (numba) kernels of the tracker's common step (issue 14, docs/design.md §2).

One call of :func:`step_kernel` does what :meth:`Tracker.step` does on its common path, from the
Jacobian Pinocchio's ``computeJointJacobians`` leaves in ``data.J`` and the pose of the control
points' joint: the task clock, the desired motion (for the compiled path and timing types), the
errors, the feedback law, the Frenet terms of every point, 𝕁 of Eq. 39 factored once, the known
terms and the curve derivatives Φ_1, Φ_2 for orders 1-3, the self-motion rule of a redundant arm,
the temporal rates (Eqs. 20-22), the limiter's fast exit and the joint command (Eqs. 23-25).

The derivative terms come from Lie brackets of the Jacobian's columns (the world twists S_j of
the joints): along a joint curve θ(λ), dS_j/dλ = ad(V_{<j}) S_j with V_{<j} = Σ_{i<j} S_i θ'_i,
so the twist V = Σ S_j θ'_j of the tip body and its λ-derivatives follow in one pass over the
chain, and r' = v + ω × r, r'' = v' + ω' × r + ω × r', r''' = v'' + ω'' × r + 2ω' × r' + ω × r''.
They are checked against Pinocchio (``getFrameClassicalAcceleration``,
``getPointClassicAccelerationDerivatives``, ``getFrameJacobianTimeVariation``) and finite
differences in tests/test_compiled.py.

Every decision the general path takes by a threshold is taken here with a margin: when a value
is near a threshold (or the step needs anything but the common path), the kernel returns a
non-zero status and the caller runs the general path instead, so that both paths decide alike.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "step_kernel",
    "step_entry",
    "work_size",
    "curve_terms",
    "jacobian_terms",
    "IP",
    "SC",
    "ST",
    "STATUS",
]

#: Relative margin kept from every threshold of the general path.
MARGIN = 1e-6

# integer parameters: slots of ``ip``
IP = {
    name: i
    for i, name in enumerate(
        (
            "nv", "K", "order", "law", "temporal_point", "auto_lead", "count_jumps",
            "redundant", "task_mode", "task_rank", "timing_rows", "timing_cols", "has_pitch",
            "has_period", "o_sc", "o_w", "o_vel", "o_acc", "o_lower", "o_upper", "o_ranged",
            "o_points", "o_offsets", "o_cos", "o_sin", "o_center", "o_axis", "o_line_point",
            "o_line_dir", "o_timing", "o_speed_finite", "m_st", "m_base", "m_wk", "m_end",
            "n_ip",
        )
    )
}  # fmt: skip
_P_O_ACC = IP["o_acc"]
_P_M_ST, _P_M_BASE, _P_M_WK, _P_M_END = IP["m_st"], IP["m_base"], IP["m_wk"], IP["m_end"]
_P_O_AXIS = IP["o_axis"]
_P_O_CENTER = IP["o_center"]
_P_O_COS = IP["o_cos"]
_P_O_LINE_DIR = IP["o_line_dir"]
_P_O_LINE_POINT = IP["o_line_point"]
_P_O_LOWER = IP["o_lower"]
_P_O_OFFSETS = IP["o_offsets"]
_P_O_POINTS = IP["o_points"]
_P_O_RANGED = IP["o_ranged"]
_P_O_SC = IP["o_sc"]
_P_O_SIN = IP["o_sin"]
_P_O_TIMING = IP["o_timing"]
_P_O_UPPER = IP["o_upper"]
_P_O_VEL = IP["o_vel"]
_P_O_W = IP["o_w"]

# float scalars: slots of the "sc" block of ``fp``
SC = {
    name: i
    for i, name in enumerate(
        (
            "kp", "kv", "decay", "h", "switch_ratio", "singular_tolerance", "max_joint_rate",
            "t_start", "t_end", "catch_up", "max_rate", "timing_slack", "pitch", "n_sc",
        )
    )
}  # fmt: skip
# persistent and per-step scalars: slots of ``st``
ST = {
    name: i
    for i, name in enumerate(
        (
            "has_last", "t_last", "tau_last", "nu_last", "alpha_last", "has_last_rate",
            "last_rate", "lead", "tau", "nu", "alpha", "delay", "point", "nu_committed",
            "rate0", "n_st",
        )
    )
}  # fmt: skip
#: Why the kernel left a step to the general path (status codes > 0).
STATUS = (
    "ok", "non-finite state", "time", "task time", "at rest or final hold", "tangent",
    "ill-conditioned or singular 𝕁", "singular (u_1 ≈ 0)", "near singular", "lead switch",
    "temporal point tie", "dwell", "limits near", "joint rate", "redundancy rule",
    "task type",
)  # fmt: skip

_I_NV, _I_K, _I_ORDER, _I_LAW, _I_TP, _I_AUTO, _I_JUMPS, _I_RED, _I_TASK, _I_RANK = range(10)
_I_TROWS, _I_TCOLS, _I_PITCH, _I_PERIOD = 10, 11, 12, 13
_S_KP, _S_KV, _S_DECAY, _S_H, _S_SWITCH, _S_SING, _S_MAXRATE = range(7)
_S_T0, _S_T1, _S_CATCH, _S_MAXCLOCK, _S_SLACK, _S_PITCH = 7, 8, 9, 10, 11, 12
_T_HAS, _T_T, _T_TAU, _T_NU, _T_ALPHA, _T_HASRATE, _T_RATE, _T_LEAD = range(8)
_T_OTAU, _T_ONU, _T_OALPHA, _T_ODELAY, _T_OPOINT = 8, 9, 10, 11, 12

_jit = numba.njit(cache=True, boundscheck=False, nogil=True, error_model="numpy")


@_jit
def _ad6(a0, a1, a2, a3, a4, a5, b0, b1, b2, b3, b4, b5):
    """The bracket ad(a) b of twists (v, ω), six scalars: (ω_a × v_b + v_a × ω_b, ω_a × ω_b)."""
    return (
        a4 * b2 - a5 * b1 + a1 * b5 - a2 * b4,
        a5 * b0 - a3 * b2 + a2 * b3 - a0 * b5,
        a3 * b1 - a4 * b0 + a0 * b4 - a1 * b3,
        a4 * b5 - a5 * b4,
        a5 * b3 - a3 * b5,
        a3 * b4 - a4 * b3,
    )


@_jit
def _cross3(w0, w1, w2, r0, r1, r2):
    """The cross product w × r, as three scalars."""
    return w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0


@_jit
def curve_terms(S, r, t1, t2, t3, order, out, scratch=None):
    """d^k r_i/dλ^k, k = 1..order (<= 3), along θ' = t1, θ'' = t2, θ''' = t3: out (order, K, 3).

    ``S``: (6, nv) world twists of the joints (Pinocchio's ``data.J``); ``r``: (K, 3) points on
    the last body. With the top derivative zero this is Φ_{order-1} of Eq. 9. (``scratch`` is
    not used; kept for the signature.)
    """
    nv = S.shape[1]
    k_points = r.shape[0]
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0  # V = Σ S_j θ'_j (so far: V_{<j})
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0  # its first λ-derivative
    e0 = e1 = e2 = e3 = e4 = e5 = 0.0  # its second
    for j in range(nv):
        s0, s1, s2, s3, s4, s5 = S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j]
        a1, a2, a3 = t1[j], t2[j], t3[j]
        if order >= 2:  # dS_j/dλ = ad(V_{<j}) S_j
            p0, p1, p2, p3, p4, p5 = _ad6(v0, v1, v2, v3, v4, v5, s0, s1, s2, s3, s4, s5)
            if order >= 3:  # d²S_j/dλ² = ad(V'_{<j}) S_j + ad(V_{<j}) S_j'
                g0, g1, g2, g3, g4, g5 = _ad6(d0, d1, d2, d3, d4, d5, s0, s1, s2, s3, s4, s5)
                h0, h1, h2, h3, h4, h5 = _ad6(v0, v1, v2, v3, v4, v5, p0, p1, p2, p3, p4, p5)
                g0, g1, g2, g3, g4, g5 = g0 + h0, g1 + h1, g2 + h2, g3 + h3, g4 + h4, g5 + h5
                e0 += g0 * a1 + 2.0 * p0 * a2 + s0 * a3
                e1 += g1 * a1 + 2.0 * p1 * a2 + s1 * a3
                e2 += g2 * a1 + 2.0 * p2 * a2 + s2 * a3
                e3 += g3 * a1 + 2.0 * p3 * a2 + s3 * a3
                e4 += g4 * a1 + 2.0 * p4 * a2 + s4 * a3
                e5 += g5 * a1 + 2.0 * p5 * a2 + s5 * a3
            d0 += p0 * a1 + s0 * a2
            d1 += p1 * a1 + s1 * a2
            d2 += p2 * a1 + s2 * a2
            d3 += p3 * a1 + s3 * a2
            d4 += p4 * a1 + s4 * a2
            d5 += p5 * a1 + s5 * a2
        v0 += s0 * a1
        v1 += s1 * a1
        v2 += s2 * a1
        v3 += s3 * a1
        v4 += s4 * a1
        v5 += s5 * a1
    for i in range(k_points):
        r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
        c0, c1, c2 = _cross3(v3, v4, v5, r0, r1, r2)
        x0, x1, x2 = v0 + c0, v1 + c1, v2 + c2  # first derivative of the point
        out[0, i, 0], out[0, i, 1], out[0, i, 2] = x0, x1, x2
        if order >= 2:  # second: v' + ω' × r + ω × (first)
            c0, c1, c2 = _cross3(d3, d4, d5, r0, r1, r2)
            y0, y1, y2 = d0 + c0, d1 + c1, d2 + c2
            c0, c1, c2 = _cross3(v3, v4, v5, x0, x1, x2)
            y0, y1, y2 = y0 + c0, y1 + c1, y2 + c2
            out[1, i, 0], out[1, i, 1], out[1, i, 2] = y0, y1, y2
            if order >= 3:  # third: v'' + ω'' × r + 2 ω' × (first) + ω × (second)
                c0, c1, c2 = _cross3(e3, e4, e5, r0, r1, r2)
                z0, z1, z2 = e0 + c0, e1 + c1, e2 + c2
                c0, c1, c2 = _cross3(d3, d4, d5, x0, x1, x2)
                z0, z1, z2 = z0 + 2.0 * c0, z1 + 2.0 * c1, z2 + 2.0 * c2
                c0, c1, c2 = _cross3(v3, v4, v5, y0, y1, y2)
                out[2, i, 0], out[2, i, 1], out[2, i, 2] = z0 + c0, z1 + c1, z2 + c2


@_jit
def jacobian_terms(S, r, t1, t2, curve1, curve2, order, out, scratch=None):
    """λ-derivatives of the point Jacobians along θ' = t1 (, θ'' = t2): out (order, 3K, nv).

    out[0] = dJ'/dλ (J'^(1)), out[1] = d²J'/dλ² (J'^(2), with ``order`` 2); J' stacks the K
    point Jacobians. ``curve1``, ``curve2``: (K, 3) the first and second λ-derivatives of the
    points along the curve. (``scratch`` is not used; kept for the signature.)
    """
    nv = S.shape[1]
    k_points = r.shape[0]
    v0 = v1 = v2 = v3 = v4 = v5 = 0.0
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    for j in range(nv):
        s0, s1, s2, s3, s4, s5 = S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j]
        p0, p1, p2, p3, p4, p5 = _ad6(v0, v1, v2, v3, v4, v5, s0, s1, s2, s3, s4, s5)
        g0 = g1 = g2 = g3 = g4 = g5 = 0.0
        if order >= 2:
            g0, g1, g2, g3, g4, g5 = _ad6(d0, d1, d2, d3, d4, d5, s0, s1, s2, s3, s4, s5)
            h0, h1, h2, h3, h4, h5 = _ad6(v0, v1, v2, v3, v4, v5, p0, p1, p2, p3, p4, p5)
            g0, g1, g2, g3, g4, g5 = g0 + h0, g1 + h1, g2 + h2, g3 + h3, g4 + h4, g5 + h5
        for i in range(k_points):
            c0, c1, c2 = _cross3(p3, p4, p5, r[i, 0], r[i, 1], r[i, 2])
            x0, x1, x2 = p0 + c0, p1 + c1, p2 + c2
            c0, c1, c2 = _cross3(s3, s4, s5, curve1[i, 0], curve1[i, 1], curve1[i, 2])
            out[0, 3 * i, j], out[0, 3 * i + 1, j] = x0 + c0, x1 + c1
            out[0, 3 * i + 2, j] = x2 + c2
            if order >= 2:
                c0, c1, c2 = _cross3(g3, g4, g5, r[i, 0], r[i, 1], r[i, 2])
                y0, y1, y2 = g0 + c0, g1 + c1, g2 + c2
                c0, c1, c2 = _cross3(p3, p4, p5, curve1[i, 0], curve1[i, 1], curve1[i, 2])
                y0, y1, y2 = y0 + 2.0 * c0, y1 + 2.0 * c1, y2 + 2.0 * c2
                c0, c1, c2 = _cross3(s3, s4, s5, curve2[i, 0], curve2[i, 1], curve2[i, 2])
                out[1, 3 * i, j], out[1, 3 * i + 1, j] = y0 + c0, y1 + c1
                out[1, 3 * i + 2, j] = y2 + c2
        d0 += p0 * t1[j] + s0 * t2[j]
        d1 += p1 * t1[j] + s1 * t2[j]
        d2 += p2 * t1[j] + s2 * t2[j]
        d3 += p3 * t1[j] + s3 * t2[j]
        d4 += p4 * t1[j] + s4 * t2[j]
        d5 += p5 * t1[j] + s5 * t2[j]
        v0 += s0 * t1[j]
        v1 += s1 * t1[j]
        v2 += s2 * t1[j]
        v3 += s3 * t1[j]
        v4 += s4 * t1[j]
        v5 += s5 * t1[j]


@_jit
def _cholesky(a, lower):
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


@_jit
def _cholesky_solve(lower, b, x):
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


@_jit
def _truncated_pinv(a, pinv, null, wk, explicit=True):
    """Pseudoinverse of ``a`` (m × n, rank n - 1) truncated at rank n - 1, and its null vector.

    The smallest right singular vector v of ``a`` is the smallest eigenvector of G = aᵀa, found
    by inverse iteration on G + δI; then a⁺ = (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ, which is the truncated
    SVD pseudoinverse (G + s vvᵀ has the eigenvalues σ_1², ..., σ_{n-1}², s + σ_n²). Returns
    trace(M) trace(M⁻¹) of M = G + s vvᵀ (>= its condition number), or inf when a factorization
    fails.
    """
    m, n = a.shape
    gram = wk[0 : n * n].reshape((n, n))
    shifted = wk[n * n : 2 * n * n].reshape((n, n))
    lower = wk[2 * n * n : 3 * n * n].reshape((n, n))
    base = 3 * n * n
    v, previous = wk[base : base + n], wk[base + n : base + 2 * n]
    e, column = wk[base + 2 * n : base + 3 * n], wk[base + 3 * n : base + 4 * n]
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for r in range(m):
                acc += a[r, i] * a[r, j]
            gram[i, j] = acc
            gram[j, i] = acc
    trace = 0.0
    for i in range(n):
        trace += gram[i, i]
    if not trace > 0.0:
        return np.inf
    shifted[:, :] = gram
    for i in range(n):
        shifted[i, i] += 1e-12 * trace
    if not _cholesky(shifted, lower):
        return np.inf
    for i in range(n):
        v[i] = 1.0 + 0.37 * i - 0.11 * i * i  # a fixed start, not orthogonal to v in practice
    norm = math.sqrt(np.sum(v * v))
    v /= norm
    for _ in range(8):
        previous[:] = v
        _cholesky_solve(lower, v, v)
        norm = math.sqrt(np.sum(v * v))
        v /= norm
        change = 0.0
        for i in range(n):
            change = max(change, abs(v[i] - previous[i]))
        if change < 1e-15:
            break
    s = trace / n
    for i in range(n):
        for j in range(n):
            shifted[i, j] = gram[i, j] + s * v[i] * v[j]
    if not _cholesky(shifted, lower):
        return np.inf
    inv_trace = 0.0  # trace(M⁻¹) = |L⁻¹|_F²
    for col in range(n):
        for i in range(n):
            acc = 1.0 if i == col else 0.0
            for k in range(col, i):
                acc -= lower[i, k] * e[k]
            e[i] = acc / lower[i, i] if i >= col else 0.0
        for i in range(col, n):
            inv_trace += e[i] * e[i]
    if explicit:
        for r in range(m):
            for i in range(n):
                column[i] = a[r, i]
            _cholesky_solve(lower, column, column)
            along = 0.0
            for i in range(n):
                along += v[i] * column[i]
            for i in range(n):
                pinv[i, r] = column[i] - along * v[i]
    for i in range(n):
        null[i] = v[i]
    return (trace + s) * inv_trace


@_jit
def _pinv_apply(a, lower, v, y, x):
    """Set x = a⁺ y with the factor of :func:`_truncated_pinv`: (I - vvᵀ)(G + s vvᵀ)⁻¹ aᵀ y."""
    m, n = a.shape
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += a[r, i] * y[r]
        x[i] = acc
    _cholesky_solve(lower, x, x)
    along = 0.0
    for i in range(n):
        along += v[i] * x[i]
    for i in range(n):
        x[i] -= along * v[i]


@_jit
def _near(value, threshold):
    """True when ``value`` is within the margin of ``threshold``, or is not finite."""
    if not math.isfinite(value):
        return True
    if not math.isfinite(threshold):
        return False
    return abs(value - threshold) <= MARGIN * (abs(value) + abs(threshold)) + 1e-300


@_jit
def _dot_rows(a, i, j, b, k, m):
    """a[i, j] · b[k, m] for 3-vectors in the last axis (no views)."""
    return a[i, j, 0] * b[k, m, 0] + a[i, j, 1] * b[k, m, 1] + a[i, j, 2] * b[k, m, 2]


@_jit
def _sq3(a):
    return a[0] * a[0] + a[1] * a[1] + a[2] * a[2]


@_jit
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _timing(fp, ip, tau, sigma):
    """σ, σ̇, σ̈, σ⃛ at τ by Horner on the coefficient table (highest power first)."""
    rows, cols = ip[_I_TROWS], ip[_I_TCOLS]
    o = ip[_P_O_TIMING]
    for k in range(4):
        row = min(k, rows - 1)
        value = 0.0
        for c in range(cols):
            value = value * tau + fp[o + row * cols + c]
        sigma[k] = value


@_jit
def _task(fp, ip, tau, base, scratch):
    """(K, 4, 3) P_i and its τ-derivatives for a compiled task (helix or line, fixed R)."""
    sc = fp[ip[_P_O_SC] :]
    sigma = scratch[:4]
    _timing(fp, ip, tau, sigma)
    g1, g2, g3 = sigma[1], sigma[2], sigma[3]
    derivs = scratch[4:16].reshape((4, 3))
    derivs[:, :] = 0.0
    s0 = sigma[0]
    if ip[_I_TASK] == 1:
        oc, os_ = ip[_P_O_COS], ip[_P_O_SIN]
        cq, sq = math.cos(s0), math.sin(s0)
        for k in range(4):
            for c in range(3):
                derivs[k, c] = cq * fp[oc + 3 * k + c] + sq * fp[os_ + 3 * k + c]
        ocen = ip[_P_O_CENTER]
        for c in range(3):
            derivs[0, c] += fp[ocen + c]
        if ip[_I_PITCH]:
            pitch = sc[_S_PITCH]
            ow = ip[_P_O_AXIS]
            for c in range(3):
                derivs[0, c] += pitch * s0 * fp[ow + c]
                derivs[1, c] += pitch * fp[ow + c]
    else:
        op, od = ip[_P_O_LINE_POINT], ip[_P_O_LINE_DIR]
        for c in range(3):
            derivs[0, c] = fp[op + c] + s0 * fp[od + c]
            derivs[1, c] = fp[od + c]
    # Faà di Bruno through σ(τ): rows 1..3 of chain_matrix(σ̇, σ̈, σ⃛)
    c11, c21, c22 = g1, g2, g1 * g1
    c31, c32, c33 = g3, 3 * g1 * g2, g1**3
    oo = ip[_P_O_OFFSETS]
    for i in range(base.shape[0]):
        for c in range(3):
            base[i, 0, c] = derivs[0, c] + fp[oo + 3 * i + c]
            base[i, 1, c] = c11 * derivs[1, c]
            base[i, 2, c] = c21 * derivs[1, c] + c22 * derivs[2, c]
            base[i, 3, c] = c31 * derivs[1, c] + c32 * derivs[2, c] + c33 * derivs[3, c]


@_jit
def clock_at(fp, ip, st, t):
    """The task clock at t into st (τ, ν, α, delay): 0, or a status for the general path."""
    sc = fp[ip[_P_O_SC] :]
    if not math.isfinite(t) or t < sc[_S_T0] - 1e-12:
        return 2
    if st[_T_HAS] == 0.0:
        tau = t
    else:
        dt = t - st[_T_T]
        nu, alpha = st[_T_NU], st[_T_ALPHA]
        if dt < -1e-12:
            return 2
        if dt > 0:
            alpha = min(max(alpha, -nu / dt), (sc[_S_MAXCLOCK] - nu) / dt)
        tau = min(st[_T_TAU] + nu * dt + 0.5 * alpha * dt * dt, t)  # never ahead of t
    if tau >= sc[_S_T1] or _near(tau, sc[_S_T1]):
        return 4  # the final hold: the path's own tangent (general path)
    delay = max(t - tau, 0.0)
    rate = min(1.0 + sc[_S_CATCH] * delay, sc[_S_MAXCLOCK])
    accel = sc[_S_CATCH] * (1.0 - rate) if rate < sc[_S_MAXCLOCK] else 0.0
    st[_T_OTAU], st[_T_ONU], st[_T_OALPHA], st[_T_ODELAY] = tau, rate, accel, delay
    return 0


@_jit
def step_kernel(ip, fp, st, S, H, q, dq, t, base, out, wk):
    """One common-path tracker step; 0 with ``out`` filled, else a status (general path).

    Args:
        ip: integer parameters and offsets into ``fp`` (slots :data:`IP`).
        fp: float parameters (scalars :data:`SC`, then per-joint and task arrays).
        st: clock, last lead rate and lead in; τ, ν, α, delay and the temporal point out.
        S: (6, nv) ``data.J`` after ``computeJointJacobians``.
        H: (4, 4) pose of the points' joint.
        q: measured configuration.
        dq: measured velocity.
        t: time [s].
        base: (K, 4, 3) the task's P and τ-derivatives at τ when ``task_mode`` is 0 (filled
            here otherwise).
        out: joint command, errors, error rates, n, u, s, curve, residual, 𝕁, lead rates.
        wk: preallocated work space (:func:`work_size` floats).
    """
    nv, k_points, order = ip[_I_NV], ip[_I_K], ip[_I_ORDER]
    sc = fp[ip[_P_O_SC] :]
    for j in range(q.shape[0]):
        if not math.isfinite(q[j]):
            return 1
    for j in range(nv):
        if not math.isfinite(dq[j]):
            return 1
    status = clock_at(fp, ip, st, t)
    if status:
        return status
    tau, nu, alpha = st[_T_OTAU], st[_T_ONU], st[_T_OALPHA]
    if ip[_I_TASK] != 0:
        slack = sc[_S_SLACK]
        if tau < sc[_S_T0] - slack or tau > sc[_S_T1] + slack:
            return 3
        _task(fp, ip, tau, base, wk[wk.shape[0] - 16 :])
    lead = int(st[_T_LEAD])
    rows3 = 3 * k_points
    cols = nv - 1 + k_points
    split = nv - 1
    # output views
    pos = 0
    joint = out[pos : pos + order * nv].reshape((order, nv))
    pos += order * nv
    errors = out[pos : pos + rows3].reshape((k_points, 3))
    pos += rows3
    error_rates = out[pos : pos + rows3].reshape((k_points, 3))
    pos += rows3
    n = out[pos : pos + order * nv].reshape((order, nv))
    pos += order * nv
    u = out[pos : pos + order * k_points].reshape((order, k_points))
    pos += order * k_points
    s = out[pos : pos + order * k_points].reshape((order, k_points))
    pos += order * k_points
    curve = out[pos : pos + order * rows3].reshape((order, k_points, 3))
    pos += order * rows3
    residual = out[pos : pos + order]
    pos += order
    matrix = out[pos : pos + rows3 * cols].reshape((rows3, cols))
    pos += rows3 * cols
    rates = out[pos : pos + order]
    # desired motion timed by the clock: chain_matrix(ν, α, 0) @ base
    w = 0  # work space, carved in order
    desired = wk[w : w + 12 * k_points].reshape((k_points, 4, 3))
    w += 12 * k_points
    n2 = nu * nu
    n3 = nu**3
    a3 = 3 * nu * alpha
    for i in range(k_points):
        for c in range(3):
            b1, b2, b3 = base[i, 1, c], base[i, 2, c], base[i, 3, c]
            desired[i, 0, c] = base[i, 0, c]
            desired[i, 1, c] = nu * b1
            desired[i, 2, c] = alpha * b1 + n2 * b2
            desired[i, 3, c] = 0.0 * b1 + a3 * b2 + n3 * b3
    # kinematics: points and their Jacobians J_i[:, j] = v_j + ω_j × r_i
    pts = wk[w : w + rows3].reshape((k_points, 3))
    w += rows3
    op = ip[_P_O_POINTS]
    for i in range(k_points):
        for a in range(3):
            pts[i, a] = (
                fp[op + 3 * i] * H[a, 0] + fp[op + 3 * i + 1] * H[a, 1]
                + fp[op + 3 * i + 2] * H[a, 2] + H[a, 3]
            )  # fmt: skip
    jac = wk[w : w + rows3 * nv].reshape((k_points, 3, nv))
    w += rows3 * nv
    for i in range(k_points):
        r = pts[i]
        for j in range(nv):
            jac[i, 0, j] = S[0, j] + (S[4, j] * r[2] - S[5, j] * r[1])
            jac[i, 1, j] = S[1, j] + (S[5, j] * r[0] - S[3, j] * r[2])
            jac[i, 2, j] = S[2, j] + (S[3, j] * r[1] - S[4, j] * r[0])
    # errors, feedback
    corrected = wk[w : w + 12 * k_points].reshape((k_points, 4, 3))
    w += 12 * k_points
    law = ip[_I_LAW]
    k_e = sc[_S_DECAY]
    kp, kv = sc[_S_KP], sc[_S_KV]
    velocity = wk[w : w + rows3].reshape((k_points, 3))
    w += rows3
    for i in range(k_points):
        for a in range(3):
            acc = 0.0
            for j in range(nv):
                acc += jac[i, a, j] * dq[j]
            velocity[i, a] = acc
            errors[i, a] = pts[i, a] - desired[i, 0, a]
            error_rates[i, a] = acc - desired[i, 1, a]
            e = errors[i, a]
            corrected[i, 0, a] = desired[i, 0, a]
            if law == 0:
                corrected[i, 1, a] = desired[i, 1, a] - k_e * e
                corrected[i, 2, a] = desired[i, 2, a] + k_e * k_e * e
                corrected[i, 3, a] = desired[i, 3, a] - k_e**3 * e
            else:
                corrected[i, 1, a] = desired[i, 1, a]
                corrected[i, 2, a] = desired[i, 2, a] - (kv * error_rates[i, a] + kp * e)
                corrected[i, 3, a] = desired[i, 3, a]
    # arc-length derivatives (regular_arc_derivatives); every point must be moving
    arcs = wk[w : w + 9 * k_points].reshape((k_points, 3, 3))
    w += 9 * k_points
    for i in range(k_points):
        speed_sq = _dot_rows(desired, i, 1, desired, i, 1)
        bound = 1e-18 * (1.0 + _dot_rows(desired, i, 2, desired, i, 2))
        if not speed_sq > bound or _near(speed_sq, bound):
            return 4
        aa = _dot_rows(corrected, i, 1, corrected, i, 1)
        if not aa > 1e-3 * speed_sq or _near(aa, 1e-3 * speed_sq):
            return 4
        speed = math.sqrt(aa)
        d1 = _dot_rows(corrected, i, 1, corrected, i, 2) / speed
        bb = _dot_rows(corrected, i, 2, corrected, i, 2)
        d2 = ((bb + _dot_rows(corrected, i, 1, corrected, i, 3)) - d1 * d1) / speed
        for c in range(3):
            av, bv, cv = corrected[i, 1, c], corrected[i, 2, c], corrected[i, 3, c]
            arcs[i, 0, c] = av / speed
            arcs[i, 1, c] = (bv - av * (d1 / speed)) / aa
            arcs[i, 2, c] = (cv - (3 * bv * d1 + av * d2 - 3 * av * (d1 * d1 / speed)) / speed) / (
                aa * speed
            )
    # 𝕁 = [J_i* | -T_i] (Eq. 39)
    for row in range(rows3):
        for c in range(cols):
            matrix[row, c] = 0.0
    for i in range(k_points):
        for a in range(3):
            c = 0
            for j in range(nv):
                if j != lead:
                    matrix[3 * i + a, c] = jac[i, a, j]
                    c += 1
            matrix[3 * i + a, split + i] = -arcs[i, 0, a]
    redundant = ip[_I_RED] != 0
    pinv = wk[w : w + cols * rows3].reshape((cols, rows3))
    w += cols * rows3
    null = np.empty((0, cols))
    structured = False  # 𝕁⁺ by _truncated_pinv's factor, held here:
    lower_m = wk[w + 2 * cols * cols : w + 3 * cols * cols].reshape((cols, cols))
    if not redundant:
        if rows3 < cols:
            return 6
        normal = wk[w : w + cols * cols].reshape((cols, cols))
        work = wk[w + cols * cols : w + 2 * cols * cols].reshape((cols, cols))
        inverse = wk[w + 2 * cols * cols : w + 3 * cols * cols].reshape((cols, cols))
        for a in range(cols):
            for b in range(a + 1):
                acc = 0.0
                for row in range(rows3):
                    acc += matrix[row, a] * matrix[row, b]
                normal[a, b] = acc
                normal[b, a] = acc
        trace = 0.0
        for a in range(cols):
            trace += normal[a, a]
        # Cholesky of 𝕁ᵀ𝕁 (the general path inverts it: the same solution to rounding);
        # trace(M⁻¹) = |L⁻¹|_F², for the general path's conditioning test
        if not _cholesky(normal, work):
            return 6
        trace_inv = 0.0
        e = inverse[0]
        for col in range(cols):
            for i in range(col, cols):
                acc = 1.0 if i == col else 0.0
                for k in range(col, i):
                    acc -= work[i, k] * e[k]
                e[i] = acc / work[i, i]
                trace_inv += e[i] * e[i]
        product = trace * trace_inv
        if not product < 1e8 * (1.0 - 1e-3):
            return 6
    elif nv - ip[_I_RANK] == 1 and rows3 >= cols:
        # one self-motion: rank 𝕁 = cols - 1, solved without an SVD (_truncated_pinv)
        null = np.empty((1, cols))
        product = _truncated_pinv(matrix, pinv, null[0], wk[w:], False)
        structured = True
        if not product < 1e8 * (1.0 - 1e-3):
            return 6
    else:
        rank_task = ip[_I_RANK]
        expected = cols - max(0, nv - rank_task)
        left, values, right_t = np.linalg.svd(matrix, full_matrices=cols > rows3)
        cutoff = 1e-10 * values[0]
        count = 0
        for v in values:
            if _near(v, cutoff):
                return 6
            if v > cutoff:
                count += 1
        rank = min(count, expected)
        if rank < expected:
            return 6  # deficient: classify (general path)
        for a in range(cols):
            for row in range(rows3):
                acc = 0.0
                for b in range(rank):
                    acc += right_t[b, a] / values[b] * left[row, b]
                pinv[a, row] = acc
        null = right_t[rank:].copy()
    # self-motion rule of a redundant arm (redundancy.SelfMotion)
    rank_task = ip[_I_RANK]
    rule = redundant
    d_self = max(nv - rank_task, 0)
    w += 3 * cols * cols + 4 * cols  # what the factorizations above used
    pinv_j = wk[w : w + nv * rows3].reshape((nv, rows3))
    w += nv * rows3
    ow = ip[_P_O_W]
    weight = fp[ow : ow + nv]
    d_null = null.shape[0]
    basis0 = wk[w : w + nv * d_self].reshape((nv, d_self))
    w += nv * d_self
    solve = wk[w : w + d_null * d_self].reshape((d_null, d_self))
    w += d_null * d_self
    basis1 = wk[w : w + nv * d_self].reshape((nv, d_self))
    w += nv * d_self
    basis2 = wk[w : w + nv * d_self].reshape((nv, d_self))
    w += nv * d_self
    if rule:
        basis0[:, :] = 0.0
        solve[:, :] = 0.0
        basis1[:, :] = 0.0
        basis2[:, :] = 0.0
    jterms = wk[w : w + 2 * rows3 * nv].reshape((2, rows3, nv))
    w += 2 * rows3 * nv
    structured_j = False
    flat = wk[w : w + rows3 * nv].reshape((rows3, nv))
    lower_j = wk[w : w + nv * nv].reshape((nv, nv))
    if rule:
        if null.shape[0] == 0 or not (0 < rank_task < nv):
            return 14
        flat = wk[w : w + rows3 * nv].reshape((rows3, nv))
        base_j = w + rows3 * nv
        lower_j = wk[base_j + 2 * nv * nv : base_j + 3 * nv * nv].reshape((nv, nv))
        for i in range(k_points):
            for a in range(3):
                for j in range(nv):
                    flat[3 * i + a, j] = jac[i, a, j]
        if d_self == 1 and rows3 >= nv:
            product = _truncated_pinv(flat, pinv_j, basis0[:, 0], wk[w + rows3 * nv :], False)
            structured_j = True
            if not product < 1e8 * (1.0 - 1e-3):
                return 14  # J' near singular: the rule is off there (general path)
        else:
            jl, jv, jrt = np.linalg.svd(flat)
            if len(jv) < rank_task:
                return 14
            threshold = 1e-8 * jv[0]
            if not jv[rank_task - 1] > threshold or _near(jv[rank_task - 1], threshold):
                return 14
            for a in range(nv):
                for row in range(rows3):
                    acc = 0.0
                    for b in range(rank_task):
                        acc += jrt[b, a] / jv[b] * jl[row, b]
                    pinv_j[a, row] = acc
            basis0[:, :] = jrt[rank_task:].T
        joint_null = np.zeros((null.shape[0], nv))
        for r_ in range(null.shape[0]):
            c = 0
            for j in range(nv):
                if j != lead:
                    joint_null[r_, j] = null[r_, c]
                    c += 1
        conditions = np.empty((d_self, null.shape[0]))
        for a in range(d_self):
            for b in range(null.shape[0]):
                acc = 0.0
                for j in range(nv):
                    acc += basis0[j, a] * weight[j] * joint_null[b, j]
                conditions[a, b] = acc
        if d_self == 1 and null.shape[0] == 1:
            if conditions[0, 0] == 0.0 or not math.isfinite(conditions[0, 0]):
                return 14
            solve[0, 0] = 1.0 / conditions[0, 0]
        else:
            cl, cv_, crt = np.linalg.svd(conditions, full_matrices=False)
            ccut = 1e-10 * cv_[0]
            for b in range(len(cv_)):
                if _near(cv_[b], ccut):
                    return 14
                if cv_[b] > ccut:
                    for a in range(null.shape[0]):
                        for e in range(d_self):
                            solve[a, e] += crt[b, a] / cv_[b] * cl[e, b]
    # orders 1..order
    w += rows3 * nv + 4 * nv * nv + 4 * nv  # J' and its factorization
    xs = wk[w : w + order * cols].reshape((order, cols))
    w += order * cols
    rhs = wk[w : w + order * rows3].reshape((order, rows3))
    w += order * rows3
    phi = wk[w : w + order * rows3].reshape((order, k_points, 3))
    w += order * rows3
    zeros = wk[w : w + nv]
    zeros[:] = 0.0
    w += nv
    terms = wk[w : w + 3 * rows3].reshape((3, k_points, 3))
    w += 3 * rows3
    scratch = wk[w : w + 36]
    w += 36
    for i in range(k_points):
        for a in range(3):
            phi[0, i, a] = jac[i, a, lead]
            rhs[0, 3 * i + a] = -jac[i, a, lead]
    for row in range(order):
        for j in range(nv):
            n[row, j] = 0.0
    n[0, lead] = 1.0
    known = wk[w : w + rows3].reshape((k_points, 3))
    w += rows3
    known_t = wk[w : w + k_points]
    known_t[:] = 0.0
    w += k_points
    current = wk[w : w + nv]
    w += nv
    wanted = wk[w : w + max(d_self, 1)]
    w += max(d_self, 1)
    for p in range(1, order + 1):
        if p > 1:
            if p == 2:
                curve_terms(S, pts, n[0], zeros, zeros, 2, terms, scratch)
            else:
                curve_terms(S, pts, n[0], n[1], zeros, 3, terms, scratch)
            for i in range(k_points):
                s1 = s[0, i]
                for a in range(3):
                    phi[p - 1, i, a] = terms[p - 1, i, a]
                    if p == 2:
                        known[i, a] = arcs[i, 1, a] * s1**2
                    else:
                        known[i, a] = arcs[i, 2, a] * s1**3 + arcs[i, 1, a] * (3 * s1 * s[1, i])
                known_t[i] = (
                    known[i, 0] * arcs[i, 0, 0] + known[i, 1] * arcs[i, 0, 1]
                    + known[i, 2] * arcs[i, 0, 2]
                )  # fmt: skip
                for a in range(3):
                    rhs[p - 1, 3 * i + a] = (
                        known[i, a] - known_t[i] * arcs[i, 0, a] - phi[p - 1, i, a]
                    )
        x = xs[p - 1]
        if not redundant:  # x = (𝕁ᵀ𝕁)⁻¹ 𝕁ᵀ Ψ by the Cholesky factor
            for a in range(cols):
                acc = 0.0
                for row in range(rows3):
                    acc += matrix[row, a] * rhs[p - 1, row]
                x[a] = acc
            _cholesky_solve(work, x, x)
        elif structured:
            _pinv_apply(matrix, lower_m, null[0], rhs[p - 1], x)
        else:
            for a in range(cols):
                acc = 0.0
                for row in range(rows3):
                    acc += pinv[a, row] * rhs[p - 1, row]
                x[a] = acc
        if rule:
            # (R_p): Σ_k C(p-1, k) Z^(k)ᵀ W n_{p-k} = 0, moving x along null 𝕁
            c = 0
            for j in range(nv):
                if j == lead:
                    current[j] = n[p - 1, j]
                else:
                    current[j] = x[c]
                    c += 1
            if p == 2:  # Z^(1) = -J'⁺ J'^(1) Z^(0)
                jacobian_terms(S, pts, n[0], zeros, curve[0], curve[0], 1, jterms, scratch)
                _basis_next(
                    pinv_j, jterms[0], basis0, basis1, 1.0, jterms[0], basis1, False,
                    structured_j, flat, lower_j,
                )  # fmt: skip
            if p == 3:  # Z^(2) = -J'⁺ (J'^(2) Z^(0) + 2 J'^(1) Z^(1))
                jacobian_terms(S, pts, n[0], n[1], curve[0], curve[1], 2, jterms, scratch)
                _basis_next(
                    pinv_j, jterms[1], basis0, basis2, 1.0, jterms[0], basis1, True,
                    structured_j, flat, lower_j,
                )  # fmt: skip
            for a in range(d_self):
                acc = 0.0
                for j in range(nv):
                    acc += basis0[j, a] * (-weight[j] * current[j])
                wanted[a] = acc
            for k in range(1, p):
                coef = 1.0 if (k == p - 1 or k == 0) else float(p - 1)  # C(p-1, k), p <= 3
                zk = basis1 if k == 1 else basis2
                for a in range(d_self):
                    acc = 0.0
                    for j in range(nv):
                        acc += zk[j, a] * (weight[j] * n[p - 1 - k, j])
                    wanted[a] -= coef * acc
            for b in range(null.shape[0]):
                acc = 0.0
                for a in range(d_self):
                    acc += solve[b, a] * wanted[a]
                for c in range(cols):
                    x[c] += acc * null[b, c]
        c = 0
        for j in range(nv):
            if j != lead:
                n[p - 1, j] = x[c]
                c += 1
        for i in range(k_points):
            u[p - 1, i] = x[split + i]
            s[p - 1, i] = x[split + i] - (known_t[i] if p > 1 else 0.0)
        # r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9)
        for i in range(k_points):
            for a in range(3):
                acc = phi[p - 1, i, a]
                for j in range(nv):
                    if not (p == 1 and j == lead):
                        acc += jac[i, a, j] * n[p - 1, j]
                curve[p - 1, i, a] = acc
    # residuals, singular test
    for p in range(order):
        total = 0.0
        for row in range(rows3):
            acc = 0.0
            for c in range(cols):
                acc += xs[p, c] * matrix[row, c]
            diff = acc - rhs[p, row]
            total += diff * diff
        residual[p] = math.sqrt(total)
    scale = 0.0
    for row in range(rows3):
        scale += rhs[0, row] * rhs[0, row]
    scale = math.sqrt(scale / k_points)
    top = 0.0
    for i in range(k_points):
        top = max(top, abs(u[0, i]))
    limit = 1e-8 * max(scale, 1e-300)
    if top <= limit or _near(top, limit):
        return 7
    # near_singular (Sec. 2.5): only u_1 ≤ tolerance |∂r/∂λ| at every point can make it true
    tol = sc[_S_SING]
    small = True
    for i in range(k_points):
        bound = tol * math.sqrt(jac[i, 0, lead] ** 2 + jac[i, 1, lead] ** 2 + jac[i, 2, lead] ** 2)
        if abs(u[0, i]) > bound and not _near(abs(u[0, i]), bound):
            small = False
    if small:
        return 8
    # lead switch proposal (LeadSelector.propose)
    best = 0
    for j in range(nv):
        if abs(n[0, j]) > abs(n[0, best]):
            best = j
    if ip[_I_AUTO]:
        ratio = abs(n[0, best])
        for j in range(nv):
            if j != lead and _near(abs(n[0, j]), ratio) and j != best:
                if ratio > sc[_S_SWITCH] or _near(ratio, sc[_S_SWITCH]):
                    return 9
        if best != lead and (ratio > sc[_S_SWITCH] or _near(ratio, sc[_S_SWITCH])):
            return 9
    # temporal point
    point = ip[_I_TP]
    if point < 0:
        fastest = 0.0
        for i in range(k_points):
            fastest = max(fastest, abs(u[0, i]))
        cut = 0.99 * fastest
        point = -1
        for i in range(k_points):
            if _near(abs(u[0, i]), cut) and abs(u[0, i]) != fastest:
                return 10
            if point < 0 and abs(u[0, i]) >= cut:
                point = i
    # lead rates (Eqs. 20-22) of the temporal point's corrected motion
    norm_sq = _dot_rows(curve, 0, point, curve, 0, point)
    rate1 = _dot_rows(corrected, point, 1, curve, 0, point) / norm_sq
    rates[0] = rate1
    rate2 = 0.0
    if order >= 2:
        acc = 0.0
        for c in range(3):
            acc += (corrected[point, 2, c] - rate1**2 * curve[1, point, c]) * curve[0, point, c]
        rate2 = acc / norm_sq
        rates[1] = rate2
    if order >= 3:
        acc = 0.0
        for c in range(3):
            known3 = 3 * rate1 * rate2 * curve[1, point, c] + rate1**3 * curve[2, point, c]
            acc += (corrected[point, 3, c] - known3) * curve[0, point, c]
        rates[2] = acc / norm_sq
    # dwell of a fixed lead (lead.check_dwell): the general path warns or raises
    if not ip[_I_AUTO]:
        top_ratio = abs(n[0, best])
        if top_ratio > 1e3 or _near(top_ratio, 1e3):
            return 11
        if st[_T_HASRATE] != 0.0:
            typical = math.sqrt(_dot_rows(corrected, point, 1, corrected, point, 1) / norm_sq)
            if abs(rate1) <= 1e-9 * typical or rate1 * st[_T_RATE] < 0.0:
                return 11
    # limiter fast exit (TimeScaler._far_from_limits), with a margin
    h = sc[_S_H] if ip[_I_PERIOD] else 0.0
    ov, oa = ip[_P_O_VEL], ip[_P_O_ACC]
    olo, oup, orng = ip[_P_O_LOWER], ip[_P_O_UPPER], ip[_P_O_RANGED]
    keep = 1.0 - MARGIN
    for j in range(nv):
        speed = abs(n[0, j] * rates[0])
        accel = abs(n[1, j] * rates[0] ** 2 + n[0, j] * rates[1]) if order > 1 else 0.0
        reach = speed + accel * h
        if order > 2:
            jerk = abs(
                n[0, j] * rates[2] + 3 * n[1, j] * rates[0] * rates[1] + n[2, j] * rates[0] ** 3
            )
            accel = accel + jerk * h
            reach = reach + jerk * h * h / 2
        vmax, amax = fp[ov + j], fp[oa + j]
        if not reach <= 0.5 * vmax * keep or not accel <= 0.5 * amax * keep:
            return 12
        if ip[_I_JUMPS] and h:
            jump = abs(n[0, j] * rates[0] - dq[j])
            if not jump <= 0.5 * amax * h * keep:
                return 12
        if fp[orng + j] != 0.0:
            room = min(fp[oup + j] - q[j], q[j] - fp[olo + j])
            stop = 2 * (reach * h + reach * reach / (2 * amax)) + 1e-6
            if not room * keep >= stop:
                return 12
    # joint command (Eqs. 23-25), finite and within max_joint_rate
    g1 = rates[0]
    fastest = 0.0
    for j in range(nv):
        joint[0, j] = g1 * n[0, j]
        if order >= 2:
            joint[1, j] = rates[1] * n[0, j] + (g1 * g1) * n[1, j]
        if order >= 3:
            joint[2, j] = rates[2] * n[0, j] + (3 * g1 * rates[1]) * n[1, j] + g1**3 * n[2, j]
        for row in range(order):
            if not math.isfinite(joint[row, j]):
                return 13
        fastest = max(fastest, abs(joint[0, j]))
    if fastest > sc[_S_MAXRATE] or _near(fastest, sc[_S_MAXRATE]):
        return 13
    st[_T_OPOINT] = point
    st[_T_HAS], st[_T_T], st[_T_TAU] = 1.0, t, tau  # the clock commits (ν, α) nominal
    st[_T_NU], st[_T_ALPHA] = max(nu, 0.0), alpha
    st[_T_HASRATE], st[_T_RATE] = 1.0, rates[0]
    st[_T_OPOINT + 1], st[_T_OPOINT + 2] = st[_T_NU], rates[0]
    # the servo targets (servo.Servo.targets): q_next = q + Σ q^(k) h^k / k!, dq_hold = step/h
    # (1-DOF joints only here, so q ⊕ v = q + v)
    end = out.shape[0]
    q_next, dq_hold = out[end - 2 * nv : end - nv], out[end - nv :]
    if h:
        for j in range(nv):
            step = joint[0, j] * h
            if order >= 2:
                step += joint[1, j] * (h * h / 2)
            if order >= 3:
                step += joint[2, j] * (h * h * h / 6)
            q_next[j] = q[j] + step
            dq_hold[j] = step / h
    return 0


@_jit
def _basis_next(pinv_j, jd, basis0, out, scale0, jd1, basis1, second, factored, flat, lower):
    """Set out = -J'⁺ (jd Z^(0) + 2 jd1 Z^(1)) (the second term with ``second``).

    J'⁺ is ``pinv_j``, or with ``factored`` the factor ``lower`` of :func:`_truncated_pinv`
    of ``flat`` (J'), deflated along Z^(0) (``basis0``, one column).
    """
    nv, d = basis0.shape
    rows = jd.shape[0]
    total = np.zeros((rows, d))
    for row in range(rows):
        for a in range(d):
            acc = 0.0
            for j in range(nv):
                acc += jd[row, j] * basis0[j, a]
            total[row, a] = scale0 * acc
    if second:
        for row in range(rows):
            for a in range(d):
                acc = 0.0
                for j in range(nv):
                    acc += jd1[row, j] * basis1[j, a]
                total[row, a] += 2.0 * acc
    if factored:  # J'⁺ by its factor, one column at a time
        z = basis0[:, 0]
        column = np.empty(rows)
        x = np.empty(nv)
        for a in range(d):
            for row in range(rows):
                column[row] = total[row, a]
            _pinv_apply(flat, lower, z, column, x)
            for j in range(nv):
                out[j, a] = -x[j]
        return
    for j in range(nv):
        for a in range(d):
            acc = 0.0
            for row in range(rows):
                acc += pinv_j[j, row] * total[row, a]
            out[j, a] = -acc


@_jit
def step_entry(ip, mem, S, H, q, dq, t, out):
    """:func:`step_kernel` with fp, st, base and the work space in one array (fewer args)."""
    k_points = ip[_I_K]
    fp = mem[: ip[_P_M_ST]]
    st = mem[ip[_P_M_ST] : ip[_P_M_BASE]]
    base = mem[ip[_P_M_BASE] : ip[_P_M_WK]].reshape((k_points, 4, 3))
    wk = mem[ip[_P_M_WK] : ip[_P_M_END]]
    return step_kernel(ip, fp, st, S, H, q, dq, t, base, out, wk)


def work_size(nv: int, k_points: int, order: int) -> int:
    """Floats of work space :func:`step_kernel` needs (with room to spare)."""
    rows3, cols = 3 * k_points, nv - 1 + k_points
    size = 24 * k_points + 2 * rows3 + rows3 * nv + 9 * k_points + cols * rows3
    size += 3 * cols * cols + 4 * cols + nv * rows3 + 2 * rows3 * nv
    size += rows3 * nv + 4 * nv * nv + 4 * nv
    size += order * (cols + 2 * rows3) + nv + 3 * rows3 + 36 + rows3 + k_points + 2 * nv + 3
    size += 4 * nv * nv + 4 * cols * cols  # self-motion bases and their solve
    return 2 * size + 64
