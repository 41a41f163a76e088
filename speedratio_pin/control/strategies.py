"""The package's singularity strategies (Sec. 2.5, Eqs. 32-34, App. C), one class each.

Each is a :class:`~.stages.SingularityStrategy`: ``claims`` (the classification), then
``coordinate`` (the speed ratios), then ``lead_rates`` (the temporal branch). The tracker asks
them in the order of :data:`DEFAULT_STRATEGIES` and the first that claims a step handles it:

1. :class:`NonOrdinary`: the desired tangents lie in col J' at a rank-deficient J' (App. C);
2. :class:`Ordinary`: u_1 = 0 (Sec. 2.5), or J' rank-deficient with P' ∉ col J' (Eq. 37);
3. :class:`NearSingular`: within ``singular_tolerance`` of an ordinary singularity and leaving
   it from rest (:func:`.singular.near_singular`): the singular branch, robust to noise;
4. :class:`Regular`: everything else (Eqs. 20-22).

A strategy of one's own is one class with these three methods, put in the chain where it
should be asked: ``Tracker(..., singularity_strategies=(Mine(), *DEFAULT_STRATEGIES))``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import numpy as np

from ..maths.geometry import PathGeometry
from ..method.coordination import Coordination, solve
from ..method.lead import singular_motion_lead
from ..method.singular import (
    Singularity,
    body_motion,
    classify,
    coordinate_nonordinary,
    near_singular,
)
from ..method.temporal import lead_rates, singular_lead_rates
from ..model.robot import KinematicState, Robot
from .stages import SingularityStrategy

__all__ = [
    "Situation", "Regular", "Ordinary", "NearSingular", "NonOrdinary", "DEFAULT_STRATEGIES",
    "select",
]  # fmt: skip


class Situation:
    """What a strategy classifies from: one step's stage results before the choice.

    Attributes:
        robot, state: the robot and its kinematics at the measured q.
        arcs: (K, order+, 3) λ-free arc terms of the corrected motion (:mod:`.geometry`).
        corrected: (K, 4, 3) the corrected desired motion P*, Ṗ*, P̈*, P⃛*.
        desired: (K, 4, 3) the desired motion timed by the clock.
        dq: the measured joint velocities.
        coordination: the ratios solved with the step's lead at the tracker's order.
        order, period, singular_tolerance, branch: the tracker's settings.
    """

    def __init__(self, robot: Robot, state: KinematicState, arcs, corrected, desired, dq,
                 coordination: Coordination, settings: tuple):  # fmt: skip
        self.robot, self.state, self.arcs = robot, state, arcs
        self.corrected, self.desired, self.dq = corrected, desired, dq
        self.coordination = coordination
        self.order, self.period, self.singular_tolerance, self.branch = settings

    @property
    def lead(self) -> int:
        """The leading joint the ratios were solved for."""
        return self.coordination.lead

    @cached_property
    def geometries(self) -> list[PathGeometry]:
        """The corrected motion's local geometry at each point (T, N, κ)."""
        return [PathGeometry(p[0], a) for p, a in zip(self.corrected, self.arcs)]

    @cached_property
    def near(self) -> bool:
        """Near an ordinary singularity and leaving it from rest (:func:`near_singular`)."""
        return near_singular(self.state, self.coordination, self.arcs, self.desired, self.dq,
                             self.singular_tolerance, self.period)  # fmt: skip

    @cached_property
    def rank_class(self) -> Singularity:
        """The class by the rank of J' and of [J' P'] (Eq. 37, :func:`.singular.classify`).

        P' is the desired rigid motion timed by the clock, one shared rate for all points
        (:func:`.singular.body_motion` of ``desired``: P', or P'' from rest), not the corrected
        motion, whose per-point feedback is not a rigid velocity field.
        """
        return classify(self.robot, self.state, body_motion(self.desired))

    @property
    def flagged(self) -> bool:
        """u_1 ≈ 0, 𝕁 rank-deficient, or near-singular: worth the rank test."""
        c = self.coordination
        return c.singular or c.deficient or self.near

    def branch_sign(self) -> int:
        """The sign of λ̇ at a singularity: the setting, or the measured lead velocity's."""
        if self.branch != "auto":
            return int(self.branch)
        return -1 if self.dq[self.lead] < 0 else 1


def _regular_rates(curve: np.ndarray, targets: np.ndarray, order: int) -> np.ndarray:
    return lead_rates(curve[:order], targets[:order])


class Regular:
    """A nonsingular configuration: the ratios as solved, the lead timed by Eqs. 20-22."""

    singularity = Singularity.NONSINGULAR

    def claims(self, situation: Situation) -> bool:
        """Every step no strategy before it claimed."""
        return True

    def coordinate(self, situation: Situation) -> Coordination:
        """The ratios solved at the tracker's order (Eq. 39)."""
        return situation.coordination

    def lead_rates(self, curve, targets, dq, situation: Situation) -> np.ndarray:
        """λ̇, λ̈ (, λ⃛) from the temporal point's path derivatives (Eqs. 20-22)."""
        return _regular_rates(curve, targets, situation.order)


class Ordinary:
    """An ordinary singularity (Sec. 2.5): u_1 = 0, λ̇ from Eqs. 32-33 on a chosen branch."""

    singularity = Singularity.ORDINARY

    def claims(self, situation: Situation) -> bool:
        """u_1 ≈ 0, or a rank-deficient J' whose tangents leave col J' (Eq. 37)."""
        c = situation.coordination
        return c.singular or (c.deficient and situation.rank_class is Singularity.ORDINARY)

    def coordinate(self, situation: Situation) -> Coordination:
        """The ratios to third order: Eq. 33 needs u_3.

        Claimed at a rank-deficient 𝕁 with u_1 != 0 (the points' own tangents fit a motion, but
        not the body's, Eq. 37): led by the joint that moves most in null J, with the points
        still at first order (``solve(still=True)``), so that r_λ = 0 as Eqs. 32-33 assume.
        """
        c = situation.coordination
        if c.deficient and not c.singular:
            lead = singular_motion_lead(situation.state, situation.singular_tolerance, c.lead)
            still = solve(situation.state, situation.arcs, c.lead if lead is None else lead, 3,
                          still=True)  # fmt: skip
            if still.singular:
                return still
        if c.order >= 3:
            return c
        return solve(situation.state, situation.arcs, c.lead, 3)

    def lead_rates(self, curve, targets, dq, situation: Situation) -> np.ndarray:
        """λ̇ = ±sqrt(...), λ̈, λ⃛ of Eqs. 32-33; the branch as ``Tracker(branch=...)`` says."""
        rates = singular_lead_rates(curve[:3], targets[:3], situation.branch_sign(),
                                    situation.period, situation.singular_tolerance)  # fmt: skip
        return rates[: situation.order]


class NearSingular(Ordinary):
    """Within ``singular_tolerance`` of an ordinary singularity, leaving from rest.

    The nonsingular solution would need λ̈ = s̈/u_1 with a tiny u_1 (a series whose radius is far
    below one period), so the step takes the singular branch of :class:`Ordinary`; encoder
    noise then cannot flip the class (:func:`.singular.near_singular`).
    """

    def claims(self, situation: Situation) -> bool:
        """:func:`.singular.near_singular`."""
        return situation.near


class NonOrdinary:
    """A non-ordinary singularity (App. C): P' ∈ col J'; one point on a 3-DOF arm only."""

    singularity = Singularity.NON_ORDINARY

    def claims(self, situation: Situation) -> bool:
        """Flagged, and [J' P'] has the rank of J' (App. C)."""
        return situation.flagged and situation.rank_class is Singularity.NON_ORDINARY

    def coordinate(self, situation: Situation) -> Coordination:
        """First- and second-order ratios of App. C (:func:`.singular.coordinate_nonordinary`).

        Raises:
            SingularityError: not one point on a 3-DOF arm, or no real root with u_1 > 0.
            LeadJointError: the lead dwells at this singularity (Eq. C1).
        """
        return coordinate_nonordinary(situation.robot, situation.state,
                                      situation.geometries[0], situation.lead)  # fmt: skip

    def lead_rates(self, curve, targets, dq, situation: Situation) -> np.ndarray:
        """Eqs. 20-22 (App. C's ratios have u_1 ≠ 0)."""
        return _regular_rates(curve, targets, situation.order)


#: The package's chain, asked in this order (the first that claims a step handles it).
DEFAULT_STRATEGIES: tuple[SingularityStrategy, ...] = (
    NonOrdinary(), Ordinary(), NearSingular(), Regular(),
)  # fmt: skip


def select(strategies: Sequence[SingularityStrategy], situation: Situation) -> SingularityStrategy:
    """The first strategy that claims ``situation``.

    Raises:
        StrategyChainError: none does (a chain without a catch-all such as :class:`Regular`).
    """
    for strategy in strategies:
        if strategy.claims(situation):
            return strategy
    from ..exceptions import StrategyChainError

    names = [type(s).__name__ for s in strategies]
    raise StrategyChainError(f"no singularity strategy claims this step (asked {names})", names)
