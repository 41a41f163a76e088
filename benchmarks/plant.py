"""One plant for every method, and the error metrics (DESIGN.md §5).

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


_GRIDS: dict[int, tuple] = {}


def _grid(task, size: int):
    """Path samples P_i(σ_j) with dP/dσ and d²P/dσ² on a uniform σ grid (cached per task)."""
    key = id(task)
    if key not in _GRIDS or _GRIDS[key][0] is not task:
        ends = [task.timing.derivatives(t, 0)[0] for t in (task.t_start, task.t_end)]
        sigma = np.linspace(min(ends), max(ends), size)
        derivs = np.array([task.path_derivatives(s, 2) for s in sigma])  # (G, K, 3, 3)
        _GRIDS[key] = (task, sigma, derivs)
    return _GRIDS[key][1:]


def path_errors(task, positions: np.ndarray, size: int = 4000) -> np.ndarray:
    """(M,) max over points of the distance from r_i to the desired curve P_i(σ) [m].

    Nearest point of a dense σ grid over the traversed part of the path, then Newton on the
    local second-order Taylor model P + P'δ + P''δ²/2 within one grid step (model error
    ~ (Δσ)³|P'''|, far below the errors measured here).
    """
    sigma, derivs = _grid(task, size)
    step = sigma[1] - sigma[0]
    out = np.zeros(len(positions))
    for i in range(positions.shape[1]):
        points = positions[:, i]
        curve = derivs[:, i, 0]
        nearest = np.empty(len(points), dtype=int)
        curve_sq = np.sum(curve * curve, axis=1)
        for lo in range(0, len(points), 1024):  # |p - c|² without the (M, G, 3) array
            chunk = points[lo : lo + 1024]
            nearest[lo : lo + 1024] = np.argmin(curve_sq[None] - 2.0 * chunk @ curve.T, axis=1)
        p0, p1, p2 = (derivs[nearest, i, j] for j in range(3))
        delta = np.zeros(len(points))
        for _ in range(6):
            offset = p0 + p1 * delta[:, None] + 0.5 * p2 * delta[:, None] ** 2 - points
            tangent = p1 + p2 * delta[:, None]
            grad = np.sum(offset * tangent, axis=1)
            hess = np.sum(tangent * tangent + offset * p2, axis=1)
            delta = np.clip(delta - grad / np.maximum(hess, 1e-300), -step, step)
        # no extrapolation past the ends of the traversed path
        at_start, at_end = nearest == 0, nearest == len(sigma) - 1
        delta = np.where(at_start, np.maximum(delta, 0.0), delta)
        delta = np.where(at_end, np.minimum(delta, 0.0), delta)
        model = p0 + p1 * delta[:, None] + 0.5 * p2 * delta[:, None] ** 2
        distance = np.linalg.norm(model - points, axis=1)
        out = np.maximum(out, np.minimum(distance, np.linalg.norm(p0 - points, axis=1)))
    return out
