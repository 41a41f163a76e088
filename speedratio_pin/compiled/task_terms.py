"""The task clock and the compiled tasks' desired motion (clock.py, task.py; docs/design.md §8).

:func:`clock_at` is ``TaskClock`` at time t (the task time τ followed, its rate ν and
acceleration α, the delay t - τ); :func:`task_base` is P_i and its τ-derivatives for a helix,
circle or line at a fixed orientation with polynomial timing (Faà di Bruno through σ(τ)).
"""

from __future__ import annotations

import math

from .layout import (
    I_PITCH,
    I_TASK,
    I_TCOLS,
    I_TROWS,
    P_O_AXIS,
    P_O_CENTER,
    P_O_COS,
    P_O_LINE_DIR,
    P_O_LINE_POINT,
    P_O_OFFSETS,
    P_O_SC,
    P_O_SIN,
    P_O_TIMING,
    S_CATCH,
    S_MAXCLOCK,
    S_PITCH,
    S_T0,
    S_T1,
    T_ALPHA,
    T_HAS,
    T_NU,
    T_OALPHA,
    T_ODELAY,
    T_ONU,
    T_OTAU,
    T_T,
    T_TAU,
    entry,
    jit,
    near,
)  # fmt: skip

__all__ = ["clock_at", "task_base", "task_positions"]


@jit
def _timing(fp, ip, tau, sigma):
    """σ, σ̇, σ̈, σ⃛ at τ by Horner on the coefficient table (highest power first)."""
    rows, cols = ip[I_TROWS], ip[I_TCOLS]
    o = ip[P_O_TIMING]
    for k in range(4):
        row = min(k, rows - 1)
        value = 0.0
        for c in range(cols):
            value = value * tau + fp[o + row * cols + c]
        sigma[k] = value


@jit
def _curve_derivatives(fp, ip, s0, derivs):
    """The curve and its σ-derivatives at σ = s0 into ``derivs`` (12: row k at 3k)."""
    for k in range(12):
        derivs[k] = 0.0
    if ip[I_TASK] == 1:  # helix or circle
        oc, os_ = ip[P_O_COS], ip[P_O_SIN]
        cq, sq = math.cos(s0), math.sin(s0)
        for k in range(4):
            for c in range(3):
                derivs[3 * k + c] = cq * fp[oc + 3 * k + c] + sq * fp[os_ + 3 * k + c]
        ocen = ip[P_O_CENTER]
        for c in range(3):
            derivs[c] += fp[ocen + c]
        if ip[I_PITCH]:
            pitch = fp[ip[P_O_SC] + S_PITCH]
            ow = ip[P_O_AXIS]
            for c in range(3):
                derivs[c] += pitch * s0 * fp[ow + c]
                derivs[3 + c] += pitch * fp[ow + c]
    else:  # line
        op, od = ip[P_O_LINE_POINT], ip[P_O_LINE_DIR]
        for c in range(3):
            derivs[c] = fp[op + c] + s0 * fp[od + c]
            derivs[3 + c] = fp[od + c]


@jit
def task_base(fp, ip, tau, base, scratch):
    """(K, 4, 3) P_i and its τ-derivatives for a compiled task (helix or line, fixed R)."""
    sigma, derivs = scratch[:4], scratch[4:16]
    _timing(fp, ip, tau, sigma)
    g1, g2, g3 = sigma[1], sigma[2], sigma[3]
    _curve_derivatives(fp, ip, sigma[0], derivs)
    # Faà di Bruno through σ(τ): rows 1..3 of chain_matrix(σ̇, σ̈, σ⃛)
    c11, c21, c22 = g1, g2, g1 * g1
    c31, c32, c33 = g3, 3 * g1 * g2, g1**3
    oo = ip[P_O_OFFSETS]
    for i in range(base.shape[0]):
        for c in range(3):
            d1, d2, d3 = derivs[3 + c], derivs[6 + c], derivs[9 + c]
            base[i, 0, c] = derivs[c] + fp[oo + 3 * i + c]
            base[i, 1, c] = c11 * d1
            base[i, 2, c] = c21 * d1 + c22 * d2
            base[i, 3, c] = c31 * d1 + c32 * d2 + c33 * d3


@jit
def task_positions(fp, ip, tau, rows, scratch):
    """(K, 3) P_i(τ) of a compiled task into ``rows`` (task.Task.positions; row 0 of task_base)."""
    sigma, derivs = scratch[:4], scratch[4:16]
    _timing(fp, ip, tau, sigma)
    _curve_derivatives(fp, ip, sigma[0], derivs)
    oo = ip[P_O_OFFSETS]
    for i in range(rows.shape[0]):
        for c in range(3):
            rows[i, c] = derivs[c] + fp[oo + 3 * i + c]


@entry
def clock_at(fp, ip, st, t):
    """The task clock at t into st (τ, ν, α, delay): 0, or a status for the general path."""
    sc = fp[ip[P_O_SC] :]
    if not math.isfinite(t) or t < sc[S_T0] - 1e-12:
        return 2
    if st[T_HAS] == 0.0:
        tau = t
    else:
        dt = t - st[T_T]
        nu, alpha = st[T_NU], st[T_ALPHA]
        if dt < -1e-12:
            return 2
        if dt > 0:
            alpha = min(max(alpha, -nu / dt), (sc[S_MAXCLOCK] - nu) / dt)
        tau = min(st[T_TAU] + nu * dt + 0.5 * alpha * dt * dt, t)  # never ahead of t
    if tau >= sc[S_T1] or near(tau, sc[S_T1]):
        return 4  # the final hold: the path's own tangent (general path)
    delay = max(t - tau, 0.0)
    rate = min(1.0 + sc[S_CATCH] * delay, sc[S_MAXCLOCK])
    accel = sc[S_CATCH] * (1.0 - rate) if rate < sc[S_MAXCLOCK] else 0.0
    st[T_OTAU], st[T_ONU], st[T_OALPHA], st[T_ODELAY] = tau, rate, accel, delay
    return 0
