"""Simulated robot and run log (docs/design.md §5).

The plant is an ideal joint-level servo: between feedback instants t_k and t_k + 1/rate the
joints follow the command's polynomial q(t_k + τ) = q_k ⊕ (q̇_c τ + q̈_c τ²/2 [+ q⃛_c τ³/6]),
and the next measurement is that polynomial at τ = 1/rate. Errors are evaluated on
``substeps`` sub-samples of every interval, not only at feedback instants.

A run says whether it succeeded (:attr:`Run.status`): it fails when its error passes the
tracking tolerance, when it ends behind the task or off its final pose, when the plant's motion
leaves a limit, or when the tracker raised a typed error mid-run (kept in ``Run.failure``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .exceptions import SpeedRatioError, TaskError
from .metrics import count_violations, path_errors
from .runfile import RunFile
from .tracker import Tracker

__all__ = ["Run", "simulate", "TOLERANCE"]

#: Default tracking tolerance of a run [m].
TOLERANCE = 1e-3
#: A run may go on past the task's end by this fraction of its duration to absorb a delay.
OVERTIME = 0.5


@dataclass
class Run(RunFile):
    """Log of one simulated run; arrays indexed by feedback step k or by sub-sample j.

    Attributes:
        times: (N+1,) feedback instants [s]; q: (N+1, nq); dq: (N+1, nv) measured states.
        commands: (N, 3, nv) commanded q̇, q̈, q⃛ (q⃛ zero unless the hold is 3).
        sample_times: (M,) sub-sample times [s]; positions, desired: (M, K, 3) generated and
            desired point positions [m]; errors: (M, K) |r_i - P_i| [m] (trajectory error);
            path_errors: (M,) max over points of the distance to the desired curve [m]
            (default: the trajectory error, an upper bound).
        sample_dq, sample_ddq: (M, nv) joint velocity and acceleration along the plant [rad/s,
            rad/s²].
        lead: (N,) leading joint index; singular, saturated, dwell: (N,) flags (dwell: a fixed
            lead passed through a dwell, Sec. 2.6); step_time: (N,) [s].
        task_time: (N,) the task time τ each step followed; delay: (N,) t - τ [s].
        joint_names: joint names; meta: run settings (rate, hold, order, kp, kv, robot, ...),
            the tolerance, the limit ``violations`` and ``failure`` ("" when none).
    """

    times: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    commands: np.ndarray
    sample_times: np.ndarray
    positions: np.ndarray
    desired: np.ndarray
    errors: np.ndarray
    sample_dq: np.ndarray
    sample_ddq: np.ndarray
    lead: np.ndarray
    singular: np.ndarray
    saturated: np.ndarray
    dwell: np.ndarray
    step_time: np.ndarray
    joint_names: list[str]
    meta: dict = field(default_factory=dict)
    path_errors: np.ndarray | None = None
    task_time: np.ndarray | None = None
    delay: np.ndarray | None = None

    def __post_init__(self):
        if self.path_errors is None:  # a run logged without them: no better figure known
            self.path_errors = self.errors.max(axis=1) if self.errors.size else self.errors[:, 0]
        if self.task_time is None:
            self.task_time = np.asarray(self.times[:-1], dtype=float)
        if self.delay is None:
            self.delay = np.zeros(len(self.lead))

    @property
    def max_position_error(self) -> float:
        """Max over sub-samples and points of |r_i(t) - P_i(t)| [m] (trajectory error)."""
        return float(self.errors.max()) if self.errors.size else float("nan")

    @property
    def final_position_error(self) -> float:
        """max_i |r_i - P_i| at the last sample [m]."""
        return float(self.errors[-1].max()) if self.errors.size else float("nan")

    @property
    def max_path_error(self) -> float:
        """Max distance of a control point from its desired curve [m]."""
        return float(self.path_errors.max()) if self.path_errors.size else float("nan")

    @property
    def max_delay(self) -> float:
        """Largest lag t - τ behind the task's timing [s] (time scaling by the limits)."""
        return float(self.delay.max()) if self.delay.size else 0.0

    @property
    def failure(self) -> str:
        """Why the run failed, or "" when it succeeded."""
        return str(self.meta.get("failure", ""))

    @property
    def status(self) -> str:
        """"succeeded" or "failed" (see :attr:`failure`)."""
        return "failed" if self.failure else "succeeded"

    def lead_switches(self) -> list[dict]:
        """Each change of the leading joint: time [s], previous and new joint names."""
        steps = np.flatnonzero(np.diff(self.lead)) + 1
        return [
            {
                "t": float(self.times[k]),
                "from": self.joint_names[int(self.lead[k - 1])],
                "to": self.joint_names[int(self.lead[k])],
            }
            for k in steps
        ]

    def summary(self) -> dict:
        """The figures the CLI reports, as plain Python values."""
        return {
            "status": self.status,
            "failure": self.failure,
            "max_position_error": self.max_position_error,
            "max_path_error": self.max_path_error,
            "final_position_error": self.final_position_error,
            "max_delay": self.max_delay,
            "tolerance": float(self.meta.get("tolerance", TOLERANCE)),
            "limit_violations": dict(self.meta.get("violations", {})),
            "max_joint_velocity": float(np.abs(self.sample_dq).max()),
            "max_joint_acceleration": float(np.abs(self.sample_ddq).max()),
            "singular_at_start": bool(self.singular[0]) if self.singular.size else False,
            "singular_steps": int(self.singular.sum()),
            "saturated_steps": int(self.saturated.sum()),
            "final_joint_angles_deg": np.rad2deg(self.meta.get("final_angles", self.q[-1]))
            .tolist(),
            "lead_joint": self.joint_names[int(self.lead[-1])] if self.lead.size else "",
            "lead_switches": self.lead_switches(),
            "lead_dwells": [float(t) for t in self.times[:-1][self.dwell]],
            "steps": len(self.lead),
            "step_time_median_us": float(np.median(self.step_time) * 1e6)
            if self.step_time.size
            else 0.0,
        }


def simulate(
    tracker: Tracker,
    q0,
    duration: float | None = None,
    rate: float = 90.0,
    hold: int = 2,
    dq0=None,
    substeps: int = 10,
    tolerance: float = TOLERANCE,
    noise: float = 0.0,
    seed: int = 0,
) -> Run:
    """Run ``tracker`` in closed loop with the ideal servo plant from ``q0`` (docs/design.md §5).

    A typed error the tracker raises mid-run ends the run: ``status == "failed"``, the message
    in ``failure``, the exception in ``run.error``. Bad arguments and a refused start raise.

    Args:
        tracker: the tracker (its task sets the start time); its period is set to 1/rate.
        q0: (nq,) start configuration, on the desired path.
        duration: run length [s]; default the task's whole timing domain. A run that is still
            behind the task's timing at its end goes on for up to half the duration more.
        rate: feedback rate [Hz].
        hold: 2 (second-order hold, q⃛ ignored) or 3 (third-order hold).
        dq0: (nv,) initial measured velocity (default zero).
        substeps: error sub-samples per feedback interval (>= 1).
        tolerance: tracking tolerance of the run's status [m].
        noise: standard deviation of Gaussian encoder noise added to every measured joint
            position, step 0 included [rad or m]; the plant moves from the true position.
        seed: seed of the noise.

    Raises:
        TaskError: a bad hold, rate, duration, substeps, noise or tolerance; or a start off
            the path.
        SpeedRatioError: any typed error of the tracker's first step (the start is refused).
        GainsError: gains that are unstable at this rate.
        StateError: q0 or dq0 of the wrong shape or not finite.
    """
    robot, task = tracker.robot, tracker.task
    steps, h = _check_run(task, duration, rate, hold, substeps, tolerance)
    q = robot.check_configuration(q0)
    dq = np.zeros(robot.nv) if dq0 is None else robot.check_velocity(dq0, "dq0")
    tracker.set_period(h, hold)
    tracker.reset()
    log = _Log(robot.nv, q, dq)
    measure = _encoder(robot, _check_noise(noise), seed)
    failure, error = _closed_loop(tracker, log, steps, h, substeps, hold, measure)
    run = _finish(tracker, log, rate, hold, substeps, tolerance, failure)
    run.error = error  # the typed error that ended the run (not saved to run files)
    return run


def _closed_loop(tracker, log: _Log, steps, h, substeps, hold, measure) -> tuple:
    """Step the tracker and the plant; go on past ``steps`` while the task clock is behind.

    Returns the failure message and the typed error that ended the run ("" and None).
    """
    robot, task = tracker.robot, tracker.task
    taus = h * np.arange(1, substeps + 1) / substeps
    extra = int(np.ceil(OVERTIME * steps))
    k = 0
    while k < steps or (extra and log.delay and log.delay[-1] > 0 and k < steps + extra):
        t = task.t_start + h * k
        start = time.perf_counter()
        try:
            command = tracker.step(t, measure(log.q[-1]), log.dq[-1])
        except SpeedRatioError as exc:
            if k == 0:
                raise  # refused at the start: nothing was commanded
            return f"{type(exc).__name__} at t = {t:.4g} s: {exc}", exc
        log.step(robot, t, command, time.perf_counter() - start, taus, hold)
        k += 1
    return "", None


def _encoder(robot, noise: float, seed: int):
    """Q ↦ the measured q: Gaussian noise of ``noise`` on every coordinate (none if 0)."""
    if not noise:
        return lambda q: q
    rng = np.random.default_rng(seed)
    return lambda q: robot.integrate(q, rng.normal(0.0, noise, robot.nv))


def _check_noise(noise) -> float:
    try:
        noise = float(noise)
    except (TypeError, ValueError) as exc:
        raise TaskError(f"noise must be a number [rad], got {noise!r}", noise) from exc
    if not (np.isfinite(noise) and noise >= 0):
        raise TaskError(f"noise must be a non-negative number [rad], got {noise!r}", noise)
    return noise


def _check_run(task, duration, rate, hold, substeps, tolerance) -> tuple[int, float]:
    if isinstance(hold, bool) or hold not in (2, 3):
        raise TaskError(f"hold {hold!r} is not supported", hold, [2, 3])
    try:
        rate, tolerance = float(rate), float(tolerance)
    except (TypeError, ValueError) as exc:
        raise TaskError(f"rate and tolerance must be numbers, got {rate!r}, {tolerance!r}") from exc
    if not (np.isfinite(rate) and rate > 0):
        raise TaskError(f"rate must be a positive number [Hz], got {rate!r}", rate)
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise TaskError(f"tolerance must be a positive number [m], got {tolerance!r}", tolerance)
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise TaskError(f"substeps must be an integer >= 1, got {substeps!r}", substeps)
    try:
        duration = task.timing.duration if duration is None else float(duration)
    except (TypeError, ValueError) as exc:
        raise TaskError(f"duration must be a number [s], got {duration!r}", duration) from exc
    if not (1.0 / rate <= duration <= task.timing.duration * (1 + 1e-9)):
        raise TaskError(
            f"duration must lie in [1/rate, {task.timing.duration:g}] s (the task's timing), "
            f"got {duration!r}",
            duration,
        )
    steps = int(round(duration * rate))
    if steps * substeps > 5_000_000:
        raise TaskError(
            f"{steps} steps × {substeps} sub-samples is too long a run (at most 5e6 samples)",
            steps,
        )
    return steps, 1.0 / rate


class _Log:
    """What the closed loop records, step by step."""

    def __init__(self, nv: int, q, dq):
        self.q, self.dq, self.times = [q], [dq], []
        self.commands, self.info, self.step_time = [], [], []
        self.delay: list[float] = []
        self.samples = [(0.0, q, dq, np.zeros(nv))]

    def step(self, robot, t, command, seconds, taus, hold) -> None:
        if not self.times:
            self.samples[0] = (t, *self.samples[0][1:])
        jerk = command.dddq if (hold == 3 and command.dddq is not None) else 0.0 * command.dq
        q = self.q[-1]
        for tau in taus:
            displacement = command.dq * tau + command.ddq * tau**2 / 2 + jerk * tau**3 / 6
            velocity = command.dq + command.ddq * tau + jerk * tau**2 / 2
            self.samples.append(
                (t + tau, robot.integrate(q, displacement), velocity, command.ddq + jerk * tau)
            )
        self.times.append(t)
        self.commands.append((command.dq, command.ddq, jerk))
        self.info.append(command.info)
        self.delay.append(command.info.delay)
        self.step_time.append(seconds)
        self.q.append(self.samples[-1][1])
        self.dq.append(self.samples[-1][2])


def _finish(tracker, log: _Log, rate, hold, substeps, tolerance, failure) -> Run:
    """The :class:`Run` of a finished (or stopped) closed loop, with its status."""
    robot, task = tracker.robot, tracker.task
    h = 1.0 / rate
    n = len(log.times)
    times = np.array([*log.times, (log.times[-1] + h) if n else task.t_start])
    sample_times = np.array([s[0] for s in log.samples])
    positions = np.array([robot.positions(s[1]) for s in log.samples])
    desired = np.array([task.positions(min(t, task.t_end)) for t in sample_times])
    sample_dq = np.array([s[2] for s in log.samples])
    sample_ddq = np.array([s[3] for s in log.samples])
    commands = np.array(log.commands).reshape(n, 3, robot.nv)
    sample_ddq[0] = commands[0, 1] if n else 0.0
    info = log.info
    run = Run(
        times=times,
        q=np.array(log.q),
        dq=np.array(log.dq),
        commands=commands,
        sample_times=sample_times,
        positions=positions,
        desired=desired,
        errors=np.linalg.norm(positions - desired, axis=2),
        path_errors=path_errors(task, positions),
        sample_dq=sample_dq,
        sample_ddq=sample_ddq,
        lead=np.array([i.lead for i in info], dtype=int),
        singular=np.array([i.singular for i in info], dtype=bool),
        saturated=np.array([i.saturated for i in info], dtype=bool),
        dwell=np.array([i.dwell for i in info], dtype=bool),
        step_time=np.array(log.step_time),
        task_time=np.array([i.task_time for i in info]),
        delay=np.array(log.delay),
        joint_names=list(tracker.joints.names),
        meta=_meta(tracker, rate, hold, substeps, tolerance),
    )
    run.meta["violations"] = _violations(tracker, run, log, h)
    run.meta["final_angles"] = robot.angles(run.q[-1]).tolist()  # one per joint [rad or m]
    run.meta["failure"] = failure or _judge(run, tolerance, info)
    return run


def _violations(tracker, run: Run, log: _Log, h: float) -> dict:
    scaler = tracker.scaler
    before = run.dq[: len(run.lead)]  # the measured velocity each command starts from
    jumps = (run.commands[:, 0] - before) / h if scaler.count_jumps else 0.0 * before
    joints = np.array([tracker.joints.positions(s[1]) for s in log.samples])
    return count_violations(run.sample_dq, run.sample_ddq, jumps, joints, scaler)


def _judge(run: Run, tolerance: float, info) -> str:
    """Why the run failed ("" when it succeeded)."""
    violations = {k: v for k, v in run.meta["violations"].items() if v}
    if violations:
        return f"the motion left the limits ({violations} samples)"
    if run.max_position_error > tolerance:
        return (
            f"max error {run.max_position_error:.3g} m > tolerance {tolerance:g} m (path error "
            f"{run.max_path_error:.3g} m, delay up to {run.max_delay:.3g} s)"
        )
    if info and info[-1].delay > 1e-9:
        return f"the run ended {info[-1].delay:.3g} s behind the task's timing"
    return ""


def _meta(tracker: Tracker, rate, hold, substeps, tolerance) -> dict:
    robot = tracker.robot
    return {
        "rate": float(rate),
        "hold": int(hold),
        "order": int(tracker.order),
        "kp": float(tracker.kp),
        "kv": float(tracker.kv),
        "feedback": tracker.feedback.law,
        "lead": tracker.joints.names[tracker.lead] if tracker.lead is not None else "",
        "locked": {str(k): float(v) for k, v in robot.locked.items()},
        "substeps": int(substeps),
        "tolerance": float(tolerance),
        "urdf": str(robot.urdf_path) if robot.urdf_path else "",
        "tip": str(robot.tip),
        "points": robot.points.tolist(),
        "num_points": int(robot.num_points),
    }
