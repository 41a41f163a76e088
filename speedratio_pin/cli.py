"""Command line of speedratio-pin: the paper's run, task files, singular scenarios, replays.

``speedratio-pin --help`` lists the commands; every command's ``--help`` shows its defaults.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import json
import os
import re
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np

from .checks import is_file
from .cli_text import (
    DESCRIPTION,
    ERROR_DEFINITION,
    LAMINA_DESCRIPTION,
    LAMINA_DWELL_NOTE,
    SCENARIO_DESCRIPTION,
    TRACK_DESCRIPTION,
    TRACK_EPILOG,
    VIEW_DESCRIPTION,
)
from .exceptions import LeadDwellWarning, ModelError, SpeedRatioError
from .feedback import FEEDBACK_LAWS
from .tolerances import TRACKING_TOLERANCE

__all__ = ["main"]

SCENARIOS = [f"{r}-singular-{w}" for r in ("ur5", "panda") for w in ("start", "end")]


def _fill(text: str, width: int = 79) -> str:
    """Wrap each paragraph of ``text``; indented lines (command examples) stay as they are."""
    out = []
    for paragraph in text.split("\n\n"):
        if paragraph.startswith(" ") or "\n " in paragraph:
            out.append(paragraph)
        else:
            out.append(textwrap.fill(" ".join(paragraph.split()), width))
    return "\n\n".join(out)


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in every option's help (none shown when there is no default); raw epilogs."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


def _version() -> str:
    try:
        return importlib.metadata.version("speedratio-pin")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - run from a bare tree
        return "(not installed)"


def _branch(text: str):
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid branch {text!r}: auto, 1 or -1") from None


def _add_run_options(
    parser: argparse.ArgumentParser, defaults: dict | None, source: str = ""
) -> None:
    """The simulation options; without ``defaults``, those of ``source`` (the task file)."""
    own = "" if defaults else f" (default: the {source}'s)"
    defaults = defaults or {}
    _add_controller_options(parser, defaults, own)
    _add_simulation_options(parser, defaults, own)
    _add_singularity_options(parser)
    _add_output_options(parser)


def _add_controller_options(parser: argparse.ArgumentParser, defaults: dict, own: str) -> None:
    """Rate, gains, lead, order and hold, each help ending in ``own``."""
    parser.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        default=defaults.get("rate"),
        help=f"feedback rate [Hz]{own}",
    )
    parser.add_argument(
        "--kp",
        type=float,
        metavar="KP",
        default=defaults.get("kp"),
        help=f"position gain k_p [1/s^2]{own}",
    )
    parser.add_argument(
        "--kv",
        type=float,
        metavar="KV",
        default=defaults.get("kv"),
        help=f"velocity gain k_v [1/s]{own}",
    )
    parser.add_argument(
        "--lead",
        metavar="JOINT",
        default=defaults.get("lead"),
        help=f'leading joint: a joint name, or "auto" to switch as needed (Sec. 2.6){own}',
    )
    parser.add_argument(
        "--order",
        type=int,
        choices=(2, 3),
        default=defaults.get("order"),
        help="2: the paper's scheme (third order only at singular configurations); "
        f"3: third-order commands with joint jerks{own}",
    )
    parser.add_argument(
        "--hold",
        type=int,
        choices=(2, 3),
        default=defaults.get("hold"),
        help="hold of the simulated servo between feedback instants: 2 (velocity and "
        f"acceleration) or 3 (and jerk){own}",
    )


def _add_simulation_options(parser: argparse.ArgumentParser, defaults: dict, own: str) -> None:
    """Feedback law, counting of velocity jumps (help ending in ``own``), tolerance, noise."""
    parser.add_argument(
        "--feedback",
        choices=FEEDBACK_LAWS,
        default="reference",
        help="feedback law: reference (the command aims at a reference that converges to the "
        "task at the gains' fastest rate) or paper (Sec. 4: P'' - kv e' - kp e only; unstable "
        "once kv/rate is about 1); docs/design.md §7",
    )
    parser.add_argument(
        "--count-jumps",
        action=argparse.BooleanOptionalAction,
        default=defaults.get("count_jumps"),
        help="count a jump from the measured to the commanded joint velocity as dq/h against "
        "the acceleration limit: the singular start then ramps up along the path and the task "
        f"clock slips (docs/design.md §8){own}",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        metavar="M",
        default=TRACKING_TOLERANCE,
        help="tracking tolerance [m]: a run with a larger error fails (exit status 3)",
    )
    parser.add_argument(
        "--noise",
        type=float,
        metavar="RAD",
        default=0.0,
        help="standard deviation of Gaussian encoder noise on every measured joint position",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the encoder noise")


def _add_singularity_options(parser: argparse.ArgumentParser) -> None:
    """The lead's sign at a singularity, and what a dwelling fixed lead does."""
    parser.add_argument(
        "--branch",
        type=_branch,
        choices=("auto", 1, -1),
        default="auto",
        help="sign of the lead velocity at a singularity (Eq. 32); auto keeps the measured "
        "sign, +1 from rest",
    )
    parser.add_argument(
        "--on-dwell",
        choices=("warn", "raise"),
        default="warn",
        help="a fixed lead whose velocity reverses (dwells, Sec. 2.6): report it, or stop",
    )


def _add_output_options(parser: argparse.ArgumentParser) -> None:
    """The output folder, the HTML replay and the JSON summary."""
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="write position_error.png, joint_velocities.png, run.npz, replay.html, "
        "summary.json and summary.txt into this folder",
    )
    parser.add_argument(
        "--html", type=Path, metavar="FILE", help="write the standalone browser replay here"
    )
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def _robot_label(robot) -> str:
    """The known name of the robot's URDF (ur5, sixr, ...), else the URDF file's stem."""
    from . import named_robots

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


def _text(summary: dict, dwell_note: str = "") -> list[str]:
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


def _report(run, tracker, scenario, args, dwell_note: str = "") -> None:
    robot, nv = _robot_label(scenario.robot), len(run.joint_names)
    run.meta.update(  # for the plots, the replay and run.npz
        robot=robot,
        task=scenario.name or "task",
        limits={
            "velocity": _limit_list(tracker.limits.velocity, nv),
            "acceleration": _limit_list(tracker.limits.acceleration, nv),
        },
    )
    summary = run.summary()
    summary.update(
        robot=robot,
        task=run.meta["task"],
        rate=run.meta["rate"],
        kp=run.meta["kp"],
        kv=run.meta["kv"],
        order=run.meta["order"],
        hold=run.meta["hold"],
        lead="auto" if tracker.auto_lead else run.meta["lead"],
        first_lead_joint=run.joint_names[int(run.lead[0])],
        position_error_definition=ERROR_DEFINITION,
    )
    files = []
    if args.out:
        from .plots import write_plots

        args.out.mkdir(parents=True, exist_ok=True)
        files += write_plots(run, args.out) + [run.save(args.out / "run.npz")]
        if not args.html:
            args.html = args.out / "replay.html"
    if args.html:
        from .viewer import export_html

        files.append(export_html(run, args.html))
    lines = _text(summary, dwell_note)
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


def _run(scenario, args, dwell_note: str = "") -> int:
    """Simulate ``scenario`` with the command line's overrides, report it; the exit status."""
    from dataclasses import replace

    from .simulate import simulate

    gains = {k: getattr(args, k) for k in ("kp", "kv") if getattr(args, k) is not None}
    limits = scenario.limits
    if args.count_jumps is not None:
        limits = replace(limits, count_jumps=args.count_jumps)
    rate = args.rate if args.rate is not None else scenario.rate
    tracker = scenario.tracker(
        lead=args.lead or scenario.lead,
        order=args.order if args.order is not None else getattr(scenario, "order", 2),
        branch=args.branch,
        on_dwell=args.on_dwell,
        feedback=args.feedback,
        limits=limits,
        period=1.0 / rate if rate > 0 else rate,
        **gains,
    )
    hold = args.hold if args.hold is not None else getattr(scenario, "hold", tracker.order)
    run = simulate(
        tracker,
        scenario.q0,
        scenario.duration,
        rate=rate,
        hold=hold,
        tolerance=args.tolerance,
        noise=args.noise,
        seed=args.seed,
    )
    _report(run, tracker, scenario, args, dwell_note)
    return 3 if run.status == "failed" else 0


def _lamina(args) -> int:
    from .example import paper_example

    return _run(paper_example(), args, LAMINA_DWELL_NOTE)


def _track(args) -> int:
    from . import named_robots
    from .taskfile import load_task_file

    try:
        scenario = load_task_file(args.task, robot=args.robot)
    except ModelError as exc:  # a robot that is neither a file nor a known name
        name = exc.value
        if exc.choices is None and isinstance(name, str) and not is_file(name):
            raise ModelError(
                f"robot {name!r} is neither a URDF file nor a known robot name",
                name,
                sorted(named_robots.names()),
            ) from exc
        raise
    return _run(scenario, args)


def _scenario(args) -> int:
    from .scenarios import singular_end, singular_start

    robot, _, which = args.name.partition("-singular-")
    return _run((singular_start if which == "start" else singular_end)(robot), args)


def _view(args) -> None:
    from .viewer import export_html, serve

    if args.html:
        print(f"wrote {export_html(args.runfile, args.html)}")
    else:
        serve(args.runfile, open_browser=args.open)


def _add_command(commands, name: str, summary: str, description: str, **kwargs):
    """A new command's parser: ``summary`` in the command list, ``description`` atop its help."""
    return commands.add_parser(
        name,
        help=summary,
        description=_fill(description),
        formatter_class=_Formatter,
        **kwargs,
    )


def _add_lamina_command(commands) -> None:
    """``lamina``: the paper's run; the paper's settings are the defaults."""
    lamina = _add_command(
        commands, "lamina", "the paper's 6R lamina-following run (Sec. 4)", LAMINA_DESCRIPTION
    )
    _add_run_options(
        lamina,
        {
            "rate": 90.0, "kp": 250.0, "kv": 70.0, "lead": "theta2", "order": 2, "hold": 2,
            "count_jumps": False,
        },
    )
    lamina.set_defaults(handler=_lamina)


def _add_track_command(commands) -> None:
    """``track``: a task file on any arm; its settings are the defaults."""
    track = _add_command(
        commands,
        "track",
        "track a TOML task file on any URDF arm",
        TRACK_DESCRIPTION,
        epilog=TRACK_EPILOG,
    )
    track.add_argument(
        "--task",
        type=Path,
        metavar="FILE",
        required=True,
        help="TOML task file: robot, q0, lead, rate, gains, [timing], [limits] and a [path] "
        "of type line, circle, screw or waypoints (format below)",
    )
    track.add_argument(
        "--robot",
        metavar="NAME|URDF",
        help="a known robot name (panda, sixr, spatial3r, ur3, ur5, ur10, xarm7) or a URDF "
        "path; overrides the task file's robot",
    )
    _add_run_options(track, None, "task file")
    track.set_defaults(handler=_track)


def _add_scenario_command(commands) -> None:
    """``scenario``: a singular start or end; its settings are the defaults."""
    scenario = _add_command(
        commands, "scenario", "UR5 / Panda singular start and end tasks", SCENARIO_DESCRIPTION
    )
    scenario.add_argument(
        "name",
        choices=SCENARIOS,
        metavar="NAME",
        help="the scenario: " + ", ".join(SCENARIOS),
    )
    _add_run_options(scenario, None, "scenario")
    scenario.set_defaults(handler=_scenario)


def _add_view_command(commands) -> None:
    """``view``: replay a run.npz live or as a standalone HTML file."""
    view = _add_command(
        commands, "view", "replay a saved run in the browser (meshcat)", VIEW_DESCRIPTION
    )
    view.add_argument("runfile", type=Path, help="a run.npz written by --out")
    view.add_argument("--open", action="store_true", help="also open a browser tab")
    view.add_argument(
        "--html", type=Path, metavar="FILE", help="write a standalone HTML replay instead"
    )
    view.set_defaults(handler=_view)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="speedratio-pin", description=_fill(DESCRIPTION), formatter_class=_Formatter
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_lamina_command(commands)
    _add_track_command(commands)
    _add_scenario_command(commands)
    _add_view_command(commands)
    from .sweep.cli import add_commands  # sweep, campaign (Dask: the [sweep] extra)

    add_commands(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``speedratio-pin`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():  # the summary reports dwells itself
            warnings.simplefilter("ignore", LeadDwellWarning)
            run = getattr(args, "handler", None) or args.func
            code = run(args) or 0
        sys.stdout.flush()
    except SpeedRatioError as exc:
        print(f"speedratio-pin: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader left (| head): the work is done, stop printing
        with contextlib.suppress(AttributeError, OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # exit flush is safe
        return 0
    except OSError as exc:  # an output folder that cannot be written, a file that vanished
        print(f"speedratio-pin: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; a sweep or campaign resumes when rerun", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
