"""The command line's commands: each one builds a scenario, runs it and reports the run.

``lamina`` (the paper's run), ``track`` (a task file), ``scenario`` (a registered scenario)
and ``view`` (a replay); :func:`run` applies the command line's overrides to a
:class:`~.scenarios.Scenario`, simulates it and reports it (:mod:`.cli_output`).
"""

from __future__ import annotations

from ..checks import is_file, short
from ..exceptions import ModelError
from .output import report
from .text import LAMINA_DWELL_NOTE

__all__ = ["lamina", "run", "scenario", "track", "view"]


def run(scenario, args, dwell_note: str = "") -> int:
    """Simulate ``scenario`` with the command line's overrides, report it; the exit status."""
    from dataclasses import replace

    from ..sim.simulate import simulate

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
    report(run, tracker, scenario, args, dwell_note)
    return 3 if run.status == "failed" else 0


def lamina(args) -> int:
    """``speedratio-pin lamina``: the paper's run, with its note on the lead's dwell."""
    from ..sim.paper import paper_example

    return run(paper_example(), args, LAMINA_DWELL_NOTE)


def track(args) -> int:
    """``speedratio-pin track --task FILE``: a task file, on its robot or ``--robot``.

    ``--task example:NAME`` is a task file shipped with the package (:mod:`.example_tasks`).

    Raises:
        ModelError: a ``--robot`` that is neither a URDF file nor a known name (listing the names).
        TaskError: an ``example:NAME`` that is not a shipped example (listing them).
        SpeedRatioError: the task file's own errors (:func:`.taskfile.load_task_file`).
    """
    from ..model import named_robots
    from ..taskfiles import examples as example_tasks
    from ..taskfiles.taskfile import load_task_file

    try:
        scenario = load_task_file(example_tasks.resolve(args.task), robot=args.robot)
    except ModelError as exc:  # a robot that is neither a file nor a known name
        name = exc.value
        if exc.choices is None and isinstance(name, str) and not is_file(name):
            raise ModelError(
                f"robot {short(name)} is neither a URDF file nor a known robot name",
                name,
                sorted(named_robots.names()),
            ) from exc
        raise
    return run(scenario, args)


def scenario(args) -> int:
    """``speedratio-pin scenario NAME``: a registered scenario (:mod:`.scenarios`)."""
    from ..sim import scenarios

    return run(scenarios.get(args.name), args)


def view(args) -> None:
    """``speedratio-pin view RUN.npz``: replay a saved run, live or as an HTML file."""
    from ..viz.viewer import export_html, serve

    if args.html:
        print(f"wrote {export_html(args.runfile, args.html)}")
    else:
        serve(args.runfile, open_browser=args.open)
