"""What one tracker step returns: the joint command and what the step saw and decided."""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..method.coordination import Coordination

if TYPE_CHECKING:
    from .clock import ClockState
    from .limits import Scaling
    from .stages import SingularityStrategy

__all__ = ["Status", "StepInfo", "Command", "StepPlan"]


class Status(str, enum.Enum):
    """What one step did (``StepInfo.status``; a str: its value), as a servo reports it.

    The codes follow the spirit of MoveIt Servo's status (no warning, decelerating for a
    singularity or a limit, halted):

    - ``EXACT``: the path and its timing, as the speed ratios give them (Eqs. 20-25);
    - ``TIME_SCALED``: the path kept, the task clock slowed or a rate clipped by a limit
      (``binding`` names the joint and the limit);
    - ``SINGULAR``: the path kept at a singular configuration (Eqs. 32-33, App. C);
    - ``DEGRADED``: no exact command fits the limits: the least-deviation command within them
      (:mod:`.degraded`; ``deviation`` is the error it accepts over the period);
    - ``RECOVERING``: exact again after degraded or stopped steps, the error or the delay not
      yet back below :data:`~speedratio_pin.tolerances.RECOVERED_ERROR` and one period;
    - ``STOPPED``: the path kept with the task clock stopped by a limit (``binding``); after
      ``max_stall`` seconds of it the tracker degrades instead of waiting.
    """

    EXACT = "exact"
    TIME_SCALED = "time-scaled"
    SINGULAR = "singular"
    DEGRADED = "degraded"
    RECOVERING = "recovering"
    STOPPED = "stopped"

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)


class StepInfo(NamedTuple):
    """What one step saw and decided.

    Attributes:
        lead: leading joint index (velocity coordinate; ``tracker.joints.names[lead]``).
        singularity: the class, a :class:`~.singular.Singularity` ("nonsingular", "ordinary",
            "non-ordinary"; Sec. 2.5, App. C), or the label of a strategy of one's own.
        singular: True at a singular configuration (ordinary or not).
        errors: (K, 3) position errors e_i = r_i - P_i(τ) [m]; error_rates: (K, 3) ė_i [m/s].
        coordination: speed ratios and arc-length derivatives (Eq. 39).
        lead_rates: λ̇, λ̈ (, λ⃛) after limits.
        saturated: True when a limit slowed the task clock or clipped a rate.
        temporal_point: index of the control point that timed the lead.
        dwell: True when a fixed lead passed through a dwell at this step (Sec. 2.6).
        task_time: τ, the task time followed [s]; delay: t - τ [s].
        clock_rate: dτ/dt over the coming period; binding: the limit that bound, or "".
        status: what the step did (:class:`Status`).
        deviation: on a degraded step, the largest predicted position error at the end of
            the period [m] it accepts; 0 on the others.

    On a degraded step ``coordination`` is None (no speed ratios were used) and
    ``lead_rates`` is empty.
    """

    lead: int
    singularity: str
    singular: bool
    errors: np.ndarray
    error_rates: np.ndarray
    coordination: Coordination | None
    lead_rates: np.ndarray
    saturated: bool
    temporal_point: int
    dwell: bool
    task_time: float
    delay: float
    clock_rate: float
    binding: str
    status: str = Status.EXACT
    deviation: float = 0.0


class Command(NamedTuple):
    """Joint command for the interval until the next feedback instant (:mod:`.servo`).

    Which field a robot interface takes:

    - a trajectory or acceleration servo (the paper's; ``simulate``'s default), or a
      computed-torque joint loop: ``dq``, ``ddq`` (, ``dddq``), the polynomial over the period;
    - a joint velocity servo (UR ``speedj``, Franka's velocity interface): ``dq_hold``;
    - a joint position servo (UR ``servoj``, KUKA FRI, Franka's position interface): ``q_next``.

    Attributes:
        dq: (nv,) joint velocities [rad/s]; ddq: (nv,) accelerations [rad/s²];
        dddq: (nv,) jerks [rad/s³] at order 3, else None.
        info: a :class:`StepInfo`.
        q_next: (nq,) position set-point for the next feedback instant: the joint series to the
            tracker's order, q ⊕ (q̇ h + q̈ h²/2 [+ q⃛ h³/6]), with the feedback in it; for a
            position servo with a known lag, the set-point that makes the lag land there.
            None while the tracker knows no period.
        dq_hold: (nv,) the velocity that, held over the period, lands on the series' point:
            (q_target ⊖ q) / h [rad/s]. None while the tracker knows no period.
    """

    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray | None
    info: StepInfo
    q_next: np.ndarray | None = None
    dq_hold: np.ndarray | None = None


class StepPlan(NamedTuple):
    """The stage results of one step, before anything is committed (``Tracker.plan``).

    ``Tracker.command(plan)`` turns it into the :class:`Command` and commits the clock, the
    lead and the servo's memory; ``Tracker.step`` is ``command(plan(t, q, dq))``.

    Attributes:
        t: the wall time [s]; q, dq: the state the step used (predicted when the measurement
            is delayed).
        clock: the task clock at t (:class:`~.clock.ClockState`: τ, ν, α, delay).
        base: (K, 4, 3) P and its τ-derivatives at τ; errors, error_rates: (K, 3) e, ė.
        coordination: the speed ratios the strategy chose (Eq. 39 or App. C).
        strategy: the :class:`~.stages.SingularityStrategy` that handled the step.
        point: the temporal point; nominal_rates: its lead rates at the nominal clock.
        scaling: the limiter's decision (:class:`~.limits.Scaling`).
        dwell: a fixed lead dwelt at this step (Sec. 2.6).
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    clock: ClockState
    base: np.ndarray
    errors: np.ndarray
    error_rates: np.ndarray
    coordination: Coordination
    strategy: SingularityStrategy
    point: int
    nominal_rates: np.ndarray
    scaling: Scaling
    dwell: bool
