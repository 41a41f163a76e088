"""Command line of the sweeps: ``speedratio-pin sweep`` and ``speedratio-pin campaign``.

Also ``python -m speedratio_pin.sweep sweep ...`` / ``... campaign ...``. Each command writes
JSON-lines records as runs finish (rerun the same command to resume after an interruption)
and a report folder; ``sweep --compare-serial`` also runs every spec serially in the same call,
times both and checks that the records are bit-identical.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..control.feedback import FEEDBACK_LAWS
from ..exceptions import OptionError, SpeedRatioError, TaskError
from ..optional import require
from ..sweep import campaign as campaigns
from ..sweep import engine, report
from ..sweep.records import moved_note, repair_records
from ..sweep.runner import run_one
from ..sweep.specs import grid, make_spec, parse_axis, sample, task_spec
from .checks import NUMBERS, check_number, check_options, error_exit, writable_folder
from .help import Formatter, fill

__all__ = ["add_commands", "main"]

_SWEEP_AXES = ("kp", "kv", "rate", "hold", "order", "lead", "feedback", "noise")
#: One value per swept option, the paper's (Sec. 4): the grid is exactly the options given.
SWEEP_DEFAULTS = {"kp": "250", "kv": "70", "rate": "90", "hold": "2"}
_UNITS = {"kp": " [1/s^2]", "kv": " [1/s]", "rate": " [Hz]", "noise": " [rad]"}
_OWN = {"order": "the hold", "lead": "the task's", "feedback": "reference", "noise": "0"}
_CHOICES = {"hold": (2, 3), "order": (2, 3), "feedback": FEEDBACK_LAWS}

SWEEP_DESCRIPTION = """\
Run every combination of the values given (or, with --sample, random settings) over a task or a
family of tasks, and report it: a records file (JSON lines; rerun the same command to resume),
a table of the runs per rate, and with --report heat maps of the error over (kp, kv).

Each swept option takes one value by default (the paper's: 90 Hz, kp 250, kv 70, hold 2), so
the grid is exactly the values named. --scheduler serial runs in this process and needs neither
dask nor tqdm; the other schedulers need the [sweep] extra (pip install "speedratio-pin[sweep]").

  speedratio-pin sweep --kp 100,250 --kv 30,70 --rate 90 --scheduler serial --report rep/
  speedratio-pin sweep --kp 1:3000:12:log --kv 0.5:300:12:log --rate 10,30,90 --report rep/"""

CAMPAIGN_DESCRIPTION = """\
Robustness campaign: random tasks (line, screw, waypoints; regular or singular starts) on
registry robots or URDFs, each run through the task-file loader with its own servo settings and
the tracker's gain check, as speedratio-pin track --task FILE --order O --hold H runs it.

Prints the runs per robot and status (succeeded, failed by reason, typed errors by type,
untyped errors and NaN apart) and writes counts.md, errors.png (histograms of the max position
error) and the worst cases as task files that reproduce them (--replay FILE reruns one).
Needs the [sweep] extra unless --scheduler serial."""


def _add_engine_options(parser: argparse.ArgumentParser, out: str) -> None:
    parser.add_argument("--out", type=Path, default=Path(out),
                        help="JSON-lines records file, appended to; a rerun resumes from it")
    parser.add_argument("--report", type=Path, help="write the report (markdown, PNGs) here")
    parser.add_argument("--scheduler", help="'local' (a LocalCluster on 127.0.0.1, the default), "
                        "'serial', or a Dask scheduler address; default $DASK_SCHEDULER_ADDRESS")
    parser.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    parser.add_argument("--chunk", type=int, default=1, help="runs per Dask task")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _sweep_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", action="append", help="'lamina' (default), a scenario "
                        "(ur5-singular-start, ...), a TOML task file or example:NAME; repeat "
                        "for a family")  # fmt: skip
    for name in _SWEEP_AXES:
        own = f" (default: {_OWN[name]})" if name in _OWN else ""
        parser.add_argument(f"--{name}", default=SWEEP_DEFAULTS.get(name),
                            help=f"{name} values{_UNITS.get(name, '')}: a,b,c or lo:hi:n[:log] "
                            f"(with --sample: lo:hi[:log] ranges){own}")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=1, help="noise seeds per setting")
    parser.add_argument("--sample", type=int, help="N random settings per task, not a grid")
    parser.add_argument("--seed", type=int, default=0, help="seed of --sample")
    parser.add_argument("--tolerance", type=float, help="tracking tolerance of a run [m]")
    parser.add_argument("--gain-check", action="store_true", help="keep the tracker's gain "
                        "check: predicted-unstable gains end as GainsError instead of running")
    parser.add_argument("--compare-serial", action="store_true", help="also run serially in "
                        "this call (records in OUT.serial.jsonl): wall times, bit-identity")
    _add_engine_options(parser, "sweep.jsonl")
    parser.set_defaults(func=_sweep)


def _range(text: str):
    """A --sample range: "lo:hi" or "lo:hi:log" (a list of values otherwise)."""
    parts = text.split(":")
    if len(parts) in (2, 3) and parts[2:] in ([], ["log"]):
        try:
            return [float(parts[0]), float(parts[1]), *parts[2:]]
        except ValueError:
            pass
    return parse_axis(text)


def _values(name: str, text: str, ranges: bool) -> list:
    """The values of the option ``--name`` (a --sample range with ``ranges``), each checked.

    Raises:
        OptionError: no value, or a value the option does not take, naming the option.
    """
    try:
        values = _range(text) if ranges else parse_axis(text)
    except TaskError as exc:
        raise OptionError(f"--{name}: {exc}", text) from None
    if not values:
        raise OptionError(f"--{name} has no values: give a,b,c or lo:hi:n[:log]", text)
    for value in values[:2] if ranges and values[-1:] == ["log"] else values:
        if name in NUMBERS:
            check_number(name, value)
        elif name in _CHOICES and value not in _CHOICES[name]:
            raise OptionError(f"--{name} must be one of {', '.join(map(str, _CHOICES[name]))}, "
                              f"got {value!r}", value, _CHOICES[name])  # fmt: skip
    return values


def sweep_specs(args) -> list[dict]:
    """The specs of a ``sweep`` command line.

    Raises:
        OptionError: a swept value the option does not take, naming the option.
        TaskError: a task that is neither a scenario, an example nor a task file.
    """
    tasks = [task_spec(t) for t in (args.task or ["lamina"])]
    fixed = {"gain_check": bool(args.gain_check)}
    if args.tolerance is not None:
        fixed["tolerance"] = args.tolerance
    given = {n: getattr(args, n) for n in _SWEEP_AXES if getattr(args, n) is not None}
    axes = {n: _values(n, v, bool(args.sample)) for n, v in given.items()}
    if args.sample:
        return sample(tasks, axes, args.sample, args.seed, fixed)
    axes.update({k: [v] for k, v in fixed.items()})
    return grid(tasks, axes, seeds=args.seeds)


def sweep_header(args, runs: int) -> str:
    """What the sweep runs: its tasks, each swept option's values (defaults marked), the rest."""
    values = [f"--{n} {getattr(args, n)}" + (" (default)" if SWEEP_DEFAULTS.get(n) ==
              getattr(args, n) else "") for n in _SWEEP_AXES if getattr(args, n) is not None]
    own = [f"{n}: {_OWN[n]}" for n in _SWEEP_AXES if getattr(args, n) is None]
    kind = f"{args.sample} random settings per task" if args.sample else "grid"
    return (f"{runs} runs ({kind}) of {', '.join(args.task or ['lamina'])}: "
            f"{', '.join(values)}; not swept: {', '.join(own) or 'none'}")  # fmt: skip


def _check_engine(args) -> None:
    """Before planning: a scheduler other than serial needs dask.distributed (``[sweep]``).

    Raises:
        DependencyError: it is not installed (the install command).
    """
    if getattr(args, "compare_serial", False) or engine.resolve_scheduler(args.scheduler) != \
            "serial":  # fmt: skip
        require("distributed", "--scheduler serial runs without it")


def _run(specs, args, out=None, scheduler=None):
    out = out or args.out
    moved = repair_records(out)[1]  # (before the run, so that its warning is one line)
    if moved:
        print(f"speedratio-pin: {moved_note(out, moved)}", file=sys.stderr)
    return engine.timed(specs, out=out, scheduler=scheduler or args.scheduler,
                        workers=args.workers, chunk=args.chunk,
                        progress=not args.no_progress)


def _compare(specs, args) -> tuple[list[dict], bool]:
    serial_out = args.out.with_suffix(".serial.jsonl")
    for path in (args.out, serial_out):
        if path.exists():
            raise TaskError(f"--compare-serial times fresh runs: {path} exists; move it away")
    start = time.perf_counter()
    with engine.local_client(args.workers) as client:
        started = time.perf_counter() - start
        records, seconds = engine.timed(specs, out=args.out, client=client,
                                        progress=not args.no_progress)
    total = time.perf_counter() - start
    serial, serial_seconds = _run(specs, args, out=serial_out, scheduler="serial")
    same = sum(engine.comparable(a) == engine.comparable(b) for a, b in zip(records, serial))
    workers = len({r["worker"] for r in records})
    print(f"{len(specs)} runs: serial {serial_seconds:.1f} s; {workers}-worker LocalCluster "
          f"{seconds:.1f} s running, {total:.1f} s with its start ({started:.1f} s) and stop: "
          f"speed-up {serial_seconds / seconds:.2f}x ({serial_seconds / total:.2f}x with start)")
    print(f"records identical to serial (all fields but {', '.join(engine.TIMING_FIELDS)}): "
          f"{same} / {len(specs)}")
    return records, same == len(specs)


def _sweep(args) -> int:
    """Run a grid (or a random sample) of settings over the tasks; report it."""
    _check_engine(args)
    specs = sweep_specs(args)
    header = sweep_header(args, len(specs))
    print(f"{header} -> {args.out}", file=sys.stderr)
    identical = True
    if args.compare_serial:
        records, identical = _compare(specs, args)
    else:
        records, seconds = _run(specs, args)
        print(f"{len(records)} records in {args.out} ({seconds:.1f} s)")
    print(report.table(records))
    if args.report:
        written = report.write_report(records, args.report, header=header)
        for path in [written["report"], *written["figures"]]:
            print(f"wrote {path}")
    return 0 if identical else 1


def _campaign_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", nargs="+", default=["sixr", "ur5", "panda"],
                        help="registry names or URDF paths")
    parser.add_argument("--tasks", type=int, default=100, help="random tasks per robot")
    parser.add_argument("--seed", type=int, default=0, help="campaign seed")
    parser.add_argument("--shapes", nargs="+", default=["line", "screw", "waypoints"],
                        choices=("line", "screw", "waypoints"))
    parser.add_argument("--starts", nargs="+", default=["regular", "singular"],
                        choices=("regular", "singular"))
    parser.add_argument("--rate", type=float, default=100.0, help="servo rate [Hz]")
    parser.add_argument("--hold", type=int, choices=(2, 3), default=2, help="servo hold order")
    parser.add_argument("--order", type=int, choices=(2, 3), default=2, help="tracker order")
    parser.add_argument("--kp", type=float, default=250.0, help="position gain [1/s^2]")
    parser.add_argument("--kv", type=float, default=70.0, help="velocity gain [1/s]")
    parser.add_argument("--velocity", type=float, help="velocity limit [rad/s] (default URDF)")
    parser.add_argument("--acceleration", type=float, default=15.0, help="[rad/s^2]")
    parser.add_argument("--tolerance", type=float, help="tracking tolerance of a run [m]")
    parser.add_argument("--worst", type=int, default=10, help="worst cases written as files")
    parser.add_argument("--replay", type=Path, help="rerun one task file and print its record")
    _add_engine_options(parser, "campaign.jsonl")
    parser.set_defaults(func=_campaign)


def _replay(path: Path) -> int:
    spec = make_spec(task_spec(str(path)), {"gain_check": True})
    record = run_one(spec)
    keys = ("status", "reason", "max_position_error", "max_path_error", "max_delay", "message")
    print(json.dumps({k: record.get(k) for k in keys}, indent=1))
    return 0


def _campaign(args) -> int:
    if args.replay:
        return _replay(args.replay)
    folder = writable_folder("--report", args.report or args.out.with_suffix(""))
    _check_engine(args)
    servo = {"rate": args.rate, "hold": args.hold, "order": args.order, "kp": args.kp,
             "kv": args.kv, "acceleration": args.acceleration}
    if args.velocity is not None:
        servo["velocity"] = args.velocity
    specs = campaigns.plan(args.robots, args.tasks, args.seed, args.shapes, args.starts, servo,
                           args.tolerance)
    print(f"{len(specs)} runs -> {args.out}", file=sys.stderr)
    records, seconds = _run(specs, args)
    print(f"{len(records)} records in {args.out} ({seconds:.1f} s)\n")
    print(campaigns.counts_table(records))
    written = campaigns.write_report(records, folder, args.worst)
    print(f"\nwrote {written['counts']}, {written['histograms']} and "
          f"{len(written['worst'])} worst cases in {folder / 'worst'}")
    findings = sum(r["status"] in ("untyped-error", "nan") for r in records)
    return 1 if findings else 0


def add_commands(subparsers) -> None:
    """Register the ``sweep`` and ``campaign`` subcommands (``set_defaults(func=...)``)."""
    _sweep_parser(subparsers.add_parser(
        "sweep", help="gain / rate / servo / noise sweeps over a task or a task family",
        description=fill(SWEEP_DESCRIPTION), formatter_class=Formatter))
    _campaign_parser(subparsers.add_parser(
        "campaign", help="robustness over random tasks on registry robots or URDFs",
        description=fill(CAMPAIGN_DESCRIPTION), formatter_class=Formatter))


def main(argv: list[str] | None = None) -> int:
    """``python -m speedratio_pin.sweep {sweep,campaign} ...``; the command's exit code."""
    parser = argparse.ArgumentParser(prog="python -m speedratio_pin.sweep", description=fill(
        "The sweep and campaign commands of speedratio-pin (also speedratio-pin sweep and "
        "speedratio-pin campaign)."))  # fmt: skip
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        check_options(args)
        return args.func(args)
    except (SpeedRatioError, ModuleNotFoundError) as exc:  # a typed error, a missing extra
        return error_exit(exc)
    except KeyboardInterrupt:
        print(f"interrupted: the finished records are in {args.out}; rerun the same command "
              "to resume", file=sys.stderr)
        return 130
