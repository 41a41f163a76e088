"""The log of one simulated run (:func:`~.simulate.simulate`) and its figures.

A run says whether it succeeded (:attr:`Run.status`): it fails when its error passes the
tracking tolerance, when it ends behind the task or off its final pose, when the plant's motion
leaves a limit, or when the tracker raised a typed error mid-run (kept in ``Run.failure``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..tolerances import TRACKING_TOLERANCE
from .runfile import RunFile

__all__ = ["Run", "TOLERANCE"]

#: Default tracking tolerance of a run [m].
TOLERANCE = TRACKING_TOLERANCE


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
        step_status: (N,) what each step did (``StepInfo.status``: "exact", "time-scaled",
            "singular", "degraded", "recovering", "stopped"; "" in a run file without them).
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
    step_status: np.ndarray | None = None
    #: the typed error that ended the run, None if none (not saved to run files)
    error: Exception | None = field(default=None, repr=False, compare=False,
                                    metadata={"saved": False})  # fmt: skip

    def __post_init__(self):
        if self.path_errors is None:  # a run logged without them: no better figure known
            self.path_errors = self.errors.max(axis=1) if self.errors.size else self.errors[:, 0]
        if self.task_time is None:
            self.task_time = np.asarray(self.times[:-1], dtype=float)
        if self.delay is None:
            self.delay = np.zeros(len(self.lead))
        if self.step_status is None:
            self.step_status = np.full(len(self.lead), "", dtype="<U11")

    def status_counts(self) -> dict[str, int]:
        """How many steps did what (:attr:`step_status`), in the order of the first step of each."""
        values, first, counts = np.unique(
            np.asarray(self.step_status), return_index=True, return_counts=True
        )
        return {str(values[i]): int(counts[i]) for i in np.argsort(first)}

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
        errors = self.path_errors
        return float(errors.max()) if errors is not None and errors.size else float("nan")

    @property
    def max_delay(self) -> float:
        """Largest lag t - τ behind the task's timing [s] (time scaling by the limits)."""
        delay = self.delay
        return float(delay.max()) if delay is not None and delay.size else 0.0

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
            "status_steps": self.status_counts(),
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
