"""End-to-end benchmark of speedratio_pin: accuracy against peers, per-step cost, growth.

Usage::

    python benchmarks/run.py            # full run, Markdown tables, PNGs in benchmarks/results/
    python benchmarks/run.py --json     # one JSON object on stdout
    python benchmarks/run.py --quick    # fewer repeats and sweep points (< 60 s on 2 cores)
    python benchmarks/run.py --json --timing-only   # the timing figures alone

Progress goes to stderr, so ``--json`` output can be piped. See benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import accuracy
import numpy as np
import pinocchio as pin
import plant
import scenes
import servo_costs
import timing
from progress import Progress
from report import markdown, median

HERE = Path(__file__).resolve().parent


def settings(quick: bool) -> dict:
    """Timing effort: every n-th replayed state, repeats over them, warm-up calls."""
    if quick:
        return {"every": 3, "repeats": 4, "warmup": 50}
    return {"every": 1, "repeats": 10, "warmup": 200}


def time_scene(scene: scenes.Scene, cfg: dict, tick) -> dict:
    """Interleaved per-step timing of every function on one scene (start state excluded)."""
    inputs = timing.states(scene, cfg["every"])[1:]
    functions, notes, traced = timing.step_functions(scene, inputs)
    functions.update(timing.coordinate_functions(scene, inputs))
    same = timing.check_same(functions, inputs[:: max(1, len(inputs) // 30)])
    passes = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, members in timing.passes(functions).items():
            chosen = {k: functions[k] for k in members}
            passes[name] = timing.interleaved(chosen, inputs, cfg["repeats"], cfg["warmup"])
        tick()
    growth = {k: v for k, v in passes["growth"].items() if k not in passes["steps"]}
    stats = passes["steps"] | growth
    return {
        "stats_hot": passes["hot"],
        "stats_growth": passes["growth"],
        "floor_calls": traced,
        "max_relative_difference": same,
        "scene": scene.name,
        "robot": scene.robot.urdf_path.stem if scene.robot.urdf_path else "",
        "nv": scene.robot.nv,
        "points": scene.robot.num_points,
        "states": len(inputs),
        "repeats": cfg["repeats"],
        "stats": stats,
        "notes": notes,
    }


def _ratio(a, b):
    return None if a is None or b is None else a / b


def headline(acc: dict, tim: dict) -> dict:
    """The flat figures asked for first: step cost (lamina, Panda), accuracy per scene.

    ``step_us_order{2,3}`` and the ratios are the compiled tracker's (the same commands as
    ``Tracker.step``, tests/compiled/test_compiled.py); ``*_general`` the general path's.
    ``floor`` is exactly the Pinocchio calls of a general step, ``floor_core`` the 3K + 3 calls of
    orders 2-3 alone; ``ratio_order3_to_dls`` is against the efficient numpy DLS.
    """
    out: dict = {}
    for prefix, name in (("", "lamina"), ("panda_", "panda-line")):
        if name not in tim:
            continue
        entry = {"stats": tim[name]["stats_hot"]}  # the hot-path pass (timing.passes)
        steps = tim[name]
        s2, s3 = median(steps, "ours_compiled_order2"), median(steps, "ours_compiled_order3")
        o2, o3 = median(entry, "ours_compiled_order2"), median(entry, "ours_compiled_order3")
        g2, g3 = median(steps, "ours_order2"), median(steps, "ours_order3")
        dls, floor = median(entry, "dls_numpy"), median(entry, "floor")
        floor2, core = median(entry, "floor_order2"), median(entry, "floor_core")
        out |= {
            f"{prefix}step_us_order2": o2,
            f"{prefix}step_us_order3": o3,
            f"{prefix}step_us_order2_general": g2,
            f"{prefix}step_us_order3_general": g3,
            f"{prefix}dls_step_us": dls,
            f"{prefix}dls_compiled_step_us": median(entry, "dls_compiled"),
            f"{prefix}dls_methods_step_us": median(steps, "dls_rate"),
            f"{prefix}pink_step_us": median(steps, "pink"),
            f"{prefix}floor_us": floor,
            f"{prefix}floor_order2_us": floor2,
            f"{prefix}floor_core_us": core,
            f"{prefix}floor_kernel_us": median(entry, "floor_kernel"),
            f"{prefix}ratio_order3_to_dls": _ratio(o3, dls),
            f"{prefix}ratio_order3_to_dls_compiled": _ratio(o3, median(entry, "dls_compiled")),
            f"{prefix}ratio_order2_to_dls": _ratio(o2, dls),
            f"{prefix}ratio_order3_to_floor": _ratio(o3, floor),
            f"{prefix}ratio_order2_to_floor": _ratio(o2, floor2),
            f"{prefix}ratio_order3_to_floor_core": _ratio(o3, core),
            f"{prefix}ratio_order2_to_floor_core": _ratio(o2, median(entry, "floor_core_order2")),
            f"{prefix}ratio_order3_general_to_floor": _ratio(g3, median(steps, "floor")),
            f"{prefix}steps_pass_ratio_order3_to_floor": _ratio(s3, median(steps, "floor")),
            f"{prefix}steps_pass_ratio_order2_to_floor": _ratio(s2, median(steps, "floor_order2")),
            f"{prefix}steps_pass_ratio_order3_to_dls": _ratio(s3, median(steps, "dls_numpy")),
            f"{prefix}max_relative_difference": steps.get("max_relative_difference"),
        }
    out["growth"] = growth(tim)
    for name, by_servo in acc.items():
        for servo, evaluation in by_servo.items():
            key = name.replace("-", "_")  # JSON keys: the scene's name with underscores
            prefix = key if servo == "acceleration" else f"{servo}_{key}"
            out |= accuracy_keys(prefix, evaluation["best"])
    if out.get("step_us_order2"):
        factor = timing.PAPER_STEP_S / (out["step_us_order2"] * 1e-6)
        out["paper_step_s"] = timing.PAPER_STEP_S
        out["paper_over_ours_order2"] = factor
        out["paper_context"] = (
            f"ours (order 2) is {factor:.0f}x faster than the paper's 0.01 s per step "
            "(MATLAB 2009a, different hardware)"
        )
    return out


def growth(tim: dict) -> dict:
    """µs and ratio to the scene's floor per joints count: steps (orders 2-3), coordinate 1-6."""
    table = {}
    for name, scene_entry in tim.items():
        entry = {"stats": scene_entry["stats_growth"], "nv": scene_entry["nv"]}
        floor = median(entry, "floor")
        row = {"scene": name, "floor_us": floor, "floor_core_us": median(entry, "floor_core")}
        names = [f"coordinate_order{p}" for p in range(1, 7)] + [
            "ours_compiled_order2", "ours_compiled_order3",
        ]  # fmt: skip
        for function in names:
            us = median(entry, function)
            row[function] = {"us": us, "ratio_to_floor": _ratio(us, floor)}
        table[f"nv{entry['nv']}"] = row
    return table


def accuracy_keys(name: str, best: dict) -> dict:
    """Flat figures of one accuracy scene: ours against the best-tuned DLS (and pink)."""
    ours, ours3, dls = best["ours order 2"], best["ours order 3"], best["DLS rate"]
    pink = best.get("pink", {})
    return {
        f"{name}_max_error_ours": ours["max_position_error"],
        f"{name}_max_error_ours_order3": ours3["max_position_error"],
        f"{name}_max_error_dls_best": dls["max_position_error"],
        f"{name}_max_error_pink_best": pink.get("max_position_error"),
        f"{name}_max_path_error_pink_best": pink.get("max_path_error"),
        f"{name}_max_joint_velocity_pink_best": pink.get("max_joint_velocity"),
        f"{name}_effort_fraction_ours": ours.get("effort_fraction"),
        f"{name}_effort_fraction_ours_order3": ours3.get("effort_fraction"),
        f"{name}_error_ratio_dls_best_to_ours": _ratio(
            dls["max_position_error"], ours["max_position_error"]
        ),
        f"{name}_max_path_error_ours": ours["max_path_error"],
        f"{name}_max_path_error_dls_best": dls["max_path_error"],
        f"{name}_max_joint_velocity_ours": ours["max_joint_velocity"],
        f"{name}_max_joint_velocity_dls_best": dls["max_joint_velocity"],
        f"{name}_reached_ours": ours["reached"],
        f"{name}_reached_ours_order3": ours3["reached"],
        f"{name}_dls_best_params": dls["params"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and sweep points")
    parser.add_argument("--out", type=Path, help="PNG/JSON folder (default results/[quick/])")
    parser.add_argument("--scenes", nargs="*", help="accuracy scenes (default: all registered)")
    parser.add_argument(
        "--servos", nargs="*", default=list(plant.SERVOS), choices=list(plant.SERVOS),
        help="servo tables to run (default: all, velocity first)",
    )  # fmt: skip
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--list", action="store_true", help="list registered scenes and exit")
    parser.add_argument("--timing-only", action="store_true", help="skip the accuracy scenes")
    args = parser.parse_args(argv)
    if args.list:
        for name, entry in scenes.SCENES.items():
            kinds = [k for k in ("accuracy", "timing") if getattr(entry, k)]
            print(f"{name:<22} {', '.join(kinds):<18} {entry.builder.__doc__.splitlines()[0]}")
        return 0
    start = time.perf_counter()
    out_dir = args.out or HERE / "results" / ("quick" if args.quick else "")
    cfg = settings(args.quick)
    accuracy_names = [] if args.timing_only else (args.scenes or scenes.names("accuracy"))
    timing_names = scenes.names("timing")
    built = {n: scenes.build(n) for n in dict.fromkeys(accuracy_names + timing_names)}
    servos = [plant.SERVOS[s] for s in args.servos]
    total = len(servos) * sum(accuracy.count(built[n], args.quick) for n in accuracy_names)
    total += len(timing_names)
    bar = Progress(total, "bench", enabled=not args.no_progress)
    acc, tim, plots = {}, {}, {}
    skipped: list[str] = []
    for name in accuracy_names:
        acc[name] = {}
        for servo in servos:
            bar.set(f"accuracy {name} ({servo.name} servo)")
            reason = plant.unavailable(servo, built[name])
            if reason:
                skipped.append(reason)
                continue
            acc[name][servo.name] = accuracy.evaluate(built[name], args.quick, bar.tick, servo)
        path = accuracy.plot(built[name], acc[name], out_dir).resolve()
        plots[name] = str(path.relative_to(HERE) if path.is_relative_to(HERE) else path)
    for name in timing_names:
        bar.set(f"timing {name}")
        tim[name] = time_scene(built[name], cfg, bar.tick)
    bar.close()
    bar.set("timing per servo")
    needed = {n: built.get(n) or scenes.build(n) for n in servo_costs.SCENES}
    per_servo = servo_costs.servo_costs(needed, cfg["repeats"], cfg["warmup"])
    fractions = timing.fraction_table({n: built[n] for n in accuracy_names}, servos)
    latency = timing.first_call_latency()
    for by_servo in acc.values():
        for evaluation in by_servo.values():
            evaluation.pop("_results")
    report = {
        "headline": headline(acc, tim) | {"first_call_latency": latency},
        "accuracy": acc,
        "timing": tim,
        "compiled_fraction": fractions,
        "servo_costs": per_servo,
        "plots": plots,
        "skipped": skipped,
        "settings": {"quick": args.quick, **cfg, "sweeps": _grids(args.quick)},
        "machine": {
            "python": platform.python_version(),
            "pinocchio": pin.__version__,
            "numpy": np.__version__,
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
        },
        "wall_time_s": time.perf_counter() - start,
        "command": "python benchmarks/run.py" + "".join(f" {a}" for a in (argv or sys.argv[1:])),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "latest.json").write_text(json.dumps(report, indent=2, default=float))
    text = "\n\n".join([markdown(report), servo_costs.costs_markdown(per_servo),
                          timing.fraction_markdown(fractions)])  # fmt: skip
    (out_dir / "latest.md").write_text(text + "\n")  # every table, as printed
    if args.json:
        print(json.dumps({**report["headline"], **report}, indent=2, default=float))
    else:
        print(text)
    return 0


def _grids(quick: bool) -> dict:
    return {k: v.tolist() for k, v in accuracy.sweep_grids(quick).items()}


if __name__ == "__main__":
    sys.exit(main())
