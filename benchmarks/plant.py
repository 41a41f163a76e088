"""The servos every method runs on, and the closed loop (docs/design.md §5).

The plants are the package's own (``speedratio_pin.sim.plants``), the same ``simulate`` uses, so a
benchmark's physics is written once. A :class:`Servo` names one benchmark table: its plant, the
command field the plant takes, the position servo's lag and the measurement delay. Every method
runs on every servo with the command that servo takes (``methods.Command`` has them all). A
method that raises, returns NaN or blows up stops the run; the result keeps what was simulated
and says why.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scenes import Scene

from speedratio_pin.exceptions import SpeedRatioError
from speedratio_pin.sim.metrics import path_errors
from speedratio_pin.sim.plants import Sensor, make_plant

__all__ = ["Result", "Servo", "SERVOS", "ACCELERATION", "run", "path_errors"]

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
        count_jumps: ours counts velocity jumps against a_max (the baselines always limit
            Δq̇/h); False keeps the scene's own setting.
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
        jumps: (N,) max_j |q̇_cmd - q̇_meas| at each feedback instant [rad/s].
        failure: why the run stopped early, or None.
        rate: feedback rate [Hz]; reach_tolerance: see ``reached`` [m]; hold: the servo's hold.
        path: (M,) max over points of the distance to the desired curve [m] (see path_errors).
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

    @property
    def max_error(self) -> float:
        """Max position (trajectory) error [m]; inf for a failed run."""
        return float(self.errors.max()) if self.failure is None else float("inf")

    @property
    def reached(self) -> bool:
        """Finished the whole task, final error below the scene's tolerance."""
        return self.failure is None and float(self.errors[-1]) < self.reach_tolerance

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
            "effort_fraction": self.effort_fraction,
        }
        return out


def run(method, scene: Scene, servo: Servo = ACCELERATION, substeps: int = 10) -> Result:
    """Closed loop of ``method`` on ``scene`` with ``servo``'s plant, from q0 at rest."""
    robot, task = scene.robot, scene.task
    h = 1.0 / scene.rate
    steps = int(round(scene.duration * scene.rate))
    taus = h * np.arange(1, substeps + 1) / substeps
    q, dq = np.array(scene.q0, float), np.zeros(robot.nv)
    plant = make_plant(servo.plant, robot, h, max(method.hold, 2), servo.lag(scene.rate))
    sensor = Sensor(robot, delay=servo.delay)
    samples = [(task.t_start, q, dq, np.zeros(robot.nv))]
    jumps, failure, last = [], None, dq
    method.reset()
    for k in range(steps):
        t = task.t_start + k * h
        q_meas, dq_meas = sensor.observe(q, dq)
        try:
            command = method.step(t, q_meas, dq_meas)
        except Exception as exc:  # noqa: BLE001 - a method's failure is a benchmark result
            failure = f"t={t:.3f}s {type(exc).__name__}: {str(exc)[:120]}"
            break
        fields = [command.dq, command.ddq, command.q_next, command.dq_hold]
        if not all(np.all(np.isfinite(x)) for x in fields if x is not None):
            failure = f"t={t:.3f}s non-finite command"
            break
        start = plant.start_velocity(command)
        before = dq if plant.name == "acceleration" else last
        jumps.append(0.0 if plant.name == "dynamic" else float(np.max(np.abs(start - before))))
        last = start
        motion = plant.advance(q, dq, command, q_meas, taus)
        if not all(np.all(np.isfinite(x[0])) and np.all(np.isfinite(x[1])) for x in motion) or (
            np.max(np.abs(motion[-1][1])) > BLOW_UP
        ):
            failure = f"t={t:.3f}s blow-up (|dq| > {BLOW_UP:g} rad/s or not finite)"
            break
        samples += [(t + s, *state) for s, state in zip(taus, motion)]
        q, dq = samples[-1][1], samples[-1][2]
    result = _result(method, scene, samples, jumps, failure)
    result.effort_fraction = plant.meta().get("effort_fraction")
    return result


def _result(method, scene: Scene, samples, jumps, failure) -> Result:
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
        jumps=np.array(jumps),
        failure=failure,
        rate=scene.rate,
        reach_tolerance=scene.reach_tolerance,
        hold=method.hold,
    )
