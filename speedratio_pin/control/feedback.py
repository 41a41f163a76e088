"""Feedback laws: how position errors enter the desired motion (paper Sec. 4, docs/design.md §7).

Both laws replace the desired derivatives (Ṗ, P̈, P⃛) of each control point by corrected ones
before the geometry and the speed ratios are computed; the tracker then follows the corrected
motion exactly (to the order of the coordination).

- ``"paper"``: the paper's resolved-acceleration scheme, P̈* = P̈ - k_v ė - k_p e, tangent kept
  from the desired motion. The commanded velocity carries no position feedback, so the error
  decays slowly (0.78 /s for k_p 250, k_v 70 at 90 Hz) and the loop is unstable once k_v h is
  about 1 (docs/design.md §7).
- ``"reference"`` (default): the commands aim at the reference trajectory
  P(t_k + τ) + e_k exp(-k_e τ), which starts at the measured position and converges to the
  desired one at the rate k_e: Ṗ* = Ṗ - k_e e, P̈* = P̈ + k_e² e, P⃛* = P⃛ - k_e³ e. Its tangent
  leans towards the path, so the velocity command carries the correction too. Per feedback
  period the error is multiplied by 1 - k_e h + (k_e h)²/2 (- (k_e h)³/6 with a third-order
  hold), which is stable for k_e h < 2 and decays at k_e. k_e is the fastest root of
  s² + k_v s + k_p (the real part where they are complex), capped at 1/h: the error then
  follows one solution of the gains' own error ODE, ë + k_v ė + k_p e = 0. For the paper's
  gains that is 66.2 /s (the slow root is 3.78 /s); at 30 Hz the cap makes it 30 /s.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..exceptions import GainsError

__all__ = ["FEEDBACK_LAWS", "Feedback", "Stability", "default_gains"]

FEEDBACK_LAWS = ("reference", "paper")
#: Largest k_e h the reference law picks by itself (stable up to 2).
MAX_DECAY_STEP = 1.0


class Stability(NamedTuple):
    """The discrete error loop of one feedback law at one period.

    Attributes:
        radius: spectral radius of the per-period error map (< 1: stable).
        decay: the error's decay rate, -ln(radius) / h [1/s].
    """

    radius: float
    decay: float


def default_gains(period: float) -> tuple[float, float]:
    """Gains (k_p [1/s²], k_v [1/s]) for a feedback period h [s]: critically damped, ω = 0.25/h.

    The error then decays at ω = rate/4 per second (22.5 /s at 90 Hz), well inside the stable
    range of both laws (k_v h = 0.5).
    """
    omega = 0.25 / period
    return omega * omega, 2.0 * omega


class Feedback:
    """A feedback law with its gains (see the module docstring).

    Args:
        law: "reference" or "paper".
        kp, kv: gains [1/s²], [1/s], >= 0.
    """

    def __init__(self, law: str, kp: float, kv: float):
        if law not in FEEDBACK_LAWS:
            raise GainsError(f"feedback law {law!r} is not known", law, FEEDBACK_LAWS)
        self.law, self.kp, self.kv = law, float(kp), float(kv)
        self.decay_rate = self._fastest_root()  # k_e [1/s]; ``for_period`` caps it

    def _fastest_root(self) -> float:
        if not (self.kp or self.kv):
            return 0.0
        return float(max(-np.roots([1.0, self.kv, self.kp]).real.min(), 0.0))

    def for_period(self, period: float, hold: int = 2) -> Stability:
        """Fix k_e for the period and check the loop; a :class:`GainsError` if unstable."""
        if self.law == "reference":
            self.decay_rate = min(self._fastest_root(), MAX_DECAY_STEP / period)
        stability = self.stability(period, hold)
        if not stability.radius < 1.0 and (self.kp or self.kv):  # zero gains: open loop
            raise GainsError(
                f"gains kp={self.kp:g}, kv={self.kv:g} make the {self.law!r} feedback loop "
                f"unstable at {1 / period:g} Hz (error growth {stability.radius:.3g} per "
                f"period); {self._stable_range(period, hold)}",
                (self.kp, self.kv),
            )
        return stability

    def stability(self, period: float, hold: int = 2) -> Stability:
        """Spectral radius and decay rate of the per-period error map (docs/design.md §7)."""
        h = period
        if self.law == "reference":
            x = self.decay_rate * h
            factor = 1.0 - x + x * x / 2 - (x**3 / 6 if hold == 3 else 0.0)
            radius = abs(factor)
        else:
            kp, kv = self.kp, self.kv
            loop = np.array([[1 - kp * h * h / 2, -kv * h * h / 2], [-kp * h, -kv * h]])
            radius = float(np.abs(np.linalg.eigvals(loop)).max())
        decay = -math.log(radius) / h if radius > 0 else math.inf
        return Stability(float(radius), float(decay))

    def _stable_range(self, period: float, hold: int) -> str:
        if self.law == "reference":
            return f"the reference law needs k_e h < 2 (k_e <= {2 / period:.3g} /s)"
        kv_max = _largest_stable_kv(self.kp, period)
        kp, kv = default_gains(period)
        return (
            f"with kp={self.kp:g} the paper's law is stable for kv < {kv_max:.3g}; or use "
            f"kp={kp:.3g}, kv={kv:.3g} (critically damped, rate/4), or feedback='reference'"
        )

    def correct(self, desired: np.ndarray, errors: np.ndarray, error_rates: np.ndarray):
        """(K, 4, 3) corrected P, Ṗ*, P̈*, P⃛* from the desired derivatives and the errors."""
        corrected = desired.copy()
        if self.law == "paper":
            corrected[:, 2] -= self.kv * error_rates + self.kp * errors  # Sec. 4
            return corrected
        k = self.decay_rate
        corrected[:, 1] -= k * errors
        corrected[:, 2] += k * k * errors
        corrected[:, 3] -= k**3 * errors
        return corrected


def _largest_stable_kv(kp: float, period: float) -> float:
    """Largest k_v that keeps the paper's loop stable for this k_p and period (bisection)."""
    law = Feedback("paper", kp, 0.0)
    low, high = 0.0, 4.0 / period
    for _ in range(50):
        law.kv = 0.5 * (low + high)
        low, high = (law.kv, high) if law.stability(period).radius < 1 else (low, law.kv)
    return low
