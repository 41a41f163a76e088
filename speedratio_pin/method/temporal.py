"""Temporal solution: leading-joint rates and joint commands (paper Sec. 2.4, 2.5).

The leading joint's time derivatives come from matching the time series of one control point's
generated path r(λ(t)) with its desired trajectory R(t): Eqs. 20-22 when the configuration is
nonsingular, Eqs. 32-33 at an ordinary singularity, where r_λ = 0. The following joints then
follow from the speed ratios by Faà di Bruno's formula (Eqs. 23-25, App. B).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import SingularityError
from ..maths import series
from ..tolerances import SINGULAR_ACCELERATION, TIE_FRACTION, TINY

if TYPE_CHECKING:
    from .coordination import Coordination

__all__ = [
    "lead_rates",
    "singular_lead_rates",
    "cubic_lead_rates",
    "joint_derivatives",
    "checked_joint_derivatives",
    "temporal_point",
]


def lead_rates(curve: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """λ̇, λ̈, λ⃛, ... at a nonsingular configuration (Eqs. 20-22).

    Each order matches the tangential component of d^p r/dt^p = Σ_j r_λ^(j) B_{p,j}(λ̇, ...)
    with that of the desired R^(p): λ^(p) = (R^(p) - Σ_{j>=2} r_λ^(j) B_{p,j}) · r_λ / r_λ·r_λ.

    Args:
        curve: (P, 3) generated path derivatives r_λ, r_λλ, ... of the point [m].
        desired: (P, 3) desired time derivatives Ṙ, R̈, ... of the point.

    Returns:
        (P,) leading-joint time derivatives [rad/s^k].
    """
    order = len(desired)
    r1 = curve[0]
    norm_sq = float(r1 @ r1)
    rates = np.zeros(order)
    rates[0] = float(desired[0] @ r1) / norm_sq  # Eq. 20
    for p in range(2, order + 1):  # Eqs. 21, 22, ...: B_{p,j}, j >= 2, needs λ̇ .. λ^(p-1) only
        known = series.chain_matrix(rates[:p])[p, 2:] @ curve[1:p]
        rates[p - 1] = float((desired[p - 1] - known) @ r1) / norm_sq
    return rates


def singular_lead_rates(
    curve: np.ndarray,
    desired: np.ndarray,
    branch: int,
    period: float | None = None,
    vanishing: float = 0.0,
) -> np.ndarray:
    """λ̇, λ̈ at an ordinary singularity, where r_λ = 0 (Eqs. 32-33); λ⃛ is set to 0.

    λ̇ = ±sqrt(R̈·r_λλ / r_λλ·r_λλ) matches the tangential acceleration (Eq. 32) and
    λ̈ = (R⃛ - λ̇³ r_λλλ)·r_λλ / (3 λ̇ r_λλ·r_λλ) the tangential jerk (Eq. 33). Both signs are
    valid solutions; ``branch`` (+1 or -1) picks one.

    Where r_λλ vanishes too (|r_λλ| <= ``vanishing`` · |r_λλλ|), Eq. 32 would divide by
    rounding noise: the step is :func:`cubic_lead_rates`'s instead.

    Args:
        curve: (3, 3) r_λ (≈ 0), r_λλ, r_λλλ of the point, from third-order coordination.
        desired: (3, 3) Ṙ, R̈, R⃛ of the point.
        branch: sign of λ̇.
        period: the feedback period h [s], for the vanishing-r_λλ case.
        vanishing: the relative size of r_λλ at or below which it vanishes [rad].

    Raises:
        SingularityError: r_λλ and r_λλλ vanish (the singularity is not ordinary), r_λλ
            vanishes and no ``period`` is known, or the desired acceleration points to the
            side of the singularity the arm cannot reach.
    """
    r2, r3 = curve[1], curve[2]
    norm_sq = r2 @ r2
    if norm_sq <= (vanishing * vanishing) * (r3 @ r3) or norm_sq <= TINY:
        return cubic_lead_rates(curve, desired, period)
    along = desired[1] @ r2 / norm_sq
    scale = max(np.linalg.norm(desired[1]), TINY) / np.sqrt(norm_sq)
    if along < -SINGULAR_ACCELERATION * scale:
        raise SingularityError(
            f"at the singular configuration the desired acceleration points against r_λλ "
            f"(R̈·r_λλ / |r_λλ|² = {along:.3g}): the path leaves the reachable side of the "
            "singularity",
            along,
        )
    rates = np.zeros(3)
    if along <= 0.0 or np.sqrt(along) <= SINGULAR_ACCELERATION * scale:
        return rates  # at rest with zero acceleration: hold still
    rates[0] = branch * np.sqrt(along)
    rates[1] = (desired[2] - rates[0] ** 3 * r3) @ r2 / (3.0 * rates[0] * norm_sq)
    return rates


def cubic_lead_rates(curve: np.ndarray, desired: np.ndarray, period: float | None) -> np.ndarray:
    """λ̇ over one period where r_λ and r_λλ vanish: λ(h)³ = 6 ΔR·r_λλλ / |r_λλλ|².

    Near such a point (within ``vanishing`` rad of it, :func:`singular_lead_rates`) the sign of
    r_λλ is rounding noise. The generated path is r_λλλ λ³/6 to leading order, which passes
    through the point (both sides are reachable, no branch), and λ̇ → ∞ as t → 0 (λ ∝ t^(2/3)
    from rest), so no series in t exists: the step instead matches the desired displacement
    over one period h, ΔR = Ṙh + R̈h²/2 + R⃛h³/6, along r_λλλ, with λ̇ = λ(h)/h and
    λ̈ = λ⃛ = 0. Its generated displacement r_λλλ λ(h)³/6 has ΔR's tangential component.

    Raises:
        SingularityError: r_λλλ vanishes too, or ``period`` is None.
    """
    r3 = curve[2]
    norm_sq = float(r3 @ r3)
    if norm_sq <= TINY:
        raise SingularityError(
            "r_λλ and r_λλλ vanish at the singular configuration: the singularity is not "
            "ordinary (App. C); choose another leading joint",
            norm_sq,
        )
    if period is None:
        raise SingularityError(
            "r_λλ vanishes at this singular configuration: leaving it needs the feedback "
            "period (Tracker(period=...))",
            norm_sq,
        )
    h = float(period)
    displacement = desired[0] * h + desired[1] * (h * h / 2) + desired[2] * (h**3 / 6)
    rates = np.zeros(3)
    rates[0] = float(np.cbrt(6.0 * float(displacement @ r3) / norm_sq)) / h
    return rates


def joint_derivatives(n: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Joint time derivatives θ^(p) = Σ_g n^(g) B_{p,g}(λ̇, λ̈, ...) (Eqs. 23-25, B1).

    Args:
        n: (P, nv) speed ratios d^kθ/dλ^k (lead entry 1 at k = 1).
        rates: (P,) λ̇, λ̈, ... of the leading joint.

    Returns:
        (P, nv): q̇, q̈, q⃛, ...
    """
    return series.chain_matrix(rates)[1:, 1:] @ n


def checked_joint_derivatives(
    n: np.ndarray, rates: np.ndarray, t: float, max_joint_rate: float
) -> np.ndarray:
    """:func:`joint_derivatives`, finite and with |q̇| <= ``max_joint_rate``, else a typed error.

    Raises:
        SingularityError: a non-finite command, or a joint rate above ``max_joint_rate``
            (the desired path passes through or near a singularity at non-zero speed).
    """
    joint = joint_derivatives(n, rates)
    if not math.isfinite(joint.sum()):
        raise SingularityError(
            f"non-finite joint command at t = {t} (speed ratios {n[0]}): the leading joint "
            "may dwell or the singularity is not ordinary"
        )
    fastest = float(np.abs(joint[0]).max())
    if fastest > max_joint_rate:
        raise SingularityError(
            f"joint rate {fastest:.3g} rad/s at t = {t:.4g} s exceeds max_joint_rate "
            f"({max_joint_rate:g}): the desired path passes through or near a singularity at "
            "non-zero speed; slow the timing there, or set joint limits",
            fastest,
        )
    return joint



def temporal_point(coordination: Coordination, setting: int | str) -> int:
    """The point whose trajectory times the lead (Eqs. 20-22).

    ``setting``: its index, or "auto": the fastest along its path (the first within 1%;
    |r_λλ| where u_1 = 0, Sec. 2.5).
    """
    if setting != "auto":
        return int(setting)
    if coordination.singular:
        speed = np.linalg.norm(coordination.curve[1], axis=1)  # |r_λλ|
    else:
        speed = np.abs(coordination.u[0])
    return int(np.argmax(speed >= TIE_FRACTION * speed.max()))
