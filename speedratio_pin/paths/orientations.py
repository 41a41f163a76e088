"""Orientation curves R(σ) with analytic derivatives: constant, and about a fixed axis.

Each implements :class:`~speedratio_pin.paths.protocols.Orientation`. Rotations are
exponentials, so their derivatives follow from Faà di Bruno's formula:
d^j/dφ^j exp(φ Ω) = Ω^j exp(φ Ω) (:func:`exp_derivatives`, also used by the rigid-body paths).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..checks import real_array
from ..exceptions import TaskError, TaskTypeError
from ..maths import series
from ..tolerances import ROTATION_TOLERANCE

__all__ = [
    "ConstantOrientation",
    "AxisRotation",
    "check_rotation",
    "exp_derivatives",
    "skew",
    "smoothstep_derivatives",
]


class ConstantOrientation:
    """A fixed orientation R (default identity): the body translates only (the lamina).

    Raises:
        TaskTypeError, TaskError: ``rotation`` is not a rotation matrix (:func:`check_rotation`).
    """

    def __init__(self, rotation=None) -> None:
        self.rotation = np.eye(3) if rotation is None else check_rotation(rotation, "rotation")
        self._rows: dict[int, np.ndarray] = {}

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3): R, then zeros (one read-only array per m, made once)."""
        rows = self._rows.get(m)
        if rows is None:
            rows = self._rows[m] = np.zeros((m + 1, 3, 3))
            rows[0] = self.rotation
            rows.setflags(write=False)
        return rows


def skew(w: np.ndarray) -> np.ndarray:
    """The cross-product matrix [w]× of a 3-vector."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_derivatives(generator: np.ndarray, angle: np.ndarray, left, right) -> np.ndarray:
    """(m+1, 3, 3) σ-derivatives of left · exp(φ(σ) [g]×) · right, with angle = φ, φ', ...

    d^j/dφ^j exp(φ Ω) = Ω^j exp(φ Ω), then Faà di Bruno through φ(σ).
    """
    m = len(angle) - 1
    middle = pin.exp3(angle[0] * generator)
    out = np.empty((m + 1, 3, 3))
    out[0] = left @ middle @ right
    if m:
        omega = skew(generator)
        powers = [left @ np.linalg.matrix_power(omega, j) @ middle @ right for j in range(1, m + 1)]
        out[1:] = series.compose(np.array(powers), angle[1:])
    return out


class AxisRotation:
    """R(σ) = exp(φ(σ) [ω]×) R0: rotation about a fixed world axis ω by φ(σ) = Σ c_k σ^k.

    Args:
        axis: rotation axis (world frame), normalized here.
        angle: polynomial coefficients of φ(σ) [rad] in increasing powers of σ.
        rotation0: orientation R0 at φ = 0.

    Raises:
        TaskTypeError: ``axis``, ``angle`` or ``rotation0`` is not numbers.
        TaskError: a zero axis, no angle coefficients, or a ``rotation0`` that is not a rotation.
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
        self.rotation0 = np.eye(3) if rotation0 is None else check_rotation(rotation0, "rotation0")

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3) rows d^kR/dσ^k at σ."""
        angle = np.array(
            [self.angle.deriv(k)(sigma) if k else self.angle(sigma) for k in range(m + 1)]
        )
        return exp_derivatives(self.axis, angle, np.eye(3), self.rotation0)


def check_rotation(value, what: str) -> np.ndarray:
    """``value`` as a 3×3 rotation matrix, else a :class:`TaskError` naming ``what``.

    Orthonormal with det +1, each within :data:`~speedratio_pin.tolerances.ROTATION_TOLERANCE`.

    Raises:
        TaskTypeError: not a 3×3 array of numbers.
        TaskError: not finite, or not a rotation.
    """
    rotation = real_array(value, what, TaskError, TaskTypeError, shape=(3, 3))
    if (
        np.abs(rotation.T @ rotation - np.eye(3)).max() > ROTATION_TOLERANCE
        or abs(np.linalg.det(rotation) - 1) > ROTATION_TOLERANCE
    ):
        raise TaskError(f"{what} must be a rotation matrix, got {rotation.tolist()}", rotation)
    return rotation


def smoothstep_derivatives(u: float, m: int) -> np.ndarray:
    """s(u) = 10u³ - 15u⁴ + 6u⁵ and its derivatives: 0 -> 1 with s', s'' zero at both ends."""
    poly = np.polynomial.Polynomial([0, 0, 0, 10, -15, 6])
    return np.array([poly.deriv(k)(u) if k else poly(u) for k in range(m + 1)])
