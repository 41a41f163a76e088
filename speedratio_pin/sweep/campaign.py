"""Robustness campaigns: random tasks on registry robots or URDFs, and their report.

:func:`plan` makes one small spec per random task (robot, seed, index, shape, start, servo);
the worker generates the task file from it (:mod:`.generate`) and runs it through the
task-file loader with the file's own servo settings, the tracker's default feedback law and its
gain check, exactly as ``speedratio-pin track --task FILE --order O --hold H`` does.

:func:`summarize` counts the records by robot and status (succeeded, failed by reason,
typed errors by type, untyped errors and NaN apart); :func:`write_report` adds the error
histograms and the worst cases, each as a task file that reproduces it.
"""

from __future__ import annotations

import collections
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..tolerances import TRACKING_TOLERANCE
from .generate import combinations
from .specs import make_spec

__all__ = ["plan", "summarize", "counts_table", "write_report", "STATUSES"]

#: Record statuses, in the order of the tables.
STATUSES = ("succeeded", "failed", "typed-error", "untyped-error", "nan")


def plan(robots, tasks: int, seed: int = 0, shapes=("line", "screw", "waypoints"),
         starts=("regular", "singular"), servo: dict | None = None,
         tolerance: float | None = None) -> list[dict]:  # fmt: skip
    """``tasks`` random-task specs per robot, cycling through the (shape, start) kinds.

    Args:
        robots: registry names or URDF paths (made absolute here).
        tasks: tasks per robot.
        seed: the campaign seed: the same seed gives the same tasks.
        shapes: path shapes (:data:`.generate.SHAPES`).
        starts: "regular" and/or "singular" (:data:`.generate.STARTS`).
        servo: rate [Hz], hold, order, kp, kv, lead, velocity (None: the URDF's), acceleration.
        tolerance: tracking tolerance of a run's status [m] (default
            :data:`~speedratio_pin.tolerances.TRACKING_TOLERANCE`).
    """
    servo = {"rate": 100.0, "hold": 2, "order": 2, "kp": 250.0, "kv": 70.0,
             "acceleration": 15.0, **(servo or {})}  # fmt: skip
    kinds = combinations(shapes, starts)
    settings: dict[str, Any] = {"gain_check": True}
    if tolerance is not None:
        settings["tolerance"] = tolerance
    specs = []
    for robot in robots:
        name = robot if robot.endswith((".urdf", ".xml")) is False else str(Path(robot).resolve())
        for index in range(tasks):
            shape, start = kinds[index % len(kinds)]
            task = {"kind": "random", "robot": name, "seed": int(seed), "index": index,
                    "shape": shape, "start": start, "servo": servo}  # fmt: skip
            specs.append(make_spec(task, settings, seed))
    return specs


def _label(record: dict) -> str:
    status = record["status"]
    if status in ("failed", "typed-error", "untyped-error"):
        return f"{status}: {record.get('reason') or '(no reason)'}"
    return status


def summarize(records: list[dict]) -> dict:
    """Counts by robot: per status, per failure reason, and per task kind."""
    out: dict = {}
    for record in records:
        task = record["task"]
        robot = Path(task["robot"]).name if "/" in task["robot"] else task["robot"]
        entry = out.setdefault(robot, {"runs": 0, "status": collections.Counter(),
                                       "reasons": collections.Counter(),
                                       "kinds": collections.Counter()})  # fmt: skip
        entry["runs"] += 1
        entry["status"][record["status"]] += 1
        if record["status"] != "succeeded":
            entry["reasons"][_label(record)] += 1
        kind = f"{task['shape']}/{task['start']}"
        entry["kinds"][(kind, record["status"] == "succeeded")] += 1
    return out


def counts_table(records: list[dict]) -> str:
    """Markdown tables: runs per status for each robot, then the failures by reason."""
    summary = summarize(records)
    robots = sorted(summary)
    lines = ["| robot | runs | " + " | ".join(STATUSES) + " |",
             "|---|---:|" + "---:|" * len(STATUSES)]  # fmt: skip
    total: collections.Counter[str] = collections.Counter()
    for robot in robots:
        entry = summary[robot]
        total.update(entry["status"])
        total["runs"] += entry["runs"]
        cells = " | ".join(str(entry["status"][s]) for s in STATUSES)
        lines.append(f"| {robot} | {entry['runs']} | {cells} |")
    cells = " | ".join(f"**{total[s]}**" for s in STATUSES)
    lines.append(f"| **all** | **{total['runs']}** | {cells} |")
    reasons = sorted({r for e in summary.values() for r in e["reasons"]})
    if reasons:
        lines += ["", "| outcome: reason | " + " | ".join(robots) + " |",
                  "|---|" + "---:|" * len(robots)]  # fmt: skip
        for reason in reasons:
            cells = " | ".join(str(summary[r]["reasons"][reason]) for r in robots)
            lines.append(f"| {reason} | {cells} |")
    kinds = sorted({k for e in summary.values() for k, _ in e["kinds"]})
    lines += ["", "| task kind: succeeded / runs | " + " | ".join(robots) + " |",
              "|---|" + "---:|" * len(robots)]  # fmt: skip
    for kind in kinds:
        row = []
        for robot in robots:
            counter = summary[robot]["kinds"]
            ok, runs = counter[(kind, True)], counter[(kind, True)] + counter[(kind, False)]
            row.append(f"{ok} / {runs}")
        lines.append(f"| {kind} | {' | '.join(row)} |")
    return "\n".join(lines)


def _error(record: dict) -> float:
    value = record.get("max_position_error")
    return value if isinstance(value, float) and math.isfinite(value) else math.nan


_COLORS = {"succeeded": "tab:green", "failed": "tab:red", "typed-error": "tab:orange",
           "untyped-error": "tab:purple", "nan": "tab:gray"}  # fmt: skip


def _legend_label(status: str, runs: list[dict], drawn: int) -> str:
    """``status (runs)``, and how many are not drawn and why (an error before the run...)."""
    left = len(runs) - drawn
    if not left:
        return f"{status} ({len(runs)})"
    before = sum("steps" not in r for r in runs)  # raised before the run: no error measured
    why = [f"{before} before the run"] if before else []
    why += [f"{left - before} non-finite"] if left - before else []
    return f"{status} ({len(runs)}; {', '.join(why)}, not drawn)"


def _tolerances(records: list[dict]) -> list[float]:
    return sorted({r["settings"].get("tolerance", TRACKING_TOLERANCE) for r in records})


def histograms(records: list[dict], path: Path) -> Path:
    """One histogram of log10 max position error per robot; the legend counts every run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    summary = sorted(summarize(records))
    fig, axes = plt.subplots(1, len(summary), figsize=(4.2 * len(summary), 4.0), squeeze=False,
                             layout="constrained")  # fmt: skip
    bins = np.linspace(-9, 1, 41)
    for ax, robot in zip(axes[0], summary):
        for status, color in _COLORS.items():
            runs = [r for r in records if _robot_label(r) == robot and r["status"] == status]
            errors = [e for e in map(_error, runs) if math.isfinite(e)]
            if runs:
                ax.hist(np.log10(np.clip(errors, 1e-9, 10)), bins=bins, color=color, alpha=0.7,
                        label=_legend_label(status, runs, len(errors)))  # fmt: skip
        for tolerance in _tolerances(records):
            ax.axvline(math.log10(tolerance), color="k", lw=0.8, ls="--",
                       label=f"tolerance {tolerance:g} m")  # fmt: skip
        ax.set(title=robot, xlabel="log10 max position error [m]", ylabel="runs")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _robot_label(record: dict) -> str:
    robot = record["task"]["robot"]
    return Path(robot).name if "/" in robot else robot


def _path_error(record: dict) -> float:
    value = record.get("max_path_error")
    return value if isinstance(value, float) and math.isfinite(value) else math.nan


def _worst(records: list[dict], count: int) -> list[dict]:
    """The largest trajectory and path errors, then one case of every other outcome and start."""
    chosen: dict[str, dict] = {}
    for measure in (_error, _path_error):
        ran = sorted((r for r in records if math.isfinite(measure(r))), key=measure, reverse=True)
        chosen.update((r["key"], r) for r in ran[:count])
    labels = {(_label(c), c["task"]["start"]) for c in chosen.values()}
    for record in records:
        label = (_label(record), record["task"]["start"])
        if record["status"] != "succeeded" and label not in labels:
            chosen[record["key"]] = record
            labels.add(label)
    return list(chosen.values())


def _case_file(record: dict) -> str:
    task, settings = record["task"], record["settings"]
    command = (f"speedratio-pin track --task THIS.toml --order {task['servo']['order']} "
               f"--hold {task['servo']['hold']}")  # fmt: skip
    lines = [
        f"# worst case {record['key']}: {record['status']}"
        + (f" ({record['reason']})" if record.get("reason") else ""),
        f"# max position error {record.get('max_position_error')!r} m, path error "
        f"{record.get('max_path_error')!r} m, tolerance "
        f"{settings.get('tolerance', TRACKING_TOLERANCE)} m",
        f"# message: {record.get('message', '')}",
        f"# reproduce: {command}",
        "#   or: python -m speedratio_pin.sweep campaign --replay THIS.toml",
    ]
    return "\n".join(lines) + "\n" + record["task_file"]


def write_report(records: list[dict], folder: str | Path, worst: int = 10) -> dict:
    """counts.md, errors.png (histograms) and worst/*.toml in ``folder``; their paths."""
    folder = Path(folder)
    (folder / "worst").mkdir(parents=True, exist_ok=True)
    table = counts_table(records)
    (folder / "counts.md").write_text(table + "\n", encoding="utf-8")
    worst_files: list[Path] = []
    written = {"counts": folder / "counts.md", "histograms": histograms(records,
               folder / "errors.png"), "worst": worst_files}  # fmt: skip
    for rank, record in enumerate(_worst(records, worst)):
        if "task_file" not in record:
            continue
        name = f"{rank:02d}_{_robot_label(record).replace('.urdf', '')}_{record['key']}.toml"
        path = folder / "worst" / name
        path.write_text(_case_file(record), encoding="utf-8")
        worst_files.append(path)
    (folder / "summary.json").write_text(
        json.dumps({r: {"runs": e["runs"], "status": dict(e["status"]),
                        "reasons": dict(e["reasons"])} for r, e in summarize(records).items()},
                   indent=1), encoding="utf-8")  # fmt: skip
    return written
