"""The servos every method runs on, and the closed loop (docs/design.md §5).

The plants are the package's own (``speedratio_pin.sim.plants``), the same ``simulate`` uses, so a
benchmark's physics is written once. A :class:`Servo` names one benchmark table: its plant, the
command field the plant takes, the position servo's lag and the measurement delay. Every method
runs on every servo with the command that servo takes (``methods.Command`` has them all). A
method that raises, returns NaN or blows up stops the run; the result keeps what was simulated
and says why.

Every run is checked against the scene's limits, the same for every method and as
``speedratio_pin.sim.simulate`` checks them (``sim.metrics``' relative slack): |q̇| <= v_max,
|q̈| <= a_max along the plant (not a lag's own decay), the velocity jumps Δq̇/h at the feedback
instants against a_max where :func:`jumps_counted`, and the joint range (with a position
servo's set-points). A run that leaves a limit has not reached the end (:attr:`Result.reached`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scenes import Scene

from speedratio_pin.exceptions import SpeedRatioError
from speedratio_pin.model.joints import JointMap
from speedratio_pin.sim.metrics import path_errors
from speedratio_pin.sim.plants import Sensor, make_plant
from speedratio_pin.tolerances import LIMIT_SLACK

__all__ = [
    "Result", "Servo", "SERVOS", "ACCELERATION", "run", "path_errors", "jumps_counted",
    "LIMIT_KINDS",
]  # fmt: skip

#: Joint speed [rad/s] above which a run counts as blown up.
BLOW_UP = 1e3


@dataclass(frozen=True)
class Servo:
    """One servo table: the plant, the tracker's servo setting, the lag and the delay.

    Attributes:
        name: the table's name; plant: ``speedratio_pin.sim.plants`` kind; command: the servo
            kind ours is built for ("acceleration", "velocity", "position").
        lag_periods: the position servo's time constant in feedback periods.
        delay: measurement delay [samples].
        count_jumps: every method counts velocity jumps Δq̇/h against a_max on this servo
            (:func:`jumps_counted`); False keeps the scene's own setting.
    """

    name: str
    plant: str
    command: str
    lag_periods: float = 0.0
    delay: int = 0
    count_jumps: bool = False

    def lag(self, rate: float) -> float | None:
        """The position servo's time constant [s], None for the other plants."""
        return self.lag_periods / rate if self.plant == "position" else None


def unavailable(servo: Servo, scene: Scene) -> str | None:
    """Why ``servo``'s plant cannot run ``scene`` (a robot without inertias), or None."""
    try:
        make_plant(servo.plant, scene.robot, 1.0 / scene.rate, 2, servo.lag(scene.rate))
    except SpeedRatioError as exc:
        return f"{servo.name} servo skipped on {scene.name}: {exc}"
    return None


def jumps_counted(scene: Scene, servo: Servo) -> bool:
    """Whether the velocity jumps Δq̇/h count against a_max on ``scene`` and ``servo``.

    One rule for every method and for the run's check: the scene's ``limits.count_jumps`` (its
    servo may jump, as the paper's robot leaves its singular rest) or the servo's
    ``count_jumps``; never on the dynamic plant, whose velocity is continuous.
    """
    return bool(scene.limits.count_jumps or servo.count_jumps) and servo.plant != "dynamic"


ACCELERATION = Servo("acceleration", "acceleration", "acceleration")
#: The tables, velocity first (the servo pink and DLS are made for).
SERVOS = {
    "velocity": Servo("velocity", "velocity", "velocity"),
    "position": Servo("position", "position", "position", lag_periods=2.0),
    "acceleration": ACCELERATION,
    "dynamic": Servo("dynamic", "dynamic", "acceleration", delay=1),
}


@dataclass
class Result:
    """Sub-sampled log of one closed-loop run.

    Attributes:
        method, params: method name and its settings.
        times: (M,) sample times [s]; q: (M, nq) configurations;
        positions: (M, K, 3) point positions [m];
        errors: (M,) max over points of |r_i - P_i(t)| [m].
        dq, ddq: (M, nv) joint velocity [rad/s] and acceleration [rad/s²] along the polynomials.
        jumps: (N,) max_j |q̇_cmd - q̇_meas| at each feedback instant [rad/s];
        jump_vectors: (N, nv) the jumps per joint [rad/s].
        failure: why the run stopped early, or None.
        rate: feedback rate [Hz]; reach_tolerance: see ``reached`` [m]; hold: the servo's hold.
        path: (M,) max over points of the distance to the desired curve [m] (see path_errors).
        violations: per limit kind left (:data:`LIMIT_KINDS`), the samples outside it and the
            joint with the most of them: ``{"velocity": {"samples": 3, "joint": "elbow"}}``.
        error_type, error_step, typed_error: the exception that stopped the run ("" when
            none), the feedback step it was raised at, and whether it is a SpeedRatioError.
    """

    method: str
    params: dict
    times: np.ndarray
    q: np.ndarray
    positions: np.ndarray
    errors: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    jumps: np.ndarray
    failure: str | None
    rate: float
    reach_tolerance: float
    hold: int
    path: np.ndarray | None = field(default=None, repr=False)
    effort_fraction: float | None = None
    violations: dict = field(default_factory=dict)
    jump_vectors: np.ndarray | None = field(default=None, repr=False)
    error_type: str = ""
    error_step: int | None = None
    typed_error: bool = False

    @property
    def max_error(self) -> float:
        """Max position (trajectory) error [m]; inf for a failed run."""
        return float(self.errors.max()) if self.failure is None else float("inf")

    @property
    def reached(self) -> bool:
        """Finished the run within every limit, final error below the scene's tolerance."""
        return (
            self.failure is None
            and not self.violations
            and float(self.errors[-1]) < self.reach_tolerance
        )

    def summary(self) -> dict:
        """Plain-Python figures for tables and JSON."""
        finite = np.isfinite(self.errors)
        out = {
            "method": self.method,
            "params": self.params,
            "hold": self.hold,
            "max_position_error": float(self.errors[finite].max()) if finite.any() else None,
            "final_position_error": float(self.errors[-1]),
            "max_path_error": None if self.path is None else float(self.path.max()),
            "max_joint_velocity": float(np.abs(self.dq).max()),
            "max_joint_acceleration": float(np.abs(self.ddq).max()),
            "max_velocity_jump": float(self.jumps.max()) if len(self.jumps) else 0.0,
            "max_jump_over_h": float(self.jumps.max() * self.rate) if len(self.jumps) else 0.0,
            "reached": self.reached,
            "failure": self.failure,
            "violations": self.violations,
            "effort_fraction": self.effort_fraction,
        }
        return out


#: The limits a run is checked against, in the order a failure names them.
LIMIT_KINDS = ("velocity", "acceleration", "jump", "position")


class _Stop(NamedTuple):
    """Why a run stopped early: the message, the step, the exception's type."""

    message: str
    step: int
    error_type: str = ""
    typed: bool = False


def run(
    method, scene: Scene, servo: Servo = ACCELERATION, substeps: int = 10, overtime: float = 1.0
) -> Result:
    """Closed loop of ``method`` on ``scene`` with ``servo``'s plant, from q0 at rest.

    The loop runs ``overtime`` × the scene's duration (1: the task's own time; more gives a
    method that slowed down the time to finish); past the task's end the errors are measured
    against its end pose.
    """
    robot = scene.robot
    h = 1.0 / scene.rate
    steps = int(round(scene.duration * scene.rate * overtime))
    taus = h * np.arange(1, substeps + 1) / substeps
    q, dq = np.array(scene.q0, float), np.zeros(robot.nv)
    plant = make_plant(servo.plant, robot, h, max(method.hold, 2), servo.lag(scene.rate))
    sensor = Sensor(robot, delay=servo.delay)
    samples = [(scene.task.t_start, q, dq, np.zeros(robot.nv))]
    jumps, setpoints, stop, last = [], [], None, dq
    method.reset()
    for k in range(steps):
        t = scene.task.t_start + k * h
        q_meas, dq_meas = sensor.observe(q, dq)
        try:
            command = method.step(t, q_meas, dq_meas)
        except Exception as exc:  # noqa: BLE001 - a method's failure is a benchmark result
            message = f"t={t:.3f}s {type(exc).__name__}: {str(exc)[:120]}"
            stop = _Stop(message, k, type(exc).__name__, isinstance(exc, SpeedRatioError))
            break
        start = plant.start_velocity(command)
        before = dq if plant.name == "acceleration" else last
        jumps.append(0.0 * start if plant.name == "dynamic" else start - before)
        last = start
        motion = plant.advance(q, dq, command, q_meas, taus) if _finite(command) else None
        stop = _check(motion, t, k)
        if stop is not None:
            jumps.pop()
            break
        setpoints += [command.q_next] if plant.takes_setpoint else []
        samples += [(t + s, *state) for s, state in zip(taus, motion)]
        q, dq = samples[-1][1], samples[-1][2]
    result = _result(method, scene, samples, np.array(jumps).reshape(-1, robot.nv), stop)
    result.violations = _violations(scene, servo, plant, result, setpoints)
    result.effort_fraction = plant.meta().get("effort_fraction")
    return result


def _finite(command) -> bool:
    fields = [command.dq, command.ddq, command.q_next, command.dq_hold]
    return all(np.all(np.isfinite(x)) for x in fields if x is not None)


def _check(motion, t: float, k: int) -> _Stop | None:
    """Why the step stops the run (a non-finite command, a blow-up), or None."""
    if motion is None:
        return _Stop(f"t={t:.3f}s non-finite command", k)
    finite = all(np.all(np.isfinite(x[0])) and np.all(np.isfinite(x[1])) for x in motion)
    if not finite or np.max(np.abs(motion[-1][1])) > BLOW_UP:
        return _Stop(f"t={t:.3f}s blow-up (|dq| > {BLOW_UP:g} rad/s or not finite)", k)
    return None


def _result(method, scene: Scene, samples, jumps: np.ndarray, stop: _Stop | None) -> Result:
    """The run's log; ``jumps`` (N, nv) are the start-velocity changes at the instants."""
    robot, task = scene.robot, scene.task
    times = np.array([s[0] for s in samples])
    positions = np.array([robot.positions(s[1]) for s in samples])
    desired = np.array([task.positions(min(t, task.t_end)) for t in times])
    errors = np.linalg.norm(positions - desired, axis=2).max(axis=1)
    ddq = np.array([s[3] for s in samples])
    ddq[0] = samples[1][3] if len(samples) > 1 else 0.0  # the first command's, as simulate()
    return Result(
        method=method.name,
        params=dict(method.params),
        times=times,
        q=np.array([s[1] for s in samples]),
        positions=positions,
        errors=errors,
        dq=np.array([s[2] for s in samples]),
        ddq=ddq,
        jumps=np.abs(jumps).max(axis=1) if jumps.size else np.zeros(0),
        jump_vectors=jumps,
        failure=None if stop is None else stop.message,
        rate=scene.rate,
        reach_tolerance=scene.reach_tolerance,
        hold=method.hold,
        error_type="" if stop is None else stop.error_type,
        error_step=None if stop is None else stop.step,
        typed_error=stop is not None and stop.typed,
    )


def _violations(scene: Scene, servo: Servo, plant, result: Result, setpoints) -> dict:
    """Per limit kind left, the samples outside it and the joint with most of them.

    As ``speedratio_pin.sim.simulate`` checks a run: a lag's own acceleration is not counted,
    a position servo's set-points are checked against the range, the jumps only where
    :func:`jumps_counted`.
    """
    robot, limits = scene.robot, scene.limits
    nv, joints = robot.nv, JointMap(robot)
    vmax = np.broadcast_to(np.asarray(limits.velocity, float), nv)
    amax = np.broadcast_to(np.asarray(limits.acceleration, float), nv)
    low = joints.lower if limits.lower is None else np.asarray(limits.lower, float)
    high = joints.upper if limits.upper is None else np.asarray(limits.upper, float)
    accel = result.ddq if plant.counts_own_acceleration else 0.0 * result.ddq
    jumps = result.jump_vectors * scene.rate if jumps_counted(scene, servo) else None
    positions = np.array([joints.positions(q) for q in [*result.q, *setpoints]])
    span = np.where(np.isfinite(high - low), np.abs(high) + np.abs(low), 0.0)
    margin = LIMIT_SLACK * (1 + span)
    masks = {
        "velocity": _over(result.dq, vmax),
        "acceleration": _over(accel, amax),
        "jump": _over(np.zeros((0, nv)) if jumps is None else jumps, amax),
        "position": (positions > high + margin) | (positions < low - margin),
    }
    names = list(robot.velocity_names)
    return {
        kind: {"samples": int(mask.any(axis=1).sum()), "joint": names[int(mask.sum(0).argmax())]}
        for kind, mask in masks.items()
        if mask.size and mask.any()
    }


def _over(values: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """(M, nv) |value| above its bound, with the package's relative slack (sim.metrics)."""
    values = np.asarray(values, float).reshape(-1, len(bound))
    return np.abs(values) > bound * (1 + LIMIT_SLACK) + LIMIT_SLACK
