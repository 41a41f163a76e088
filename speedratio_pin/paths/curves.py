"""Position curves with analytic derivatives of any order: line, helix, circle.

Each implements :class:`~speedratio_pin.paths.protocols.Curve`: ``derivatives(σ, m)`` gives the
rows d^kR/dσ^k, k = 0..m, at the path parameter σ.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import real_array, real_number
from ..exceptions import GeometryError, GeometryTypeError

__all__ = ["Line", "Helix", "Circle"]


def _vector3(value, what: str) -> np.ndarray:
    return real_array(value, what, GeometryError, GeometryTypeError, shape=(3,))


def _nonzero3(value, what: str) -> np.ndarray:
    arr = _vector3(value, what)
    if not np.linalg.norm(arr) > 0:
        raise GeometryError(f"{what} must be a non-zero 3-vector, got {arr.tolist()}", arr)
    return arr


class Line:
    """Straight line R(σ) = point + σ · direction (``direction`` non-zero, not normalized).

    Raises:
        GeometryTypeError: ``point`` or ``direction`` is not numbers.
        GeometryError: not 3 finite numbers, or a zero direction.
    """

    def __init__(self, point, direction):
        self.point = _vector3(point, "line point")
        self.direction = _nonzero3(direction, "line direction")

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3) rows d^kR/dσ^k at σ."""
        out = np.zeros((m + 1, 3))
        out[0] = self.point + sigma * self.direction
        if m >= 1:
            out[1] = self.direction
        return out


def _plane_axes(normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal u, v, w with w along ``normal``; u is world x projected when possible."""
    w = _nonzero3(normal, "axis")
    w = w / np.linalg.norm(w)
    helper = np.eye(3)[0] if abs(w[0]) < 0.9 else np.eye(3)[1]
    u = helper - (helper @ w) * w
    u /= np.linalg.norm(u)
    return u, np.cross(w, u), w


class Helix:
    """R(σ) = center + radius (cos σ u + sin σ v) + pitch · σ w, with w the unit axis.

    ``pitch`` is the rise per radian [m/rad]; pitch 0 is a circle. ``radius`` > 0.

    Raises:
        GeometryTypeError: a value that is not numbers.
        GeometryError: a non-positive radius, a zero axis, or a value that is not finite.
    """

    def __init__(self, center, radius: float, axis=(0.0, 0.0, 1.0), pitch: float = 0.0):
        self.center = _vector3(center, "center")
        self.radius = real_number(
            radius, "radius", GeometryError, GeometryTypeError, low=0.0, low_open=True
        )
        self.pitch = real_number(pitch, "pitch", GeometryError, GeometryTypeError)
        self.u, self.v, self.w = _plane_axes(axis)
        u, v = self.radius * np.array([self.u, self.v])
        # d^k/dσ^k (cos σ u + sin σ v) = cos σ · cos_rows[k % 4] + sin σ · sin_rows[k % 4]
        self._cos_rows = np.array([u, v, -u, -v])
        self._sin_rows = np.array([v, -u, -v, u])

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3) rows d^kR/dσ^k at σ."""
        if m >= len(self._cos_rows):  # the tables repeat with period 4: extend them once
            self._cos_rows = np.resize(self._cos_rows, (m + 1, 3))
            self._sin_rows = np.resize(self._sin_rows, (m + 1, 3))
        out = math.cos(sigma) * self._cos_rows[: m + 1] + math.sin(sigma) * self._sin_rows[: m + 1]
        out[0] += self.center
        if self.pitch:
            out[0] += self.pitch * sigma * self.w
            if m >= 1:
                out[1] += self.pitch * self.w
        return out


class Circle(Helix):
    """Circle R(σ) = center + radius (cos σ u + sin σ v) in the plane normal to ``normal``."""

    def __init__(self, center, radius: float, normal=(0.0, 0.0, 1.0)):
        super().__init__(center, radius, normal, pitch=0.0)
