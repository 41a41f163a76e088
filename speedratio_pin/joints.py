"""Joints by velocity coordinate: names, position ranges and positions (for limits and leads).

A URDF revolute or prismatic joint has one configuration and one velocity coordinate; a
continuous joint has two configuration coordinates (cos, sin), one velocity coordinate and no
range; a multi-DOF joint has several of each, and its velocity coordinates are named
``joint[i]``.
"""

from __future__ import annotations

import numpy as np

from .robot import Robot

__all__ = ["JointMap"]


class JointMap:
    """The velocity coordinates of a robot.

    Attributes:
        names: (nv,) one name per velocity coordinate.
        lower, upper: (nv,) position limits per velocity coordinate (±inf where none).
    """

    def __init__(self, robot: Robot):
        model = robot.model
        names, lower, upper, q_index, v_index = [], [], [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nv == 1:
                names.append(model.names[j])
            else:
                names.extend(f"{model.names[j]}[{i}]" for i in range(joint.nv))
            if joint.nq == joint.nv == 1:
                lower.append(robot.lower[joint.idx_q])
                upper.append(robot.upper[joint.idx_q])
                q_index.append(joint.idx_q)
                v_index.append(joint.idx_v)
            else:
                lower.extend([-np.inf] * joint.nv)
                upper.extend([np.inf] * joint.nv)
        self.names = names
        self.lower, self.upper = np.array(lower, float), np.array(upper, float)
        self._q_index, self._v_index = np.array(q_index, int), np.array(v_index, int)
        self._nv = robot.nv

    def positions(self, q: np.ndarray) -> np.ndarray:
        """(nv,) the position of each 1-DOF joint at q [rad or m]; 0 where there is no range."""
        out = np.zeros(self._nv)
        out[self._v_index] = q[self._q_index]
        return out
