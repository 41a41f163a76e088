"""Simulated robot and run log (DESIGN.md §5).

The plant is an ideal joint-level servo: between feedback instants t_k and t_k + 1/rate the
joints follow the command's polynomial q(t_k + τ) = q_k ⊕ (q̇_c τ + q̈_c τ²/2 [+ q⃛_c τ³/6]),
and the next measurement is that polynomial at τ = 1/rate. Errors are evaluated on
``substeps`` sub-samples of every interval, not only at feedback instants.
"""

from __future__ import annotations

import time
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .exceptions import RunFileError, TaskError
from .tracker import Tracker

__all__ = ["Run", "simulate"]


@dataclass
class Run:
    """Log of one simulated run; arrays indexed by feedback step k or by sub-sample j.

    Attributes:
        times: (N+1,) feedback instants [s]; q: (N+1, nq); dq: (N+1, nv) measured states.
        commands: (N, 3, nv) commanded q̇, q̈, q⃛ (q⃛ zero unless the hold is 3).
        sample_times: (M,) sub-sample times [s]; positions, desired: (M, K, 3) generated and
            desired point positions [m]; errors: (M, K) |r_i - P_i| [m].
        sample_dq, sample_ddq: (M, nv) joint velocity and acceleration along the plant [rad/s,
            rad/s²].
        lead: (N,) leading joint index; singular, saturated, dwell: (N,) flags (dwell: a fixed
            lead passed through a dwell, Sec. 2.6); step_time: (N,) [s].
        joint_names: joint names; meta: run settings (rate, hold, order, kp, kv, robot, ...).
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

    @property
    def max_position_error(self) -> float:
        """Max over sub-samples and points of |r_i - P_i| [m]."""
        return float(self.errors.max())

    @property
    def final_position_error(self) -> float:
        """max_i |r_i - P_i| at the last sample [m]."""
        return float(self.errors[-1].max())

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
            "max_position_error": self.max_position_error,
            "final_position_error": self.final_position_error,
            "max_joint_velocity": float(np.abs(self.sample_dq).max()),
            "max_joint_acceleration": float(np.abs(self.sample_ddq).max()),
            "singular_at_start": bool(self.singular[0]),
            "singular_steps": int(self.singular.sum()),
            "saturated_steps": int(self.saturated.sum()),
            "final_joint_angles_deg": np.rad2deg(self.q[-1]).tolist(),
            "lead_joint": self.joint_names[int(self.lead[-1])],
            "lead_switches": self.lead_switches(),
            "lead_dwells": [float(t) for t in self.times[:-1][self.dwell]],
            "steps": len(self.lead),
            "step_time_median_us": float(np.median(self.step_time) * 1e6),
        }

    def save(self, path: str | Path) -> Path:
        """Write the run as a compressed ``.npz`` file; return its path."""
        path = Path(path)
        data = {k: v for k, v in asdict(self).items() if k not in ("joint_names", "meta")}
        np.savez_compressed(
            path, **data, joint_names=np.array(self.joint_names), meta=np.array(repr(self.meta))
        )
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> Run:
        """Read a run written by :meth:`save`; a :class:`RunFileError` if missing or corrupt."""
        path = Path(path)
        if not path.is_file():
            raise RunFileError(f"run file not found: {str(path)!r}", str(path))
        try:
            with np.load(path, allow_pickle=False) as archive:
                fields = {k: archive[k] for k in archive.files}
            fields["joint_names"] = [str(n) for n in fields["joint_names"]]
            fields["meta"] = _literal(str(fields["meta"]))
            return cls(**fields)
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            raise RunFileError(f"run file {str(path)!r} is corrupt: {exc}", str(path)) from exc


def _literal(text: str) -> dict:
    import ast

    return ast.literal_eval(text)


def simulate(
    tracker: Tracker,
    q0,
    duration: float | None = None,
    rate: float = 90.0,
    hold: int = 2,
    dq0=None,
    substeps: int = 10,
) -> Run:
    """Run ``tracker`` in closed loop with the ideal servo plant from ``q0`` (DESIGN.md §5).

    Args:
        tracker: the tracker (its task sets the start time).
        q0: (nq,) start configuration, on the desired path.
        duration: run length [s]; default the task's whole timing domain.
        rate: feedback rate [Hz].
        hold: 2 (second-order hold, q⃛ ignored) or 3 (third-order hold).
        dq0: (nv,) initial measured velocity (default zero).
        substeps: error sub-samples per feedback interval (>= 1).
    """
    robot, task = tracker.robot, tracker.task
    if hold not in (2, 3):
        raise TaskError(f"hold {hold!r} is not supported", hold, [2, 3])
    if not (np.isfinite(rate) and rate > 0):
        raise TaskError(f"rate must be a positive number [Hz], got {rate!r}", rate)
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise TaskError(f"substeps must be an integer >= 1, got {substeps!r}", substeps)
    duration = task.timing.duration if duration is None else float(duration)
    if not (1.0 / rate <= duration <= task.timing.duration * (1 + 1e-9)):
        raise TaskError(
            f"duration must lie in [1/rate, {task.timing.duration:g}] s (the task's timing), "
            f"got {duration!r}",
            duration,
        )
    steps = int(round(duration * rate))
    h = 1.0 / rate
    q = robot.check_configuration(q0)
    dq = np.zeros(robot.nv) if dq0 is None else robot.check_velocity(dq0, "dq0")
    tracker.reset()
    if tracker.period is None:
        tracker.period = h
    nv, k_points = robot.nv, robot.num_points
    times = task.t_start + h * np.arange(steps + 1)
    qs, dqs = [q], [dq]
    commands = np.zeros((steps, 3, nv))
    lead = np.zeros(steps, dtype=int)
    singular = np.zeros(steps, dtype=bool)
    saturated = np.zeros(steps, dtype=bool)
    dwell = np.zeros(steps, dtype=bool)
    step_time = np.zeros(steps)
    taus = h * np.arange(1, substeps + 1) / substeps
    samples = [(times[0], q, dq, np.zeros(nv))]
    for k in range(steps):
        start = time.perf_counter()
        command = tracker.step(times[k], q, dq)
        step_time[k] = time.perf_counter() - start
        jerk = command.dddq if (hold == 3 and command.dddq is not None) else np.zeros(nv)
        commands[k] = command.dq, command.ddq, jerk
        lead[k], singular[k] = command.info.lead, command.info.singular
        saturated[k], dwell[k] = command.info.saturated, command.info.dwell
        for tau in taus:
            displacement = command.dq * tau + command.ddq * tau**2 / 2 + jerk * tau**3 / 6
            velocity = command.dq + command.ddq * tau + jerk * tau**2 / 2
            samples.append(
                (
                    times[k] + tau,
                    robot.integrate(q, displacement),
                    velocity,
                    command.ddq + jerk * tau,
                )
            )
        q, dq = samples[-1][1], samples[-1][2]
        qs.append(q)
        dqs.append(dq)
    sample_times = np.array([s[0] for s in samples])
    positions = np.array([robot.positions(s[1]) for s in samples])
    desired = np.array([task.positions(min(t, task.t_end)) for t in sample_times])
    sample_ddq = np.array([s[3] for s in samples])
    sample_ddq[0] = commands[0, 1] if steps else 0.0
    meta = {
        "rate": float(rate),
        "hold": hold,
        "order": tracker.order,
        "kp": tracker.kp,
        "kv": tracker.kv,
        "lead": robot.joint_names[tracker.lead],
        "locked": dict(robot.locked),
        "substeps": substeps,
        "urdf": str(robot.urdf_path) if robot.urdf_path else "",
        "tip": robot.tip,
        "points": robot.points.tolist(),
        "num_points": k_points,
    }
    return Run(
        times=times,
        q=np.array(qs),
        dq=np.array(dqs),
        commands=commands,
        sample_times=sample_times,
        positions=positions,
        desired=desired,
        errors=np.linalg.norm(positions - desired, axis=2),
        sample_dq=np.array([s[2] for s in samples]),
        sample_ddq=sample_ddq,
        lead=lead,
        singular=singular,
        saturated=saturated,
        dwell=dwell,
        step_time=step_time,
        joint_names=list(robot.joint_names),
        meta=meta,
    )
