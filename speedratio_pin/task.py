"""Tasks that keep geometry and timing apart (paper Sec. 2.4 and 3).

A :class:`Task` is a rigid-body path of the end effector, its pose as a function of a geometric
parameter σ, plus a timing law σ(t). The control points ride on the body at fixed offsets, so
their desired paths P_i(σ) = p(σ) + R(σ) b_i are consistent with a rigid body; time derivatives
Ṗ, P̈, P⃛ follow by the chain rule (Faà di Bruno, App. B).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import series
from .exceptions import TaskError, TimeDomainError
from .geometry import PathGeometry
from .poses import WaypointPath

__all__ = ["Curve", "Orientation", "ConstantOrientation", "PolynomialTiming", "Task"]


class Curve(Protocol):
    """A position curve with analytic derivatives (see :mod:`speedratio_pin.geometry`)."""

    def derivatives(self, q: float, m: int) -> np.ndarray:
        """(m+1, 3) rows d^kR/dq^k at q."""


class Orientation(Protocol):
    """An orientation curve R(σ) with analytic derivatives."""

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3) rows d^kR/dσ^k at σ."""


class ConstantOrientation:
    """A fixed orientation R (default identity): the body translates only (the lamina)."""

    def __init__(self, rotation=None):
        self.rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3): R, then zeros."""
        out = np.zeros((m + 1, 3, 3))
        out[0] = self.rotation
        return out


@dataclass(frozen=True)
class PolynomialTiming:
    """σ(t) = Σ c_k t^k on [t_start, t_end] (e.g. the paper's cubic q(t)).

    Attributes:
        coefficients: c_0, c_1, ... in increasing powers of t.
        t_start, t_end: time domain [s].
    """

    coefficients: tuple[float, ...]
    t_start: float
    t_end: float

    def __post_init__(self):
        if (
            not (np.isfinite(self.t_start) and np.isfinite(self.t_end))
            or self.t_end <= self.t_start
        ):
            raise TaskError(f"timing domain [{self.t_start}, {self.t_end}] is empty or not finite")
        coefficients, table = [float(c) for c in self.coefficients], []
        while coefficients:  # highest power first, for Horner
            table.append(tuple(reversed(coefficients)))
            coefficients = [i * c for i, c in enumerate(coefficients)][1:]
        table.append((0.0,))
        object.__setattr__(self, "_derivative_coefficients", tuple(table))

    @classmethod
    def rest_to_rest(
        cls, duration: float, start: float = 0.0, end: float = 1.0, degree: int = 5
    ) -> PolynomialTiming:
        """σ(t) from ``start`` to ``end`` in ``duration`` [s], at rest at both ends.

        ``degree=5``: start + Δ(10τ³ - 15τ⁴ + 6τ⁵), τ = t/duration, with zero velocity and
        acceleration at both ends. ``degree=3``: start + Δ(3τ² - 2τ³), zero velocity but a
        non-zero acceleration at the ends, like the paper's cubic; a motion that starts at a
        singularity needs it, since Eq. 32 takes the lead's velocity from that acceleration.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise TaskError(f"duration must be positive and finite, got {duration!r}", duration)
        if degree not in (3, 5):
            raise TaskError(f"degree must be 3 or 5, got {degree!r}", degree, [3, 5])
        d, T = end - start, float(duration)
        if degree == 3:
            coefficients = (start, 0.0, 3 * d / T**2, -2 * d / T**3)
        else:
            coefficients = (start, 0.0, 0.0, 10 * d / T**3, -15 * d / T**4, 6 * d / T**5)
        return cls(coefficients, 0.0, T)

    @property
    def duration(self) -> float:
        """t_end - t_start [s]."""
        return self.t_end - self.t_start

    def derivatives(self, t: float, m: int) -> np.ndarray:
        """(m+1,) σ, σ̇, σ̈, ... at time t; a :class:`TimeDomainError` outside the domain."""
        slack = 1e-9 * max(1.0, abs(self.t_end))
        if not np.isfinite(t) or t < self.t_start - slack or t > self.t_end + slack:
            raise TimeDomainError(
                f"time t = {t!r} is outside the timing domain [{self.t_start}, {self.t_end}] s", t
            )
        out = np.empty(m + 1)
        for k in range(m + 1):
            value = 0.0
            for c in self._derivative_coefficients[min(k, len(self._derivative_coefficients) - 1)]:
                value = value * t + c  # Horner
            out[k] = value
        return out

    @property
    def direction(self) -> int:
        """+1 when σ increases over the motion, -1 when it decreases."""
        s = np.polynomial.Polynomial(self.coefficients)
        return 1 if s(self.t_end) >= s(self.t_start) else -1


class Task:
    """Control points riding on a rigid-body path, with a timing law.

    Args:
        curve: position p(σ) of the body origin [m].
        timing: σ(t); must move σ monotonically.
        offsets: (K, 3) control points in the body frame [m]; K = 1 for a point task.
        orientation: R(σ) of the body; default constant identity.
    """

    def __init__(self, curve: Curve, timing: PolynomialTiming, offsets, orientation=None):
        self.curve = curve
        self.timing = timing
        self.offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
        if self.offsets.shape[1] != 3:
            raise TaskError(f"offsets must have shape (K, 3), got {self.offsets.shape}")
        self.orientation = orientation or ConstantOrientation()
        if isinstance(self.orientation, ConstantOrientation):
            self._world_offsets = self.offsets @ self.orientation.rotation.T

    @classmethod
    def point(cls, curve: Curve, timing: PolynomialTiming) -> Task:
        """A single-point task for 3-DOF arms: the point follows ``curve`` itself."""
        return cls(curve, timing, np.zeros((1, 3)))

    @classmethod
    def from_waypoints(cls, poses, duration: float, offsets) -> Task:
        """A rest-to-rest task through waypoint poses (:class:`~.poses.WaypointPath`).

        Args:
            poses: ``pin.SE3`` body poses, the first being the start pose.
            duration: motion time [s] (quintic rest-to-rest timing).
            offsets: (K, 3) control points in the body frame [m].
        """
        path = WaypointPath(poses)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, path.sigma_end)
        return cls(path.position, timing, offsets, path.orientation)

    @property
    def num_points(self) -> int:
        """Number K of control points."""
        return len(self.offsets)

    @property
    def t_start(self) -> float:
        """Start time [s]."""
        return self.timing.t_start

    @property
    def t_end(self) -> float:
        """End time [s]."""
        return self.timing.t_end

    def path_derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(K, m+1, 3) σ-derivatives d^kP_i/dσ^k of each point path [m]."""
        position = self.curve.derivatives(sigma, m)
        if isinstance(self.orientation, ConstantOrientation):
            out = np.repeat(position[None], self.num_points, axis=0)
            out[:, 0] += self.offsets @ self.orientation.rotation.T
            return out
        rotation = self.orientation.derivatives(sigma, m)
        return position[None] + np.einsum("kab,ib->ika", rotation, self.offsets)

    def time_derivatives(self, t: float, m: int) -> np.ndarray:
        """(K, m+1, 3): P_i, Ṗ_i, P̈_i, ... at time t (chain rule through σ(t))."""
        sigma = self.timing.derivatives(t, m)
        chain = series.chain_matrix(sigma[1:])  # Faà di Bruno through σ(t)
        if isinstance(self.orientation, ConstantOrientation):  # one curve, shifted per point
            out = np.empty((self.num_points, m + 1, 3))
            out[:] = chain @ self.curve.derivatives(sigma[0], m)
            out[:, 0] += self._world_offsets
            return out
        return chain @ self.path_derivatives(sigma[0], m)

    def positions(self, t: float) -> np.ndarray:
        """(K, 3) desired control-point positions at time t [m]."""
        sigma = self.timing.derivatives(t, 0)[0]
        return self.path_derivatives(sigma, 0)[:, 0]

    def path_geometries(self, t: float, m: int = 3) -> list[PathGeometry]:
        """Geometry of each point path at the desired point at time t, in the motion's direction."""
        sigma = self.timing.derivatives(t, 0)[0]
        derivs = self.path_derivatives(sigma, m)
        return PathGeometry.batch(derivs, self.timing.direction, allow_stationary=True)
