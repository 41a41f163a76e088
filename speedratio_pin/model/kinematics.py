"""Kinematics of a :class:`Robot` at one configuration, along a joint curve (paper Sec. 2.3).

:class:`KinematicState` computes forward kinematics and Jacobians once for one configuration
(like pink's ``Configuration``) and gives the derivatives d^k r_i / dλ^k of every control point
along a joint curve θ(λ) with known derivatives θ', θ'', θ''' (Eq. 9 and App. A).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import OrderError
from ..maths.jets import point_jets

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["KinematicState", "MAX_CURVE_ORDER"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Highest order of :meth:`KinematicState.curve_derivative`: Pinocchio up to 3, jets above.
MAX_CURVE_ORDER = 6


class KinematicState:
    """Kinematics of a :class:`Robot` at one configuration, computed once.

    Positions and Jacobians are computed on construction. The robot's Pinocchio ``Data`` is
    reused (creating one costs more than a whole kinematics pass), and every call that needs it
    recomputes from ``q``; so states stay valid, but a robot must not be used from two threads.

    Attributes:
        q: (nq,) configuration (read-only).
    """

    def __init__(self, robot: Robot, q: np.ndarray):
        self.robot = robot
        self.q = q.copy()
        self.q.setflags(write=False)
        model, data = robot.model, robot.data
        pin.computeJointJacobians(model, data, self.q)
        joint = data.oMi[robot.tip_joint]
        #: (K, 3) world positions r_i of the control points [m].
        self.positions = robot.points_in_joint @ joint.rotation.T + joint.translation
        #: (K, 3, nv) point Jacobians dr_i/dθ, LOCAL_WORLD_ALIGNED [m/rad] (Eq. 8).
        self.jacobians = np.array(
            [pin.getFrameJacobian(model, data, f, _LWA)[:3] for f in robot.frame_ids]
        ).reshape(robot.num_points, 3, robot.nv)  # a 6×1 Jacobian comes back 1-D from Eigen

    def curve_derivative(self, jet: Sequence[np.ndarray]) -> np.ndarray:
        """d^p r_i/dλ^p, p = len(jet), along a joint curve with θ^(k) = ``jet[k-1]``: (K, 3) [m].

        p = 1 is J θ'; p = 2 the classical acceleration at (θ', θ''); p = 3 uses
        ``getPointClassicAccelerationDerivatives``: a_dq θ' + a_dv θ'' + a_da θ^(3); above, a
        Taylor-mode propagation through the chain (:mod:`.jets`). With the top entry of ``jet``
        zero, this is the paper's Φ_{p-1} (Eq. 9).

        Raises:
            OrderError: an order above :data:`MAX_CURVE_ORDER`, or above 3 (2 with a mimic
                joint) on a chain with a multi-DOF joint.
        """
        order = len(jet)
        robot, data = self.robot, self.robot.data
        model = robot.model
        if order == 1:
            return self.jacobians @ jet[0]
        if order == 2:
            pin.forwardKinematics(model, data, self.q, jet[0], jet[1])
            return np.array(
                [
                    pin.getFrameClassicalAcceleration(model, data, f, _LWA).linear
                    for f in robot.frame_ids
                ]
            )
        if robot._multi_dof and (order > 3 or (order == 3 and robot._has_mimic)):
            raise OrderError(
                f"curve derivatives of order {order} are not available for multi-DOF joints "
                f"({', '.join(robot.joint_names)})",
                order,
                [1, 2, 3] if not robot._has_mimic else [1, 2],
            )
        if order == 3 and robot._has_mimic:  # Pinocchio's derivatives do not take mimics
            return point_jets(model, data, self.q, robot.points_in_joint, jet)[-1]
        if order == 3:
            return self._third_derivative(jet)
        if 3 < order <= MAX_CURVE_ORDER:
            return point_jets(model, data, self.q, robot.points_in_joint, jet)[-1]
        raise OrderError(
            f"curve derivatives of order {order} are not available",
            order,
            list(range(1, MAX_CURVE_ORDER + 1)),
        )

    def _third_derivative(self, jet: Sequence[np.ndarray]) -> np.ndarray:
        """d³r_i/dλ³ = a_dq θ' + a_dv θ'' + a_da θ^(3), from Pinocchio (a chain without mimics)."""
        robot, data = self.robot, self.robot.data
        model = robot.model
        pin.computeForwardKinematicsDerivatives(model, data, self.q, jet[0], jet[1])
        jerk = bool(jet[2].any())
        out = np.empty((robot.num_points, 3))
        for i, placement in enumerate(robot.point_frame_placements):
            derivatives = pin.getPointClassicAccelerationDerivatives(
                model, data, robot.tip_joint, placement, _LWA
            )[1:]  # (3, nv) each; Pinocchio gives a 1-DOF model's as (3,)
            a_dq, a_dv, a_da = (np.reshape(a, (3, robot.nv)) for a in derivatives)
            out[i] = a_dq @ jet[0] + a_dv @ jet[1]
            if jerk:
                out[i] += a_da @ jet[2]
        return out

    def jacobian_rate(self, velocity: np.ndarray) -> np.ndarray:
        """dJ_i/dλ along θ' = ``velocity``: (K, 3, nv), so that d²r_i/dλ² = J_i θ'' + (dJ_i/dλ) θ'.

        Pinocchio's LOCAL_WORLD_ALIGNED Jacobian time variation (its linear rows are the
        derivative of the point Jacobians of Eq. 8). Pinocchio does not apply it to mimic
        joints; with one, each column comes from the classical acceleration by polarization,
        (dJ/dλ) e_j = (r''(θ' + e_j) - r''(θ' - e_j)) / 4 with r'' at θ'' = 0.
        """
        robot = self.robot
        if robot._has_mimic:
            zero, second = np.zeros(robot.nv), self.curve_derivative
            columns = [
                second([velocity + e, zero]) - second([velocity - e, zero])
                for e in np.eye(robot.nv)
            ]
            return np.stack(columns, axis=-1) / 4.0
        model, data = robot.model, robot.data
        pin.computeJointJacobiansTimeVariation(model, data, self.q, velocity)
        return np.array(
            [pin.getFrameJacobianTimeVariation(model, data, f, _LWA)[:3] for f in robot.frame_ids]
        ).reshape(robot.num_points, 3, robot.nv)
