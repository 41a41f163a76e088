"""Choosing a nondwelling leading joint (paper Sec. 2.6).

As the lead approaches a dwell, the first-order speed ratios d θ_j / dλ grow without bound.
The joint with the largest |n_j| moves fastest; with it leading, every first-order ratio is at
most 1 in magnitude (1/n, k/n, ...). :class:`LeadSelector` switches to it when the current
lead's largest ratio passes ``switch_ratio``, which gives hysteresis: right after a switch
the largest ratio is 1. At the start, the lead is the largest component of the joint motion
that produces the desired tangents: the null vector of [J' | -T_1 ⊕ ... ⊕ -T_K].
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from .coordination import Coordination
from .exceptions import LeadDwellWarning, LeadJointError
from .geometry import PathGeometry
from .robot import KinematicState

__all__ = ["LeadSelector", "initial_lead", "check_dwell"]

#: Largest first-order speed ratio a fixed lead may reach before it counts as dwelling.
DWELL_RATIO = 1e3


def initial_lead(state: KinematicState, geometries: Sequence[PathGeometry]) -> int:
    """The joint that moves most in the first-order motion along the desired tangents."""
    jac = state.jacobians
    k_points, _, nv = jac.shape
    augmented = np.zeros((3 * k_points, nv + k_points))
    augmented[:, :nv] = jac.reshape(3 * k_points, nv)
    for i, geometry in enumerate(geometries):
        augmented[3 * i : 3 * i + 3, nv + i] = -geometry.T
    motion = np.linalg.svd(augmented)[2][-1, :nv]  # smallest right singular vector
    return int(np.argmax(np.abs(motion)))


def check_dwell(
    coordination: Coordination,
    joint_names: list[str],
    t: float,
    rate: float,
    previous_rate: float | None,
    on_dwell: str,
) -> bool:
    """Detect a dwell of a fixed lead; warn or raise as ``on_dwell`` says ("warn"/"raise").

    The lead dwells when its velocity λ̇ reverses between two steps, or when its largest
    first-order speed ratio passes :data:`DWELL_RATIO` (Sec. 2.6). Returns True at a dwell.
    """
    ratios = np.abs(coordination.n[0])
    reversed_ = previous_rate is not None and rate * previous_rate < 0.0
    if not (reversed_ or ratios.max() > DWELL_RATIO):
        return False
    lead = joint_names[coordination.lead]
    fastest = joint_names[int(np.argmax(ratios))]
    why = "its velocity reverses" if reversed_ else f"its speed ratios reach {ratios.max():.3g}"
    message = (
        f"leading joint {lead!r} dwells at t = {t:.4g} s: {why} (Sec. 2.6); use lead='auto' "
        f"or a joint that keeps moving, e.g. {fastest!r}"
    )
    if on_dwell == "raise":
        raise LeadJointError(message, lead, joint_names)
    warnings.warn(message, LeadDwellWarning, stacklevel=3)
    return True


class LeadSelector:
    """Automatic leading joint with hysteresis (Sec. 2.6).

    Args:
        switch_ratio: switch when the largest first-order ratio |dθ_j/dλ| exceeds this (> 1).
    """

    def __init__(self, switch_ratio: float = 2.0):
        if not switch_ratio > 1.0:
            raise LeadJointError(f"switch_ratio must be > 1, got {switch_ratio!r}", switch_ratio)
        self.switch_ratio = float(switch_ratio)

    def propose(self, coordination: Coordination) -> int | None:
        """The joint to switch to, or None to keep the current lead."""
        ratios = np.abs(coordination.n[0])
        best = int(np.argmax(ratios))
        if best != coordination.lead and ratios[best] > self.switch_ratio:
            return best
        return None
