"""Joint limits as guarantees, by time scaling of the task (paper Sec. 4, docs/design.md §5).

The joint motion is θ(λ(t)) with q̇ = n λ̇, q̈ = n λ̈ + n^(2) λ̇², q⃛ = n λ⃛ + 3 n^(2) λ̇ λ̈ +
n^(3) λ̇³ (Eqs. 23-25). The lead's rates come from the desired motion timed by a task clock
τ(t) with rate ν = dτ/dt and acceleration α (:mod:`.clock`). Slowing the clock changes the
timing and never the geometry, so the path is kept. :class:`TimeScaler` finds the fastest clock
rate ν <= ν_nominal whose command fits every limit (clipping λ̈, λ⃛ within it); the tracker then
advances the clock by the arc length the limited command covers:

- velocity: |q̇| <= v_max, and braking: a joint at distance d from its range end moves towards
  it no faster than it can stop within d at a_max (this keeps the position limits);
- the velocity jump from the measured to the commanded q̇ counts as acceleration, Δq̇/h (with
  no period known yet, at a tracker's first step, a joint with an acceleration limit may not
  jump at all);
- acceleration: |q̈| <= a_max, and the velocity (and braking bound) at the end of the period;
- with order 3: the acceleration and velocity at the end of the period under the jerk.

When no clock rate ν >= 0 fits, no command within the limits follows the path: a
:class:`LimitsError` says which joint and limit, before anything is commanded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..checks import real_array, short
from ..exceptions import JointRangeError, LimitsError, LimitsTypeError
from ..tolerances import BINDING_ROOM, RANGE_TOLERANCE, STOPPED_FRACTION, TINY, ZERO_RATIO
from ..tolerances import LIMIT_SLACK as SLACK

__all__ = ["Limits", "Scaling", "TimeScaler"]

#: Bisection steps on the clock rate ν when a limit binds.
BISECTIONS = 20


@dataclass(frozen=True)
class Limits:
    """Joint limits, one value for all joints or one per joint (velocity coordinates).

    Attributes:
        velocity: (nv,) or scalar [rad/s or m/s].
        acceleration: (nv,) or scalar [rad/s² or m/s²].
        lower, upper: (nv,) joint position range [rad or m]; None takes the robot's URDF
            range (continuous joints have none).
        count_jumps: a jump from the measured to the commanded q̇ counts as Δq̇/h against the
            acceleration limit (True). False lets the ideal servo of docs/design.md §5 jump, as
            the paper's robot leaves its singular rest pose.
    """

    velocity: np.ndarray | float = np.inf
    acceleration: np.ndarray | float = np.inf
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    count_jumps: bool = True

    def __post_init__(self):
        for name in ("velocity", "acceleration"):
            value = _numbers(name, getattr(self, name))
            if value.ndim > 1 or value.size == 0 or np.any(np.isnan(value)) or np.any(value <= 0):
                raise LimitsError(f"{name} limit must be positive, got {value.tolist()}", value)
            object.__setattr__(self, name, value)
        for name in ("lower", "upper"):
            if getattr(self, name) is not None:
                value = _numbers(name, getattr(self, name))
                if value.ndim != 1 or np.any(np.isnan(value)):
                    raise LimitsError(f"{name} must be a vector of numbers, got {value}", value)
                object.__setattr__(self, name, value)
        if not isinstance(self.count_jumps, (bool, np.bool_)):
            raise LimitsTypeError(f"count_jumps must be a bool, got {short(self.count_jumps)}")


def _numbers(name: str, value) -> np.ndarray:
    """A limit as floats; a bool (also in a list), a string or None is a LimitsTypeError."""
    if isinstance(value, (list, tuple)) and any(isinstance(x, (bool, np.bool_)) for x in value):
        raise LimitsTypeError(f"{name} limit must be real numbers, got {short(value)}", value)
    return real_array(value, f"{name} limit", LimitsError, LimitsTypeError, finite=False)


def _per_joint(value: np.ndarray | float, nv: int, name: str) -> np.ndarray:
    value = np.asarray(value, dtype=float)
    if value.ndim == 1 and value.shape != (nv,):
        raise LimitsError(
            f"{name} limits have {value.shape[0]} values for {nv} joints", value.shape, [1, nv]
        )
    return np.array(np.broadcast_to(value, nv), dtype=float)


class Scaling(NamedTuple):
    """What the time scaler decided for one step.

    Attributes:
        rates: (order,) λ̇, λ̈ (, λ⃛) within the limits.
        clock_rate: ν, the task clock's rate dτ/dt the rates were computed for.
        clock_acceleration: α, its acceleration [1/s].
        saturated: True when a limit made the clock slower than nominal or clipped a rate.
        binding: the limit that bound ("" when none), e.g. "velocity of 'theta3'".
    """

    rates: np.ndarray
    clock_rate: float
    clock_acceleration: float
    saturated: bool
    binding: str


class _Bounds(NamedTuple):
    low: np.ndarray
    high: np.ndarray
    kind: np.ndarray  # per joint, which limit gave the tighter high bound (for messages)


class TimeScaler:
    """Applies :class:`Limits` to the lead's rates by slowing the task clock.

    Args:
        limits: the limits.
        names: joint names (velocity coordinates), for messages.
        lower, upper: (nv,) the robot's URDF range, used where ``limits`` give none.
        period: feedback period [s] (None: only the instant is checked).
        max_rate: the fastest the task clock may run (catching up) [1].
    """

    def __init__(
        self, limits: Limits, names, lower, upper, period: float | None = None, max_rate=1.5
    ):
        nv = len(names)
        self.names = list(names)
        self.velocity = _per_joint(limits.velocity, nv, "velocity")
        self.acceleration = _per_joint(limits.acceleration, nv, "acceleration")
        self.lower = _per_joint(limits.lower if limits.lower is not None else lower, nv, "lower")
        self.upper = _per_joint(limits.upper if limits.upper is not None else upper, nv, "upper")
        if np.any(self.lower > self.upper):
            raise LimitsError(f"joint range lower > upper: {self.lower} > {self.upper}")
        self.count_jumps = bool(limits.count_jumps)
        self.velocity_limit = self.velocity  # the given one; ``velocity``: what q̇ is held to
        self.jump_share = 1.0  # the share of a_max h the start jump may use
        self.setpoint_lead = 1.0  # how far ahead of the landing point a set-point lies, in steps
        self.period, self.max_rate = period, float(max_rate)
        self._ranged = np.isfinite(self.upper) & np.isfinite(self.lower)
        self._braking_accel = self.acceleration[self._ranged & np.isfinite(self.acceleration)]

    def for_servo(self, speed_factor: float, holds_velocity: bool,
                  setpoint_lead: float = 1.0) -> None:  # fmt: skip
        """Bound the command for a servo (:mod:`.servo`).

        ``speed_factor``: the servo's peak over mean speed; ``holds_velocity``: it holds one
        velocity per period, so the jump gets half of a_max h and the polynomial's own
        acceleration the other half (|Δ dq_hold| / h <= a_max); ``setpoint_lead``: a lagging
        position servo's set-point lies 1 / (1 - e^(-h/T)) steps ahead of where it lands, and
        stays within the range too (the braking bound's first period counts that many).
        """
        self.velocity = self.velocity_limit / speed_factor
        self.jump_share = 0.5 if holds_velocity else 1.0
        self.setpoint_lead = float(setpoint_lead)

    def velocity_bounds(self, q: np.ndarray, dq: np.ndarray | None = None) -> _Bounds:
        """Bounds on q̇ at joint positions q; with the measured ``dq``, the jump bound too."""
        h, a = self.period or 0.0, self.acceleration
        low, high = -self.velocity.copy(), self.velocity.copy()
        kind = np.zeros(len(q), dtype=int)
        ranged = self._ranged
        if ranged.any() and (h or self._braking_accel.size):
            a_r = a[ranged]
            ahead = h * self.setpoint_lead
            brake_up = _braking(self.upper[ranged] - q[ranged], a_r, ahead)
            brake_down = _braking(q[ranged] - self.lower[ranged], a_r, ahead)
            kind[ranged] = np.where(brake_up < high[ranged], 1, 0)
            high[ranged] = np.minimum(high[ranged], brake_up)
            low[ranged] = np.maximum(low[ranged], -brake_down)
        if self.count_jumps and dq is not None:
            # no period yet: Δq̇/h is unbounded as h → 0, so a limited joint may not jump
            jump = a * (h * self.jump_share) if h else np.where(np.isfinite(a), 0.0, np.inf)
            jump_high, jump_low = dq + jump, dq - jump
            kind[jump_high < high] = 2
            high, low = np.minimum(high, jump_high), np.maximum(low, jump_low)
        return _Bounds(low, high, kind)

    def apply(
        self,
        n: np.ndarray,
        rates_at: Callable[[float, float], np.ndarray],
        clock: tuple[float, float],
        q: np.ndarray,
        dq: np.ndarray,
        nominal: np.ndarray | None = None,
    ) -> Scaling:
        """Rates within the limits, and the clock rate and acceleration they stand for.

        Args:
            n: (order, nv) speed ratios.
            rates_at: (ν, α) ↦ (order,) λ̇, λ̈, ... for the desired motion timed by the clock.
            clock: nominal (ν, α).
            q: (nv,) joint positions [rad or m].
            dq: (nv,) measured joint velocities.
            nominal: ``rates_at(*clock)`` if already computed.
        """
        nu, alpha = clock
        nominal = np.asarray(rates_at(nu, alpha) if nominal is None else nominal, dtype=float)
        if self._far_from_limits(n, nominal, q, dq):
            return Scaling(nominal, nu, alpha, False, "")
        bounds = self.velocity_bounds(q, dq)
        first = self._try(n, nominal, nu, alpha, q, bounds)
        if first is not None:
            return first
        target = float(nominal[0])

        def slowed(x: float) -> np.ndarray:  # the clock at x ν
            return rates_at(x * nu, alpha)

        found = self._search(n, slowed, q, bounds, target, self.max_rate / max(nu, TINY))
        if found is None:  # even a stopped clock is too fast: slow the correction down too
            still = np.array(rates_at(0.0, alpha), dtype=float)

            def damped(x: float) -> np.ndarray:
                return still * x ** np.arange(1, len(still) + 1)

            found = self._search(n, damped, q, bounds, target)
            if found is None:
                raise LimitsError(self._infeasible(n, still, q, bounds), self.names)
            found = found._replace(clock_rate=0.0)
        else:
            found = found._replace(clock_rate=found.clock_rate * nu)
        self._check_range(n, target, found.clock_rate / max(nu, TINY), q)
        return found._replace(
            clock_acceleration=alpha, saturated=True, binding=self._tightest(n, found, bounds)
        )

    def _far_from_limits(self, n, rates, q, dq) -> bool:
        """A cheap, conservative test: every limit holds with a factor 2 to spare.

        Over the period the velocity stays within |q̇| + |q̈| h (+ |q⃛| h²/2), the joint moves
        less than that times h, and braking from that speed needs v h + v²/(2a).
        """
        h = self.period or 0.0
        speed = np.abs(n[0] * rates[0])
        accel = np.abs(n[1] * rates[0] ** 2 + n[0] * rates[1]) if len(rates) > 1 else 0 * speed
        reach = speed + accel * h
        if len(rates) > 2 and len(n) > 2:
            jerk = np.abs(
                n[0] * rates[2] + 3 * n[1] * rates[0] * rates[1] + n[2] * rates[0] ** 3
            )
            accel = accel + jerk * h
            reach = reach + jerk * h * h / 2
        if np.any(reach > 0.5 * self.velocity) or np.any(accel > 0.5 * self.acceleration):
            return False
        jump = np.abs(n[0] * rates[0] - dq)
        if self.count_jumps and np.any(jump > 0.5 * self.jump_share * self.acceleration * h):
            return False  # with no period yet (h = 0) any jump of a limited joint
        ranged = self._ranged
        if ranged.any():
            room = np.minimum(self.upper[ranged] - q[ranged], q[ranged] - self.lower[ranged])
            v = reach[ranged]
            stop = v * h * self.setpoint_lead + v * v / (2 * self.acceleration[ranged])
            stop = 2 * stop + RANGE_TOLERANCE
            if np.any(room < stop):
                return False
        return True

    def _search(self, n, rates_of, q, bounds: _Bounds, target, most=1.0) -> Scaling | None:
        """The x nearest 1 in [0, most] whose rates fit (λ̇ affine in x), or None.

        Below 1 the largest that fits; above 1 (the robot moves faster than the clock's rate
        allows it to slow down, Δq̇/h) the smallest.
        """
        at_zero = float(rates_of(0.0)[0])
        slope = float(rates_of(1.0)[0]) - at_zero
        interval = _interval(n[0] * slope, n[0] * at_zero, bounds.low, bounds.high)
        if interval is None or interval[1] < 0.0 or interval[0] > most:
            return None
        if interval[0] > 1.0:  # only a faster clock keeps the velocity within the jump bound
            x = interval[0]
            return self._try(n, rates_of(x), x, 0.0, q, bounds, target)
        low, high = max(interval[0], 0.0), min(interval[1], 1.0)
        found = self._try(n, rates_of(low), low, 0.0, q, bounds, target)
        if found is None:
            return None
        for _ in range(BISECTIONS):
            middle = 0.5 * (low + high)
            attempt = self._try(n, rates_of(middle), middle, 0.0, q, bounds, target)
            if attempt is None:
                high = middle
            else:
                low, found = middle, attempt
        return found

    def _check_range(self, n, nominal_rate: float, fraction: float, q) -> None:
        """A :class:`JointRangeError` when the path pushes a joint stopped at its range end."""
        if fraction > STOPPED_FRACTION:
            return
        outward = n[0] * nominal_rate
        at_upper = (self.upper - q <= RANGE_TOLERANCE) & (outward > 0)
        at_lower = (q - self.lower <= RANGE_TOLERANCE) & (outward < 0)
        for j in np.flatnonzero(at_upper | at_lower):
            end = "upper" if at_upper[j] else "lower"
            value = self.upper[j] if at_upper[j] else self.lower[j]
            raise JointRangeError(
                f"the path leaves the range of joint {self.names[j]!r}: it is stopped on the "
                f"path at its {end} limit {value:.6g}",
                self.names[j],
            )

    def _try(self, n, rates, nu, alpha, q, bounds: _Bounds, target=None) -> Scaling | None:
        """The command at clock rate ν if some λ̈ (and λ⃛) fits, else None.

        With a ``target`` lead rate (the nominal one, when ν is below nominal), λ̈ heads for
        it as fast as the limits allow: the lead ramps up along the path, and the clock
        follows the progress made.
        """
        rates = np.array(rates, dtype=float)
        velocity = n[0] * rates[0]
        if not _within(velocity, bounds.low, bounds.high):
            return None
        if len(rates) < 2:
            return Scaling(rates, nu, alpha, False, "")
        h = self.period
        base = n[1] * rates[0] ** 2  # q̈ = n λ̈ + base
        low, high = -self.acceleration, self.acceleration.copy()
        if h:
            end = self.velocity_bounds(q + velocity * h)  # at the end of the period
            low = np.maximum(low, (end.low - velocity) / h)
            high = np.minimum(high, (end.high - velocity) / h)
        interval = _interval(n[0], base, low, high)
        if interval is None:
            return None
        wanted = rates[1] if target is None or not h else (target - rates[0]) / h
        clipped = min(max(wanted, interval[0]), interval[1])
        saturated = clipped != rates[1]
        rates[1] = clipped
        if len(rates) == 3 and h and len(n) >= 3:
            accel = n[0] * rates[1] + base
            rest = 3 * n[1] * rates[0] * rates[1] + n[2] * rates[0] ** 3
            low = np.maximum((-self.acceleration - accel) / h, 2 * (low - accel) / h)
            high = np.minimum((self.acceleration - accel) / h, 2 * (high - accel) / h)
            interval = _interval(n[0], rest, low, high)
            if interval is None:
                return None
            jerk = min(max(rates[2], interval[0]), interval[1])
            saturated |= jerk != rates[2]
            rates[2] = jerk
        return Scaling(rates, nu, alpha, bool(saturated), "")

    def _tightest(self, n, found: Scaling, bounds: _Bounds) -> str:
        velocity = n[0] * found.rates[0]
        room = np.minimum(bounds.high - velocity, velocity - bounds.low)
        room /= np.maximum(self.velocity, TINY) if np.isfinite(self.velocity).all() else 1.0
        j = int(np.argmin(room))
        return binding_name(3 if room[j] > BINDING_ROOM else int(bounds.kind[j]), self.names[j])

    def _infeasible(self, n, rates, q, bounds: _Bounds) -> str:
        velocity = n[0] * rates[0]
        over = np.maximum(velocity - bounds.high, bounds.low - velocity)
        j = int(np.argmax(over))
        what = BOUND_KINDS[bounds.kind[j]]
        if over[j] <= 0:
            return (
                "no command follows the path within the acceleration limits even with the "
                "task clock stopped: the path's curvature needs more than the joints give at "
                "the measured velocity"
            )
        return (
            f"no command follows the path within the limits even with the task clock stopped: "
            f"joint {self.names[j]!r} at {q[j]:.6g} needs q̇ = {velocity[j]:.4g}, outside "
            f"[{bounds.low[j]:.4g}, {bounds.high[j]:.4g}] ({what})"
        )


#: What bounds a joint (``_Bounds.kind``, then 3 for the acceleration limit), for messages.
BOUND_KINDS = ("velocity limit", "range end (braking)", "velocity jump (Δq̇/h)",
               "acceleration limit")  # fmt: skip


def binding_name(kind: int, joint: str) -> str:
    """The binding limit as ``Scaling.binding`` names it, e.g. "velocity limit of 'theta3'"."""
    return f"{BOUND_KINDS[kind]} of {joint!r}"


def _braking(room: np.ndarray, accel: np.ndarray, h: float) -> np.ndarray:
    """Largest speed towards a range end ``room`` away that can still stop before it.

    Moving one period at v and then braking at a: v h + v²/(2a) <= room (``h`` times the
    set-point lead for a lagging position servo: its set-point lies that far ahead).
    """
    room = np.maximum(room, 0.0)  # finite: only joints with a range come here
    finite = np.isfinite(accel)
    if finite.all():
        ah = accel * h
        return np.sqrt(ah * ah + 2 * accel * room) - ah
    out = room / h if h else np.full_like(room, np.inf)
    a = accel[finite]
    out[finite] = np.sqrt((a * h) ** 2 + 2 * a * room[finite]) - a * h
    return out


def _within(value: np.ndarray, low: np.ndarray, high: np.ndarray) -> bool:
    scale = SLACK * (1.0 + np.abs(value))
    return bool(np.all(value <= high + scale) and np.all(value >= low - scale))


def _interval(slope, offset, low, high) -> tuple[float, float] | None:
    """The x with low <= slope x + offset <= high for every joint, or None if empty."""
    scale = SLACK * (1.0 + np.abs(offset) + np.abs(low) + np.abs(high))
    moving = np.abs(slope) > ZERO_RATIO
    fixed = ~moving
    if np.any(offset[fixed] > high[fixed] + scale[fixed]) or np.any(
        offset[fixed] < low[fixed] - scale[fixed]
    ):
        return None
    if not moving.any():
        return -np.inf, np.inf
    ends = np.array([low - offset, high - offset])[:, moving] / slope[moving]
    lo, hi = float(ends.min(axis=0).max()), float(ends.max(axis=0).min())
    if lo > hi + SLACK * (1.0 + abs(lo) + abs(hi)):
        return None
    return lo, max(lo, hi)
