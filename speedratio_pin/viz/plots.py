"""Figures of a run: the paper's Fig. 3 (position errors) and Fig. 4 (joint velocities).

Each figure's title names the robot, the task, the feedback rate, the gains and the lead. Both
mark the singular steps (the singular start, where the robot leaves with the joint rates of
Eqs. 32-33), lead switches and dwells of a fixed lead. The joint-rate figure draws the velocity
and acceleration limits as dashed lines. The names come from ``run.meta`` ("robot", "task",
"limits", as the CLI stores them) or from the keyword arguments.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np

from ..sim.simulate import Run
from ..tolerances import TINY

__all__ = [
    "plot_position_error",
    "plot_joint_velocities",
    "write_plots",
    "run_names",
    "run_title",
]

#: Colors (Okabe-Ito, readable with color-blindness), line styles and markers per curve.
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
POINT_STYLES = (("-", 2.6, "o"), ("--", 1.8, "s"), (":", 2.2, "^"))
JOINT_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def run_names(run: Run, robot: str | None = None, task: str | None = None) -> tuple[str, str]:
    """(robot, task) names of a run: the arguments, else ``run.meta``, else the URDF's stem."""
    meta = run.meta
    robot = robot or meta.get("robot") or Path(str(meta.get("urdf") or "robot")).stem
    duration = float(run.times[-1] - run.times[0]) if len(run.times) else 0.0
    return str(robot), str(task or meta.get("task") or f"{duration:.3g} s run")


def run_title(run: Run, robot: str | None = None, task: str | None = None) -> str:
    """The title line of a run's figures and replay: robot, task, rate, gains, lead."""
    robot, task = run_names(run, robot, task)
    meta = run.meta
    leads = [run.joint_names[int(run.lead[0])]] + [s["to"] for s in run.lead_switches()]
    lead = " -> ".join(leads) if len(leads) <= 4 else f"{leads[0]} -> ... ({len(leads) - 1})"
    settings = []
    if "rate" in meta:
        settings.append(f"{meta['rate']:g} Hz")
    if "kp" in meta and "kv" in meta:
        settings.append(f"k_p {meta['kp']:g} 1/s², k_v {meta['kv']:g} 1/s")
    if "order" in meta:
        settings.append(f"order {meta['order']}")
    text = ", ".join(settings)
    return f"{robot}, {task}: " + (f"{text}; " if text else "") + f"lead {lead}"


def _title(what: str, run: Run, robot: str | None, task: str | None) -> str:
    line = run_title(run, robot, task)
    lines = [line] if len(line) <= 88 else line.split("; ", 1)
    return "\n".join([what, *(textwrap.fill(part, 88) for part in lines)])


def _mark_events(ax, run: Run, label_start: bool = True) -> None:
    """Singular steps (shaded; the singular start labelled), lead switches and dwells."""
    h = float(run.times[1] - run.times[0]) if len(run.times) > 1 else 0.0
    singular = np.flatnonzero(run.singular)
    for k, i in enumerate(singular):
        label = "singular configuration" if k == 0 else None
        ax.axvspan(run.times[i], run.times[i] + h, color="0.55", alpha=0.35, lw=0, label=label)
    if label_start and len(run.singular) and run.singular[0]:
        ax.annotate(
            "singular start\n(Eqs. 32-33)",
            xy=(run.times[0], 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(6, -6),
            textcoords="offset points",
            va="top",
            fontsize="small",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.6", "alpha": 0.9},
        )
    events = [(s["t"], f"lead -> {s['to']}") for s in run.lead_switches()]
    events += [
        (float(run.times[k]), f"{run.joint_names[int(run.lead[k])]} dwells")
        for k in np.flatnonzero(run.dwell)
    ]
    for t, text in events:
        ax.axvline(t, color="0.35", ls=(0, (1, 2)), lw=1.0)
        ax.annotate(
            text,
            xy=(t, 0.98),
            xycoords=("data", "axes fraction"),
            xytext=(3, 0),
            textcoords="offset points",
            rotation=90,
            va="top",
            fontsize="x-small",
            color="0.3",
            bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.75},
        )


def plot_position_error(
    run: Run, path: str | Path, robot: str | None = None, task: str | None = None
) -> Path:
    """Each control point's |r_i - P_i| against time (Fig. 3), log scale."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.4), dpi=120)
    worst = max(run.max_position_error, TINY)
    every = max(len(run.sample_times) // 12, 1)
    for i in range(run.errors.shape[1]):
        style, width, marker = POINT_STYLES[i % len(POINT_STYLES)]
        ax.semilogy(
            run.sample_times,
            np.maximum(run.errors[:, i], worst * 1e-6),
            color=COLORS[i % len(COLORS)],
            ls=style,
            lw=width,
            marker=marker,
            markevery=(i * every // 3, every),
            ms=5,
            mfc="none",
            label=f"point {i + 1}",
        )
    ax.axhline(worst, color="0.2", lw=0.8, ls="-.", label=f"max {worst:.2g}")
    _mark_events(ax, run)
    ax.set_ylim(worst * 1e-4, worst * 3)
    ax.set(
        xlabel="time [s]",
        ylabel="position error |r_i - P_i| [m]",
        title=_title("Position error", run, robot, task),
    )
    ax.title.set_fontsize("medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def _limits(run: Run, limits, kind: str) -> np.ndarray:
    """(nv,) limits [rad/s or rad/s²] from ``limits`` (a Limits) or ``run.meta``; inf: none."""
    nv = len(run.joint_names)
    if limits is not None:
        value = getattr(limits, kind)
    else:
        value = (run.meta.get("limits") or {}).get(kind)
    if value is None:
        return np.full(nv, np.inf)
    value = np.asarray(
        [np.inf if v is None else v for v in np.atleast_1d(np.asarray(value, dtype=object))],
        dtype=float,
    )
    return np.broadcast_to(value, nv).copy()


def _draw_limits(ax, limit: np.ndarray, peak: float, unit: str, names) -> None:
    """Dashed ±limit lines; the axis keeps the data readable, a note says if they are off it."""
    finite = limit[np.isfinite(limit)]
    if not len(finite):
        ax.text(
            0.99,
            0.98,
            "no limits",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize="small",
            color="0.3",
        )
        ax.set_ylim(-1.12 * peak, 1.12 * peak)
        return
    shown = finite[finite <= 5 * peak] if peak > 0 else finite
    dashes = ["--", (0, (6, 2, 1, 2)), (0, (2, 2)), (0, (8, 3))]
    for k, value in enumerate(np.unique(finite)):
        prefix = os.path.commonprefix(list(names)) if len(names) > 1 else ""
        joints = [n[len(prefix) :] for n, v in zip(names, limit) if v == value]
        which = "" if len(joints) == len(names) else f" ({prefix}{', '.join(joints)})"
        style = {"color": "0.15", "ls": dashes[k % len(dashes)], "lw": 1.3}
        ax.axhline(value, label=f"limit ±{value:.3g} {unit}{which}", **style)
        ax.axhline(-value, **style)
    top = max(1.12 * peak, 1.06 * shown.max()) if len(shown) else 1.12 * peak
    ax.set_ylim(-top, top)
    if len(shown) < len(finite):
        ax.text(
            0.99,
            0.98,
            f"limit ±{finite.max():.3g} {unit}: off this scale (peak {peak:.3g})",
            transform=ax.transAxes,
            ha="right",
            va="top",
            fontsize="small",
            color="0.2",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.6", "alpha": 0.9},
        )


def _plot_joint_curves(ax, run: Run, values: np.ndarray, every: int) -> None:
    """One curve per joint of ``values`` (samples x joints), markers every ``every`` samples."""
    for j, name in enumerate(run.joint_names):
        ax.plot(
            run.sample_times,
            values[:, j],
            color=COLORS[j % len(COLORS)],
            lw=1.6,
            marker=JOINT_MARKERS[j % len(JOINT_MARKERS)],
            markevery=(j * every // max(len(run.joint_names), 1), every),
            ms=5,
            mfc="none",
            label=name,
        )


def _legends_beside(axes, joint_names) -> None:
    """Legends right of the axes; the joints are listed in the first one only."""
    for k, ax in enumerate(axes):  # beside the axes, so that no curve hides behind a legend
        handles, labels = ax.get_legend_handles_labels()
        keep = [i for i, label in enumerate(labels) if k == 0 or label not in joint_names]
        ax.legend(
            [handles[i] for i in keep],
            [labels[i] for i in keep],
            fontsize="x-small",
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
        )


def plot_joint_velocities(
    run: Run,
    path: str | Path,
    robot: str | None = None,
    task: str | None = None,
    limits=None,
) -> Path:
    """Joint velocities (Fig. 4) and accelerations against time, limits dashed.

    Args:
        run: the run.
        path: the PNG to write.
        robot: robot name for the title (default from ``run.meta``).
        task: task name for the title (default from ``run.meta``).
        limits: a :class:`~speedratio_pin.control.limits.Limits` (default ``run.meta["limits"]``).
    """
    plt = _pyplot()
    fig, axes = plt.subplots(
        2, 1, figsize=(10, 6.6), dpi=120, sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    every = max(len(run.sample_times) // 10, 1)
    for ax, values, kind, unit in (
        (axes[0], run.sample_dq, "velocity", "rad/s"),
        (axes[1], run.sample_ddq, "acceleration", "rad/s²"),
    ):
        _plot_joint_curves(ax, run, values, every)
        peak = float(np.abs(values).max()) if values.size else 0.0
        _draw_limits(ax, _limits(run, limits, kind), max(peak, 1e-12), unit, run.joint_names)
        _mark_events(ax, run, label_start=kind == "velocity")
        ax.set_ylabel(f"joint {kind} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(
        _title("Joint velocities and accelerations", run, robot, task), fontsize="medium"
    )
    axes[1].set_xlabel("time [s]")
    _legends_beside(axes, run.joint_names)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def write_plots(
    run: Run, directory: str | Path, robot: str | None = None, task: str | None = None, limits=None
) -> list[Path]:
    """Write ``position_error.png`` and ``joint_velocities.png`` into ``directory``."""
    directory = Path(directory)
    return [
        plot_position_error(run, directory / "position_error.png", robot, task),
        plot_joint_velocities(run, directory / "joint_velocities.png", robot, task, limits),
    ]
