"""The timed hold: a singular departure's held velocity nearest the timing (docs/design.md §14).

At a singular rest start the exact motion leaves at λ ∝ t^(3/2) (Eqs. 32-33): its lead joint
needs an infinite acceleration at t = 0. On a servo that holds one velocity per period with the
jumps counted (|Δq̇_hold| / h <= a_max), the time scaler ramps the lead at a_max and the clock
falls behind: the exact step keeps the path and runs up to 2.6e-4 m behind the task's timing on
the campaign's Panda singular starts. Along the lost direction no joint motion helps at first
order, but the rest of the points' lag is in col J, and the other joints can take it up while
the lead ramps.

So over the departure (:class:`Departure`: the steps of the look-ahead's exact run on the
chosen branch, :mod:`.branching`, until its clock is back on the task's timing), the tracker
holds the velocity v that brings the control points nearest their timed positions over the
period, within the per-joint box of the least-deviation step
(:func:`.degraded.acceleration_box`: the jump, the velocity limits, the ranges' braking bound)
and a tube around the exact run (each joint within :data:`TUBE` of where the run
ends the step, so the exact step can take over):

    v = argmin Σ_s |r(q ⊕ s h v) - P(t + s h)|² + μ² |v - v_k|²,   s ∈ {1/2, 1},

where v_k is the exact run's held velocity at that step, μ = :data:`~.degraded.WARM` h σ_max(J).
It is solved by bounded nonlinear least squares (scipy's trust-region reflective solver) from
v_k: the forward kinematics at q ⊕ s h v, not a linearization at q, where the lost direction's
motion is second order. The exact run is the reference that knows the way ahead (its lead
ramps up and back within the limits, on the branch Eq. 34 leaves open); without it, the
nearest hold alone accelerated the lead past the path's speed and could not brake in time
(panda#23 of the campaign: 5.4e-4 m). The task clock is committed where the points reach
(:func:`reached_time`). docs/design.md §14 gives the figures.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares, minimize_scalar  # type: ignore[import-untyped]

from .degraded import WARM

__all__ = [
    "SAMPLES", "TUBE", "Departure", "TimedHold", "hold_jacobian", "hold_residual",
    "reached_time", "timed_hold", "timing_gap", "tube_box",
]  # fmt: skip

#: The instants of the period, in periods, where the held velocity's error is taken.
SAMPLES = (0.5, 1.0)
#: How far a timed hold may leave each joint from where the look-ahead's exact run ends the
#: same step [rad, m]: near enough that the exact step can take over (docs/design.md §14).
TUBE = 2e-3


class Departure(NamedTuple):
    """The exact departure's held velocities, from the branch's look-ahead (:mod:`.branching`).

    Attributes:
        start: the time of its first step [s]; period: the feedback period [s].
        holds: (M, nv) the held velocity of each step until the exact step is back on the
            task's timing (neither slowed nor behind) [rad/s].
        ends: (M, nq) the configuration each of those steps ends at.
    """

    start: float
    period: float
    holds: np.ndarray
    ends: np.ndarray

    def step_of(self, t: float) -> int:
        """The step of time t (rounded to the period)."""
        return int(round((t - self.start) / self.period))

    def covers(self, t: float) -> bool:
        """True when t is one of its steps."""
        return 0 <= self.step_of(t) < len(self.holds)


class TimedHold(NamedTuple):
    """The held velocity of a timed step.

    Attributes:
        velocity: (nv,) the held velocity within the box [rad/s].
        positions: (K, 3) the points at the end of the period under it [m].
        errors: (K,) |r_i - P_i(t + h)| at the end of the period under it [m].
        reference_errors: (K,) the same under the reference velocity (clipped into the box).
        weight: μ, the weight of the reference in the cost [m s].
    """

    velocity: np.ndarray
    positions: np.ndarray
    errors: np.ndarray
    reference_errors: np.ndarray
    weight: float


def hold_residual(robot, q, h: float, v, timed, reference, mu: float) -> np.ndarray:
    """The residuals of the cost: r(q ⊕ s h v) - P(t + s h) per sample s, then μ (v - v_k)."""
    gaps = [robot.positions(robot.integrate(q, (s * h) * v)) - p for s, p in zip(SAMPLES, timed)]
    return np.concatenate([*(g.ravel() for g in gaps), mu * (v - reference)])


def hold_jacobian(robot, q, h: float, v, mu: float) -> np.ndarray:
    """D :func:`hold_residual` / dv: s h J(q ⊕ s h v) per sample, then μ I.

    Exact for 1-DOF joints (revolute, prismatic, continuous: q ⊕ δ adds δ to the joint's
    coordinate or angle); for a multi-DOF joint it leaves out the exponential map's
    differential, an approximation the solver's steps absorb.
    """
    blocks = [(s * h) * robot.state(robot.integrate(q, (s * h) * v)).jacobians.reshape(-1, len(v))
              for s in SAMPLES]  # fmt: skip
    return np.vstack([*blocks, mu * np.eye(len(v))])


def tube_box(robot, q, end, box: tuple[np.ndarray, np.ndarray], h: float,
             width: float = TUBE) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The held velocities of ``box`` that end each joint within ``width`` of ``end``.

    q ⊕ h v within ``width`` of the exact run's configuration ``end``, per joint; where that
    is out of ``box``'s reach, the one velocity of ``box`` nearest it.
    """
    lo, hi = box
    aim = pin.difference(robot.model, q, end) / h
    near = np.maximum(lo, aim - width / h), np.minimum(hi, aim + width / h)
    apart = near[0] > near[1]
    nearest = np.clip(aim, lo, hi)
    return np.where(apart, nearest, near[0]), np.where(apart, nearest, near[1])


def timing_gap(task, timed: float, kept: float) -> float:
    """max_i |P_i(timed) - P_i(kept)| [m], both times taken within the task's end.

    How far a clock at ``kept`` leaves a point from where the timing puts it.
    """
    gap = task.positions(min(timed, task.t_end)) - task.positions(min(kept, task.t_end))
    return float(np.linalg.norm(gap, axis=1).max())


def reached_time(task, positions: np.ndarray, low: float, high: float) -> float:
    """The task time in [low, high] whose P is nearest ``positions`` (K, 3) (max over points).

    Where the timed hold leaves the points: the task clock is committed there, so the exact
    step that follows sees the points' own lag, as if it had kept the path (docs/design.md §14).
    Brent's bounded search (scipy) to 1e-9 s.
    """
    if not high > low:
        return float(high)

    def gap(tau: float) -> float:
        return float(np.linalg.norm(positions - task.positions(tau), axis=1).max())

    found = minimize_scalar(gap, bounds=(low, high), method="bounded", options={"xatol": 1e-9})
    return float(min((float(found.x), low, high), key=gap))  # Brent's, unless an end is nearer


def timed_hold(robot, task, q: np.ndarray, t: float, h: float, reference: np.ndarray,
               box: tuple[np.ndarray, np.ndarray]) -> TimedHold:  # fmt: skip
    """The :class:`TimedHold` at (t, q) over the period h (the module docstring's problem).

    Args:
        robot: the :class:`~speedratio_pin.model.robot.Robot` (``positions``, ``state``).
        task: the task (``positions(τ)``, ``t_end``).
        q: the configuration the period starts from.
        t: the time the period starts at [s].
        h: the period [s].
        reference: (nv,) v_k, the exact departure's held velocity at this step
            (:class:`Departure`); the solver starts there, clipped into the box.
        box: (lo, hi) per joint, the held velocities the limits allow.
    """
    lo, hi = (np.asarray(b, dtype=float) for b in box)
    hi = np.maximum(hi, lo + 1e-12 * (1.0 + np.abs(lo)))  # the solver needs lo < hi
    timed = np.array([task.positions(min(t + s * h, task.t_end)) for s in SAMPLES])
    jac = robot.state(q).jacobians
    mu = WARM * h * max(float(np.linalg.norm(jac.reshape(-1, jac.shape[-1]), 2)), 1e-12)
    found = least_squares(
        lambda v: hold_residual(robot, q, h, v, timed, reference, mu), np.clip(reference, lo, hi),
        jac=lambda v: hold_jacobian(robot, q, h, v, mu), bounds=(lo, hi), method="trf",
        x_scale="jac", max_nfev=20,
    )  # fmt: skip
    velocity = np.clip(found.x, lo, hi)
    end = robot.positions(robot.integrate(q, h * velocity))
    kept = robot.positions(robot.integrate(q, h * np.clip(reference, lo, hi)))
    return TimedHold(velocity, end, np.linalg.norm(end - timed[-1], axis=1),
                     np.linalg.norm(kept - timed[-1], axis=1), mu)  # fmt: skip
