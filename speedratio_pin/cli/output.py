"""What a command-line run prints and writes: the summary table, its notes, the output files.

:func:`report` completes a run's log and summary with the command's settings, writes the
plots, run log, replay and summary files asked for (``--out``, ``--html``) and prints the
summary as a table or, with ``--json``, as one JSON object.
"""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np

from ..exceptions import ModelError
from .text import ERROR_DEFINITION

__all__ = ["report", "robot_label", "summary_lines"]


def robot_label(robot) -> str:
    """The known name of the robot's URDF (ur5, sixr, ...), else the URDF file's stem."""
    from ..model import named_robots

    path = Path(robot.urdf_path or "robot")
    for name in named_robots.names():
        try:
            if named_robots.urdf_path(name).resolve() == path.resolve():
                return name
        except ModelError:  # pragma: no cover - example-robot-data missing
            continue
    return path.stem


def _rows(summary: dict) -> list[tuple[str, str]]:
    lead = summary["lead_joint"]
    first = summary["first_lead_joint"]
    switches = len(summary["lead_switches"])
    if summary["lead"] != "auto":
        how = "fixed"
    elif switches:
        how = f"auto, from {first}"
    else:
        how = "auto, no switch"
    violations = sum(summary["limit_violations"].values())
    return [
        ("status", summary["status"]),
        ("robot", summary["robot"]),
        ("task", summary["task"]),
        (
            "rate [Hz], kp [1/s^2], kv [1/s]",
            f"{summary['rate']:g}, {summary['kp']:g}, {summary['kv']:g}",
        ),
        ("max position error", f"{summary['max_position_error']:.3g}"),
        ("max path error", f"{summary['max_path_error']:.3g}"),
        ("final position error", f"{summary['final_position_error']:.3g}"),
        ("max delay [s]", f"{summary['max_delay']:.3g}"),
        ("samples outside the limits", str(violations)),
        ("max joint velocity [rad/s]", f"{summary['max_joint_velocity']:.3g}"),
        ("max joint acceleration [rad/s^2]", f"{summary['max_joint_acceleration']:.3g}"),
        ("singular at start", str(summary["singular_at_start"])),
        ("final lead joint", f"{lead} ({how})"),
        ("steps", str(summary["steps"])),
        ("median step time [us]", f"{summary['step_time_median_us']:.0f}"),
        (
            "final joint angles [deg]",
            " ".join(f"{a:.2f}" for a in summary["final_joint_angles_deg"]),
        ),
    ]


def summary_lines(summary: dict, dwell_note: str = "") -> list[str]:
    """The summary table and its notes, as printed and as written to summary.txt."""
    rows = _rows(summary)
    width = max(len(name) for name, _ in rows)
    table = [f"{name:<{width}}  {value}" for name, value in rows]
    lines = [f"failed: {summary['failure']}"] if summary["failure"] else []
    for switch in summary["lead_switches"]:
        lines.append(f"lead switch at t = {switch['t']:.3f} s: {switch['from']} -> {switch['to']}")
    for t in summary["lead_dwells"]:
        lines.append(
            f"note: the fixed lead {summary['lead_joint']} dwells at t = {t:.3f} s (Sec. 2.6): "
            f"its velocity changes sign, so the speed ratios d(theta)/d({summary['lead_joint']})"
            " peak there while the joint rates stay finite; the errors above include that "
            "instant."
        )
    if summary["lead_dwells"] and dwell_note:
        lines.append(dwell_note)
    lines.append(
        "position error: the largest |r_i - P_i| over the control points and over 10 "
        "sub-samples of every feedback interval."
    )
    return table + [_wrap(line) for line in lines]


def _wrap(line: str) -> str:
    """``line`` filled to 79 columns, never breaking inside "t = 1.756 s"."""
    keep = re.sub(r"t = [-\d.e]+ s\b", lambda m: m[0].replace(" ", "\0"), line)
    return textwrap.fill(keep, 79, subsequent_indent="  ").replace("\0", " ")


def _limit_list(value, nv: int) -> list:
    """Per-joint limits as plain floats, None where there is none (for run.meta)."""
    values = np.broadcast_to(np.asarray(value, dtype=float), nv)
    return [float(v) if np.isfinite(v) else None for v in values]


def report(run, tracker, scenario, args, dwell_note: str = "") -> None:
    """Complete the run's log and summary, write the files asked for, print the summary.

    Args:
        run: the :class:`~.simulate.Run`.
        tracker: the tracker that ran (its limits and lead mode enter the summary).
        scenario: the :class:`~.scenarios.Scenario` run (robot and name).
        args: the parsed command line (``out``, ``html``, ``json``).
        dwell_note: a note printed when the fixed lead dwells.

    Raises:
        OSError: an output file that cannot be written.
    """
    summary = _summary(run, tracker, scenario)
    lines = summary_lines(summary, dwell_note)
    files = _write_outputs(run, args)
    if args.out:
        files += [args.out / "summary.txt", args.out / "summary.json"]
    summary["files"] = [str(p) for p in files]
    if args.out:
        (args.out / "summary.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary))
        return
    for line in lines:
        print(line)
    for path in summary["files"]:
        print(f"wrote {path}")


def _summary(run, tracker, scenario) -> dict:
    """The run's summary with the command's settings; the run's meta gets robot, task, limits."""
    robot, nv = robot_label(scenario.robot), len(run.joint_names)
    run.meta.update(  # for the plots, the replay and run.npz
        robot=robot,
        task=scenario.name or "task",
        limits={
            "velocity": _limit_list(tracker.limits.velocity, nv),
            "acceleration": _limit_list(tracker.limits.acceleration, nv),
        },
    )
    summary = run.summary()
    meta = run.meta
    summary.update(
        robot=robot,
        task=meta["task"],
        **{key: meta[key] for key in ("rate", "kp", "kv", "order", "hold")},
        lead="auto" if tracker.auto_lead else meta["lead"],
        first_lead_joint=run.joint_names[int(run.lead[0])],
        position_error_definition=ERROR_DEFINITION,
    )
    return summary


def _write_outputs(run, args) -> list[Path]:
    """The plots, run.npz and the replay (``--out``, ``--html``); the files written."""
    files = []
    if args.out:
        from ..viz.plots import write_plots

        args.out.mkdir(parents=True, exist_ok=True)
        files += write_plots(run, args.out) + [run.save(args.out / "run.npz")]
        if not args.html:
            args.html = args.out / "replay.html"
    if args.html:
        from ..viz.viewer import export_html

        files.append(export_html(run, args.html))
    return files
