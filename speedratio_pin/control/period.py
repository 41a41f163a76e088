"""The feedback period learned from the times of the steps (a Tracker built without ``period=``).

A controller in a user's own loop is called at the loop's rate; the rate is in the times it is
called at, as a ROS controller's ``update(time, period)`` gets it from the call. The rule:

- the first step has no period (one time gives no interval: :meth:`.tracker.Tracker.step` says
  what it commands then);
- the second step's interval is the period: the default gains are picked, the gain check runs
  (a :class:`~speedratio_pin.exceptions.GainsError` is raised there, before any command) and
  the limits over the period and the compiled step apply from this step on;
- then the period is the median of the last :data:`WINDOW` intervals (a jittered clock, one late
  step, one missed deadline move it little), set again on the tracker (gains, gain check) when
  it moves by more than :data:`DEADBAND` of the period in use;
- a change of the loop's rate is **followed**: when :data:`CHANGE_STEPS` intervals in a row lie
  more than :data:`CHANGE` away from the period in use, on the same side, the window restarts
  from them and their median is the period (with the gain check: a rate at which the gains are
  unstable raises ``GainsError``). A single interval that far off is a late step, not a change.

Intervals of zero (a step repeated at the same t) are not counted; a time before the last one is
left to the task clock (a :class:`~speedratio_pin.exceptions.TimeDomainError`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["CHANGE", "CHANGE_STEPS", "DEADBAND", "WINDOW", "PeriodLearner"]

#: The period is the median of this many recent intervals.
WINDOW = 8
#: The period in use is set again when the median moves by more than this fraction of it.
DEADBAND = 0.01
#: An interval more than this fraction away from the period in use is off it (late, or a change).
CHANGE = 0.2
#: This many intervals in a row off the period, on the same side, are a change of the loop's
#: rate: the window restarts from them.
CHANGE_STEPS = 3
_SHORTEST = 1e-9  # [s] an interval shorter than this is a repeated time, not a period


class PeriodLearner:
    """The times of a tracker's steps and the period they give (module docstring).

    :meth:`propose` reads a step's time and returns the period to set before the step, without
    changing anything; :meth:`commit` records the time once the step has given its command, so
    that a step that raises (a ``GainsError``, a bad time) leaves the learner as it was.
    """

    def __init__(self, window: int = WINDOW):
        self.intervals: deque[float] = deque(maxlen=window)
        self.last: float | None = None  # the time of the last step
        self.period: float | None = None  # the period learned (set on the tracker)
        self._pending: tuple[float, float | None, bool] | None = None
        self._steady = 0  # trailing intervals within DEADBAND of the period (the fast path)

    def forget_time(self) -> None:
        """Forget the last step's time (a restart: the next interval starts from the next step).

        The period learned and the intervals are kept: a restarted run is in the same loop.
        """
        self.last, self._pending = None, None

    def propose(self, t) -> float | None:
        """The period to set before the step at t, or None to keep the one in use."""
        self._pending = None
        last = self.last
        if type(t) is not float and not _real(t):
            return None  # the task clock raises its typed error for such a time
        t = float(t)
        if not math.isfinite(t):
            return None
        if last is None:
            self._pending = (t, None, False)
            return None
        dt = t - last
        if not dt > _SHORTEST:
            return None
        period = self.period
        if (
            period is not None and self._steady >= len(self.intervals)
            and abs(dt - period) <= DEADBAND * period
        ):  # fmt: skip
            # the window and dt all within DEADBAND of the period: so is their median, and no
            # interval is off by CHANGE (> DEADBAND); the period stays (the common step)
            self._pending = (t, dt, False)
            return None
        restart = self._changed(dt)
        window = list(self.intervals)[-(CHANGE_STEPS - 1):] if restart else list(self.intervals)
        window = (window + [dt])[-self.intervals.maxlen:]  # type: ignore[operator]
        median = _median(window)
        self._pending = (t, dt, restart)
        if period is None or abs(median - period) > DEADBAND * period:
            return median
        return None

    def _changed(self, dt: float) -> bool:
        """True when dt and the last CHANGE_STEPS - 1 intervals are all off the period, one side."""
        period = self.period
        if period is None or len(self.intervals) < CHANGE_STEPS - 1:
            return False
        recent = [*list(self.intervals)[-(CHANGE_STEPS - 1):], dt]
        return all(x > period * (1 + CHANGE) for x in recent) or all(
            x < period * (1 - CHANGE) for x in recent
        )

    def commit(self, period: float | None) -> None:
        """Record the step proposed last (its time, its interval) and the period now in use."""
        pending, self._pending = self._pending, None
        if pending is None:
            return
        t, dt, restart = pending
        if restart:
            kept = list(self.intervals)[-(CHANGE_STEPS - 1):]
            self.intervals.clear()
            self.intervals.extend(kept)
        if dt is not None:
            self.intervals.append(dt)
        if restart or period != self.period:
            self._steady = _trailing_steady(self.intervals, period)
        elif dt is not None and period is not None and abs(dt - period) <= DEADBAND * period:
            self._steady = min(self._steady + 1, len(self.intervals))
        elif dt is not None:
            self._steady = 0
        self.last, self.period = t, period


def _real(t) -> bool:
    """A real number that is not a bool (what the task clock takes as a time)."""
    return not isinstance(t, (bool, np.bool_)) and isinstance(t, (int, float, np.integer,
                                                                   np.floating))  # fmt: skip


def _trailing_steady(intervals, period: float | None) -> int:
    """How many of the last intervals lie within DEADBAND of ``period`` (none without one)."""
    if period is None:
        return 0
    count = 0
    for dt in reversed(intervals):
        if abs(dt - period) > DEADBAND * period:
            break
        count += 1
    return count


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    middle = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[middle]
    return 0.5 * (ordered[middle - 1] + ordered[middle])
