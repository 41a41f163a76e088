"""Joint rate limits applied by time scaling, so that the path is kept (paper Sec. 4).

The joint motion is θ(λ(t)) with q̇ = n λ̇, q̈ = n λ̈ + n^(2) λ̇², q⃛ = n λ⃛ + 3 n^(2) λ̇ λ̈ +
n^(3) λ̇³ (Eqs. 23-25). Changing only the leading joint's rates λ̇, λ̈, λ⃛ changes the timing,
never the geometry: λ̇ is scaled until every |q̇_j| fits, then λ̈ and λ⃛ are clipped to the
interval where every joint's acceleration (and, over one feedback period, the velocity and
acceleration it reaches) fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import LimitsError

__all__ = ["Limits", "JointLimiter"]


@dataclass(frozen=True)
class Limits:
    """Joint rate limits, one value for all joints or one per joint.

    Attributes:
        velocity: (nv,) or scalar [rad/s].
        acceleration: (nv,) or scalar [rad/s²].
    """

    velocity: np.ndarray | float = np.inf
    acceleration: np.ndarray | float = np.inf

    def __post_init__(self):
        for name in ("velocity", "acceleration"):
            try:
                value = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError) as exc:
                raise LimitsError(
                    f"{name} limit must be numbers, got {getattr(self, name)!r}"
                ) from exc
            if value.ndim > 1 or np.any(np.isnan(value)) or np.any(value <= 0):
                raise LimitsError(f"{name} limit must be positive, got {value.tolist()}", value)
            object.__setattr__(self, name, value)


def _per_joint(value: np.ndarray, nv: int, name: str) -> np.ndarray:
    if value.ndim == 1 and value.shape != (nv,):
        raise LimitsError(
            f"{name} limits have {value.shape[0]} values for {nv} joints", value.shape, [1, nv]
        )
    return np.broadcast_to(value, nv)


def _clip(rate: float, n1: np.ndarray, rest: np.ndarray, low, high) -> tuple[float, bool]:
    """Clip ``rate`` so that low <= n1 · rate + rest <= high for every joint, if possible."""
    value = n1 * rate + rest
    if not ((value < low) | (value > high)).any():
        return rate, False
    moving = np.abs(n1) > 1e-12
    ends = np.array([low - rest, high - rest])[:, moving] / n1[moving]
    lo, hi = float(ends.min(axis=0).max()), float(ends.max(axis=0).min())
    if lo > hi:  # no rate satisfies every joint: split the violation between the two sides
        return 0.5 * (lo + hi), True
    return min(max(rate, lo), hi), True


class JointLimiter:
    """Applies :class:`Limits` to the leading joint's rates (time scaling).

    Args:
        limits: the limits.
        nv: number of joints.
        period: feedback period [s], if known: the velocity and acceleration reached at its end
            are then bounded too.
    """

    def __init__(self, limits: Limits, nv: int, period: float | None = None):
        self.velocity, self.acceleration = (
            _per_joint(limits.velocity, nv, "velocity"),
            _per_joint(limits.acceleration, nv, "acceleration"),
        )
        self.limited = bool(
            np.isfinite(self.velocity).any() or np.isfinite(self.acceleration).any()
        )
        self.period = period

    def apply(self, n: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """Limited (λ̇, λ̈, ...), the factor applied to λ̇, and whether any limit acted."""
        if not self.limited:
            return rates, 1.0, False
        rates = rates.copy()
        speeds = np.abs(n[0]) * abs(rates[0])
        scale = float(min(1.0, (self.velocity / np.maximum(speeds, 1e-300)).min()))
        rates[0] *= scale
        saturated = scale < 1.0
        if len(rates) < 2:
            return rates, scale, saturated
        h = self.period
        velocity, base = n[0] * rates[0], n[1] * rates[0] ** 2  # q̈ = n λ̈ + base
        low, high = -self.acceleration, self.acceleration
        if h:
            low = np.maximum(low, (-self.velocity - velocity) / h)
            high = np.minimum(high, (self.velocity - velocity) / h)
        rates[1], clipped = _clip(rates[1], n[0], base, low, high)
        saturated |= clipped
        if len(rates) == 3 and h and len(n) >= 3:  # q⃛ = n λ⃛ + rest, over one period
            accel = n[0] * rates[1] + base
            rest = 3 * n[1] * rates[0] * rates[1] + n[2] * rates[0] ** 3
            low = np.maximum(
                (-self.acceleration - accel) / h, 2 * (-self.velocity - velocity - accel * h) / h**2
            )
            high = np.minimum(
                (self.acceleration - accel) / h, 2 * (self.velocity - velocity - accel * h) / h**2
            )
            rates[2], clipped = _clip(rates[2], n[0], rest, low, high)
            saturated |= clipped
        return rates, scale, saturated
