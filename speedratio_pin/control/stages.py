"""The stage interfaces a :class:`~.tracker.Tracker` takes: swap a stage without touching it.

One step of the tracker (:meth:`~.tracker.Tracker.plan`, then
:meth:`~.tracker.Tracker.command`) runs its stages in order; three of them are parts a user can
replace (``docs/design.md`` §10, "Extension points"):

- :class:`LeadPolicy` (``Tracker(lead=...)``): which joint leads (Sec. 2.6). The package has
  :class:`~.lead.FixedLead` and :class:`~.lead.AutoLead` (switching with hysteresis).
- :class:`SingularityStrategy` (``Tracker(singularity_strategies=...)``): classify the
  configuration, coordinate, then the temporal branch (Sec. 2.5, Eqs. 32-34, App. C). The
  tracker asks the strategies in order and the first that claims the step handles it; the
  package's chain is :data:`~.strategies.DEFAULT_STRATEGIES` (non-ordinary, ordinary,
  near-singular, regular).
- :class:`Limiter` (``Tracker(limiter=...)``): the lead's rates within the joint limits, by
  slowing the task clock (:class:`~.limits.TimeScaler`), returned as a
  :class:`~.limits.Scaling`.

A new path type is a class with the :class:`~.paths.Curve` protocol (see ``paths/``).

The compiled common step (:mod:`.compiled`) implements the package's own stages; a tracker
given a stage of its own takes the general path at every step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from ..maths.geometry import PathGeometry
    from ..method.coordination import Coordination
    from ..model.robot import KinematicState
    from .limits import Scaling
    from .strategies import Situation

__all__ = ["LeadPolicy", "Limiter", "SingularityStrategy"]


class LeadPolicy(Protocol):
    """How the tracker picks its leading joint (Sec. 2.6).

    Attributes:
        fixed: the lead before the first step, or None: :meth:`initial` picks it then.
        checks_dwell: the lead is never switched, so a dwell is reported (``on_dwell``).
    """

    fixed: int | None
    checks_dwell: bool

    def initial(self, state: KinematicState, geometries: Sequence[PathGeometry]) -> int:
        """The lead at the first step (when :attr:`fixed` is None)."""
        ...

    def switch(self, coordination: Coordination) -> int | None:
        """The lead to switch to after solving with the current one, or None to keep it."""
        ...


class SingularityStrategy(Protocol):
    """One way of handling a class of configurations: classify, coordinate, time the lead.

    Attributes:
        singularity: what ``StepInfo.singularity`` reports for the steps it handles
            ("nonsingular" for a regular step; a :class:`~.singular.Singularity` for the
            package's own strategies). A fixed lead's dwell is checked on "nonsingular" steps.
    """

    @property
    def singularity(self) -> str:
        """What ``StepInfo.singularity`` reports for its steps."""
        ...

    def claims(self, situation: Situation) -> bool:
        """True when this strategy handles the step (the classification, Sec. 2.5)."""
        ...

    def coordinate(self, situation: Situation) -> Coordination:
        """The speed ratios the step uses (Eq. 39, or App. C)."""
        ...

    def lead_rates(
        self, curve: np.ndarray, targets: np.ndarray, dq: np.ndarray, situation: Situation
    ) -> np.ndarray:
        """λ̇, λ̈ (, λ⃛) for the temporal point (Eqs. 20-22, or 32-33 at a singularity).

        ``curve``: (order, 3) d^k r/dλ^k of the temporal point; ``targets``: its corrected
        ṙ*, r̈* (, r⃛*); ``dq``: the measured joint velocities.
        """
        ...


class Limiter(Protocol):
    """The lead's rates within the joint limits (:class:`~.limits.TimeScaler`).

    Attributes:
        period: the feedback period [s] the limits hold over (set by the tracker).
        velocity_limit, acceleration, lower, upper: (nv,) the bounds it holds (``simulate``
            counts violations against them); count_jumps: it bounds Δq̇/h too.
    """

    period: float | None
    velocity_limit: np.ndarray
    acceleration: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    count_jumps: bool

    def for_servo(self, speed_factor: float, holds_velocity: bool,
                  setpoint_lead: float = 1.0) -> None:  # fmt: skip
        """Bound the command for the servo.

        Its peak-to-mean speed, whether it holds a velocity, and how many steps ahead of its
        landing point a position servo's set-point lies.
        """
        ...

    def apply(
        self,
        n: np.ndarray,
        rates_at: Callable[[float, float], np.ndarray],
        clock: tuple[float, float],
        q: np.ndarray,
        dq: np.ndarray,
        nominal: np.ndarray | None = None,
    ) -> Scaling:
        """Rates within the limits and the clock rate they stand for (a typed result)."""
        ...
