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
"""

from __future__ import annotations

import numpy as np

from .exceptions import TaskError
from .plants import lag_setpoint, lag_speed_factor
from .settings import positive

__all__ = ["SERVOS", "Servo"]

SERVOS = ("acceleration", "velocity", "position")


class Servo:
    """The servo kind and its lag; builds q_next and dq_hold from the joint command.

    Args:
        kind: "acceleration", "velocity" or "position".
        time_constant: first-order lag of a position servo [s]; None: not known (0 in your own
            loop; ``simulate`` fills it from its plant), 0: an ideal position servo.

    Raises:
        TaskError: an unknown kind, a bad time constant, or a time constant for a servo that
            is not a position servo.
    """

    def __init__(self, kind: str = "acceleration", time_constant: float | None = None):
        if kind not in SERVOS:
            raise TaskError(f"servo {kind!r} is not known", kind, list(SERVOS))
        if time_constant is not None:
            time_constant = positive("servo_time_constant", time_constant, TaskError, zero=True)
            if kind != "position":
                raise TaskError(
                    f"servo_time_constant is for servo='position', not servo={kind!r}",
                    time_constant,
                )
        self.kind, self.time_constant = kind, time_constant

    @property
    def holds_velocity(self) -> bool:
        """True for the servos that take a constant velocity or a set-point per period."""
        return self.kind != "acceleration"

    def speed_factor(self, period: float) -> float:
        """Peak speed over the period divided by dq_hold (1 but for a lagging position servo)."""
        return lag_speed_factor(period, self.time_constant or 0.0) if self.kind == "position" else 1

    def targets(self, robot, q, joint, period: float | None):
        """(q_next, dq_hold) from the measured q and the joint command (q̇, q̈ [, q⃛]).

        None, None without a period.
        """
        if period is None:
            return None, None
        h = period
        step = joint[0] * h + joint[1] * (h * h / 2)
        if len(joint) > 2 and joint[2] is not None:
            step = step + joint[2] * (h**3 / 6)
        target = robot.integrate(q, step)
        if self.kind == "position" and self.time_constant:
            target = lag_setpoint(robot, q, target, h, self.time_constant)
        return target, np.asarray(step / h)
