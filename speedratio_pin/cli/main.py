"""Command line of speedratio-pin: the paper's run, task files, singular scenarios, replays.

``speedratio-pin --help`` lists the commands; every command's ``--help`` shows its defaults.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import sys
import warnings
from pathlib import Path

from ..control.feedback import FEEDBACK_LAWS
from ..exceptions import LeadDwellWarning, SpeedRatioError
from ..model import named_robots
from ..sim import scenarios
from ..taskfiles import examples as example_tasks
from ..tolerances import TRACKING_TOLERANCE
from . import commands as commands_
from .checks import check_options, error_exit
from .help import Formatter, fill
from .text import (
    DESCRIPTION,
    LAMINA_DESCRIPTION,
    SCENARIO_DESCRIPTION,
    TRACK_DESCRIPTION,
    TRACK_EPILOG,
    VIEW_DESCRIPTION,
)

__all__ = ["main"]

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


def _add_command(commands, name: str, summary: str, description: str, **kwargs):
    """A new command's parser: ``summary`` in the command list, ``description`` atop its help."""
    return commands.add_parser(
        name,
        help=summary,
        description=fill(description),
        formatter_class=Formatter,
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
    lamina.set_defaults(handler=commands_.lamina)


def _add_track_command(commands) -> None:
    """``track``: a task file on any arm; its settings are the defaults."""
    track = _add_command(
        commands,
        "track",
        "track a TOML task file on any URDF arm",
        TRACK_DESCRIPTION,
        epilog=TRACK_EPILOG,
    )
    examples = ", ".join(example_tasks.names())
    track.add_argument(
        "--task",
        metavar="FILE|example:NAME",
        required=True,
        help="TOML task file: robot, q0, lead, rate, gains, [timing], [limits] and a [path] "
        "of type line, circle, screw or waypoints (format below); or example:NAME, a task "
        f"file shipped with the package: NAME one of {examples}",
    )
    track.add_argument(
        "--robot",
        metavar="NAME|URDF",
        help=f"a known robot name ({', '.join(sorted(named_robots.names()))}) or a URDF "
        "path; overrides the task file's robot",
    )
    _add_run_options(track, None, "task file")
    track.set_defaults(handler=commands_.track)


def _add_scenario_command(commands) -> None:
    """``scenario``: a singular start or end; its settings are the defaults."""
    scenario = _add_command(
        commands, "scenario", "UR5 / Panda singular start and end tasks", SCENARIO_DESCRIPTION
    )
    names = scenarios.names()
    scenario.add_argument(
        "name", choices=names, metavar="NAME", help="the scenario: " + ", ".join(names)
    )
    _add_run_options(scenario, None, "scenario")
    scenario.set_defaults(handler=commands_.scenario)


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
    view.set_defaults(handler=commands_.view)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="speedratio-pin", description=fill(DESCRIPTION), formatter_class=Formatter
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_lamina_command(commands)
    _add_track_command(commands)
    _add_scenario_command(commands)
    _add_view_command(commands)
    from .compile import add_command as add_compile

    add_compile(commands, _add_command)
    from .sweep import add_commands  # sweep, campaign (Dask: the [sweep] extra)

    add_commands(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``speedratio-pin`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():  # the summary reports dwells itself
            warnings.simplefilter("ignore", LeadDwellWarning)
            check_options(args)
            run = getattr(args, "handler", None) or args.func
            code = run(args) or 0
        sys.stdout.flush()
    except (SpeedRatioError, ModuleNotFoundError) as exc:  # a typed error, a missing extra
        return error_exit(exc)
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
