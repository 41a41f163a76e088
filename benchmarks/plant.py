"""One plant for every method, and the error metrics (docs/design.md §5).

The plant is the package's ideal joint servo (``speedratio_pin.simulate``), written once for any
method: between feedback instants the joints follow the command polynomial of the method's hold
order, the next measurement is that polynomial at τ = 1/rate, and errors are taken on
``substeps`` sub-samples of every interval. A method that raises, returns NaN or blows up stops
the run; the result keeps what was simulated and says why.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scenes import Scene

from speedratio_pin.metrics import path_errors

__all__ = ["Result", "run", "path_errors"]

#: Joint speed [rad/s] above which a run counts as blown up.
BLOW_UP = 1e3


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
        }
        return out


def run(method, scene: Scene, substeps: int = 10) -> Result:
    """Closed loop of ``method`` on ``scene`` from q0 at rest."""
    robot, task = scene.robot, scene.task
    h = 1.0 / scene.rate
    steps = int(round(scene.duration * scene.rate))
    taus = h * np.arange(1, substeps + 1) / substeps
    q, dq = np.array(scene.q0, float), np.zeros(robot.nv)
    zero = np.zeros(robot.nv)
    samples = [(task.t_start, q, dq, zero)]
    jumps, failure = [], None
    method.reset()
    for k in range(steps):
        t = task.t_start + k * h
        try:
            command = method.step(t, q, dq)
        except Exception as exc:  # noqa: BLE001 - a method's failure is a benchmark result
            failure = f"t={t:.3f}s {type(exc).__name__}: {str(exc)[:120]}"
            break
        jerk = command.dddq if (method.hold == 3 and command.dddq is not None) else zero
        if not all(np.all(np.isfinite(x)) for x in (command.dq, command.ddq, jerk)):
            failure = f"t={t:.3f}s non-finite command"
            break
        jumps.append(float(np.max(np.abs(command.dq - dq))))
        for tau in taus:
            displacement = command.dq * tau + command.ddq * tau**2 / 2 + jerk * tau**3 / 6
            velocity = command.dq + command.ddq * tau + jerk * tau**2 / 2
            samples.append(
                (t + tau, robot.integrate(q, displacement), velocity, command.ddq + jerk * tau)
            )
        q, dq = samples[-1][1], samples[-1][2]
        if np.max(np.abs(dq)) > BLOW_UP:
            failure = f"t={t:.3f}s blow-up (|dq| > {BLOW_UP:g} rad/s)"
            break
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
