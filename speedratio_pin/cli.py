"""Command line: ``speedratio-pin lamina`` reruns the paper's example (Sec. 4)."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from .exceptions import LeadDwellWarning, SpeedRatioError

__all__ = ["main"]

SCENARIOS = [f"{r}-singular-{w}" for r in ("ur5", "panda") for w in ("start", "end")]


def _branch(text: str):
    return text if text == "auto" else int(text)


def _add_run_options(parser: argparse.ArgumentParser, rate: float, kp: float, kv: float) -> None:
    parser.add_argument("--rate", type=float, default=rate, help="feedback rate [Hz]")
    parser.add_argument("--kp", type=float, default=kp, help="position gain [1/s^2]")
    parser.add_argument("--kv", type=float, default=kv, help="velocity gain [1/s]")
    parser.add_argument(
        "--order",
        type=int,
        choices=(2, 3),
        default=2,
        help="2: the paper's scheme (third order only at singular configurations); 3: jerk too",
    )
    parser.add_argument("--hold", type=int, choices=(2, 3), default=2, help="plant hold order")
    parser.add_argument(
        "--branch",
        type=_branch,
        choices=("auto", 1, -1),
        default="auto",
        help="sign of the lead velocity at a singularity (Eq. 32)",
    )
    parser.add_argument(
        "--on-dwell",
        choices=("warn", "raise"),
        default="warn",
        help="a fixed lead that dwells: warn, or fail (Sec. 2.6)",
    )
    parser.add_argument("--out", type=Path, help="write plots, run.npz and replay.html here")
    parser.add_argument("--html", type=Path, help="write the standalone browser replay here")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _report(run, args) -> None:
    summary = run.summary()
    if args.out:
        from .plots import write_plots

        args.out.mkdir(parents=True, exist_ok=True)
        written = write_plots(run, args.out) + [run.save(args.out / "run.npz")]
        if not args.html:
            args.html = args.out / "replay.html"
        summary["files"] = [str(p) for p in written]
    if args.html:
        from .viewer import export_html

        summary.setdefault("files", []).append(str(export_html(run, args.html)))
    if args.json:
        print(json.dumps(summary))
        return
    rows = [
        ("max position error", f"{summary['max_position_error']:.3g}"),
        ("final position error", f"{summary['final_position_error']:.3g}"),
        ("max joint velocity [rad/s]", f"{summary['max_joint_velocity']:.3g}"),
        ("max joint acceleration [rad/s^2]", f"{summary['max_joint_acceleration']:.3g}"),
        ("singular at start", str(summary["singular_at_start"])),
        ("lead joint", summary["lead_joint"]),
        ("steps", str(summary["steps"])),
        ("median step time [us]", f"{summary['step_time_median_us']:.0f}"),
        (
            "final joint angles [deg]",
            " ".join(f"{a:.2f}" for a in summary["final_joint_angles_deg"]),
        ),
    ]
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    for switch in summary["lead_switches"]:
        print(f"lead switch at t = {switch['t']:.3f} s: {switch['from']} -> {switch['to']}")
    for t in summary["lead_dwells"]:
        print(f"the fixed lead {summary['lead_joint']} dwells at t = {t:.3f} s (Sec. 2.6)")
    for path in summary.get("files", []):
        print(f"wrote {path}")


def _run(scenario, args) -> None:
    """Simulate ``scenario`` with the command line's overrides and report it."""
    from .simulate import simulate

    gains = {k: getattr(args, k) for k in ("kp", "kv") if getattr(args, k) is not None}
    tracker = scenario.tracker(
        lead=args.lead or scenario.lead,
        order=args.order,
        branch=args.branch,
        on_dwell=args.on_dwell,
        **gains,
    )
    rate = args.rate or scenario.rate
    run = simulate(tracker, scenario.q0, scenario.duration, rate=rate, hold=args.hold)
    _report(run, args)


def _lamina(args) -> None:
    from .example import paper_example

    _run(paper_example(), args)


def _track(args) -> None:
    from .taskfile import load_task_file

    _run(load_task_file(args.task, robot=args.robot), args)


def _scenario(args) -> None:
    from .scenarios import singular_end, singular_start

    robot, _, which = args.name.partition("-singular-")
    _run((singular_start if which == "start" else singular_end)(robot), args)


def _view(args) -> None:
    from .viewer import export_html, serve

    if args.html:
        print(f"wrote {export_html(args.runfile, args.html)}")
    else:
        serve(args.runfile, open_browser=args.open)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``speedratio-pin`` command."""
    parser = argparse.ArgumentParser(prog="speedratio-pin", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    lamina = commands.add_parser("lamina", help="the paper's 6R lamina-following run (Sec. 4)")
    _add_run_options(lamina, rate=90.0, kp=250.0, kv=70.0)
    lamina.add_argument("--lead", default="theta2", help='leading joint name, or "auto"')
    lamina.set_defaults(handler=_lamina)
    track = commands.add_parser("track", help="track a task file on any URDF arm")
    track.add_argument("--robot", help="example robot name or URDF path (overrides the file)")
    track.add_argument("--task", type=Path, required=True, help="TOML task file")
    _add_run_options(track, rate=None, kp=None, kv=None)
    track.add_argument("--lead", help='leading joint name or "auto" (overrides the file)')
    track.set_defaults(handler=_track)
    scenario = commands.add_parser("scenario", help="UR5 / Panda singular start and end tasks")
    scenario.add_argument("name", choices=SCENARIOS)
    _add_run_options(scenario, rate=None, kp=None, kv=None)
    scenario.add_argument("--lead", help='leading joint name or "auto" (default)')
    scenario.set_defaults(handler=_scenario)
    view = commands.add_parser("view", help="replay a saved run in the browser (meshcat)")
    view.add_argument("runfile", type=Path, help="a run.npz written by --out")
    view.add_argument("--open", action="store_true", help="open a browser tab")
    view.add_argument("--html", type=Path, help="write a standalone HTML replay instead")
    view.set_defaults(handler=_view)
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():  # the summary reports dwells itself
            warnings.simplefilter("ignore", LeadDwellWarning)
            args.handler(args)
    except SpeedRatioError as exc:
        print(f"speedratio-pin: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
