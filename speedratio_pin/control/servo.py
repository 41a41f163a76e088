"""The servo a tracker commands: which command fields it takes, and what the limits bound.

One step gives every field (:class:`~.commands.Command`); the servo kind says which one the
robot takes and what the limits and the feedback are computed for (docs/design.md §8):

- ``"acceleration"``: the joints follow the polynomial (q̇, q̈ [, q⃛]) over the period (the
  paper's ideal servo). The limits bound the polynomial over the period.
- ``"velocity"``: ``dq_hold`` is held over the period (UR ``speedj``, Franka's joint velocity
  interface). It lands on q_next by construction: q_next = q ⊕ dq_hold h. The limits bound
  |dq_hold| (the mean of the polynomial's q̇) and count its change from the last one as
  acceleration, |Δ dq_hold| / h <= a_max (half of a_max h for the jump to the polynomial's start,
  half for the polynomial's own acceleration over the period).
- ``"position"``: ``q_next`` is the set-point of the next instant (UR ``servoj``, KUKA FRI,
  Franka's joint position interface). With a known first-order lag T (``time_constant``), the
  set-point is placed so that the lag lands on the path: q ⊕ (q_target ⊖ q) / (1 - exp(-h/T)).
  The lag's peak speed is (h/T)/(1 - exp(-h/T)) times the mean, so the velocity limit is
  divided by that factor; the acceleration limit bounds the landing positions' sequence, as for
  the velocity servo (a lag's own acceleration -q̇/T belongs to the servo).

For all three, q_next is the joint series to the tracker's order along the corrected motion:
q ⊕ (q̇ h + q̈ h²/2 [+ q⃛ h³/6]), the point where the acceleration servo lands, so the feedback
loop per period is the same for each.

**Balanced aim** (``balance=True``, the default for velocity servos and lagging position
servos). Between the instants such a servo leaves the path in a known way: a velocity servo cuts
a chord (the error peaks mid-period, about |a| h²/8), a lag runs ahead early in the period. With
the samples on the path, the error is 0 at the instants and E at the peak. Aiming every sample at
P + b with b = -E/2 makes it ±E/2: half the largest error, the minimax placement for this servo.
E is the last step's peak error, predicted from the servo's own motion (one forward kinematics
at the peak instant); the tracker's feedback then follows P + b. The errors at the feedback
instants are then about E/2, not 0; ``balance=False`` lands on the path there instead.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from ..exceptions import TaskError
from .settings import positive

__all__ = [
    "MAX_LAG_PERIODS", "SERVOS", "Servo", "UnseenCommands", "check_lag", "end_velocity",
    "held_velocity", "lag_setpoint", "lag_speed_factor",
]  # fmt: skip

SERVOS = ("acceleration", "velocity", "position")
#: The slowest first-order lag a position servo may have, in feedback periods: the set-point
#: lies 1/(1 - exp(-h/T)) ≈ T/h + 1/2 steps ahead of where the lag lands, so at this bound a
#: thousand steps ahead (1 mm of motion per period puts it 1 m away).
MAX_LAG_PERIODS = 1000


def check_lag(time_constant: float, period: float | None = None, duration: float | None = None,
              name: str = "servo_time_constant") -> None:  # fmt: skip
    """A :class:`TaskError` for a lag T slower than :data:`MAX_LAG_PERIODS` periods or ``duration``.

    A lag longer than the task has not covered 63 % of a step when the task ends; one longer
    than a thousand periods asks for set-points a thousand steps ahead (see above).
    """
    if period is not None and time_constant > MAX_LAG_PERIODS * period:
        raise TaskError(
            f"{name} must be at most {MAX_LAG_PERIODS} feedback periods "
            f"({MAX_LAG_PERIODS * period:g} s at {period:g} s), got {time_constant!r}: the set-"
            f"point would lie about T/h = {time_constant / period:.3g} steps ahead",
            time_constant,
        )
    if duration is not None and time_constant > duration:
        raise TaskError(
            f"{name} must be at most the task's duration ({duration:g} s), got {time_constant!r}",
            time_constant,
        )


def lag_setpoint(robot, q, q_target, period: float, time_constant: float) -> np.ndarray:
    """The set-point that brings a first-order lag from q to ``q_target`` in one period.

    q ⊕ (q_target ⊖ q) / (1 - exp(-h/T)); ``q_target`` itself when T = 0.
    """
    if not time_constant:
        return np.array(q_target, dtype=float)
    reach = -math.expm1(-period / time_constant)
    return robot.integrate(q, pin.difference(robot.model, q, q_target) / reach)


def lag_speed_factor(period: float, time_constant: float) -> float:
    """Peak over mean speed of a first-order lag over one period: (h/T) / (1 - exp(-h/T))."""
    if not time_constant:
        return 1.0
    x = period / time_constant
    return x / -math.expm1(-x)


class Servo:
    """The servo kind and its lag; builds q_next and dq_hold from the joint command.

    Args:
        kind: "acceleration", "velocity" or "position".
        time_constant: first-order lag of a position servo [s]; None: not known (0 in your own
            loop; ``simulate`` fills it from its plant), 0: an ideal position servo. At most
            the task's ``duration`` and :data:`MAX_LAG_PERIODS` periods (:func:`check_lag`;
            the second is checked when the period is known, :meth:`check_period`).
        balance: aim the samples so that the error inside the period is balanced (see the
            module docstring); only where the servo's motion inside the period is known.
        duration: the task's duration [s], the longest lag accepted (None: not checked).

    Raises:
        TaskError: an unknown kind, a bad time constant (negative, not finite, longer than
            ``duration``), or a time constant for a servo that is not a position servo.
    """

    def __init__(
        self, kind: str = "acceleration", time_constant: float | None = None, balance: bool = True,
        duration: float | None = None,
    ):  # fmt: skip
        if kind not in SERVOS:
            raise TaskError(f"servo {kind!r} is not known", kind, list(SERVOS))
        if time_constant is not None:
            time_constant = positive("servo_time_constant", time_constant, TaskError, zero=True)
            check_lag(time_constant, duration=duration)
            if kind != "position":
                raise TaskError(
                    f"servo_time_constant is for servo='position', not servo={kind!r}",
                    time_constant,
                )
        if not isinstance(balance, (bool, np.bool_)):
            raise TaskError(f"servo_balance must be True or False, got {balance!r}", balance)
        self.kind, self.time_constant, self.balance = kind, time_constant, bool(balance)

    def check_period(self, period: float) -> None:
        """A :class:`TaskError` if the lag is slower than :data:`MAX_LAG_PERIODS` ``period``."""
        if self.kind == "position" and self.time_constant:
            check_lag(self.time_constant, period)

    @property
    def holds_velocity(self) -> bool:
        """True for the servos that take a constant velocity or a set-point per period."""
        return self.kind != "acceleration"

    def speed_factor(self, period: float) -> float:
        """Peak speed over the period divided by dq_hold (1 but for a lagging position servo)."""
        return lag_speed_factor(period, self.time_constant or 0.0) if self.kind == "position" else 1

    def setpoint_lead(self, period: float) -> float:
        """How far ahead of its landing point q_next lies, in steps: 1 / (1 - e^(-h/T)), or 1."""
        if self.kind != "position" or not self.time_constant:
            return 1.0
        return 1.0 / -math.expm1(-period / self.time_constant)

    def targets(self, robot, q, joint, period: float | None):
        """(q_next, dq_hold) from the measured q and the joint command (q̇, q̈ [, q⃛]).

        None, None without a period.
        """
        if period is None:
            return None, None
        step = held_velocity(joint, period) * period
        target = robot.integrate(q, step)
        if self.kind == "position" and self.time_constant:
            target = lag_setpoint(robot, q, target, period, self.time_constant)
        return target, np.asarray(step / period)

    def peak(self, period: float) -> tuple[float, float] | None:
        """(s*, c*): when the servo's error inside the period peaks, and the step's share done.

        c* is the share of q_next ⊖ q covered by s*; None where the servo's motion inside the
        period is not known, or not balanced.

        Velocity servo: mid-period, half the step. First-order lag T: s* maximizes
        (1 - e^(-s/T)) / (1 - e^(-h/T)) - s/h, at s* = T ln(h / (T (1 - e^(-h/T)))).
        """
        if not self.balance or self.kind == "acceleration":
            return None
        if self.kind == "velocity":
            return period / 2, 0.5
        T = self.time_constant
        if not T:
            return None
        reach = -math.expm1(-period / T)
        s = T * math.log(period / (T * reach))
        return s, -math.expm1(-s / T) / reach

    def aim(self, robot, task, q, dq_hold, errors, aim, period, time: float, rate: float):
        """The next aim offset b (K, 3) [m]: -1/2 of the predicted peak error (see above).

        ``errors``: r - P at the step; ``aim``: the offset this period's sample is aimed at
        (its error at the next instant); ``time``, ``rate``: the task time at the step and the
        clock's rate over the period. The peak error is taken from the line between the two
        instants' errors, so only the servo's own excursion is balanced.
        """
        peak = self.peak(period)
        if peak is None or dq_hold is None:
            return aim
        s, covered = peak
        tool = robot.positions(robot.integrate(q, dq_hold * (period * covered)))
        error = tool - task.positions(min(time + rate * s, task.t_end))
        share = s / period
        return -0.5 * (error - (1 - share) * errors - share * aim)


class UnseenCommands:
    """The commands a measurement ``delay`` periods old has not seen yet, to predict from.

    The present state is the measured q moved by their steps, q ⊕ Σ dq_hold h, with the last
    one's end velocity: exact on a servo that lands where it is sent (docs/design.md §11).
    """

    def __init__(self, robot, delay: int):
        self.robot = robot
        self._steps: deque = deque(maxlen=delay)  # (step ⊖, end velocity)

    def predict(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The present (q, q̇) from a delayed measurement."""
        if not self._steps:
            return q, dq
        for step, _ in self._steps:
            q = self.robot.integrate(q, step)
        return q, self._steps[-1][1]

    def remember(self, step: np.ndarray, end_velocity: np.ndarray) -> None:
        """Keep one command: its step (tangent) over the period and the velocity it ends at."""
        if self._steps.maxlen:
            self._steps.append((step, end_velocity))


def held_velocity(joint, h: float) -> np.ndarray:
    """The mean of q̇ over the period under the polynomial (q̇, q̈ [, q⃛]): what a servo holds."""
    held = joint[0] + joint[1] * (h / 2)
    if len(joint) > 2 and joint[2] is not None:
        held = held + joint[2] * (h * h / 6)
    return np.asarray(held)


def end_velocity(joint, h: float, order: int) -> np.ndarray:
    """q̇ at the end of the period under the polynomial (q̇, q̈ [, q⃛])."""
    return joint[0] + joint[1] * h + (joint[2] * (h * h / 2) if order == 3 else 0.0)
