"""The least-deviation command within the limits, where the exact one has none (docs/design.md §14).

The speed-ratio step keeps the path's geometry exactly (Eqs. 13, 39, 20-25). Where no such
command fits the limits (the exact branch near a singularity asks thousands of rad/s, a clock
stopped at a limit cannot leave it, a non-ordinary start), the tracker takes, for that step,
the command within the limits that deviates least from the corrected motion:

    q̈ = argmin |J q̈ + J̇q̇ - P̈*|² + μ² |q̈ + k_v q̇|²   subject to   lo <= q̈ <= hi,

on the same stacked point Jacobian J (3K × nv) of the three (or one) control points, with the
resolved-acceleration target P̈* = P̈ - k_v ė - k_p e: critically damped, k_p = ω², k_v = 2ω,
at ω = min(k_e, 1/(4h)) (k_e the tracker's decay rate, :mod:`.feedback`), so that the error
decays at the tracker's rate wherever the limits allow and the discrete loop is stable
(k_v h <= 1/2). The damping μ = :data:`DAMPING` σ_max(J) keeps q̈ bounded at a singular J
without limits; its term damps the joint velocity the task does not need (a redundant arm's
self-motion).
The box [lo, hi] is the time scaler's: |q̈| <= a_max, and the velocity at the end of the period
within the velocity limit and the braking bound of every joint's range
(:meth:`.limits.TimeScaler.velocity_bounds`). The command starts from the velocity the servo
holds, so it has no jump. The box is exact per joint, so a bounded least-squares solver solves
the problem exactly (scipy's BVLS, :func:`scipy.optimize.lsq_linear`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import lsq_linear  # type: ignore[import-untyped]

__all__ = ["DAMPING", "WARM", "Deviation", "Recovery", "acceleration_box", "least_deviation"]

#: Damping of the least-deviation step, relative to the largest singular value of J.
DAMPING = 1e-3
#: Weight of the exact step's command in a warm-started least-deviation step, relative to the
#: largest singular value of J.
WARM = 0.1


class Deviation(NamedTuple):
    """The least-deviation command of one step.

    Attributes:
        ddq: (nv,) the joint acceleration within the limits [rad/s²].
        residual: (K,) |J q̈ + J̇q̇ - P̈*| per point: the acceleration it could not give [m/s²].
        deviation: (K,) the predicted position error at the end of the period [m], when the
            command is held (|e + ė h + (J q̈ + J̇q̇ - P̈) h²/2|).
    """

    ddq: np.ndarray
    residual: np.ndarray
    deviation: np.ndarray


def acceleration_box(limiter, q: np.ndarray, dq: np.ndarray, h: float, holds: bool = False):
    """(lo, hi): per joint, the q̈ that keeps |q̈| <= a_max and the end velocity in its bounds.

    The end velocity is dq + q̈ h. On the acceleration servo it is reached near q + dq h, where
    its bounds (the braking bound of a range end) are taken. On a servo that holds one velocity
    over the period (``holds``: velocity, position) it is the held velocity itself, from q on:
    its change over the period is q̈ h (the limits' |Δ dq_hold| / h <= a_max), and the joint
    leaves q at it, so its bounds are those at q. Where they cannot both hold (a velocity
    already beyond its bound, e.g. after a knock), the box is the one q̈ within a_max nearest to
    them: the joint brakes as hard as it may.
    """
    a = limiter.acceleration
    end = limiter.velocity_bounds(q if holds else q + dq * h)
    lo = np.maximum(-a, (end.low - dq) / h)
    hi = np.minimum(a, (end.high - dq) / h)
    empty = lo > hi
    if empty.any():  # the end velocity cannot be brought within its bounds: brake hardest
        middle = np.clip(0.5 * (lo + hi), -a, a)
        lo, hi = np.where(empty, middle, lo), np.where(empty, middle, hi)
    return lo, hi


def least_deviation(state, dq, target, errors, error_rates, desired_accel, box, kv, h,
                    warm=None, weight=WARM, holds=False):  # fmt: skip
    """The :class:`Deviation` of one step (the module docstring's problem).

    Args:
        state: the kinematics at q (``jacobians`` (K, 3, nv), ``curve_derivative``).
        dq: (nv,) the velocity the command starts from (the servo's).
        target: (K, 3) P̈*, the corrected acceleration the command aims at [m/s²].
        errors: (K, 3) e of the points, for the predicted deviation.
        error_rates: (K, 3) ė of the points.
        desired_accel: (K, 3) the desired P̈ (timed by the clock).
        box: (lo, hi) per joint (:func:`acceleration_box`).
        kv: the velocity gain that damps the unneeded joint velocity [1/s].
        h: the feedback period [s].
        warm: (nv,) the exact step's q̈ (towards its velocity at t + h), or None. Given, the
            second term is ``weight``² σ_max² |q̈ - warm|²: where J cannot tell (its singular
            directions: the motion that leaves an ordinary singularity, Eq. 32, lies there)
            the command follows the exact one as far as the box allows.
        weight: that weight relative to σ_max, :data:`WARM` (the steps of an episode that keeps
            the timing take :data:`DAMPING`: the path's term decides, docs/design.md §14).
        holds: the servo holds one velocity over the period, dq + q̈ h (:func:`acceleration_box`):
            the predicted deviation counts q̈ h² of motion, not q̈ h²/2.
    """
    jac = state.jacobians.reshape(-1, state.jacobians.shape[-1])
    drift = np.asarray(state.curve_derivative([dq, np.zeros_like(dq)]), dtype=float)
    rhs = (target - drift).reshape(-1)
    sigma = max(float(np.linalg.norm(jac, 2)), 1e-12)
    nv = jac.shape[1]
    if warm is None or not np.all(np.isfinite(warm)):
        mu, reference = DAMPING * sigma, -kv * dq
    else:  # the exact step's q̈ scaled uniformly into the box (its direction kept)
        warm = np.asarray(warm, dtype=float)
        lo, hi = box
        room = np.where(warm > 0, hi, np.where(warm < 0, lo, np.inf)) / np.where(warm, warm, 1)
        mu, reference = weight * sigma, warm * float(np.clip(np.min(room), 0.0, 1.0))
    matrix = np.vstack([jac, mu * np.eye(nv)])
    vector = np.concatenate([rhs, mu * reference])
    lo, hi = box
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):
        ddq = np.linalg.lstsq(matrix, vector, rcond=None)[0]
    else:  # BVLS needs lo < hi: a joint held to one value gets a rounding-size interval
        width = np.where(np.isfinite(lo), 1e-12 * (1.0 + np.abs(lo)), 0.0)
        ddq = lsq_linear(matrix, vector, bounds=(lo, np.maximum(hi, lo + width)),
                         method="bvls").x  # fmt: skip
    ddq = np.clip(ddq, lo, hi)
    made = (jac @ ddq).reshape(target.shape) + drift
    residual = np.linalg.norm(made - target, axis=1)
    ahead = errors + error_rates * h + (made - desired_accel) * (h * h / (1 if holds else 2))
    return Deviation(ddq, residual, np.linalg.norm(ahead, axis=1))


class Recovery:
    """When a tracker degrades, and what its exact steps report (:class:`~.commands.Status`).

    Args:
        max_stall: the longest the task clock may stay stopped by a limit before the tracker
            degrades instead of waiting [s].
    """

    def __init__(self, max_stall: float):
        self.max_stall = float(max_stall)
        self.reset()

    def reset(self) -> None:
        """Forget the run."""
        self._stalled_since: float | None = None
        self._over: tuple[float, float] | None = None
        self.holding = False  # degraded after a stall: stays so until the error is recovered
        self.episode = False  # a degraded or stopped episode not yet recovered from
        self.degrading = False  # the last step was degraded

    def stalled(self, t: float, stopped: bool) -> bool:
        """Record an exact step's clock; True when it has been stopped too long: degrade."""
        if not stopped:
            self._stalled_since = None
            return False
        self.episode = True
        if self._stalled_since is None:
            self._stalled_since = t
        if t - self._stalled_since > self.max_stall:
            self.holding = True
        return self.holding

    def degraded(self, degraded: bool = True) -> None:
        """A degraded step (or, ``degraded=False``, an exact one) was commanded."""
        self.degrading = degraded
        if degraded:
            self.episode = True
            self._stalled_since = None

    def departed(self) -> None:
        """A timed hold was commanded (:mod:`.timed`): an episode its exact steps end."""
        self.degrading, self.episode, self._stalled_since = False, True, None

    def diverging(self, t: float, error: float, max_deviation: float | None) -> bool:
        """True when degraded steps held the error above ``max_deviation`` too long.

        Too long: ``max_stall`` seconds without bringing it below its smallest value since it
        passed the bound. No command within the limits follows the path there (out of reach,
        a limit the path needs more than).
        """
        if max_deviation is None or error <= max_deviation:
            self._over = None
            return False
        if self._over is None or error < self._over[1]:
            self._over = (t, error)  # the smallest error over the bound, and since when
        return t - self._over[0] > self.max_stall

    def recovered(self, error: float, delay: float, period: float | None) -> bool:
        """True when an episode is over: the error and the delay are back (ends it)."""
        from ..tolerances import RECOVERED_ERROR

        if error <= RECOVERED_ERROR and delay <= (period or 0.0):
            self.episode = self.holding = False
        return not self.episode
