"""Accuracy against peers: every method, tuned by a sweep, on the same scene and servo.

Each servo (:data:`plant.SERVOS`: velocity, position, acceleration, dynamic) is its own table;
every method runs on it with the command that servo takes.

Families and their sweeps (best = reached the end, then smallest max position error):

- ours order 2 (hold 2) and ours order 3 (hold 3): no tuning, the scene's k_p, k_v;
- DLS rate: λ on a log grid × feedback gain k as fractions of the feedback rate;
- KDL pinv: gain k only (eps = 1e-5 is KDL's);
- DLS accel: λ on the log grid, the scene's k_p, k_v;
- pink: Tikhonov damping on a log grid (skipped with a note when pink is missing).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from methods import (
    DelayCompensated,
    KdlPinv,
    PinkIK,
    ResolvedAccelerationDLS,
    ResolvedRateDLS,
    SpeedRatio,
    pink_available,
)
from plant import ACCELERATION, Result, Servo, path_errors, run
from scenes import Scene

__all__ = ["sweep_grids", "candidates", "evaluate", "plot"]


def sweep_grids(quick: bool) -> dict[str, np.ndarray]:
    """Damping [m] and gain grids (gains as fractions of the feedback rate [1/s])."""
    if quick:
        return {
            "lambda": np.logspace(-5, -1, 5),
            "gain_fraction": np.array([0.25, 0.5, 1.0]),
            "pink_damping": np.logspace(-10, -2, 5),
        }
    return {
        "lambda": np.logspace(-6, 0, 13),
        "gain_fraction": np.array([0.02, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0]),
        "pink_damping": np.logspace(-12, -1, 12),
    }


def candidates(
    scene: Scene, quick: bool, servo: Servo = ACCELERATION
) -> tuple[dict[str, list[Callable]], list[str]]:
    """Method factories per family for ``servo``, and notes on families left out."""
    grid = sweep_grids(quick)
    gains = grid["gain_fraction"] * scene.rate
    families: dict[str, list[Callable]] = {
        "ours order 2": [lambda: SpeedRatio(scene, 2, servo)],
        "ours order 3": [lambda: SpeedRatio(scene, 3, servo)],
        "DLS rate": [
            (lambda lam=lam, k=k: ResolvedRateDLS(scene, lam, k, servo))
            for lam in grid["lambda"]
            for k in gains
        ],
        "KDL pinv": [(lambda k=k: KdlPinv(scene, k, servo=servo)) for k in gains],
        "DLS accel": [
            (lambda lam=lam: ResolvedAccelerationDLS(scene, lam, servo))
            for lam in grid["lambda"]
        ],
    }
    notes = []
    missing = pink_available()
    if missing is None:
        families["pink"] = [
            (lambda d=d: PinkIK(scene, d, servo=servo)) for d in grid["pink_damping"]
        ]
    else:
        notes.append(f"pink skipped: {missing}")
    return families, notes


def _run_noting_warnings(method, scene: Scene, servo: Servo) -> tuple[Result, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run(method, scene, servo)
    messages = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return result, messages


def evaluate(scene: Scene, quick: bool, tick=None, servo: Servo = ACCELERATION) -> dict:
    """Run every candidate on ``servo``; the best per family, its path error, the sweeps."""
    families, notes = candidates(scene, quick, servo)
    best: dict[str, Result] = {}
    sweeps: dict[str, list[dict]] = {}
    family_notes: dict[str, list[str]] = {}
    for family, factories in families.items():
        tried = []
        for factory in factories:
            method = factory()
            if servo.delay and family not in ("ours order 2", "ours order 3"):
                method = DelayCompensated(method, scene.robot, servo.delay, 1.0 / scene.rate)
            result, messages = _run_noting_warnings(method, scene, servo)
            tried.append((result, messages))
            if tick:
                tick()
        chosen, messages = min(tried, key=lambda rm: (not rm[0].reached, rm[0].max_error))
        notes += _edge_notes(family, chosen.params, [r.params for r, _ in tried])
        chosen.path = path_errors(scene.task, chosen.positions)
        best[family] = chosen
        family_notes[family] = messages
        sweeps[family] = [
            {**r.params, "max_position_error": _finite(r.max_error), "reached": r.reached}
            for r, _ in tried
        ]
    summaries = {}
    for family, result in best.items():
        summary = result.summary() | _limit_use(result, scene)
        summary["warnings"] = family_notes[family]
        summaries[family] = summary
    return {
        "scene": scene.name,
        "servo": servo.name,
        "delay_samples": servo.delay,
        "lag_periods": servo.lag_periods,
        "description": scene.description,
        "rate": scene.rate,
        "kp": scene.kp,
        "kv": scene.kv,
        "limits": {
            "velocity": np.atleast_1d(scene.limits.velocity).tolist(),
            "acceleration": np.atleast_1d(scene.limits.acceleration).tolist(),
        },
        "best": summaries,
        "sweeps": sweeps,
        "notes": notes,
        "_results": best,
    }


def _limit_use(result: Result, scene: Scene) -> dict:
    """Peak |q̇_j| / v_max,j and |q̈_j| / a_max,j along the held polynomials (> 1: over)."""
    nv = scene.robot.nv
    vmax = np.broadcast_to(np.asarray(scene.limits.velocity, float), nv)
    amax = np.broadcast_to(np.asarray(scene.limits.acceleration, float), nv)
    return {
        "max_velocity_over_limit": float(np.max(np.abs(result.dq) / vmax)),
        "max_acceleration_over_limit": float(np.max(np.abs(result.ddq) / amax)),
    }


def _edge_notes(family: str, best: dict, tried: list[dict]) -> list[str]:
    """Say when the best setting sits at the end of its sweep (a wider grid may do better)."""
    notes = []
    for key in ("lambda", "k", "damping"):
        values = sorted({p[key] for p in tried if key in p})
        if len(values) > 1 and best.get(key) in (values[0], values[-1]):
            notes.append(f"{family}: best {key}={best[key]:.3g} is at the end of the sweep")
    return notes


def _finite(x: float) -> float | None:
    return x if np.isfinite(x) else None


def count(scene: Scene, quick: bool) -> int:
    """Number of closed-loop runs ``evaluate`` makes per servo (for the progress bar)."""
    families, _ = candidates(scene, quick)
    return sum(len(f) for f in families.values())


def _label(family: str, params: dict) -> str:
    shown = {k: v for k, v in params.items() if k not in ("solver", "eps", "kp", "kv")}
    if not shown:
        return family
    return family + " (" + ", ".join(f"{k}={v:.3g}" for k, v in shown.items()) + ")"


def plot(scene: Scene, evaluations: dict, out_dir: Path) -> Path:
    """Position error vs time of every family's best run, one panel per servo, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        len(evaluations), 1, figsize=(8, 3.2 * len(evaluations)), constrained_layout=True,
        squeeze=False, sharex=True,
    )  # fmt: skip
    for ax, (servo, evaluation) in zip(axes[:, 0], evaluations.items()):
        for family, result in evaluation["_results"].items():
            failed = "" if result.failure is None else " [failed]"
            label = _label(family, result.params) + failed
            ax.semilogy(result.times, np.maximum(result.errors, 1e-12), label=label, lw=1.2)
        ax.set_ylabel("max position error [m]")
        ax.set_title(f"{servo} servo" + _servo_note(evaluation), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{scene.name}, {scene.rate:g} Hz: {scene.description}", fontsize=10)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{scene.name}_error.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _servo_note(evaluation: dict) -> str:
    notes = []
    if evaluation.get("lag_periods"):
        notes.append(f"first-order lag {evaluation['lag_periods']:g} periods")
    if evaluation.get("delay_samples"):
        notes.append(f"measurement delay {evaluation['delay_samples']} sample")
    return f" ({', '.join(notes)})" if notes else ""
