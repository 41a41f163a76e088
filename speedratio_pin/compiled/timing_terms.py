"""The temporal stages of the compiled step: lead rates at any clock rate and the time scaler.

:func:`lead_rates` gives λ̇, λ̈ (, λ⃛) of the temporal point's corrected motion (Eqs. 20-22).
:func:`time_scale` is :meth:`~speedratio_pin.control.limits.TimeScaler.apply` where the
nominal command does not fit (:func:`.limit_terms.limits_status` 12, §8): the command at the
nominal clock with λ̈ (λ⃛) clipped into the limits (``TimeScaler._try``), else the clock rate
x ν nearest 1 whose command fits, x in [0, max_rate / ν] (``TimeScaler._search``: the interval
of λ̇ affine in x, then the same bisection). Each trial's rates come from the task timed at
(x ν, α) and corrected by the feedback (``Tracker._rates_function``): :func:`_rates_at`. It
returns 12 (the general path decides) where no clock rate fits (the general path stops the
clock, degrades or raises) or the clock would stop (x <= STOPPED_FRACTION: a stall, a range
end). A time-scaled step commits the clock by the progress its command makes along the path,
``TaskClock.commit_progress``: :func:`commit_progress`.
"""

from __future__ import annotations

import math

from ..control.limits import BISECTIONS
from ..tolerances import (
    BINDING_ROOM,
    NEGLIGIBLE_CURVING,
    REST_SPEED,
    STOPPED_FRACTION,
    TINY,
    ZERO_RATIO,
)
from ..tolerances import LIMIT_SLACK as SLACK
from .layout import (
    I_JUMPS,
    I_K,
    I_LAW,
    I_NV,
    MARGIN,
    P_O_ACC,
    P_O_SC,
    P_O_VEL,
    S_DECAY,
    S_JUMP,
    S_KP,
    S_KV,
    S_MAXCLOCK,
    S_REACH,
    S_SCALEMAX,
    SCALE_ROWS,
    T_BJOINT,
    T_BKIND,
    T_OALPHA,
    T_ONU,
    T_OTAU,
    T_SAT,
    W_AIM,
    W_DES,
    W_SCALE,
    Y_ERATE,
    Y_ERR,
    block,
    jit,
)  # fmt: skip
from .limit_terms import _velocity_bounds, limits_status

__all__ = ["commit_progress", "lead_rates", "time_scale"]

# rows of the w_scale block: per joint (nv wide), then rates (3 wide) and the point's P* rows
_LOW, _HIGH, _KIND, _ALOW, _AHIGH, _BASE, _JLOW, _JHIGH, _REST, _SLOPE, _OFFSET = range(11)
_TRIAL, _FOUND, _CSTAR = 11, 12, 14  # P* in rows 14-17: P (unused), Ṗ*, P̈*, P⃛*
ROWS = SCALE_ROWS


@jit
def lead_rates(C, curve, point, k, order, rates):
    """λ̇, λ̈ (, λ⃛) of a corrected motion (rows 1-3 of C: Ṗ*, P̈*, P⃛*) (Eqs. 20-22).

    ``curve``: r_λ^(p) of every point (row (p-1) K + point); returns |r_λ'|².
    """
    c1, c2, c3 = point, k + point, 2 * k + point
    norm_sq = curve[c1, 0] * curve[c1, 0] + curve[c1, 1] * curve[c1, 1]
    norm_sq += curve[c1, 2] * curve[c1, 2]
    rate1 = (C[1, 0] * curve[c1, 0] + C[1, 1] * curve[c1, 1]
             + C[1, 2] * curve[c1, 2]) / norm_sq  # fmt: skip
    rates[0] = rate1
    rate2 = 0.0
    if order >= 2:
        acc = 0.0
        for c in range(3):
            acc += (C[2, c] - rate1**2 * curve[c2, c]) * curve[c1, c]
        rate2 = acc / norm_sq
        rates[1] = rate2
    if order >= 3:
        acc = 0.0
        for c in range(3):
            known3 = 3 * rate1 * rate2 * curve[c2, c] + rate1**3 * curve[c3, c]
            acc += (C[3, c] - known3) * curve[c1, c]
        rates[2] = acc / norm_sq
    return norm_sq


@jit
def _rates_at(ip, fp, W, base, out, curve, point, nu, alpha, order, rates):
    """The lead rates for the task timed at (ν, α): series.timed, Feedback.correct, Eqs. 20-22."""
    sc, k = ip[P_O_SC], ip[I_K]
    k_e, kp, kv = fp[sc + S_DECAY], fp[sc + S_KP], fp[sc + S_KV]
    D, aim = block(W, ip, W_DES, 4 * k, 3), block(W, ip, W_AIM, k, 3)
    star = block(W, ip, W_SCALE, ROWS, 3)[_CSTAR : _CSTAR + 4]  # rows 1-3: Ṗ*, P̈*, P⃛*
    for a in range(3):
        b1, b2, b3 = base[point, 1, a], base[point, 2, a], base[point, 3, a]
        d1, d2 = nu * b1, alpha * b1 + (nu * nu) * b2
        d3 = 0.0 * b1 + (3 * nu * alpha) * b2 + nu**3 * b3
        error = out[ip[Y_ERR] + 3 * point + a] - aim[point, a]
        if ip[I_LAW] == 0:  # reference law
            star[1, a], star[2, a] = d1 - k_e * error, d2 + k_e * k_e * error
            star[3, a] = d3 - k_e**3 * error
        else:  # the paper's law, its ė at this clock: ṙ - Ṗ(ν)
            velocity = out[ip[Y_ERATE] + 3 * point + a] + D[4 * point + 1, a]
            star[1, a], star[2, a] = d1, d2 - (kv * (velocity - d1) + kp * error)
            star[3, a] = d3
    lead_rates(star, curve, point, k, order, rates)


@jit
def _interval(slope, offset, low, high):
    """(found, lo, hi): the x with low <= slope x + offset <= high for every joint (limits.py)."""
    lo, hi, moving = -math.inf, math.inf, False
    for j in range(slope.shape[0]):
        if abs(slope[j]) > ZERO_RATIO:
            a, b = (low[j] - offset[j]) / slope[j], (high[j] - offset[j]) / slope[j]
            lo, hi, moving = max(lo, min(a, b)), min(hi, max(a, b)), True
        else:
            scale = SLACK * (1.0 + abs(offset[j]) + abs(low[j]) + abs(high[j]))
            if offset[j] > high[j] + scale or offset[j] < low[j] - scale:
                return False, 0.0, 0.0
    if not moving:
        return True, -math.inf, math.inf
    if lo > hi + SLACK * (1.0 + abs(lo) + abs(hi)):
        return False, 0.0, 0.0
    return True, lo, max(lo, hi)


@jit
def _bounds(ip, fp, q, dq, h, ahead, R):
    """TimeScaler.velocity_bounds with the jump bound: rows _LOW, _HIGH and the kind (0-2)."""
    share = fp[ip[P_O_SC] + S_JUMP]
    for j in range(q.shape[0]):
        amax = fp[ip[P_O_ACC] + j]
        low, high = _velocity_bounds(ip, fp, j, q[j], ahead)
        kind = 1.0 if high < fp[ip[P_O_VEL] + j] else 0.0  # the braking bound is the tighter
        if ip[I_JUMPS]:
            jump = amax * (h * share)
            if dq[j] + jump < high:
                kind = 2.0
            high, low = min(high, dq[j] + jump), max(low, dq[j] - jump)
        R[_LOW, j], R[_HIGH, j], R[_KIND, j] = low, high, kind


@jit
def _try(ip, fp, n, rates, q, h, ahead, order, R, target):
    """TimeScaler._try: (fits, clipped) for ``rates`` at its clock, λ̈ (λ⃛) clipped in place.

    ``target``: the nominal λ̇ that λ̈ heads for (NaN: keep λ̈ where it fits).
    """
    nv = n.shape[1]
    for j in range(nv):
        v = n[0, j] * rates[0]
        scale = SLACK * (1.0 + abs(v))
        if not (v <= R[_HIGH, j] + scale and v >= R[_LOW, j] - scale):
            return False, False
    for j in range(nv):
        v, amax = n[0, j] * rates[0], fp[ip[P_O_ACC] + j]
        end_low, end_high = _velocity_bounds(ip, fp, j, q[j] + v * h, ahead)
        R[_ALOW, j], R[_AHIGH, j] = max(-amax, (end_low - v) / h), min(amax, (end_high - v) / h)
        R[_BASE, j] = n[1, j] * rates[0] ** 2
    found, lo, hi = _interval(n[0], R[_BASE, :nv], R[_ALOW, :nv], R[_AHIGH, :nv])
    if not found:
        return False, False
    wanted = rates[1] if math.isnan(target) else (target - rates[0]) / h
    clipped = min(max(wanted, lo), hi)
    saturated = clipped != rates[1]
    rates[1] = clipped
    if order < 3:
        return True, saturated
    for j in range(nv):
        amax, accel = fp[ip[P_O_ACC] + j], n[0, j] * rates[1] + R[_BASE, j]
        R[_REST, j] = 3 * n[1, j] * rates[0] * rates[1] + n[2, j] * rates[0] ** 3
        R[_JLOW, j] = max((-amax - accel) / h, 2 * (R[_ALOW, j] - accel) / h)
        R[_JHIGH, j] = min((amax - accel) / h, 2 * (R[_AHIGH, j] - accel) / h)
    found, lo, hi = _interval(n[0], R[_REST, :nv], R[_JLOW, :nv], R[_JHIGH, :nv])
    if not found:
        return False, False
    jerk = min(max(rates[2], lo), hi)
    saturated = saturated or jerk != rates[2]
    rates[2] = jerk
    return True, saturated


@jit
def _trial(ip, fp, st, W, base, out, curve, point, x, order, R):
    """The rates with the clock at x ν, into row _TRIAL (``slowed`` of TimeScaler.apply)."""
    trial = R[_TRIAL, :order]
    _rates_at(ip, fp, W, base, out, curve, point, x * st[T_ONU], st[T_OALPHA], order, trial)
    return trial


@jit
def _search(ip, fp, st, W, base, out, curve, point, n, q, h, ahead, order, R, most, target):
    """TimeScaler._search: (found, x) with the x nearest 1 in [0, most] whose rates fit.

    The interval of λ̇ (affine in x) first; below 1 the largest x that fits, by bisection, above
    1 the smallest. λ̈ heads for ``target`` (the nominal λ̇); the fitting rates are left in row
    _FOUND.
    """
    nv = n.shape[1]
    zero = _trial(ip, fp, st, W, base, out, curve, point, 0.0, order, R)[0]
    one = _trial(ip, fp, st, W, base, out, curve, point, 1.0, order, R)[0]
    for j in range(nv):
        R[_OFFSET, j], R[_SLOPE, j] = n[0, j] * zero, n[0, j] * (one - zero)
    found, lo, hi = _interval(R[_SLOPE, :nv], R[_OFFSET, :nv], R[_LOW, :nv], R[_HIGH, :nv])
    if not found or hi < 0.0 or lo > most:
        return False, 0.0
    low, high = (lo, lo) if lo > 1.0 else (max(lo, 0.0), min(hi, 1.0))
    trial = _trial(ip, fp, st, W, base, out, curve, point, low, order, R)
    fits, _ = _try(ip, fp, n, trial, q, h, ahead, order, R, target)
    if not fits:
        return False, 0.0
    for p in range(order):  # loops, not slice copies (whose shape checks compile slowly)
        R[_FOUND, p] = trial[p]
    if lo > 1.0:  # only a faster clock keeps the velocity within the jump bound
        return True, low
    for _ in range(BISECTIONS):
        middle = 0.5 * (low + high)
        trial = _trial(ip, fp, st, W, base, out, curve, point, middle, order, R)
        fits, _ = _try(ip, fp, n, trial, q, h, ahead, order, R, target)
        if fits:
            low = middle
            for p in range(order):
                R[_FOUND, p] = trial[p]
        else:
            high = middle
    return True, low


@jit
def _tightest(ip, fp, n, rates, R):
    """TimeScaler._tightest: (joint, kind) of the bound nearest the velocity (kind 3: q̈)."""
    nv, finite = n.shape[1], True
    for j in range(nv):
        finite = finite and math.isfinite(fp[ip[P_O_VEL] + j])
    best, tightest = 0, math.inf
    for j in range(nv):
        v = n[0, j] * rates[0]
        room = min(R[_HIGH, j] - v, v - R[_LOW, j])
        if finite:
            room /= max(fp[ip[P_O_VEL] + j], TINY)
        if room < tightest:
            best, tightest = j, room
    return best, 3.0 if tightest > BINDING_ROOM else R[_KIND, best]


@jit
def time_scale(ip, fp, st, W, base, out, curve, point, n, rates, q, dq, h, order):
    """The limited rates in ``rates`` (module docstring): 0, or 12 for the general path.

    12 where the clock would stop: the clock rate x ν or its fraction x at most
    ``STOPPED_FRACTION`` (with the margin), where the general path calls the step stopped (a
    stall, Tracker.general_step) or a joint stopped at its range end (TimeScaler._check_range).

    Sets st's ``saturated`` (the clock is committed by the progress made), its binding joint
    and kind (-1: none named) and ν (T_ONU) to the clock rate the rates stand for.
    """
    st[T_SAT], st[T_BJOINT], st[T_BKIND] = 0.0, -1.0, -1.0
    if not h > 0.0:
        return 12
    if limits_status(ip, fp, n, rates, q, dq, h, order) == 0:
        return 0
    R, nu = block(W, ip, W_SCALE, ROWS, max(ip[I_NV], 3)), st[T_ONU]
    ahead = h / fp[ip[P_O_SC] + S_REACH]
    _bounds(ip, fp, q, dq, h, ahead, R)
    trial = R[_TRIAL, :order]
    for p in range(order):  # loops, not slice copies (whose shape checks compile slowly)
        trial[p] = rates[p]
    fits, clipped = _try(ip, fp, n, trial, q, h, ahead, order, R, math.nan)
    if fits:  # the nominal clock, λ̈ (λ⃛) clipped or not
        st[T_SAT] = 1.0 if clipped else 0.0
        for p in range(order):
            rates[p] = trial[p]
        return 0
    most = fp[ip[P_O_SC] + S_SCALEMAX] / max(nu, TINY)
    found, x = _search(ip, fp, st, W, base, out, curve, point, n, q, h, ahead, order, R, most,
                       rates[0])  # fmt: skip
    stop = STOPPED_FRACTION * (1.0 + MARGIN)  # general_step's "stopped" and _check_range's
    if not found or x * nu <= stop or x * nu / max(nu, TINY) <= stop:
        return 12  # a stopped clock: the general path (a stall, a range end, its error)
    for p in range(order):
        rates[p] = R[_FOUND, p]
    st[T_SAT], st[T_ONU] = 1.0, x * nu
    st[T_BJOINT], st[T_BKIND] = _tightest(ip, fp, n, rates, R)
    return 0


@jit
def commit_progress(st, fp, ip, t, rates, curve, base, point, h, order):
    """TaskClock.commit_progress: ν by the arc the command covers over the period, α = 0.

    Δλ = Σ λ^(k) h^k / k!, the point's Δr = Σ r_λ^(k) Δλ^k / k! and its progress Δs = Δr·T
    along the task's tangent T (P' at τ, P'' from rest); ν = the Δτ over which the task covers
    Δs, over h, at most max_rate and never past t + h (st's τ is the step's).
    """
    k = ip[I_K]
    step, factorial = 0.0, 1.0
    for p in range(order):
        factorial *= p + 1
        step += rates[p] * h ** (p + 1) / factorial
    speed_sq, along_sq = 0.0, 0.0
    for a in range(3):
        speed_sq += base[point, 1, a] * base[point, 1, a]
        along_sq += base[point, 2, a] * base[point, 2, a]
    speed = math.sqrt(speed_sq)
    row = 1 if speed > REST_SPEED else 2
    norm = max(speed if row == 1 else math.sqrt(along_sq), TINY)
    progress, curving, factorial = 0.0, 0.0, 1.0
    for p in range(order):
        factorial *= p + 1
        power = step ** (p + 1) / factorial
        for a in range(3):
            progress += power * curve[p * k + point, a] * (base[point, row, a] / norm)
    for a in range(3):
        curving += base[point, 2, a] * (base[point, row, a] / norm)
    advance = _arc_to_time(max(progress, 0.0), speed, curving)
    ahead = max(t + h - st[T_OTAU], 0.0)
    return min(min(advance, ahead) / h, fp[ip[P_O_SC] + S_MAXCLOCK])


@jit
def _arc_to_time(arc, speed, curving):
    """clock._arc_to_time: the Δτ >= 0 with speed Δτ + curving Δτ²/2 = arc."""
    if arc <= 0.0:
        return 0.0
    if abs(curving) * arc <= NEGLIGIBLE_CURVING * speed * speed:
        return arc / speed if speed > 0 else 0.0
    disc = speed * speed + 2.0 * curving * arc
    if disc < 0.0:
        return speed / -curving
    return (math.sqrt(disc) - speed) / curving if curving else arc / speed
