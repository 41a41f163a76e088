"""The task clock: the time τ(t) at which the task is followed (time scaling, Sec. 4).

The tracker follows the task's path at the task time τ, not at the wall time t. Normally
τ = t. When a joint limit makes the robot slower than the task's timing, the time scaler
(:mod:`.limits`) slows the clock instead of leaving the path, and the delay t - τ grows; when
the limits allow, the clock runs faster than t (rate 1 + k_c·delay, at most ``max_rate``)
until it has caught up. Past the task's end τ stays at the end: the final pose is held with
feedback.

With a look-ahead ``plan`` (:class:`~.lookahead.TimingPlan`, set by
:func:`~.lookahead.attach_plan`), the rate at τ is also capped by the plan:
min(1 + k_c·delay, max_rate, ν_plan(τ)), where ν_plan(τ) is the fastest rate from which the
rest of the path is feasible within the velocity and acceleration limits; where the plan's
cap binds, the clock's acceleration is the plan's, dν_plan/dt. Without a plan (the default)
nothing changes.

Times: a step at the same t as the last one gives the same clock; a t before the last step
raises a :class:`TimeDomainError` (call ``reset`` to start again).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..exceptions import TimeDomainError, TimeDomainTypeError
from ..tolerances import CLOCK_SLACK, NEGLIGIBLE_CURVING, REST_SPEED, TINY

if TYPE_CHECKING:
    from .lookahead import TimingPlan

__all__ = ["CATCH_UP", "ClockState", "TaskClock"]

#: Slowest catch-up gain of the task clock [1/s] (the delay decays at least this fast).
CATCH_UP = 4.0


class ClockState(NamedTuple):
    """The clock at one step.

    Attributes:
        time: the task time τ [s]; rate: nominal dτ/dt; acceleration: nominal d²τ/dt² [1/s].
        delay: t - τ [s], how far the motion is behind the task's timing (0 once τ has
            reached the task's end).
    """

    time: float
    rate: float
    acceleration: float
    delay: float


class TaskClock:
    """τ(t), advanced between steps by the rate and acceleration the last step committed.

    Args:
        t_start, t_end: the task's timing domain [s].
        catch_up: gain k_c of the catch-up rate 1 + k_c·delay [1/s]: the delay decays at k_c.
            A tracker with a period sets it to its feedback's decay rate k_e (at least
            :data:`CATCH_UP`, at most 1/h), so that the timing recovers as fast as an error.
        max_rate: the fastest the clock may run while catching up (>= 1).

    Attributes:
        plan: a look-ahead :class:`~.lookahead.TimingPlan` that caps the rate, or None.
    """

    plan: TimingPlan | None = None

    def __init__(
        self, t_start: float, t_end: float, catch_up: float = CATCH_UP, max_rate: float = 1.5
    ):
        self.t_start, self.t_end = float(t_start), float(t_end)
        self.catch_up, self.max_rate = float(catch_up), float(max_rate)
        self.reset()

    def reset(self) -> None:
        """Start again: the next step sets τ = t."""
        self._last: tuple[float, float, float, float] | None = None  # t, τ, ν, α

    def at(self, t: float) -> ClockState:
        """The clock at wall time t, with the nominal rate for this step."""
        if isinstance(t, (bool, str)) or not isinstance(t, (int, float, np.integer, np.floating)):
            raise TimeDomainTypeError(f"time t must be a real number [s], got {t!r}", t)
        t = float(t)
        if not math.isfinite(t) or t < self.t_start - CLOCK_SLACK:
            raise TimeDomainError(
                f"time {t!r} is before the task's start {self.t_start:g} s", t, [self.t_start]
            )
        if self._last is None:
            tau = t
        else:
            t_last, tau_last, nu, alpha = self._last
            dt = t - t_last
            if dt < -CLOCK_SLACK:
                raise TimeDomainError(
                    f"time went backwards: t = {t!r} after {t_last!r}; call reset() to restart",
                    t,
                )
            if dt > 0:  # the rate stays within [0, max_rate] over the step
                alpha = min(max(alpha, -nu / dt), (self.max_rate - nu) / dt)
            tau = min(tau_last + nu * dt + 0.5 * alpha * dt * dt, t)  # never ahead of t
        if tau >= self.t_end:  # the task is done: hold its final pose
            return ClockState(self.t_end, 0.0, 0.0, 0.0)
        delay = max(t - tau, 0.0)
        rate = min(1.0 + self.catch_up * delay, self.max_rate)
        acceleration = self.catch_up * (1.0 - rate) if rate < self.max_rate else 0.0
        if self.plan is not None:
            cap, slope = self.plan.limit(tau)
            if cap < rate:  # the look-ahead: slow down ahead of where the limits need it
                rate, acceleration = cap, slope
        return ClockState(tau, rate, acceleration, delay)

    def commit(self, t: float, state: ClockState, rate: float, acceleration: float) -> None:
        """Record the rate and acceleration the step's command stands for."""
        self._last = (float(t), state.time, max(float(rate), 0.0), float(acceleration))

    def commit_progress(self, t, state: ClockState, rates, curve, base, period: float) -> None:
        """Advance the clock by the progress a limited command makes along the path.

        The command moves the lead by Δλ = Σ λ^(k) h^k / k! over the period and the temporal
        point by Δr = Σ r_λ^(k) Δλ^k / k! (``curve``: d^k r / dλ^k); Δs = Δr·T is the progress
        along the path's tangent T. The clock advances by the Δτ over which the task covers
        the same arc length, Δs = |P'| Δτ + (P''·T) Δτ²/2 (``base``: P, P', P'' at τ).
        """
        h = period
        step = sum(r * h ** (k + 1) / math.factorial(k + 1) for k, r in enumerate(rates))
        powers = np.array([step ** (k + 1) / math.factorial(k + 1) for k in range(len(curve))])
        speed = float(np.linalg.norm(base[1]))
        along = base[1] if speed > REST_SPEED else base[2]  # from rest, the path leaves along P''
        tangent = along / max(float(np.linalg.norm(along)), TINY)
        progress = max(float((powers @ curve) @ tangent), 0.0)
        advance = _arc_to_time(progress, speed, float(base[2] @ tangent))
        ahead = max(t + h - state.time, 0.0)  # the clock catches up with t, never passes it
        self.commit(t, state, min(min(advance, ahead) / h, self.max_rate), 0.0)


def _arc_to_time(arc: float, speed: float, curving: float) -> float:
    """The Δτ >= 0 with speed Δτ + curving Δτ²/2 = arc (the task's arc length over Δτ)."""
    if arc <= 0.0:
        return 0.0
    if abs(curving) * arc <= NEGLIGIBLE_CURVING * speed * speed:
        return arc / speed if speed > 0 else 0.0
    disc = speed * speed + 2.0 * curving * arc
    if disc < 0.0:  # the task stops before covering that arc: go to where it stops
        return speed / -curving
    return (math.sqrt(disc) - speed) / curving if curving else arc / speed
