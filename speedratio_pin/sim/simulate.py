"""Closed-loop simulation of a tracker on a plant (docs/design.md §5).

Between feedback instants t_k and t_k + 1/rate the plant (:mod:`.plants`) moves the joints with
the command field its servo takes: the ideal acceleration servo follows the command's
polynomial q ⊕ (q̇ s + q̈ s²/2 [+ q⃛ s³/6]) (the default, and the paper's), a velocity servo
holds ``dq_hold``, a position servo follows ``q_next`` through a first-order lag, and the
dynamic plant integrates the rigid-body dynamics under a computed-torque joint loop. The
sensor (:class:`~.plants.Sensor`) gives the tracker the measurement: optionally delayed, noisy
and quantized. Errors are evaluated on ``substeps`` sub-samples of every interval, not only at
feedback instants; a run's status is in :class:`~.run.Run`.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ..checks import short
from ..control.servo import check_lag
from ..control.settings import positive
from ..control.tracker import Tracker
from ..exceptions import SpeedRatioError, TaskError, TaskTypeError
from ..tolerances import TIME_SLACK
from .metrics import count_violations, path_errors
from .plants import Plant, PositionLag, Sensor, make_plant
from .run import TOLERANCE, Run

__all__ = ["Run", "simulate", "TOLERANCE"]

#: A run may go on past the task's end by this fraction of its duration to absorb a delay.
OVERTIME = 0.5


def simulate(
    tracker: Tracker, q0, duration: float | None = None, rate: float = 90.0, hold: int = 2,
    dq0=None, substeps: int = 10, tolerance: float = TOLERANCE, noise: float = 0.0,
    seed: int = 0, plant: str | Plant | None = None, delay: int = 0, quantization: float = 0.0,
    time_constant: float | None = None,
) -> Run:  # fmt: skip
    """Run ``tracker`` in closed loop with a plant from ``q0`` (docs/design.md §5, §11).

    A typed error the tracker raises mid-run ends the run: ``status == "failed"``, the message
    in ``failure``, the exception in ``run.error``. Bad arguments and a refused start raise.

    Args:
        tracker: the tracker (its task sets the start time); its period is set to 1/rate.
        q0: (nq,) start configuration, on the desired path.
        duration: run length [s], default the task's (and up to half more while behind).
        rate: feedback rate [Hz].
        hold: polynomial order of the acceleration servo and the dynamic plant, 2 or 3.
        dq0: (nv,) start velocity (default zero).
        substeps: error sub-samples per interval (>= 1; the dynamic plant's loop runs on each).
        tolerance: the run's tracking tolerance [m].
        noise: standard deviation of Gaussian noise on the measured q [rad or m].
        seed: the noise's seed.
        plant: "acceleration", "velocity", "position", "dynamic" or a Plant (default the servo).
        delay: measurement delay [samples], shorter than the run; a tracker that knows none is
            told it for the run.
        quantization: encoder resolution [rad or m], e.g. 2π/2¹⁹ (0: none).
        time_constant: position servo lag [s]; default the tracker's, else two periods. At most
            the task's duration and 1000 periods (:func:`.servo.check_lag`).

    Raises:
        TaskError: a bad argument, or a start off the path. SpeedRatioError: a typed error of
            the first step. GainsError: unstable gains. StateError: a bad q0 or dq0.
    """
    steps, h, q, dq, model, sensor = _setup(tracker, locals())
    untold = _tell(tracker, model, sensor)
    try:
        tracker.set_period(h, hold if model.name in ("acceleration", "dynamic") else tracker.order)
        tracker.reset()
        log = _Log(tracker.robot.nv, q, dq)
        failure, error = _closed_loop(tracker, model, sensor, log, steps, h, substeps)
    finally:
        untold()
    run = _finish(tracker, model, log, rate, hold, substeps, tolerance, failure)
    run.meta.update(plant=model.name, delay_samples=sensor.delay, noise=sensor.noise,
                    quantization=sensor.quantization, **model.meta())  # fmt: skip
    run.error = error
    return run


def _setup(tracker, given: dict) -> tuple:
    """The checked run length and period, start state, plant and sensor of a run."""
    robot, hold = tracker.robot, given["hold"]
    steps, h = _check_run(tracker.task, given["duration"], given["rate"], hold,
                          given["substeps"], given["tolerance"])  # fmt: skip
    q = robot.check_configuration(given["q0"])
    dq0 = given["dq0"]
    dq = np.zeros(robot.nv) if dq0 is None else robot.check_velocity(dq0, "dq0")
    servo, lag = tracker.servo, given["time_constant"]
    lag = servo.time_constant if lag is None else lag
    plant = given["plant"]
    model = make_plant(servo.kind if plant is None else plant, robot, h, hold, lag)
    if isinstance(model, PositionLag):  # the lag the tracker is told (as servo_time_constant)
        check_lag(model.time_constant, h, tracker.task.timing.duration, "time_constant")
    sensor = Sensor(robot, given["noise"], given["seed"], given["delay"], given["quantization"])
    if sensor.delay >= steps:
        raise TaskError(
            f"delay must be shorter than the run ({steps} samples: at most {steps - 1}), got "
            f"{given['delay']!r}: the tracker would never see a measurement but the start",
            given["delay"],
        )
    return steps, h, q, dq, model, sensor


def _tell(tracker, model, sensor):
    """Tell a tracker what it does not know of its servo: a position lag, the sensor's delay.

    As the period is told; the returned call forgets it again after the run.
    """
    servo, before = tracker.servo, (tracker.servo.time_constant, tracker.measurement_delay)
    if servo.kind == "position" and servo.time_constant is None and model.name == "position":
        servo.time_constant = model.meta()["time_constant"]
    if tracker.measurement_delay is None:
        tracker.measurement_delay = sensor.delay

    def untold() -> None:
        servo.time_constant, tracker.measurement_delay = before

    return untold


def _closed_loop(tracker, plant, sensor, log: _Log, steps, h, substeps) -> tuple:
    """Step the tracker and the plant; go on past ``steps`` while the task clock is behind.

    Returns the failure message and the typed error that ended the run ("" and None).
    """
    task = tracker.task
    taus = h * np.arange(1, substeps + 1) / substeps
    extra = int(np.ceil(OVERTIME * steps))
    k = 0
    while k < steps or (extra and log.delay and log.delay[-1] > 0 and k < steps + extra):
        t = task.t_start + h * k
        q_meas, dq_meas = sensor.observe(log.q[-1], log.dq[-1])
        start = time.perf_counter()
        try:
            command = tracker.step(t, q_meas, dq_meas)
        except SpeedRatioError as exc:
            if k == 0:
                raise  # refused at the start: nothing was commanded
            return f"{type(exc).__name__} at t = {t:.4g} s: {exc}", exc
        seconds = time.perf_counter() - start
        motion = plant.advance(log.q[-1], log.dq[-1], command, q_meas, taus)
        log.step(t, command, seconds, taus, motion, plant.start_velocity(command))
        k += 1
    return "", None


def _check_run(task, duration, rate, hold, substeps, tolerance) -> tuple[int, float]:
    for name, value, choices in (("hold", hold, (2, 3)), ("substeps", substeps, None)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise TaskTypeError(f"{name} must be an integer, got {short(value)}", value, choices)
    if hold not in (2, 3):
        raise TaskError(f"hold {hold!r} is not supported", hold, [2, 3])
    if substeps < 1:
        raise TaskError(f"substeps must be an integer >= 1, got {substeps!r}", substeps)
    rate, tolerance = positive("rate", rate, TaskError), positive("tolerance", tolerance, TaskError)
    if duration is None:
        duration = task.timing.duration
    duration = positive("duration", duration, TaskError)
    if not (1.0 / rate <= duration <= task.timing.duration * (1 + TIME_SLACK)):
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
        self.q, self.dq, self.times = [q], [dq], []  # type: list, list, list[float]
        self.commands: list = []
        self.info: list = []
        self.step_time: list[float] = []
        self.delay: list[float] = []
        self.starts: list[np.ndarray] = []  # the velocity each servo command starts from
        self.setpoints: list[np.ndarray] = []  # q_next: a position servo's set-points
        self.samples = [(0.0, q, dq, np.zeros(nv))]

    def step(self, t, command, seconds, taus, motion, start_velocity) -> None:
        if not self.times:
            self.samples[0] = (t, *self.samples[0][1:])
        self.samples.extend((t + s, *state) for s, state in zip(taus, motion))
        jerk = command.dddq if command.dddq is not None else 0.0 * command.dq
        self.times.append(t)
        self.commands.append((command.dq, command.ddq, jerk))
        self.starts.append(start_velocity)
        self.setpoints.append(command.q_next)
        self.info.append(command.info)
        self.delay.append(command.info.delay)
        self.step_time.append(seconds)
        self.q.append(self.samples[-1][1])
        self.dq.append(self.samples[-1][2])


def _finish(tracker, plant, log: _Log, rate, hold, substeps, tolerance, failure) -> Run:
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
    if n:  # the first command's (acceleration servo), else the plant's first sub-sample's
        sample_ddq[0] = commands[0, 1] if plant.name == "acceleration" else sample_ddq[1]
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
        step_status=np.array([str(i.status) for i in info], dtype="<U11"),
        joint_names=list(tracker.joints.names),
        meta=_meta(tracker, rate, hold, substeps, tolerance),
    )
    run.meta["violations"] = _violations(tracker, plant, run, log, h)
    run.meta["final_angles"] = robot.angles(run.q[-1]).tolist()  # one per joint [rad or m]
    run.meta["failure"] = failure or _judge(run, tolerance, info)
    return run


def _violations(tracker, plant, run: Run, log: _Log, h: float) -> dict:
    """Samples outside the given limits (:func:`.metrics.count_violations`) on this plant.

    The jumps are the changes of the servo's start velocity: from the velocity the plant
    reached (acceleration servo) or from the last one held (velocity and position servos); the
    dynamic plant's velocity is continuous. A lag's own acceleration is not counted. A position
    servo's set-points are commanded positions: each one outside the joint range counts as a
    "position" sample (a lag of T places them about T/h steps ahead of where it lands).
    """
    scaler = tracker.limiter
    starts = np.array(log.starts).reshape(len(log.starts), -1)
    if plant.name == "acceleration":
        before = run.dq[: len(starts)]
    else:
        before = np.vstack([run.dq[:1], starts[:-1]])[: len(starts)]
    counted = scaler.count_jumps and plant.name != "dynamic"
    jumps = (starts - before) / h if counted else 0.0 * starts
    accel = run.sample_ddq if plant.counts_own_acceleration else 0.0 * run.sample_ddq
    positions = [s[1] for s in log.samples] + (log.setpoints if plant.takes_setpoint else [])
    joints = np.array([tracker.joints.positions(q) for q in positions])
    given = _Given(scaler.velocity_limit, scaler.acceleration, scaler.lower, scaler.upper)
    return count_violations(run.sample_dq, accel, jumps, joints, given)


class _Given(NamedTuple):
    velocity: np.ndarray
    acceleration: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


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
    if info and info[-1].delay > TIME_SLACK:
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
