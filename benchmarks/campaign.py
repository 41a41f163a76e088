"""The package's own random campaign tasks, run by ours, pink and DLS side by side.

The tasks are exactly those ``speedratio-pin campaign`` runs: ``sweep.campaign.plan`` gives the
specs, ``sweep.runner.task_text`` their task files, read by the task-file loader. Each becomes
a benchmark :class:`~scenes.Scene` with the task's robot, task, q0, limits (velocity,
acceleration, the URDF range), rate and gains, and a tolerance of 1 mm. Every method runs on the
velocity and the acceleration servo under the same limits, with its velocity jumps Δq̇/h counted
(the campaign's task files count them), for :data:`OVERTIME` × the task's duration.

One success rule for every method (:func:`judge`): the run neither raised nor blew up, left no
limit (|q̇| <= v_max, |q̈| <= a_max with the jumps Δq̇/h, the joint range; relative slack 1e-9),
ended within the tolerance of the task's end pose, and its max position error (against the
task's timing, then its end pose) is within the tolerance.

Usage (from the repository root)::

    python benchmarks/campaign.py                      # 300 tasks on sixr, ur5, panda
    python benchmarks/campaign.py --robots ur5 --tasks 6 --out /tmp/c.jsonl
    python benchmarks/campaign.py --report-only benchmarks/results/campaign.jsonl
    python benchmarks/campaign.py --calibrate          # how the baselines' settings were chosen

Records are JSON lines, one per (task, method, servo), written as they come; a second run with
the same ``--out`` skips the keys already there.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import statistics
import sys
import time
import warnings
from pathlib import Path

from methods import PinkIK, ResolvedRateDLS, SpeedRatio, pink_available
from plant import LIMIT_KINDS, SERVOS, path_errors, run
from progress import Progress
from report import campaign_markdown
from scenes import Scene

from speedratio_pin.exceptions import SpeedRatioError
from speedratio_pin.sweep.campaign import plan
from speedratio_pin.sweep.runner import task_text
from speedratio_pin.taskfiles.taskfile import load_task_text

__all__ = ["judge", "scene_of", "run_task", "campaign", "calibrate", "main", "METHODS"]

#: Tracking tolerance of every run [m].
TOLERANCE = 1e-3
#: Every method runs this many times the task's duration, the same for all.
OVERTIME = 1.5
#: The methods, in the order of the tables.
METHODS = ("ours", "pink", "DLS")
SERVO_NAMES = ("velocity", "acceleration")
#: The baselines' one setting each, chosen by :func:`calibrate` (``--calibrate``) on a
#: calibration set apart from the default campaign (seed 1, 2 tasks per robot: a line from a
#: regular and from a singular start, both servos, 12 runs a setting) over
#: ``accuracy.sweep_grids(quick=True)``: the most runs succeeded, then, among the settings
#: within 5 % of the smallest median max error, the most damped (robustness near
#: singularities at no cost in accuracy). Measured: DLS λ ≤ 1e-3 with any gain all succeed
#: on 8 / 12 and λ = 1e-5, 1e-4 at k = 0.5 × rate have the smallest medians (6.71e-5 m,
#: 6.82e-5 m): λ = 1e-4 m, k = 0.5 × rate; pink damping 1e-10 (8 / 12, 1.46e-5 m; 1e-8 is
#: 2.15e-5 m), at the end of the quick grid.
DLS_SETTING = {"lambda": 1e-4, "gain_fraction": 0.5}
PINK_SETTING = {"damping": 1e-10}
#: A setting whose median max error is within this factor of the best counts as as accurate.
AS_ACCURATE = 1.05


def task_id(spec: dict) -> str:
    """``robot#index`` of a spec (the robot's file name for a URDF)."""
    task = spec["task"]
    return f"{Path(task['robot']).name}#{task['index']}"


def record_key(spec: dict, method: str, servo: str) -> str:
    """The key of one run in the JSON lines: seed, task, method, servo."""
    return f"seed{spec['task']['seed']}/{task_id(spec)}/{method}/{servo}"


def scene_of(spec: dict) -> Scene:
    """The benchmark scene of a campaign spec (its task file, tolerance :data:`TOLERANCE`).

    Raises:
        SpeedRatioError: the task cannot be generated or read (as the package's campaign).
    """
    text = task_text(spec["task"])
    task = load_task_text(text, f"task{spec['task']['index']}")
    kind = f"{spec['task']['shape']}, {spec['task']['start']} start"
    return Scene.from_scenario(
        task, name=task_id(spec), description=kind, reach_tolerance=TOLERANCE
    )


def make_method(name: str, scene: Scene, servo, dls=None, pink=None):
    """``name`` ("ours", "pink", "DLS") built for ``scene`` and ``servo`` with its setting."""
    if name == "ours":
        return SpeedRatio(scene, 2, servo)
    if name == "pink":
        return PinkIK(scene, (pink or PINK_SETTING)["damping"], servo=servo)
    dls = dls or DLS_SETTING
    return ResolvedRateDLS(scene, dls["lambda"], dls["gain_fraction"] * scene.rate, servo)


def _limit_reason(violations: dict) -> str:
    kind = next(k for k in LIMIT_KINDS if k in violations)
    label = "acceleration (jump Δq̇/h)" if kind == "jump" else kind
    label = "joint range" if kind == "position" else label
    return f"limit: {label} of joint {violations[kind]['joint']}"


def judge(result, tolerance: float = TOLERANCE) -> tuple[str, str]:
    """(outcome, reason) of a run under the one success rule (module docstring).

    outcome is "succeeded", "refused" (a typed error at the first step) or "failed"; reason
    is "" for a success, else e.g. "limit: velocity of joint J", "missed: max error X m",
    "missed: end (final error X m)", "error: TypeName: message".
    """
    if result.failure is not None:
        refused = result.typed_error and result.error_step == 0
        head = result.failure.split(" ", 1)[-1]  # without "t=...s"
        return ("refused" if refused else "failed"), f"error: {head}"
    if result.violations:
        return "failed", _limit_reason(result.violations)
    final, peak = float(result.errors[-1]), float(result.errors.max())
    if not final <= tolerance:
        return "failed", f"missed: end (final error {final:.3g} m)"
    if not peak <= tolerance:
        return "failed", f"missed: max error {peak:.3g} m"
    return "succeeded", ""


def _figures(result, scene: Scene) -> dict:
    path = path_errors(scene.task, result.positions)
    return {
        "max_position_error": float(result.errors.max()),
        "final_position_error": float(result.errors[-1]),
        "max_path_error": float(path.max()),
        "violations": result.violations,
        "steps": len(result.jumps),
    }


def run_pair(spec: dict, scene: Scene | None, method: str, servo: str, **settings) -> dict:
    """The record of ``method`` on ``servo`` for one task (never raises for a run's outcome)."""
    task = spec["task"]
    record = {"key": record_key(spec, method, servo), "task": task_id(spec),
              "robot": Path(task["robot"]).name, "index": task["index"], "seed": task["seed"],
              "shape": task["shape"], "start": task["start"], "method": method, "servo": servo,
              "tolerance": TOLERANCE, "overtime": OVERTIME}  # fmt: skip
    begin = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            if scene is None:
                scene = scene_of(spec)
            built = make_method(method, scene, SERVOS[servo], **settings)
        except Exception as exc:  # noqa: BLE001 - an untyped error is a finding, recorded
            typed = isinstance(exc, SpeedRatioError)
            where = "task" if scene is None else ("refused" if typed else "failed")
            return record | {"outcome": where, "reason": f"error: {_head(exc)}",
                             "run_time": time.perf_counter() - begin}  # fmt: skip
        begin = time.perf_counter()  # the closed loop only
        result = run(built, scene, SERVOS[servo], overtime=OVERTIME)
        elapsed = time.perf_counter() - begin
    outcome, reason = judge(result)
    record |= {"outcome": outcome, "reason": reason, "params": result.params}
    record |= _figures(result, scene) if len(result.times) > 1 else {}
    if method == "ours":
        record["statuses"] = dict(built.statuses)
    record["run_time"] = elapsed
    return record


def _head(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {str(exc)[:120]}"


def run_task(job: tuple[dict, list[tuple[str, str]]]) -> list[dict]:
    """The records of one task's missing (method, servo) runs; the scene is built once."""
    spec, pairs = job
    _quiet_logs()
    try:
        scene = scene_of(spec)
    except SpeedRatioError:
        scene = None  # every record says why (outcome "task")
    return [run_pair(spec, scene, method, servo) for method, servo in pairs]


def _quiet_logs() -> None:
    """Silence the root logger's warnings in this process (pink logs each q out of range)."""
    logging.getLogger().setLevel(logging.ERROR)


def read_records(path: Path) -> list[dict]:
    """The records of a JSON-lines file (none when it does not exist)."""
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def _jobs(specs: list[dict], methods, servos, done: set[str]) -> list[tuple]:
    jobs = []
    for spec in specs:
        pairs = [(m, s) for m in methods for s in servos if record_key(spec, m, s) not in done]
        if pairs:
            jobs.append((spec, pairs))
    return jobs


def campaign(robots, tasks: int, seed: int, out: Path, methods=METHODS, servos=SERVO_NAMES,
             workers: int = 2, show: bool = True) -> list[dict]:  # fmt: skip
    """Run the missing records of the campaign into ``out``; every record of it, done before too.

    ``workers`` > 1 runs tasks in a spawned process pool (one task per job); 1 runs in this
    process. Each record is appended to ``out`` as it comes, so a stopped run resumes.
    """
    specs = plan(list(robots), tasks, seed)
    done = {r["key"] for r in read_records(out)}
    jobs = _jobs(specs, methods, servos, done)
    out.parent.mkdir(parents=True, exist_ok=True)
    bar = Progress(sum(len(p) for _, p in jobs), "campaign", enabled=show)
    with out.open("a", encoding="utf-8") as sink:
        for records in _map(run_task, jobs, workers):
            for record in records:
                sink.write(json.dumps(record) + "\n")
            sink.flush()
            bar.tick(len(records))
    bar.close()
    keys = {record_key(s, m, v) for s in specs for m in methods for v in servos}
    return [r for r in read_records(out) if r["key"] in keys]


def _map(function, jobs: list, workers: int):
    """``function`` over ``jobs``, in this process or a spawned pool (results as they come)."""
    if workers <= 1 or len(jobs) <= 1:
        yield from map(function, jobs)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(min(workers, len(jobs))) as pool:
        yield from pool.imap_unordered(function, jobs)


def _calibration_runs(job) -> list[dict]:
    """One task's runs of every candidate setting on both servos (for :func:`calibrate`)."""
    from accuracy import sweep_grids

    spec, method = job
    _quiet_logs()
    grid, scene = sweep_grids(True), scene_of(spec)
    if method == "DLS":
        settings = [{"dls": {"lambda": float(lam), "gain_fraction": float(f)}}
                    for lam in grid["lambda"] for f in grid["gain_fraction"]]  # fmt: skip
    else:
        settings = [{"pink": {"damping": float(d)}} for d in grid["pink_damping"]]
    records = []
    for setting in settings:
        for servo in SERVO_NAMES:
            record = run_pair(spec, scene, method, servo, **setting)
            records.append(record | {"setting": json.dumps(next(iter(setting.values())))})
    return records


def calibrate(robots, tasks: int = 2, seed: int = 1, workers: int = 2) -> str:
    """Markdown: per baseline setting, runs succeeded, median max error, the one chosen."""
    specs = plan(list(robots), tasks, seed)
    methods = ["DLS"] + (["pink"] if pink_available() is None else [])
    jobs = [(spec, method) for spec in specs for method in methods]
    records = [r for batch in _map(_calibration_runs, jobs, workers) for r in batch]
    lines = ["| method | setting | succeeded | median max error [m] | chosen |"]
    lines.append("|---|---|---:|---:|---|")
    for method in methods:
        rows = _setting_rows([r for r in records if r["method"] == method])
        chosen = _chosen(rows)
        for ok, runs, median, setting in rows:
            mark = "yes" if setting == chosen else ""
            lines.append(f"| {method} | {setting} | {ok} / {runs} | {median:.3g} | {mark} |")
    return "\n".join(lines)


def _setting_rows(records: list[dict]) -> list[tuple]:
    """(succeeded, runs, median max error, setting) per setting, best first."""
    rows = []
    for setting in {r["setting"] for r in records}:
        runs = [r for r in records if r["setting"] == setting]
        ok = sum(r["outcome"] == "succeeded" for r in runs)
        errors = [r.get("max_position_error", float("inf")) for r in runs]
        rows.append((ok, len(runs), statistics.median(errors), setting))
    return sorted(rows, key=lambda row: (-row[0], row[2]))


def _chosen(rows: list[tuple]) -> str:
    """The most successes; of those within :data:`AS_ACCURATE` of the best median, most damped."""
    best_ok, _, best_median, _ = rows[0]
    close = [row[3] for row in rows if row[0] == best_ok and row[2] <= AS_ACCURATE * best_median]
    return max(close, key=lambda setting: next(iter(json.loads(setting).values())))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", default=["sixr", "ur5", "panda"])
    parser.add_argument("--tasks", type=int, default=300, help="tasks per robot")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--servos", nargs="+", default=list(SERVO_NAMES), choices=SERVO_NAMES)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/campaign.jsonl"))
    parser.add_argument("--report-only", type=Path, metavar="FILE")
    parser.add_argument("--calibrate", action="store_true", help="the baselines' settings")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def main(argv=None) -> int:
    """Command line (module docstring)."""
    args = _parser().parse_args(argv)
    if args.calibrate:
        print(calibrate(args.robots, workers=args.workers))
        return 0
    if args.report_only is not None:
        records = read_records(args.report_only)
    else:
        methods = [m for m in args.methods if m != "pink" or pink_available() is None]
        if methods != args.methods:
            print(f"pink left out: {pink_available()}", file=sys.stderr)
        records = campaign(args.robots, args.tasks, args.seed, args.out, methods,
                           args.servos, args.workers, not args.quiet)  # fmt: skip
    print(campaign_markdown(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
