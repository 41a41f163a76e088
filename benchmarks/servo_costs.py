"""Step cost per servo, with and without ``period=``, beside the floor and an efficient DLS.

Ours on the acceleration, velocity and position servos, orders 2 and 3,
with ``period=`` and without it (the period learned from the step times), beside the Pinocchio
floor and the efficient numpy DLS, all in one interleaved pass per scene (``timing.interleaved``).

Scenes: the paper's 6R (``lamina``), the UR5 and the Panda on their regular lines (``ur5-line``,
``panda-ready-line``). Every tracker is ``Tracker.step`` as a user calls it (the compiled path
first), on the same replayed states (every state of a run of ours, so that a learned period sees
the run's own interval). The position servo has its lag (two periods, as ``plant.SERVOS``).
Reported per scene: the median step [µs] of each tracker, its ratio to the acceleration servo's
at the same order and period setting, to the floor (exactly the Pinocchio calls one general step
makes, ``timing.traced_floor``), and the compiled fraction of its replayed steps. A tracker
without ``period=`` is stepped at t0 and t0 + h before the pass: it has learned h by then.
"""

from __future__ import annotations

import warnings

import numpy as np
from baselines_fast import NumpyDLS
from methods import SpeedRatio
from plant import SERVOS
from scenes import Scene
from timing import _replayed, interleaved, states, traced_floor

__all__ = ["SCENES", "KINDS", "servo_costs", "costs_markdown"]

SCENES = ("lamina", "ur5-line", "panda-ready-line")
KINDS = ("acceleration", "velocity", "position")


def _tracker(scene: Scene, kind: str, order: int, learned: bool):
    """The scene's tracker on servo ``kind`` (the benchmarks' settings), its start check passed.

    ``learned``: built without ``period=`` and stepped at t0 and t0 + h: it has learned h.
    """
    tracker = SpeedRatio(scene, order, SERVOS[kind], learn_period=learned).tracker
    h, t0, q0 = 1.0 / scene.rate, scene.task.t_start, scene.q0
    dq0 = np.zeros(scene.robot.nv)
    tracker.step(t0, q0, dq0)
    if learned:
        tracker.step(t0 + h, q0, dq0)
        assert tracker._period is not None and abs(tracker._period - h) <= 1e-9 * h
    return tracker


def servo_costs(built: dict[str, Scene], repeats: int, warmup: int, names=SCENES,
                states_at_most: int | None = None) -> dict:  # fmt: skip
    """Per scene: the median step [µs], ratios and compiled fraction of each tracker.

    ``states_at_most``: time only the first so many replayed states (a smoke test).
    """
    table = {}
    for name in names:
        scene = built[name]
        inputs = states(scene)[1:][:states_at_most]
        functions, trackers = {}, {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for kind in KINDS:
                for order in (2, 3):
                    for learned in (False, True):
                        key = f"{kind}_order{order}" + ("_learned" if learned else "")
                        trackers[key] = tracker = _tracker(scene, kind, order, learned)
                        functions[key] = _replayed(tracker)
            floor, _ = traced_floor(trackers["acceleration_order3"], inputs[len(inputs) // 2])
            functions["floor"] = floor
            functions["dls_numpy"] = NumpyDLS(scene, 1e-2, 0.5 * scene.rate).step
            for tracker in trackers.values():
                tracker.compiled_steps = tracker.general_steps = 0
            stats = interleaved(functions, inputs, repeats, warmup)
        table[name] = _rows(stats, trackers)
    return table


def _rows(stats: dict, trackers: dict) -> dict:
    floor, dls = stats["floor"]["median_us"], stats["dls_numpy"]["median_us"]
    rows = {"floor_us": floor, "dls_numpy_us": dls}
    for key, tracker in trackers.items():
        kind, rest = key.split("_", 1)
        reference = stats["acceleration_" + rest]["median_us"]
        us = stats[key]["median_us"]
        steps = tracker.compiled_steps + tracker.general_steps
        rows[key] = {
            "median_us": us, "to_acceleration": us / reference, "to_floor": us / floor,
            "to_dls": us / dls, "compiled": tracker.compiled_steps / steps if steps else 0.0,
        }  # fmt: skip
    for key in [k for k in trackers if k.endswith("_learned")]:
        rows[key]["to_given_period"] = rows[key]["median_us"] / rows[key[: -len("_learned")]][
            "median_us"
        ]
    return rows


def costs_markdown(table: dict) -> str:
    """The table: scene, servo, order, period given / learned, µs and ratios."""
    lines = [
        "| scene | servo | order | period | step [µs] | / acceleration | / floor | / DLS "
        "| / period given | compiled |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, rows in table.items():
        for key, row in rows.items():
            if not isinstance(row, dict):
                continue
            kind, order = key.split("_")[0], key.split("order")[1][0]
            learned = key.endswith("_learned")
            given = f"{row['to_given_period']:.2f}" if learned else "—"
            lines.append(
                f"| {name} | {kind} | {order} | {'learned' if learned else 'given'} "
                f"| {row['median_us']:.1f} | {row['to_acceleration']:.2f} | {row['to_floor']:.2f} "
                f"| {row['to_dls']:.2f} | {given} | {row['compiled']:.1%} |"
            )
        lines.append(f"| {name} | floor | | | {rows['floor_us']:.1f} | | | | | |")
        lines.append(f"| {name} | DLS (numpy) | | | {rows['dls_numpy_us']:.1f} | | | | | |")
    return "\n".join(lines)

