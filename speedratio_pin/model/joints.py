"""Joints by velocity coordinate: names, position ranges and positions (for limits and leads).

A URDF revolute or prismatic joint has one configuration and one velocity coordinate; a
continuous joint has two configuration coordinates (cos, sin), one velocity coordinate and no
range; a multi-DOF joint has several of each (:attr:`Robot.velocity_names`).
"""

from __future__ import annotations

import numpy as np

from .robot import Robot

__all__ = ["JointMap"]


class JointMap:
    """The velocity coordinates of a robot, for the limits.

    Attributes:
        names: (nv,) one name per velocity coordinate.
        lower, upper: (nv,) position limits per velocity coordinate (±inf where none).
    """

    def __init__(self, robot: Robot):
        model = robot.model
        q_index, v_index = [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq == joint.nv == 1:
                q_index.append(joint.idx_q)
                v_index.append(joint.idx_v)
        self.names = list(robot.velocity_names)
        self.lower = np.array(robot.lower, dtype=float)
        self.upper = np.array(robot.upper, dtype=float)
        self._q_index, self._v_index = np.array(q_index, int), np.array(v_index, int)
        self._nv = robot.nv

    def positions(self, q: np.ndarray) -> np.ndarray:
        """(nv,) the position of each 1-DOF joint at q [rad or m]; 0 where there is no range."""
        out = np.zeros(self._nv)
        out[self._v_index] = q[self._q_index]
        return out
