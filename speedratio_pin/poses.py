"""Rigid-body (SE(3)) paths: orientation curves and waypoint interpolation (paper Sec. 3).

A rigid-body path is a position curve p(σ) plus an orientation R(σ), each with analytic
σ-derivatives up to any order; :class:`~speedratio_pin.task.Task` turns it into the control
points' paths P_i(σ) = p(σ) + R(σ) b_i. Rotations are exponentials, so their derivatives follow
from Faà di Bruno's formula: d^j/dφ^j exp(φ Ω) = Ω^j exp(φ Ω).
"""

from __future__ import annotations

from collections.abc import Sequence
from math import factorial

import numpy as np
import pinocchio as pin

from . import series
from .checks import real_array
from .exceptions import TaskError, TaskTypeError
from .tolerances import ROTATION_TOLERANCE, ZERO_LENGTH

__all__ = ["AxisRotation", "ScrewMotion", "WaypointPath", "smoothstep_derivatives"]


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _exp_derivatives(generator: np.ndarray, angle: np.ndarray, left, right) -> np.ndarray:
    """(m+1, 3, 3) σ-derivatives of left · exp(φ(σ) [g]×) · right, with angle = φ, φ', ...

    d^j/dφ^j exp(φ Ω) = Ω^j exp(φ Ω), then Faà di Bruno through φ(σ).
    """
    m = len(angle) - 1
    middle = pin.exp3(angle[0] * generator)
    out = np.empty((m + 1, 3, 3))
    out[0] = left @ middle @ right
    if m:
        omega = _skew(generator)
        powers = [left @ np.linalg.matrix_power(omega, j) @ middle @ right for j in range(1, m + 1)]
        out[1:] = series.compose(np.array(powers), angle[1:])
    return out


class AxisRotation:
    """R(σ) = exp(φ(σ) [ω]×) R0: rotation about a fixed world axis ω by φ(σ) = Σ c_k σ^k.

    Args:
        axis: rotation axis (world frame), normalized here.
        angle: polynomial coefficients of φ(σ) [rad] in increasing powers of σ.
        rotation0: orientation R0 at φ = 0.
    """

    def __init__(self, axis, angle: Sequence[float], rotation0=None):
        axis = real_array(axis, "rotation axis", TaskError, TaskTypeError, shape=(3,))
        if not np.linalg.norm(axis) > 0:
            raise TaskError(f"rotation axis must be a non-zero 3-vector, got {axis.tolist()}")
        self.axis = axis / np.linalg.norm(axis)
        coefficients = real_array(angle, "angle coefficients", TaskError, TaskTypeError)
        if coefficients.ndim != 1 or coefficients.size == 0:
            raise TaskError(
                f"angle coefficients must be a non-empty list of numbers, got {angle!r}", angle
            )
        self.angle = np.polynomial.Polynomial(coefficients)
        self.rotation0 = np.eye(3) if rotation0 is None else _rotation(rotation0, "rotation0")

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3) rows d^kR/dσ^k at σ."""
        angle = np.array(
            [self.angle.deriv(k)(sigma) if k else self.angle(sigma) for k in range(m + 1)]
        )
        return _exp_derivatives(self.axis, angle, np.eye(3), self.rotation0)


def _rotation(value, what: str) -> np.ndarray:
    """A 3×3 rotation matrix (orthonormal, det +1 within ROTATION_TOLERANCE), else a TaskError."""
    rotation = real_array(value, what, TaskError, TaskTypeError, shape=(3, 3))
    if (
        np.abs(rotation.T @ rotation - np.eye(3)).max() > ROTATION_TOLERANCE
        or abs(np.linalg.det(rotation) - 1) > ROTATION_TOLERANCE
    ):
        raise TaskError(f"{what} must be a rotation matrix, got {rotation.tolist()}", rotation)
    return rotation


def _pose(value, what: str) -> pin.SE3:
    if not isinstance(value, pin.SE3):
        raise TaskTypeError(f"{what} must be a pinocchio.SE3, got {type(value).__name__}", value)
    if not (np.isfinite(value.translation).all() and np.isfinite(value.rotation).all()):
        raise TaskError(f"{what} must be finite, got {value}", value)
    _rotation(value.rotation, f"{what}.rotation")
    return value


def smoothstep_derivatives(u: float, m: int) -> np.ndarray:
    """s(u) = 10u³ - 15u⁴ + 6u⁵ and its derivatives: 0 -> 1 with s', s'' zero at both ends."""
    poly = np.polynomial.Polynomial([0, 0, 0, 10, -15, 6])
    return np.array([poly.deriv(k)(u) if k else poly(u) for k in range(m + 1)])


class WaypointPath:
    """A C² rigid-body path through waypoint poses, σ ∈ [0, N-1] (σ = i at waypoint i).

    Positions: quintic Hermite segments with Catmull-Rom tangents and zero second derivative
    at the waypoints. Orientations: R_i exp(s(u) log(R_iᵀ R_{i+1})) with the quintic
    smoothstep s, so the angular velocity and acceleration vanish at the waypoints. Use
    ``.position`` and ``.orientation`` as a Task's curve and orientation.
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
        return _exp_derivatives(
            path.logs[i], smoothstep_derivatives(u, m), path.rotations[i], np.eye(3)
        )


class ScrewMotion:
    """H(σ) = exp(σ ξ) H0: the body moves along a screw with world twist ξ = (v, ω).

    ``.position`` is the body origin's helix and ``.orientation`` its rotation exp(σ[ω]×) R0;
    every body point follows a helix (a line when ω = 0), exactly as a rigid body can.
    """

    def __init__(self, twist, pose0: pin.SE3):
        twist = real_array(twist, "twist", TaskError, TaskTypeError, shape=(6,))
        if not np.linalg.norm(twist) > 0:
            raise TaskError(f"twist must be a non-zero 6-vector (v, ω), got {twist.tolist()}")
        self.twist = twist
        self.pose0 = _pose(pose0, "pose0")
        self.matrix = np.zeros((4, 4))
        self.matrix[:3, :3] = _skew(twist[3:])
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
        omega = _skew(screw.twist[3:])
        return np.array([np.linalg.matrix_power(omega, k) @ rotation for k in range(m + 1)])
