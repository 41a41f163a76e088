"""CompiledTracker against Tracker, step by step, on the benchmark scenes (issue 14).

Usage::

    python benchmarks/equality.py [scene ...]     # default: every scene, orders 2 and 3

Both trackers step the measured states of one run of ``Tracker``. Per step and per part of the
command (q̇, q̈, q⃛) the relative difference max|a - b| / max|a| is taken; where it is above
1e-10, the general step's own rounding sensitivity is measured (its command's change when q and
q̇ move by 2 ulp, 4 draws) and the ratio of the difference to it is reported.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np
import scenes

from speedratio_pin import simulate
from speedratio_pin.compiled import CompiledTracker
from speedratio_pin.control.tracker import Tracker


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _parts(command, order):
    return [command.dq, command.ddq] + ([command.dddq] if order == 3 else [])


def compare(scene, order: int) -> dict:
    """Worst differences, steps above 1e-10, worst difference / sensitivity, fallbacks."""
    settings = dict(
        lead=scene.lead, order=order, kp=scene.kp, kv=scene.kv, limits=scene.limits,
        period=1.0 / scene.rate,
    )  # fmt: skip
    run = simulate(Tracker(scene.robot, scene.task, **settings), scene.q0, rate=scene.rate,
                   hold=order, duration=scene.duration)  # fmt: skip
    plain = Tracker(scene.robot, scene.task, compiled=False, **settings)
    fast = CompiledTracker(scene.robot, scene.task, **settings)
    for tracker in (plain, fast):
        tracker.set_period(1.0 / scene.rate, order)
        tracker.reset()
    rng = np.random.default_rng(0)
    worst, over, ratio = np.zeros(order), 0, 0.0
    for k in range(len(run.lead)):
        t, q, dq = run.times[k], run.q[k], run.dq[k]
        saved = (plain.clock._last, plain._last_rate, plain.lead)
        a, b = plain.step(t, q, dq), fast.step(t, q, dq)
        diffs = np.array([_rel(x, y) for x, y in zip(_parts(a, order), _parts(b, order))])
        worst = np.maximum(worst, diffs)
        if diffs.max() <= 1e-10:
            continue
        over += 1
        after = (plain.clock._last, plain._last_rate, plain.lead)
        sensitivity = np.zeros(order)
        for _ in range(4):
            plain.clock._last, plain._last_rate, plain.lead = saved
            qp = q + rng.choice([-2.0, 2.0], q.size) * np.spacing(q)
            dqp = dq + rng.choice([-2.0, 2.0], dq.size) * np.spacing(dq)
            c = plain.step(t, qp, dqp)
            moved = [_rel(x, y) for x, y in zip(_parts(a, order), _parts(c, order))]
            sensitivity = np.maximum(sensitivity, moved)
        plain.clock._last, plain._last_rate, plain.lead = after
        loose = diffs > 1e-10
        ratio = max(ratio, float((diffs[loose] / np.maximum(sensitivity[loose], 1e-300)).max()))
    return {
        "steps": len(run.lead), "worst": worst.tolist(), "above_1e-10": over,
        "worst_over_sensitivity": ratio, "paths": fast._fast.summary,
    }  # fmt: skip


def main(argv: list[str]) -> int:
    names = argv or list(scenes.SCENES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in names:
            scene = scenes.build(name)
            for order in (2, 3):
                print(name, order, compare(scene, order), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
