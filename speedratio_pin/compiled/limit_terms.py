"""The limiter's stage of the compiled step: the nominal command where it fits (§8, issue 23).

:class:`~speedratio_pin.control.limits.TimeScaler` returns the nominal rates unscaled when
they fit every limit: by its fast exit (every limit at most half used) or by its first
:meth:`~speedratio_pin.control.limits.TimeScaler._try` at the nominal clock when nothing is
clipped. :func:`limits_status` is both: 0 where the nominal command fits with a margin
(:data:`.layout.MARGIN`) on every bound, 12 ("limits near") where a bound may bind: the
time scaler's stage (:func:`.timing_terms.time_scale`) then decides. The bounds are the time
scaler's, per joint:

- q̇ = n λ̇ within ±v_max, the braking bound of the range at q (one period at v, the set-point
  lead L of a lagging position servo, then braking at a_max: v h L + v²/(2 a_max) <= room) and,
  with jumps counted, the jump share of a_max h from the velocity the servo holds;
- q̈ = n λ̈ + n' λ̇² within ±a_max and the velocity bounds at the end of the period (at q + q̇ h,
  without the jump bound);
- order 3: q⃛ = n λ⃛ + 3 n' λ̇ λ̈ + n'' λ̇³ within ±a_max / h about q̈ and twice the end-velocity room.
"""

from __future__ import annotations

import math

from .layout import (
    I_JUMPS,
    MARGIN,
    P_O_ACC,
    P_O_LOWER,
    P_O_RANGED,
    P_O_SC,
    P_O_UPPER,
    P_O_VEL,
    S_JUMP,
    S_REACH,
    jit,
)

__all__ = ["limits_status"]


@jit
def _braking(room, accel, ahead):
    """limits._braking for one joint: the largest speed that stops within ``room``."""
    room = max(room, 0.0)
    if math.isinf(accel):
        return room / ahead
    ah = accel * ahead
    return math.sqrt(ah * ah + 2.0 * accel * room) - ah


@jit
def _inside(value, low, high):
    """True when low < value < high with the kernel's margin on both sides."""
    return (
        value >= low + MARGIN * (abs(low) + abs(value)) + 1e-300
        and value <= high - MARGIN * (abs(high) + abs(value)) - 1e-300
    )


@jit
def _velocity_bounds(ip, fp, j, q, ahead):
    """(low, high) of q̇_j at position q: the velocity limit and the range's braking bound."""
    vmax, amax = fp[ip[P_O_VEL] + j], fp[ip[P_O_ACC] + j]
    low, high = -vmax, vmax
    if fp[ip[P_O_RANGED] + j] != 0.0:
        high = min(high, _braking(fp[ip[P_O_UPPER] + j] - q, amax, ahead))
        low = max(low, -_braking(q - fp[ip[P_O_LOWER] + j], amax, ahead))
    return low, high


@jit
def _far(speed, accel, vmax, amax, room, ranged, ahead):
    """TimeScaler._far_from_limits for one joint: every limit at most half used."""
    keep = 1.0 - MARGIN
    if not speed <= 0.5 * vmax * keep or not accel <= 0.5 * amax * keep:
        return False
    return not ranged or room * keep >= 2 * (speed * ahead + speed * speed / (2 * amax)) + 1e-6


@jit
def _fits(ip, fp, j, n, rates, q, dq, h, order, ahead):
    """True when the nominal command of joint j fits its bounds unclipped (TimeScaler._try)."""
    amax = fp[ip[P_O_ACC] + j]
    velocity = n[0, j] * rates[0]
    low, high = _velocity_bounds(ip, fp, j, q[j], ahead)
    if ip[I_JUMPS]:
        jump = amax * h * fp[ip[P_O_SC] + S_JUMP]
        low, high = max(low, dq[j] - jump), min(high, dq[j] + jump)
    if not _inside(velocity, low, high):
        return False
    if order < 2:
        return True
    end_low, end_high = _velocity_bounds(ip, fp, j, q[j] + velocity * h, ahead)
    low, high = max(-amax, (end_low - velocity) / h), min(amax, (end_high - velocity) / h)
    accel = n[0, j] * rates[1] + n[1, j] * rates[0] ** 2
    if not _inside(accel, low, high):
        return False
    if order < 3:
        return True
    jerk = n[0, j] * rates[2] + 3 * n[1, j] * rates[0] * rates[1] + n[2, j] * rates[0] ** 3
    jerk_low = max((-amax - accel) / h, 2 * (low - accel) / h)
    jerk_high = min((amax - accel) / h, 2 * (high - accel) / h)
    return _inside(jerk, jerk_low, jerk_high)


@jit
def limits_status(ip, fp, n, rates, q, dq, h, order):
    """0 where the nominal command fits every limit (see the module docstring), else 12.

    ``dq``: the velocity the jump starts from (the last dq_hold when there is one, as
    Tracker.plan gives it). The fast exit is tried first for all joints, as the time scaler
    does; where it fails, the exact fit at the nominal clock.
    """
    if not h > 0.0:
        return 12
    ahead = h / fp[ip[P_O_SC] + S_REACH]  # h times a lag's set-point lead (1 / reach)
    share = fp[ip[P_O_SC] + S_JUMP]
    far = True
    for j in range(n.shape[1]):
        speed = abs(n[0, j] * rates[0])
        accel = abs(n[1, j] * rates[0] ** 2 + n[0, j] * rates[1]) if order > 1 else 0.0
        reach = speed + accel * h
        if order > 2:
            jerk = abs(
                n[0, j] * rates[2] + 3 * n[1, j] * rates[0] * rates[1] + n[2, j] * rates[0] ** 3
            )
            accel, reach = accel + jerk * h, reach + jerk * h * h / 2
        vmax, amax = fp[ip[P_O_VEL] + j], fp[ip[P_O_ACC] + j]
        ranged = fp[ip[P_O_RANGED] + j] != 0.0
        room = min(fp[ip[P_O_UPPER] + j] - q[j], q[j] - fp[ip[P_O_LOWER] + j])
        jump_ok = not ip[I_JUMPS] or abs(n[0, j] * rates[0] - dq[j]) <= (
            0.5 * share * amax * h * (1.0 - MARGIN)
        )
        if not (jump_ok and _far(reach, accel, vmax, amax, room, ranged, ahead)):
            far = False
            break
    if far:
        return 0
    for j in range(n.shape[1]):
        if not _fits(ip, fp, j, n, rates, q, dq, h, order, ahead):
            return 12
    return 0
