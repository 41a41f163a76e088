"""The compiled common step as a pipeline of stages (issue 14, docs/design.md §2).

:func:`step_kernel` does what :meth:`Tracker.step` does on its common path, from the Jacobian
Pinocchio's ``computeJointJacobians`` leaves in ``data.J`` and the pose of the points' joint:
:func:`.desired_terms.motion_terms` (clock, desired and corrected motion, Frenet terms, 𝕁 of
Eq. 39), :func:`.solves.factor`, :func:`.metric_terms.metric_terms` and
:func:`.solves.rule_setup` (a redundant arm's self-motion rule), :func:`.solves.solve_orders`
(Eqs. 9-16), then here the singular tests (Sec. 2.5), the lead switch and the temporal point
(Sec. 2.6), the lead rates (Eqs. 20-22), the dwell, the time scaler
(:func:`.timing_terms.time_scale`, §8), the joint command (Eqs. 23-25), the clock's commit and
the servo's targets.

Every decision the general path takes by a threshold is taken with a margin: when a value is
near a threshold (or the step needs anything but the common path), the kernel returns a
non-zero status (:data:`.layout.STATUS`) and the caller runs the general path instead.
"""

from __future__ import annotations

import math

from .desired_terms import motion_terms
from .layout import (
    I_AUTO,
    I_K,
    I_NV,
    I_ORDER,
    I_PERIOD,
    I_RED,
    I_TP,
    P_M_BASE,
    P_M_END,
    P_M_ST,
    P_M_WK,
    P_O_SC,
    P_W_ROWS,
    P_W_WIDTH,
    S_H,
    S_MAXRATE,
    S_SING,
    S_SWITCH,
    T_ALPHA,
    T_HAS,
    T_HASHOLD,
    T_HASRATE,
    T_LEAD,
    T_NU,
    T_OALPHA,
    T_ONU,
    T_OPOINT,
    T_OTAU,
    T_RATE,
    T_SAT,
    T_T,
    T_TAU,
    W_COR,
    W_CURVE,
    W_HOLD,
    W_JAC,
    W_MAT,
    W_N,
    W_RHS,
    W_S,
    W_U,
    W_X,
    Y_CURVE,
    Y_MAT,
    Y_N,
    Y_RATES,
    Y_RES,
    Y_S,
    Y_U,
    block,
    entry,
    jit,
    near,
    pipeline,
)  # fmt: skip
from .metric_terms import metric_terms
from .servo_terms import servo_commit
from .solves import factor, rule_setup, solve_orders
from .timing_terms import commit_progress, lead_rates, time_scale

__all__ = ["step_kernel", "step_entry"]


@jit
def _residuals(ip, W, out, k, cols, order):
    """|𝕁 x_p - Ψ_p| per order: the residual of Eq. 39 (coordination's ``residual``)."""
    X, M = block(W, ip, W_X, order, cols), block(W, ip, W_MAT, 3 * k, cols)
    rhs = block(W, ip, W_RHS, order, 3 * k)
    for p in range(order):
        total = 0.0
        for row in range(3 * k):
            acc = 0.0
            for c in range(cols):
                acc += X[p, c] * M[row, c]
            diff = acc - rhs[p, row]
            total += diff * diff
        out[ip[Y_RES] + p] = math.sqrt(total)


@jit
def _singular(ip, fp, W, lead, k, nv, order):
    """0, 7 (singular: u_1 ≈ 0) or 8 (near singular, Sec. 2.5; singular.near_singular)."""
    rhs, u = block(W, ip, W_RHS, order, 3 * k), block(W, ip, W_U, order, k)
    jac = block(W, ip, W_JAC, 3 * k, nv)
    scale = 0.0
    for row in range(3 * k):
        scale += rhs[0, row] * rhs[0, row]
    scale = math.sqrt(scale / k)
    top = 0.0
    for i in range(k):
        top = max(top, abs(u[0, i]))
    limit = 1e-8 * max(scale, 1e-300)
    if top <= limit or near(top, limit):
        return 7
    # only u_1 ≤ tolerance |∂r/∂λ| at every point can make near_singular true
    tol = fp[ip[P_O_SC] + S_SING]
    for i in range(k):
        j0, j1, j2 = jac[3 * i, lead], jac[3 * i + 1, lead], jac[3 * i + 2, lead]
        bound = tol * math.sqrt(j0**2 + j1**2 + j2**2)
        if abs(u[0, i]) > bound and not near(abs(u[0, i]), bound):
            return 0
    return 8


@jit
def _lead_switch(ip, fp, n, lead):
    """(status, best): 9 when an automatic lead would switch or tie (Sec. 2.6, LeadSelector)."""
    best = 0
    for j in range(n.shape[1]):
        if abs(n[0, j]) > abs(n[0, best]):
            best = j
    if ip[I_AUTO]:
        ratio, switch = abs(n[0, best]), fp[ip[P_O_SC] + S_SWITCH]
        for j in range(n.shape[1]):
            if j != lead and near(abs(n[0, j]), ratio) and j != best:
                if ratio > switch or near(ratio, switch):
                    return 9, best
        if best != lead and (ratio > switch or near(ratio, switch)):
            return 9, best
    return 0, best


@jit
def _temporal_point(ip, u, k):
    """(status, point): the point timing the lead rates (Eqs. 20-22); 10 near a tie.

    The fixed point, or the first whose |u_1| is within 0.99 of the fastest (temporal.py).
    """
    point = ip[I_TP]
    if point >= 0:
        return 0, point
    fastest = 0.0
    for i in range(k):
        fastest = max(fastest, abs(u[0, i]))
    cut = 0.99 * fastest
    for i in range(k):
        if near(abs(u[0, i]), cut) and abs(u[0, i]) != fastest:
            return 10, point
        if point < 0 and abs(u[0, i]) >= cut:
            point = i
    return 0, point


@jit
def _dwell(ip, st, C, n, best, point, rate1, norm_sq):
    """11 when a fixed lead dwells (lead.check_dwell: the general path warns or raises)."""
    if ip[I_AUTO]:
        return 0
    top_ratio = abs(n[0, best])
    if top_ratio > 1e3 or near(top_ratio, 1e3):
        return 11
    if st[T_HASRATE] != 0.0:
        r = 4 * point + 1
        speed_sq = C[r, 0] * C[r, 0] + C[r, 1] * C[r, 1] + C[r, 2] * C[r, 2]
        typical = math.sqrt(speed_sq / norm_sq)
        if abs(rate1) <= 1e-9 * typical or rate1 * st[T_RATE] < 0.0:
            return 11
    return 0


@jit
def _joint_command(ip, fp, n, rates, out, order):
    """q̇, q̈ (, q⃛) = Faà di Bruno of n̄ and the lead rates (Eqs. 23-25): 13 if not finite/fast."""
    nv = n.shape[1]
    g1 = rates[0]
    fastest = 0.0
    for j in range(nv):
        out[j] = g1 * n[0, j]
        if order >= 2:
            out[nv + j] = rates[1] * n[0, j] + (g1 * g1) * n[1, j]
        if order >= 3:
            out[2 * nv + j] = rates[2] * n[0, j] + (3 * g1 * rates[1]) * n[1, j] + g1**3 * n[2, j]
        for row in range(order):
            if not math.isfinite(out[row * nv + j]):
                return 13
        fastest = max(fastest, abs(out[j]))
    maxrate = fp[ip[P_O_SC] + S_MAXRATE]
    if fastest > maxrate or near(fastest, maxrate):
        return 13
    return 0


@jit
def _commit(st, t, rate0, point, nu, alpha):
    """The clock commits (ν, α) (§8), the nominal lead rate λ̇ and the temporal point.

    (ν, α): nominal, or for a time-scaled step the progress rate and 0
    (:func:`.timing_terms.commit_progress`).
    """
    st[T_OPOINT] = point
    st[T_HAS], st[T_T], st[T_TAU] = 1.0, t, st[T_OTAU]
    st[T_NU], st[T_ALPHA] = max(nu, 0.0), alpha
    st[T_OALPHA] = alpha
    st[T_HASRATE], st[T_RATE] = 1.0, rate0
    st[T_OPOINT + 1], st[T_OPOINT + 2] = st[T_NU], rate0


@jit
def _copy_outputs(ip, W, out, k, nv, cols, order):
    """n̄, u, s, r_λ^(p) (Eq. 9) and 𝕁 (Eq. 39) from W into the step's output (``info``)."""
    n, u, s = block(W, ip, W_N, order, nv), block(W, ip, W_U, order, k), block(W, ip, W_S, order, k)
    curve, M = block(W, ip, W_CURVE, order * k, 3), block(W, ip, W_MAT, 3 * k, cols)
    y_n, y_u, y_s, y_curve, y_mat = ip[Y_N], ip[Y_U], ip[Y_S], ip[Y_CURVE], ip[Y_MAT]
    for p in range(order):
        for j in range(nv):
            out[y_n + p * nv + j] = n[p, j]
        for i in range(k):
            out[y_u + p * k + i], out[y_s + p * k + i] = u[p, i], s[p, i]
    for row in range(order * k):
        for a in range(3):
            out[y_curve + 3 * row + a] = curve[row, a]
    for row in range(3 * k):
        for c in range(cols):
            out[y_mat + row * cols + c] = M[row, c]


@pipeline
def _finish(ip, fp, st, S, q, dq, t, base, out, W, lead):
    """After the solves: singular tests, lead, temporal point, rates, dwell, limits, command."""
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    cols = nv - 1 + k
    n, u = block(W, ip, W_N, order, nv), block(W, ip, W_U, order, k)
    _residuals(ip, W, out, k, cols, order)
    status = _singular(ip, fp, W, lead, k, nv, order)
    if status:
        return status
    status, best = _lead_switch(ip, fp, n, lead)
    if status:
        return status
    status, point = _temporal_point(ip, u, k)
    if status:
        return status
    # a strided view (layout "A", as the time scaler's rows): lead_rates is compiled once
    rates = out[ip[Y_RATES] : ip[Y_RATES] + order : 1]
    C, curve = block(W, ip, W_COR, 4 * k, 3), block(W, ip, W_CURVE, order * k, 3)
    norm_sq = lead_rates(C[4 * point : 4 * point + 4], curve, point, k, order, rates)
    status = _dwell(ip, st, C, n, best, point, rates[0], norm_sq)
    if status:
        return status
    h = fp[ip[P_O_SC] + S_H] if ip[I_PERIOD] else 0.0
    start = W[ip[W_HOLD], :nv] if st[T_HASHOLD] != 0.0 else dq  # Tracker.plan's servo_dq
    rate0 = rates[0]  # the nominal λ̇ (the tracker's last rate, for the dwell test)
    status = time_scale(ip, fp, st, W, base, out, curve, point, n, rates, q, start, h, order)
    if status:
        return status
    status = _joint_command(ip, fp, n, rates, out, order)
    if status:
        return status
    if st[T_SAT] != 0.0:  # TaskClock.commit_progress
        nu = commit_progress(st, fp, ip, t, rates, curve, base, point, h, order)
        _commit(st, t, rate0, point, nu, 0.0)
    else:
        _commit(st, t, rate0, point, st[T_ONU], st[T_OALPHA])
    servo_commit(ip, fp, st, S, W, q, out, h, nv, order)
    _copy_outputs(ip, W, out, k, nv, cols, order)
    return 0


@pipeline
def step_kernel(ip, fp, st, S, H, q, dq, t, base, out, W):
    """One common-path tracker step; 0 with ``out`` filled, else a status (general path).

    Args:
        ip: integer parameters and offsets (slots :data:`.layout.IP`).
        fp: float parameters (scalars :data:`.layout.SC`, then per-joint and task arrays).
        st: clock, last lead rate and lead in; τ, ν, α, delay and the temporal point out.
        S: (6, nv) ``data.J`` after ``computeJointJacobians``.
        H: (3 or 4, 4) pose of the points' joint (rotation | translation rows).
        q: measured configuration.
        dq: measured velocity.
        t: time [s].
        base: (K, 4, 3) the task's P and τ-derivatives at τ when ``task_mode`` is 0 (filled
            here otherwise).
        out: joint command, errors, error rates, n, u, s, curve, residual, 𝕁, lead rates,
            q_next, dq_hold (offsets ``y_*`` of ``ip``).
        W: the work matrix (:func:`.layout.work_layout`).
    """
    lead = int(st[T_LEAD])
    status = motion_terms(ip, fp, st, S, H, q, dq, t, base, out, W, lead)
    if status:
        return status
    status = factor(ip, W)
    if status:
        return status
    if ip[I_RED]:
        metric_terms(ip, fp, q, W)  # the metric at q and its terms (redundancy.RangeMetric)
        status = rule_setup(ip, fp, W, lead)
        if status:
            return status
    solve_orders(ip, fp, S, W, lead)
    return _finish(ip, fp, st, S, q, dq, t, base, out, W, lead)


@entry
def step_entry(ip, mem, S, H, q, dq, t, out):
    """:func:`step_kernel` with fp, st, base and W in one array ``mem`` (fewer arguments)."""
    fp = mem[: ip[P_M_ST]]
    st = mem[ip[P_M_ST] : ip[P_M_BASE]]
    base = mem[ip[P_M_BASE] : ip[P_M_WK]].reshape((ip[I_K], 4, 3))
    W = mem[ip[P_M_WK] : ip[P_M_END]].reshape((ip[P_W_ROWS], ip[P_W_WIDTH]))
    return step_kernel(ip, fp, st, S, H, q, dq, t, base, out, W)
