"""Choosing a nondwelling leading joint (paper Sec. 2.6).

As the lead approaches a dwell, the first-order speed ratios d θ_j / dλ grow without bound.
The joint with the largest |n_j| moves fastest; with it leading, every first-order ratio is at
most 1 in magnitude (1/n, k/n, ...). :class:`LeadSelector` switches to it when the current
lead's largest ratio passes ``switch_ratio``, which gives hysteresis: right after a switch
the largest ratio is 1. At the start, the lead is the largest component of the joint motion
that produces the desired tangents with the least joint motion: a null vector of
[J' | -T_1 ⊕ ... ⊕ -T_K] (for a redundant arm, the one with the smallest joint motion per unit
path speed in the speed-scale metric of :mod:`.redundancy`, so that self-motion does not pick
the lead).

Leads are velocity coordinates (:attr:`Robot.velocity_names`): a continuous joint has one, a
planar base three (``base_x``, ``base_y``, ``base_theta``); :func:`resolve_lead` maps a name to
its index.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..checks import scalar, short
from ..exceptions import LeadDwellWarning, LeadJointError, LeadJointTypeError, SpeedRatioError
from ..maths.geometry import PathGeometry
from ..maths.redundancy import metric_weight
from ..model.robot import KinematicState, Robot
from ..tolerances import RANK_TOLERANCE, TINY

if TYPE_CHECKING:  # coordination imports robot only; keep lead importable from it
    from ..control.stages import LeadPolicy
    from .coordination import Coordination

__all__ = [
    "FixedLead", "AutoLead", "LeadSelector", "initial_lead", "check_dwell",
    "resolve_lead", "lead_policy",
]  # fmt: skip

#: Largest first-order speed ratio a fixed lead may reach before it counts as dwelling.
DWELL_RATIO = 1e3


def resolve_lead(robot: Robot, lead: int | str) -> int:
    """Velocity index of a leading joint given by index or name (:attr:`Robot.velocity_names`).

    A multi-DOF joint's name (``base``), a mimic or a locked joint, an unknown name, an index
    out of range or a value of another type give a :class:`LeadJointError` with the choices.

    Raises:
        LeadJointTypeError: ``lead`` is neither a name nor an index.
        LeadJointError: an unknown, multi-DOF, mimic or locked joint, or an index out of range
            (``choices`` lists the valid ones).
    """
    if isinstance(lead, (bool, np.bool_)) or not isinstance(lead, (str, int, np.integer)):
        raise LeadJointTypeError(
            f"leading joint must be a name or an index, got {short(lead)}",
            lead,
            robot.velocity_names,
        )
    try:
        return robot.velocity_index(lead)
    except SpeedRatioError as exc:
        error = LeadJointError(f"leading joint: {exc}", lead)  # exc's text lists the choices
        error.choices = exc.choices
        raise error from exc


def initial_lead(state: KinematicState, geometries: Sequence[PathGeometry]) -> int:
    """The joint that moves most in the first-order motion along the desired tangents.

    The motions (θ', u) with J θ' = T_i u_i for every point span the null space of
    [J' | -T_1 ⊕ ... ⊕ -T_K]; one dimension for a nonredundant arm. With more (self-motion),
    the one that maximizes |u|² / |θ'|²_W, the least joint motion per unit path speed in the
    metric of :mod:`.redundancy` (|θ'|²_W = Σ W_j θ'_j², W = :func:`.redundancy.metric_weight`:
    1/s² with s = ``robot.speed_scale``, grown near a range end), is taken: the motion whose
    ratios :func:`.coordination.solve` then gives.
    """
    jac = state.jacobians
    k_points, _, nv = jac.shape
    augmented = np.zeros((3 * k_points, nv + k_points))
    augmented[:, :nv] = jac.reshape(3 * k_points, nv)
    for i, geometry in enumerate(geometries):
        augmented[3 * i : 3 * i + 3, nv + i] = -geometry.T
    _, values, right_t = np.linalg.svd(augmented)
    full = np.zeros(nv + k_points)
    full[: len(values)] = values
    null = right_t[full <= RANK_TOLERANCE * max(values[0], TINY)]
    if len(null) <= 1:
        motion = right_t[-1, :nv]  # smallest right singular vector
    else:
        joints, speeds = null[:, :nv], null[:, nv:]
        scaled = joints * np.sqrt(metric_weight(state.robot, state.q))
        a_joint, a_speed = scaled @ scaled.T, speeds @ speeds.T
        try:
            lower = np.linalg.cholesky(a_joint)
        except np.linalg.LinAlgError:
            motion = right_t[-1, :nv]
        else:
            inverse = np.linalg.inv(lower)
            _, vectors = np.linalg.eigh(inverse @ a_speed @ inverse.T)
            motion = (inverse.T @ vectors[:, -1]) @ joints
    return int(np.argmax(np.abs(motion)))


def check_dwell(
    coordination: Coordination,
    joint_names: Sequence[str],
    t: float,
    rate: float,
    previous_rate: float | None,
    on_dwell: str,
) -> bool:
    """Detect a dwell of a fixed lead; warn or raise as ``on_dwell`` says ("warn"/"raise").

    ``joint_names`` has one name per velocity coordinate (:attr:`Robot.velocity_names`).

    The lead dwells when its velocity λ̇ reverses between two steps, or when its largest
    first-order speed ratio passes :data:`DWELL_RATIO` (Sec. 2.6). Returns True at a dwell.

    Raises:
        LeadJointError: the lead dwells and ``on_dwell`` is "raise".
    """
    ratios = np.abs(coordination.n[0])
    reversed_ = previous_rate is not None and rate * previous_rate < 0.0
    if not (reversed_ or ratios.max() > DWELL_RATIO):
        return False
    lead = joint_names[coordination.lead]
    fastest = joint_names[int(np.argmax(ratios))]
    why = "its velocity reverses" if reversed_ else f"its speed ratios reach {ratios.max():.3g}"
    message = (
        f"leading joint {short(lead)} dwells at t = {t:.4g} s: {why} (Sec. 2.6); use lead='auto' "
        f"or a joint that keeps moving, e.g. {short(fastest)}"
    )
    if on_dwell == "raise":
        raise LeadJointError(message, lead, list(joint_names))
    warnings.warn(message, LeadDwellWarning, stacklevel=3)
    return True


class LeadSelector:
    """Automatic leading joint with hysteresis (Sec. 2.6).

    **Rule.** With lead j, switch to the fastest joint i when |n_i| > r |n_j| (r =
    ``switch_ratio``; |n_j| = 1, the lead's own ratio). The first-order ratios are one joint
    motion v scaled by the lead (n = v / v_j: Sec. 2.6 for a nonredundant arm, and the rule of
    :mod:`.redundancy` does not depend on the lead either), so the rule reads |v_i| > r |v_j|
    and right after a switch every ratio is within 1. The band is r wide on each side: a switch
    back from i to j needs |v_j| > r |v_i| where it was |v_j| < |v_i| / r, the ratio |v_j / v_i|
    grown by more than r² (4 at the default r = 2). No state is kept (the compiled step makes
    the same choice, :func:`.compiled.step._lead_switch`); a lead goes back and forth only where
    the joint motion turns by that much between two steps, at or past a singularity (a path
    leaving the workspace). Between switches every ratio stays within r: the dwell of Sec. 2.6
    is never reached.

    Args:
        switch_ratio: switch when the largest first-order ratio |dθ_j/dλ| exceeds this (> 1).

    Raises:
        LeadJointTypeError: ``switch_ratio`` is not a number. LeadJointError: not above 1.
    """

    def __init__(self, switch_ratio: float = 2.0):
        self.switch_ratio = scalar(switch_ratio, "switch_ratio", LeadJointError, low=1.0, inf=True)

    def propose(self, coordination: Coordination) -> int | None:
        """The joint to switch to, or None to keep the current lead."""
        ratios = np.abs(coordination.n[0])
        best = int(np.argmax(ratios))
        if best != coordination.lead and ratios[best] > self.switch_ratio:
            return best
        return None


class FixedLead:
    """One leading joint for the whole run; a dwell warns or raises (``on_dwell``).

    Raises:
        LeadJointTypeError, LeadJointError: see :func:`resolve_lead`.
    """

    checks_dwell = True

    def __init__(self, robot: Robot, lead: int | str):
        self.fixed: int | None = resolve_lead(robot, lead)

    def initial(self, state: KinematicState, geometries: Sequence[PathGeometry]) -> int:
        """The fixed lead."""
        assert self.fixed is not None
        return self.fixed

    def switch(self, coordination: Coordination) -> int | None:
        """Never switches."""
        return None


class AutoLead:
    """The lead of :func:`initial_lead` at the start, switched by :class:`LeadSelector`.

    Raises:
        LeadJointError: ``switch_ratio`` is not above 1.
    """

    checks_dwell = False
    fixed: int | None = None

    def __init__(self, switch_ratio: float = 2.0):
        self.selector = LeadSelector(switch_ratio)

    def initial(self, state: KinematicState, geometries: Sequence[PathGeometry]) -> int:
        """The joint that moves most along the desired tangents (:func:`initial_lead`)."""
        return initial_lead(state, geometries)

    def switch(self, coordination: Coordination) -> int | None:
        """The fastest joint once a first-order ratio passes the switch ratio."""
        return self.selector.propose(coordination)


def lead_policy(robot: Robot, lead, switch_ratio: float = 2.0) -> LeadPolicy:
    """The :class:`LeadPolicy` for a tracker's ``lead`` setting: "auto", a joint, or a policy.

    Raises:
        LeadJointTypeError, LeadJointError: an unknown joint, or a bad ``switch_ratio``.
    """
    if isinstance(lead, str) and lead == "auto":
        return AutoLead(switch_ratio)
    if callable(getattr(lead, "switch", None)) and callable(getattr(lead, "initial", None)):
        return lead  # a LeadPolicy of the caller's (:mod:`.stages`)
    return FixedLead(robot, lead)


#: A first-order solve of Eq. 39 that misses by more than this fraction of |∂r/∂λ| has a lead
#: the singular motion does not move (:func:`singular_motion_lead`).
INCONSISTENT = 1e-2


def misses(coordination: Coordination, state: KinematicState) -> bool:
    """The first-order solve of Eq. 39 misses by more than :data:`INCONSISTENT` of |∂r/∂λ|."""
    scale = float(np.linalg.norm(state.jacobians[:, :, coordination.lead]))
    return bool(coordination.residual[0] > INCONSISTENT * max(scale, TINY))


def singular_motion_lead(state: KinematicState, tolerance: float, lead: int) -> int | None:
    """The joint that moves most in null J' (J' within ``tolerance`` of rank-deficient)."""
    jac = state.jacobians.reshape(-1, state.jacobians.shape[-1])
    if jac.shape[1] > jac.shape[0]:
        return None
    _, values, right_t = np.linalg.svd(jac)
    if values[-1] > tolerance * max(values[0], TINY):
        return None
    motion = np.abs(right_t[-1])
    return int(np.argmax(motion)) if motion.max() > motion[lead] else None
