"""Limits with a look-ahead: the task clock's timing planned by TOPP-RA (issue 22).

The :class:`~.limits.TimeScaler` decides one step at a time; it can reach a state from which
no command within the limits follows the path (it arrives too fast where the path needs a slow
joint motion). The joint path along the task is known before the motion reaches it, so its
timing can be planned ahead:

1. the exact pass: a copy of the tracker without limits (general path, ideal acceleration
   servo) runs from q0 at its period, and the joint positions θ(τ) are sampled at the task
   times τ (its clock is nominal: τ = t). If it raises (a singular path), the plan covers the
   part before.
2. TOPP-RA (``toppra``) on θ(s) with s = τ: |θ'(s) ṡ| <= v_max / speed factor (the tracker's
   ``limiter.velocity``), |θ' s̈ + θ'' ṡ²| <= a_max, and ṡ <= 1 by a dummy coordinate equal to
   s: the task's own timing is the fastest wanted. Both limits are used at ``margin`` of
   their value, for the feedback, the interpolation between gridpoints and the period.
3. The same problem with ṡ <= the clock's ``max_rate`` gives the controllable sets K(s): the
   largest ṡ(s) from which the rest of the path is still feasible. That :meth:`TimingPlan.limit`
   caps the task clock (:mod:`.clock`): the clock runs at min(1 + k_c·delay, max_rate, ν_K(τ))
   and so may still catch up where the plan leaves room, but never reaches a state the
   scaler cannot get out of. Braking to range ends and the velocity jumps stay with the
   per-step scaler.

:meth:`TimingPlan.rate` is the planned timing itself (ṡ <= 1): the time-optimal motion along
the path within the limits, which the clock follows while it is not delayed.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import SpeedRatioError
from .limits import Limits

__all__ = ["JointPath", "TimingPlan", "attach_plan", "exact_pass", "plan_timing"]

#: Share of the velocity and acceleration limits the plan uses (the rest is for the feedback,
#: the interpolation between toppra's gridpoints and the discrete period).
MARGIN = 0.95
#: Stand-in for an infinite limit in toppra's constraints (toppra takes finite numbers).
UNBOUNDED = 1e4
#: A planned rate below 1 - SLOW slows the clock.
SLOW = 1e-6
#: The fewest samples a plan is made from (fewer: no plan).
FEWEST = 4


@dataclass(frozen=True)
class JointPath:
    """The joint path of the exact pass, sampled at the task times.

    Attributes:
        times: (N,) task times τ [s]; positions: (N, nv) joint positions (unwrapped for
        continuous joints); complete: the pass reached the task's end; failure: the message
        of what stopped it, else ""; seconds: its compute time.
    """

    times: np.ndarray
    positions: np.ndarray
    complete: bool
    failure: str
    seconds: float


@dataclass(frozen=True)
class TimingPlan:
    """Planned timing of the task clock on gridpoints s_i (task times) [s].

    Attributes:
        gridpoints: (M,) s_i; profile: (M,) planned ṡ² (ṡ <= 1); bound: (M,) the largest
            controllable ṡ² (ṡ <= ``max_rate``); max_rate: the clock's fastest rate.
        slow_from: the first τ where the planned rate may be below 1 - 1e-6 (None: never).
        timings: seconds of the exact pass ("pass") and of toppra ("toppra").
        path: the exact pass's joint path.
    """

    gridpoints: np.ndarray
    profile: np.ndarray
    bound: np.ndarray
    max_rate: float
    slow_from: float | None
    timings: dict = field(default_factory=dict)
    path: JointPath | None = None

    @property
    def end(self) -> float:
        """The last planned task time [s]."""
        return float(self.gridpoints[-1])

    def rate(self, tau: float) -> tuple[float, float]:
        """The planned ṡ and s̈ at task time τ (toppra's constant s̈ between gridpoints)."""
        return _sample(self.gridpoints, self.profile, tau)

    def limit(self, tau: float) -> tuple[float, float]:
        """The fastest clock rate at τ from which the rest is feasible, and its slope d/dt.

        Past the planned part the plan holds its last value (a plan of a part only: its end's).
        """
        return _sample(self.gridpoints, self.bound, tau)

    def free(self, start: float, stop: float) -> bool:
        """True when the plan cannot cap the clock anywhere on [start, stop] (ν_K = max_rate)."""
        grid = self.gridpoints
        low = max(int(np.searchsorted(grid, start, side="right")) - 1, 0)
        high = min(int(np.searchsorted(grid, stop, side="left")), len(grid) - 1)
        top = self.max_rate**2 * (1.0 - SLOW)
        return bool(np.all(self.bound[low : high + 1] >= top))

    def times(self) -> np.ndarray:
        """(M,) the wall times at which the planned motion passes the gridpoints [s]."""
        ds = np.diff(self.gridpoints)
        speeds = np.sqrt(np.maximum(self.profile, 0.0))
        mean = np.maximum(speeds[:-1] + speeds[1:], 1e-12) / 2.0
        return self.gridpoints[0] + np.concatenate([[0.0], np.cumsum(ds / mean)])


def _sample(grid: np.ndarray, squares: np.ndarray, tau: float) -> tuple[float, float]:
    """ṡ and s̈ at s = τ of a profile ṡ² piecewise linear in s (s̈ constant on each piece)."""
    i = int(np.clip(np.searchsorted(grid, tau, side="right") - 1, 0, len(grid) - 2))
    ds = grid[i + 1] - grid[i]
    slope = (squares[i + 1] - squares[i]) / (2.0 * ds)
    local = min(max(tau - grid[i], 0.0), ds)
    return float(np.sqrt(max(squares[i] + 2.0 * slope * local, 0.0))), float(slope)


def _reference(tracker, max_joint_rate: float = 100.0):
    """A copy of the tracker without limits (nor range), on the general path, ideal servo."""
    Tracker = type(tracker)  # the tracker's own class (this module is below tracker.py)
    nv = tracker.robot.nv
    free = Limits(lower=np.full(nv, -np.inf), upper=np.full(nv, np.inf))
    return Tracker(
        tracker.robot, tracker.task, lead=tracker.lead_policy, order=tracker.order,
        kp=tracker.kp, kv=tracker.kv, feedback=tracker.feedback.law, limits=free,
        singularity_strategies=tracker.singularity_strategies, branch=tracker.branch,
        start_tolerance=tracker.start_tolerance, singular_tolerance=tracker.singular_tolerance,
        temporal_point=tracker.temporal_point, on_dwell="warn", period=tracker.period,
        degrade=False,
        max_joint_rate=max_joint_rate, compiled=False,
    )  # fmt: skip


def exact_pass(tracker, q0, dq0=None) -> JointPath:
    """θ(τ): the unlimited copy of the tracker from (q0, dq0) on an ideal acceleration plant.

    q ⊕ (q̇ h + q̈ h²/2 [+ q⃛ h³/6]) over each period h (the tracker's), to the task's end;
    a typed error stops it and the path is the part before (``failure`` says why).
    """
    started = time.perf_counter()
    copy = _reference(tracker)
    h, task, robot = float(tracker.period), tracker.task, tracker.robot
    q = np.array(q0, dtype=float)
    dq = np.zeros(robot.nv) if dq0 is None else np.array(dq0, dtype=float)
    x = tracker.joints.positions(q)
    steps = int(np.ceil((task.t_end - task.t_start) / h - 1e-9))
    times, positions, failure = [task.t_start], [x.copy()], ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(steps):
            t = task.t_start + k * h
            try:
                cmd = copy.step(t, q, dq)
            except SpeedRatioError as error:
                failure = f"{type(error).__name__} at t = {t:.4g} s: {error}"
                break
            jerk = cmd.dddq if cmd.dddq is not None else 0.0 * cmd.dq
            move = cmd.dq * h + cmd.ddq * (h * h / 2) + jerk * (h**3 / 6)
            q, x = robot.integrate(q, move), x + move
            dq = cmd.dq + cmd.ddq * h + jerk * (h * h / 2)
            times.append(min(t + h, task.t_end))
            positions.append(x.copy())
    return JointPath(np.array(times), np.array(positions), not failure, failure,
                     time.perf_counter() - started)  # fmt: skip


def _constraints(path: JointPath, velocity, acceleration, top: float, margin: float):
    """The path for toppra (θ and a dummy coordinate s) and its joint constraints, ṡ <= top."""
    import toppra  # type: ignore[import-untyped]
    import toppra.constraint as constraint  # type: ignore[import-untyped]

    s = path.times
    waypoints = np.column_stack([path.positions, s])
    spline = toppra.SplineInterpolator(s, waypoints)
    v = np.minimum(np.append(np.asarray(velocity, dtype=float) * margin, top), UNBOUNDED)
    a = np.minimum(np.append(np.asarray(acceleration, dtype=float) * margin, UNBOUNDED),
                   UNBOUNDED)  # fmt: skip
    limits = [
        constraint.JointVelocityConstraint(np.column_stack([-v, v])),
        constraint.JointAccelerationConstraint(np.column_stack([-a, a])),
    ]
    return spline, limits


def _solver(path: JointPath, velocity, acceleration, top: float, margin: float):
    """A TOPPRA instance on the sampled path's own times as gridpoints."""
    import toppra.algorithm as algorithm  # type: ignore[import-untyped]

    spline, limits = _constraints(path, velocity, acceleration, top, margin)
    return algorithm.TOPPRA(limits, spline, gridpoints=path.times, solver_wrapper="seidel")


def _start_rate(path: JointPath, dq0) -> float:
    """The ṡ that best explains the measured joint velocity at the start, within [0, 1].

    θ'(s_0) ṡ ≈ q̇_0. From rest, or on a path that starts at rest (θ' = 0), the nominal 1:
    leaving a (singular) rest pose the tracker jumps to the path's velocity, and the per-step
    scaler bounds that jump; the plan only looks ahead (:func:`_profile` falls back on 0).
    """
    tangent = (path.positions[1] - path.positions[0]) / (path.times[1] - path.times[0])
    size = float(tangent @ tangent)
    if size < 1e-12 or dq0 is None or not np.any(np.asarray(dq0, dtype=float)):
        return 1.0
    return float(np.clip(np.asarray(dq0, dtype=float) @ tangent / size, 0.0, 1.0))


def _profile(solver, start: float, ends=(1.0, 0.5, 0.1, 0.0)) -> np.ndarray | None:
    """The planned ṡ² from ``start`` (else from rest): the fastest end speed of ``ends``.

    A plan of the part before a failure ends at rest (ends = (0,)): the path stops there.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for first, end in [(start, end) for end in ends] + [(0.0, end) for end in ends]:
            speeds = solver.compute_parameterization(first, end)[1]
            if speeds is not None and np.all(np.isfinite(speeds)):
                return np.minimum(np.asarray(speeds, dtype=float), 1.0) ** 2
    return None


def _slow_from(grid: np.ndarray, profile: np.ndarray) -> float | None:
    """The start of the first interval on which the planned rate goes below 1 - SLOW."""
    slow = np.flatnonzero(profile < (1.0 - SLOW) ** 2)
    if slow.size == 0:
        return None
    return float(grid[max(int(slow[0]) - 1, 0)])


def plan_timing(tracker, q0, dq0=None, margin: float = MARGIN) -> TimingPlan | None:
    """The :class:`TimingPlan` of ``tracker``'s task from (q0, dq0), or None (nothing to plan).

    The tracker needs its period (``simulate`` sets it) and its limits (``tracker.limiter``:
    velocity already divided by the servo's speed factor). None when the exact pass gives
    fewer than :data:`FEWEST` samples or toppra finds no feasible timing from the start.
    """
    path = exact_pass(tracker, q0, dq0)
    if len(path.times) < FEWEST:
        return None
    started = time.perf_counter()
    limiter, top = tracker.limiter, tracker.clock.max_rate
    planned = _solver(path, limiter.velocity, limiter.acceleration, 1.0, margin)
    profile = _profile(planned, _start_rate(path, dq0), (1.0, 0.5, 0.1, 0.0) if path.complete
                       else (0.0,))  # fmt: skip
    if profile is None:
        return None
    bounding = _solver(path, limiter.velocity, limiter.acceleration, top, margin)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sets = bounding.compute_controllable_sets(0.0, top if path.complete else 0.0)
    sets = np.asarray(sets, dtype=float)
    bound = np.where(np.isfinite(sets[:, 1]), np.minimum(sets[:, 1], top * top), profile)
    bound = np.maximum(bound, profile)  # the plan itself is feasible
    timings = {"pass": path.seconds, "toppra": time.perf_counter() - started}
    grid = path.times
    return TimingPlan(grid, profile, bound, top, _slow_from(grid, profile), timings, path)


def wants_plan(tracker) -> bool:
    """True when a look-ahead can matter: some velocity or acceleration limit is finite."""
    limiter = getattr(tracker, "limiter", None)
    if limiter is None or tracker.period is None:
        return False
    finite = np.isfinite(np.asarray(limiter.velocity)) | np.isfinite(limiter.acceleration)
    return bool(np.any(finite))


def attach_plan(tracker, q0, dq0=None, margin: float = MARGIN) -> TimingPlan | None:
    """Plan the timing (:func:`plan_timing`) and set it on ``tracker.clock``; return it.

    No finite velocity or acceleration limit, no period, or no feasible plan: the clock gets
    no plan (None) and runs as without a look-ahead.
    """
    plan = plan_timing(tracker, q0, dq0, margin) if wants_plan(tracker) else None
    tracker.clock.plan = plan
    return plan
