"""One run of a spec, the same code in the serial loop and on every Dask worker.

:func:`run_one` is a pure function of the spec (task, settings, seed): it builds the task's
scenario once per process (:func:`functools.lru_cache` keyed by the task spec), a fresh tracker,
and runs :func:`~speedratio_pin.sim.simulate` on it. Its record is plain JSON values. Every outcome
is a record, never an exception:

- ``"succeeded"`` / ``"failed"``: the run's own status; ``reason`` says why it failed;
- ``"typed-error"``: a :class:`~speedratio_pin.SpeedRatioError` before or during the run
  (``reason`` is its type, e.g. ``GainsError``, ``JointRangeError``);
- ``"untyped-error"``: any other exception: a finding about the toolkit, with its type,
  message and the innermost frames of its traceback;
- ``"nan"``: a run whose logged states, commands or errors are not all finite.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import time
import traceback
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..control.feedback import Feedback, Stability
from ..control.tracker import Tracker
from ..exceptions import GainsError, SpeedRatioError, TaskError
from ..sim.simulate import simulate
from ..tolerances import TRACKING_TOLERANCE
from .specs import spec_key

__all__ = ["run_one", "run_many", "scenario", "SweepTracker", "TIMING_FIELDS"]

#: Record fields that measure the machine, not the run: left out when records are compared.
TIMING_FIELDS = ("wall_time", "step_time_median_us", "worker")


class SweepTracker(Tracker):
    """A :class:`~speedratio_pin.Tracker` that measures with noise and may run unstable gains.

    Args:
        *args, **kwargs: the tracker's own arguments.
        noise: std of zero-mean Gaussian noise added to every measured joint angle [rad]
            (drawn from ``numpy.random.default_rng(seed)``, restarted by :meth:`reset`).
        seed: the noise seed.
        gain_check: False runs gains that the tracker's loop check (:mod:`..feedback`) finds
            unstable at the period, so that the sweep measures what they do.
    """

    def __init__(self, *args, noise: float = 0.0, seed: int = 0, gain_check: bool = True,
                 **kwargs):  # fmt: skip
        self.noise, self.seed, self.gain_check = float(noise), int(seed), bool(gain_check)
        self._rng: np.random.Generator | None = None
        super().__init__(*args, **kwargs)

    def _loop_stability(self, period: float) -> Stability:
        """The tracker's loop check, passed with the gain check off (the gains are kept).

        Raises:
            GainsError: with the gain check on, gains that make the loop unstable at this period.
        """
        try:
            return super()._loop_stability(period)
        except GainsError:
            if self.gain_check:
                raise
            return self.feedback.stability(period, self._hold)

    def reset(self) -> None:
        """Forget the run, and restart the noise."""
        super().reset()
        self._rng = np.random.default_rng(self.seed) if self.noise > 0 else None

    def step(self, t: float, q, dq):
        """The command from the measured (q, q̇); q with noise when ``noise`` > 0."""
        if self._rng is not None:
            q = self.robot.integrate(
                self.robot.check_configuration(q), self._rng.normal(0.0, self.noise, self.robot.nv)
            )
        return super().step(t, q, dq)


@functools.lru_cache(maxsize=64)
def _cached(task_json: str):
    return _build(json.loads(task_json))


def scenario(task: dict):
    """The :class:`~speedratio_pin.sim.scenario.Scenario` of a task spec, built once a process."""
    return _cached(json.dumps(task, sort_keys=True))


def _build(task: dict):
    from ..taskfiles.taskfile import load_task_file, load_task_text

    kind = task.get("kind")
    if kind in ("lamina", "scenario"):  # {"kind": "lamina"}: the spec of older sweeps
        from ..sim import scenarios

        return scenarios.get(task.get("name", "lamina"))
    if kind == "file":
        path = Path(task["path"])
        digest = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None
        if task.get("sha256") and digest != task["sha256"]:
            raise TaskError(f"task file {str(path)!r} is missing or changed since the sweep was "
                            "planned (its SHA-256 differs)", str(path))  # fmt: skip
        return load_task_file(path)
    if kind == "toml":
        return load_task_text(task["text"], task.get("name", "task"))
    if kind == "random":
        return load_task_text(task_text(task), f"task{task['index']}")
    raise TaskError(
        f"unknown task kind {kind!r}", kind, ["lamina", "scenario", "file", "toml", "random"]
    )


def task_text(task: dict) -> str:
    """The task-file text of a ``"random"`` task spec (:mod:`.generate`)."""
    from .generate import random_task_text

    servo = json.dumps(task["servo"], sort_keys=True)
    return random_task_text(
        task["robot"], task["seed"], task["index"], task["shape"], task["start"], servo
    )


def _tracker(case, settings: dict, seed: int) -> SweepTracker:
    order = settings.get("order", settings.get("hold", getattr(case, "order", 2)))
    return SweepTracker(
        case.robot,
        case.task,
        lead=settings.get("lead", case.lead),
        order=order,
        kp=settings.get("kp", case.kp),
        kv=settings.get("kv", case.kv),
        feedback=settings.get("feedback", "reference"),
        limits=case.limits,
        period=1.0 / settings.get("rate", case.rate),
        noise=settings.get("noise", 0.0),
        seed=seed,
        gain_check=settings.get("gain_check", False),
    )


def predicted_radius(law: str, kp: float, kv: float, rate: float, hold: int) -> float:
    """Spectral radius of the error loop the tracker's own check computes (< 1: stable)."""
    feedback = Feedback(law, kp, kv)
    try:
        return feedback.for_period(1.0 / rate, hold).radius
    except GainsError:
        return feedback.stability(1.0 / rate, hold).radius


def _prediction(case, settings: dict) -> dict:
    """The loop the tracker's own check predicts (:meth:`Feedback.stability`)."""
    radius = predicted_radius(
        settings.get("feedback", "reference"),
        settings.get("kp", case.kp),
        settings.get("kv", case.kv),
        settings.get("rate", case.rate),
        settings.get("hold", getattr(case, "hold", 2)),
    )
    return {"spectral_radius": _finite(radius), "predicted_stable": bool(radius < 1)}


def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def _all_finite(run) -> bool:
    arrays = (run.q, run.dq, run.commands, run.errors, run.positions, run.path_errors)
    return all(bool(np.all(np.isfinite(a))) for a in arrays)


def reason_of(failure: str) -> str:
    """A short class of a run's failure message (the message itself is kept beside it)."""
    if not failure:
        return ""
    typed = re.match(r"(\w+Error) at t = ", failure)
    if typed:
        return typed.group(1)
    for pattern, reason in (
        (r"left the limits", "left the limits"),
        (r"> tolerance", "error above tolerance"),
        (r"behind the task", "ended behind the task"),
    ):
        if re.search(pattern, failure):
            return reason
    return failure.split(":")[0][:60]


def _outcome(run) -> dict:
    summary = run.summary()
    status, reason = summary["status"], reason_of(run.failure)
    if run.error is not None:
        status = "typed-error"
    if not _all_finite(run):
        status, reason = "nan", "non-finite values in the run"
    keys = ("max_position_error", "max_path_error", "final_position_error", "max_delay",
            "max_joint_velocity", "max_joint_acceleration", "step_time_median_us")  # fmt: skip
    record = {k: _finite(summary[k]) for k in keys}
    record.update(
        status=status,
        reason=reason,
        error_type=type(run.error).__name__ if run.error is not None else "",
        message=run.failure[:300],
        steps=summary["steps"],
        singular_at_start=summary["singular_at_start"],
        singular_steps=summary["singular_steps"],
        saturated_steps=summary["saturated_steps"],
        lead_switches=len(summary["lead_switches"]),
        lead_dwells=len(summary["lead_dwells"]),
        limit_violations=summary["limit_violations"],
    )
    return record


def _error_record(exc: BaseException, typed: bool) -> dict:
    record: dict[str, Any] = {
              "status": "typed-error" if typed else "untyped-error", "reason": type(exc).__name__,
              "error_type": type(exc).__name__, "message": str(exc)[:300]}  # fmt: skip
    if not typed:
        frames = traceback.extract_tb(exc.__traceback__)[-4:]
        record["traceback"] = [f"{Path(f.filename).name}:{f.lineno} {f.name}" for f in frames]
    return record


def run_one(spec: dict) -> dict:
    """The record of one run (module docstring); never raises for a run's own outcome."""
    start = time.perf_counter()
    settings, seed = spec["settings"], spec["seed"]
    record = {"key": spec_key(spec), **spec}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if spec["task"].get("kind") == "random":
                record["task_file"] = task_text(spec["task"])
            case = scenario(spec["task"])
            record.update(_prediction(case, settings))
            tracker = _tracker(case, settings, seed)
            run = simulate(
                tracker,
                case.q0,
                case.duration,
                rate=settings.get("rate", case.rate),
                hold=settings.get("hold", getattr(case, "hold", 2)),
                tolerance=settings.get("tolerance", TRACKING_TOLERANCE),
            )
            record.update(_outcome(run))
        except SpeedRatioError as exc:
            record.update(_error_record(exc, typed=True))
        except Exception as exc:  # noqa: BLE001 - an untyped error is a finding, recorded
            record.update(_error_record(exc, typed=False))
    counts: dict[str, int] = {}
    for warning in caught:
        name = warning.category.__name__
        counts[name] = counts.get(name, 0) + 1
    record["warnings"] = counts
    record["wall_time"] = time.perf_counter() - start
    record["worker"] = os.getpid()
    return record


def run_many(specs: list[dict]) -> list[dict]:
    """The records of a chunk of specs, in order (one Dask task per chunk)."""
    return [run_one(spec) for spec in specs]
