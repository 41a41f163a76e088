"""Local geometry of a desired path: Frenet-Serret frame and arc-length derivatives (Eqs. 3-6).

:class:`PathGeometry` holds the arc-length derivatives R_s, R_ss, R_sss, ... of a desired
point path at the current point. From them follow the paper's T, N, B, κ, τ and κ_s
(Eqs. 4-6 and the Frenet-Serret relations R_ss = κN, R_sss = -κ²T + κ_s N + κτ B), and the
known part of d^p R(s(λ))/dλ^p that enters the coordination equation (Eqs. 10-13).

It works on any path's derivatives with respect to its own parameter σ; the path types
themselves are in :mod:`speedratio_pin.paths`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import factorial

import numpy as np

from ..exceptions import GeometryError
from ..tolerances import (
    CORRECTED_SPEED_FRACTION,
    MOVING_SPEED_SQ,
    STATIONARY_TANGENT,
    STRAIGHT_CURVATURE,
)
from . import series

__all__ = [
    "corrected_arcs",
    "PathGeometry",
    "arc_length_derivatives",
    "regular_arc_derivatives",
    "known_terms",
]


@dataclass(frozen=True)
class PathGeometry:
    """Arc-length derivatives of a desired path at one point.

    Attributes:
        position: (3,) R at the current point [m].
        arc_derivatives: (m, 3) rows d^j R/ds^j, j = 1..m; row 0 is the unit tangent T.
    """

    position: np.ndarray
    arc_derivatives: np.ndarray

    @classmethod
    def from_derivatives(cls, derivs, direction: int = 1) -> PathGeometry:
        """Geometry from R(σ), dR/dσ, ..., d^mR/dσ^m for any regular path parameter σ.

        Args:
            derivs: (m+1, 3) array of parameter derivatives at the current point.
            direction: +1 when the motion goes toward increasing σ, -1 otherwise.

        Raises:
            GeometryError: ``derivs`` of the wrong shape, not finite, or with R' = 0
                (:func:`arc_length_derivatives`).
        """
        derivs = np.asarray(derivs, dtype=float)
        if derivs.ndim != 2:
            raise GeometryError(f"derivs must have shape (m+1, 3), m >= 1; got {derivs.shape}")
        return cls(derivs[0].copy(), arc_length_derivatives(derivs, direction))

    @classmethod
    def batch(
        cls, derivs: np.ndarray, direction: int = 1, allow_stationary: bool = False
    ) -> list[PathGeometry]:
        """One geometry per row of a (K, m+1, 3) derivative array (vectorized).

        With ``allow_stationary``, a point whose tangent vanishes gets T = 0 (Sec. 3).

        Raises:
            GeometryError: as :func:`arc_length_derivatives`.
        """
        arcs = arc_length_derivatives(derivs, direction, allow_stationary)
        return [cls(d[0], a) for d, a in zip(derivs, arcs)]

    @property
    def order(self) -> int:
        """Highest arc-length derivative m available."""
        return len(self.arc_derivatives)

    @property
    def stationary(self) -> bool:
        """True for a point that does not move along its path (T = 0, Sec. 3)."""
        return not self.arc_derivatives[0].any()

    @property
    def T(self) -> np.ndarray:  # noqa: N802
        """Unit tangent (Eq. 4); zero for a stationary point."""
        return self.arc_derivatives[0]

    @property
    def kappa(self) -> float:
        """Curvature κ = |R_ss| [1/m]."""
        return float(np.linalg.norm(self.arc_derivatives[1])) if self.order >= 2 else 0.0

    @property
    def N(self) -> np.ndarray:  # noqa: N802
        """Unit principal normal (Eq. 5); on a straight stretch, a fixed unit vector ⊥ T."""
        if self.kappa > STRAIGHT_CURVATURE:
            return self.arc_derivatives[1] / self.kappa
        helper = np.eye(3)[int(np.argmin(np.abs(self.T)))]
        normal = helper - (helper @ self.T) * self.T
        return normal / np.linalg.norm(normal)

    @property
    def B(self) -> np.ndarray:  # noqa: N802
        """Unit binormal B = T × N (Eq. 6)."""
        return np.cross(self.T, self.N)

    @property
    def kappa_s(self) -> float:
        """dκ/ds [1/m²], from R_sss · N."""
        return float(self.arc_derivatives[2] @ self.N) if self.order >= 3 else 0.0

    @property
    def tau(self) -> float:
        """Torsion τ [1/m], from R_sss · B = κτ; zero on a straight stretch."""
        if self.order < 3 or self.kappa <= STRAIGHT_CURVATURE:
            return 0.0
        return float(self.arc_derivatives[2] @ self.B) / self.kappa

    def known_term(self, s: np.ndarray, p: int) -> np.ndarray:
        """The part of d^p R(s(λ))/dλ^p fixed by s_1..s_{p-1} (Eqs. 3 and 10).

        d^p R/dλ^p = s_p T + Σ_{j>=2} R^(j)(s) B_{p,j}(s_1, ...). Its component along T is
        u_p - s_p; its normal part is v_p N + w_p B of Eq. 11. ``s`` holds s_1..s_{p-1}.

        Raises:
            GeometryError: ``p`` above the geometry's order.
        """
        if p > self.order:
            raise GeometryError(f"order {p} needs {p} path derivatives, geometry has {self.order}")
        return known_terms(self.arc_derivatives[None], np.asarray(s, float)[:, None], p)[0]


def known_terms(arcs: np.ndarray, s: np.ndarray, p: int) -> np.ndarray:
    """(K, 3) part of d^p R_i/dλ^p fixed by s_1..s_{p-1}: Σ_{j>=2} R_i^(j) B_{p,j}(s_i) (Eq. 3)."""
    if p == 1:
        return np.zeros(arcs[:, 0].shape)
    if len(s) >= p:  # B_{p,j}, j >= 2, does not read s_p: any value will do
        x = s[:p]
    else:
        x = np.concatenate([s[: p - 1], np.zeros((1,) + s.shape[1:])])
    b = series.chain_matrix(x)[p, 2 : p + 1]  # (p-1, K)
    return (b.T[:, None, :] @ arcs[:, 1:p])[:, 0]


def arc_length_derivatives(
    derivs, direction: int = 1, allow_stationary: bool = False
) -> np.ndarray:
    """Arc-length derivatives d^jR/ds^j, j = 1..m, from parameter derivatives d^kR/dσ^k.

    Args:
        derivs: (..., m+1, 3) rows R, dR/dσ, ..., d^mR/dσ^m (leading axes: several points).
        direction: +1 when the motion goes toward increasing σ, -1 otherwise.
        allow_stationary: give all-zero rows (T = 0) for a point whose tangent vanishes, e.g.
            on the screw axis of a pure rotation (Sec. 3), instead of a :class:`GeometryError`.

    Returns:
        (..., m, 3). Closed forms for m <= 3, with a, b, c = R', R'', R^(3) and v = |a|
        (the path's speed ds/dσ): R_s = a/v, R_ss = b/v² - a v'/v³,
        R_sss = c/v³ - 3bv'/v⁴ - av''/v⁴ + 3av'²/v⁵; truncated Taylor series
        (d/ds = v⁻¹ d/dσ) above.

    Raises:
        GeometryError: ``derivs`` of the wrong shape or not finite, ``direction`` not ±1, or
            a vanishing tangent R' (without ``allow_stationary``).
    """
    derivs = _checked(derivs, direction)
    m = derivs.shape[-2] - 1
    if direction == -1:
        derivs = derivs * (-1.0) ** np.arange(m + 1)[:, None]
    a = derivs[..., 1, :]
    aa = ((a * a) @ _ONES)[..., None]
    scale = 1.0 + (derivs[..., 0, :] * derivs[..., 0, :]) @ _ONES
    still = [
        x <= STATIONARY_TANGENT * y for x, y in zip(aa.ravel().tolist(), scale.ravel().tolist())
    ]
    if any(still) and allow_stationary and m <= 3:
        still = np.array(still).reshape(aa.shape)
        out = arc_length_derivatives(np.where(still[..., None], _UNIT_LINE[: m + 1], derivs))
        out[np.broadcast_to(still[..., None], out.shape)] = 0.0
        return out
    if any(still):
        raise GeometryError(
            f"the path tangent dR/dσ = {a.tolist()} vanishes: no Frenet-Serret frame (Eq. 4); "
            "reparameterize the path or move the control point off the screw axis",
            a,
        )
    if m > 3:
        flat = derivs.reshape(-1, m + 1, 3)
        return np.array([_arc_series(d) for d in flat]).reshape(derivs.shape[:-2] + (m, 3))
    return regular_arc_derivatives(derivs)


def _checked(derivs, direction: int) -> np.ndarray:
    """``derivs`` as a finite (..., m+1, 3) float array, m >= 1, and ``direction`` ±1."""
    derivs = np.asarray(derivs, dtype=float)
    if derivs.shape[-1] != 3 or derivs.ndim < 2 or derivs.shape[-2] < 2:
        raise GeometryError(f"derivs must have shape (..., m+1, 3), m >= 1; got {derivs.shape}")
    if direction not in (1, -1):
        raise GeometryError(f"direction must be +1 or -1, got {direction!r}", direction, [1, -1])
    if not math.isfinite(derivs.sum()):
        raise GeometryError("path derivatives contain NaN or inf", derivs)
    return derivs


def regular_arc_derivatives(derivs: np.ndarray) -> np.ndarray:
    """The closed forms of :func:`arc_length_derivatives` for m <= 3, without input checks.

    For the hot path: ``derivs`` (..., m+1, 3) must be finite with non-zero R'.
    """
    m = derivs.shape[-2] - 1
    rows = derivs[..., 1:, :]  # a, b, c = R', R'', R^(3)
    gram = rows @ np.swapaxes(rows, -1, -2)  # their dot products
    inv = 1.0 / np.sqrt(gram[..., 0, 0])  # 1/v, v = |R'| = ds/dσ
    if m == 1:
        return rows * inv[..., None, None]
    inv2 = inv * inv
    u = gram[..., 0, 1] * inv2  # v'/v
    weights = np.zeros(derivs.shape[:-2] + (m, m))  # d^j R/ds^j = Σ_k weights[j, k] R^(k+1)
    weights[..., 0, 0] = inv
    weights[..., 1, 0] = -u * inv2
    weights[..., 1, 1] = inv2
    if m == 3:  # v''/v = (b·b + a·c)/v² - (v'/v)²
        inv3 = inv2 * inv
        weights[..., 2, 0] = (4 * u * u - (gram[..., 1, 1] + gram[..., 0, 2]) * inv2) * inv3
        weights[..., 2, 1] = -3 * u * inv3
        weights[..., 2, 2] = inv3
    return weights @ rows


_ONES = np.ones(3)
_UNIT_LINE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 0, 0]])  # a regular stand-in


def _arc_series(derivs: np.ndarray) -> np.ndarray:
    """Arc-length derivatives of one path by truncated Taylor series, any order."""
    m = len(derivs) - 1
    taylor = derivs / np.array([factorial(k) for k in range(m + 1)])[:, None]
    velocity = series.derivative(taylor)
    speed_sq = np.array(
        [sum(velocity[j] @ velocity[k - j] for j in range(k + 1)) for k in range(m)]
    )
    inv_speed = series.reciprocal(series.sqrt(speed_sq))
    arc = np.empty((m, 3))
    f = taylor
    for j in range(m):  # d/ds = (dσ/ds) d/dσ
        df = series.derivative(f)
        f = np.array([sum(inv_speed[i] * df[k - i] for i in range(k + 1)) for k in range(len(df))])
        arc[j] = f[0]
    return arc


_ONES3 = np.ones(3)


def corrected_arcs(task, tau: float, corrected: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(K, 3, 3) arc-length derivatives of each point's corrected motion (Eqs. 3-6).

    From (Ṗ*, P̈*, P⃛*) while the desired point moves, else from ``task``'s path at τ (at rest,
    or for a point on the screw axis): a correction alone gives no tangent to follow.
    """
    speed_sq = (desired[:, 1] * desired[:, 1]) @ _ONES3
    accel = desired[:, 2]
    moving = speed_sq > MOVING_SPEED_SQ * (1.0 + (accel * accel) @ _ONES3)
    moving &= (corrected[:, 1] * corrected[:, 1]) @ _ONES3 > CORRECTED_SPEED_FRACTION * speed_sq
    if moving.all():
        return regular_arc_derivatives(corrected)
    path = np.array([g.arc_derivatives for g in task.path_geometries(tau, 3)])
    if moving.any():
        path[moving] = regular_arc_derivatives(corrected[moving])
    return path
