"""Rigid-body (SE(3)) paths: a screw motion and waypoint interpolation (paper Sec. 3).

A rigid-body path is a position curve p(σ) plus an orientation R(σ), each with analytic
σ-derivatives up to any order; :class:`~speedratio_pin.paths.task.Task` turns it into the control
points' paths P_i(σ) = p(σ) + R(σ) b_i. The classes here hand their two curves out as
``.position`` (a :class:`~.protocols.Curve`) and ``.orientation`` (an
:class:`~.protocols.Orientation`).
"""

from __future__ import annotations

from collections.abc import Sequence
from math import factorial

import numpy as np
import pinocchio as pin

from ..checks import real_array
from ..exceptions import TaskError, TaskTypeError
from ..tolerances import ZERO_LENGTH
from .orientations import check_rotation, exp_derivatives, skew, smoothstep_derivatives

__all__ = ["ScrewMotion", "WaypointPath"]


def _pose(value, what: str) -> pin.SE3:
    if not isinstance(value, pin.SE3):
        raise TaskTypeError(f"{what} must be a pinocchio.SE3, got {type(value).__name__}", value)
    if not (np.isfinite(value.translation).all() and np.isfinite(value.rotation).all()):
        raise TaskError(f"{what} must be finite, got {value}", value)
    check_rotation(value.rotation, f"{what}.rotation")
    return value


class WaypointPath:
    """A C² rigid-body path through waypoint poses, σ ∈ [0, N-1] (σ = i at waypoint i).

    Positions: quintic Hermite segments with Catmull-Rom tangents and zero second derivative
    at the waypoints. Orientations: R_i exp(s(u) log(R_iᵀ R_{i+1})) with the quintic
    smoothstep s, so the angular velocity and acceleration vanish at the waypoints. Use
    ``.position`` and ``.orientation`` as a Task's curve and orientation.

    Raises:
        TaskTypeError: ``poses`` is not a list of ``pinocchio.SE3``.
        TaskError: fewer than 2 poses, a pose that is not finite or not a rotation, or two
            neighbours at the same position (the path would stall there).
    """

    def __init__(self, poses: Sequence[pin.SE3]):
        if isinstance(poses, (str, bytes, pin.SE3)) or not isinstance(poses, Sequence):
            raise TaskTypeError(f"poses must be a list of pinocchio.SE3, got {poses!r}", poses)
        poses = [_pose(p, f"waypoint {i}") for i, p in enumerate(poses)]
        if len(poses) < 2:
            raise TaskError(f"a waypoint path needs at least 2 poses, got {len(poses)}")
        self.points = np.array([np.asarray(p.translation, dtype=float) for p in poses])
        self.rotations = np.array([np.asarray(p.rotation, dtype=float) for p in poses])
        n = len(poses)
        ends = np.vstack([self.points[:1], self.points, self.points[-1:]])
        self.tangents = (ends[2:] - ends[:-2]) / np.where(
            (np.arange(n) == 0) | (np.arange(n) == n - 1), 1.0, 2.0
        )[:, None]
        self.logs = np.array(
            [pin.log3(a.T @ b) for a, b in zip(self.rotations[:-1], self.rotations[1:])]
        )
        chords = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        for i, (chord, tangent) in enumerate(zip(np.append(chords, 1.0), self.tangents)):
            if chord < ZERO_LENGTH or np.linalg.norm(tangent) < ZERO_LENGTH:
                raise TaskError(
                    f"waypoint {i}: it coincides in position with a neighbour, so the path "
                    "stalls or loops there; space the waypoints out",
                    i,
                )
        self.position = _Positions(self)
        self.orientation = _Orientations(self)

    @property
    def sigma_end(self) -> float:
        """σ at the last waypoint."""
        return float(len(self.points) - 1)

    def _segment(self, sigma: float) -> tuple[int, float]:
        i = int(np.clip(np.floor(sigma), 0, len(self.points) - 2))
        return i, sigma - i


class _Positions:
    """Quintic Hermite position curve of a :class:`WaypointPath`."""

    def __init__(self, path: WaypointPath):
        self.path = path

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        path = self.path
        i, u = path._segment(sigma)
        p0, p1 = path.points[i], path.points[i + 1]
        v0, v1 = path.tangents[i], path.tangents[i + 1]
        # quintic Hermite with zero end accelerations: coefficients in increasing powers of u
        coefficients = np.array(
            [
                p0,
                v0,
                np.zeros(3),
                10 * (p1 - p0) - 6 * v0 - 4 * v1,
                -15 * (p1 - p0) + 8 * v0 + 7 * v1,
                6 * (p1 - p0) - 3 * v0 - 3 * v1,
            ]
        )
        out = np.zeros((m + 1, 3))
        for k in range(min(m, 5) + 1):
            for j in range(k, 6):
                out[k] += coefficients[j] * (factorial(j) / factorial(j - k)) * u ** (j - k)
        return out


class _Orientations:
    """Smoothstep-slerp orientation curve of a :class:`WaypointPath`."""

    def __init__(self, path: WaypointPath):
        self.path = path

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        path = self.path
        i, u = path._segment(sigma)
        return exp_derivatives(
            path.logs[i], smoothstep_derivatives(u, m), path.rotations[i], np.eye(3)
        )


class ScrewMotion:
    """H(σ) = exp(σ ξ) H0: the body moves along a screw with world twist ξ = (v, ω).

    ``.position`` is the body origin's helix and ``.orientation`` its rotation exp(σ[ω]×) R0;
    every body point follows a helix (a line when ω = 0), exactly as a rigid body can.

    Raises:
        TaskTypeError: ``twist`` is not numbers, or ``pose0`` not a ``pinocchio.SE3``.
        TaskError: a zero or non-finite twist, or a ``pose0`` that is not a finite rigid motion.
    """

    def __init__(self, twist, pose0: pin.SE3):
        twist = real_array(twist, "twist", TaskError, TaskTypeError, shape=(6,))
        if not np.linalg.norm(twist) > 0:
            raise TaskError(f"twist must be a non-zero 6-vector (v, ω), got {twist.tolist()}")
        self.twist = twist
        self.pose0 = _pose(pose0, "pose0")
        self.matrix = np.zeros((4, 4))
        self.matrix[:3, :3] = skew(twist[3:])
        self.matrix[:3, 3] = twist[:3]
        self.position = _ScrewPositions(self)
        self.orientation = _ScrewOrientations(self)


class _ScrewPositions:
    def __init__(self, screw: ScrewMotion):
        self.screw = screw

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        screw = self.screw
        point = pin.exp6(sigma * screw.twist).homogeneous @ np.append(screw.pose0.translation, 1)
        return np.array(
            [(np.linalg.matrix_power(screw.matrix, k) @ point)[:3] for k in range(m + 1)]
        )


class _ScrewOrientations:
    def __init__(self, screw: ScrewMotion):
        self.screw = screw

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        screw = self.screw
        rotation = pin.exp3(sigma * screw.twist[3:]) @ screw.pose0.rotation
        omega = skew(screw.twist[3:])
        return np.array([np.linalg.matrix_power(omega, k) @ rotation for k in range(m + 1)])
