"""Continuous joints for the kernel: q's (cos, sin) pairs as one angle per velocity coordinate.

The kernel works in velocity coordinates: its q is one angle or position per coordinate
(:meth:`.coordinates.JointLayout.angles`), so ``q[j]`` pairs with ``dq[j]``. A continuous
joint (Pinocchio's ``RUB*``, nq = 2, nv = 1) keeps (cos θ, sin θ) in q; :class:`AngleMap`
gives the kernel θ = atan2(sin, cos) and turns its q_next back into (cos, sin), which is
``robot.integrate(q, step)`` of the general path (:meth:`.servo.Servo.targets`): for such a
joint q ⊕ v turns (cos θ, sin θ) by v. Its range is ±inf (no range limit applies), and the
kernel's forward kinematics comes from Pinocchio's twists at q (``computeJointJacobians``).
"""

from __future__ import annotations

import numpy as np

from ..tolerances import NORM_TOLERANCE

__all__ = ["AngleMap", "CONTINUOUS"]

#: Pinocchio's continuous (unbounded revolute) joint models: q = (cos θ, sin θ), v = θ̇.
CONTINUOUS = frozenset({"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                        "JointModelRevoluteUnboundedUnaligned"})  # fmt: skip


class AngleMap:
    """q (nq) ↔ one angle or position per velocity coordinate (nv), vectorized."""

    def __init__(self, robot):
        plain_q, plain_v, pair_q, pair_v = [], [], [], []
        for kind, q_slice, v_slice in robot._blocks:
            if kind == "continuous":
                pair_q.append(q_slice.start)
                pair_v.append(v_slice.start)
            else:  # 1-DOF: one q entry per coordinate (the kernel takes no other kind)
                plain_q.append(q_slice.start)
                plain_v.append(v_slice.start)
        self.nq, self.nv = robot.nq, robot.nv
        self._plain_q, self._plain_v = np.array(plain_q, int), np.array(plain_v, int)
        self._cos, self._pair_v = np.array(pair_q, int), np.array(pair_v, int)
        self._sin = self._cos + 1

    def angles(self, q: np.ndarray) -> np.ndarray | None:
        """(nv,) the kernel's q; None where a (cos, sin) pair is off unit norm.

        The general path raises its typed :class:`~speedratio_pin.exceptions.StateError` for
        that state (:meth:`.coordinates.JointLayout.check_unit_norms`, the same tolerance).
        """
        c, s = q[self._cos], q[self._sin]
        if not np.all(np.abs(c * c + s * s - 1.0) <= NORM_TOLERANCE):
            return None
        out = np.empty(self.nv)
        out[self._plain_v] = q[self._plain_q]
        out[self._pair_v] = np.arctan2(s, c)
        return out

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """(nq,) q of the kernel's (nv,) angles: (cos θ, sin θ) for each continuous joint."""
        q = np.empty(self.nq)
        q[self._plain_q] = angles[self._plain_v]
        theta = angles[self._pair_v]
        q[self._cos], q[self._sin] = np.cos(theta), np.sin(theta)
        return q
