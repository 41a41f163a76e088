"""Clean singular starts with velocity jumps counted: timing error, path error and catch-up.

The package's UR5 and Panda singular starts (``speedratio_pin.sim.scenarios.singular_start``),
with Δq̇/h counted against the acceleration limit for every method, run by ours, pink and DLS
(``benchmarks/campaign.py``'s methods and settings, 1.5 T of overtime) on the velocity and
acceleration servos. Per run: the max position error against the task's timing, the max path
error, and for ours the largest delay t - τ of its task clock and the catch-up time (the last
instant its delay was above one period)::

    python tools/clean_starts.py
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _folder in (ROOT / "benchmarks", ROOT):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

import campaign  # noqa: E402
import plant  # noqa: E402
from scenes import Scene  # noqa: E402

from speedratio_pin.sim.scenarios import singular_start  # noqa: E402

ROBOTS = ("ur5", "panda")
SERVOS = ("velocity", "acceleration")


def scene(name: str) -> Scene:
    """The singular start of ``name`` with velocity jumps counted, tolerance 1 mm."""
    start = singular_start(name)
    limits = replace(start.limits, count_jumps=True)
    return Scene.from_scenario(start, limits=limits, reach_tolerance=campaign.TOLERANCE)


def _logged(method) -> list[float]:
    """Wrap ours' tracker so that each step's delay t - τ is recorded."""
    delays: list[float] = []
    step = method.tracker.step

    def logging_step(t, q, dq):
        command = step(t, q, dq)
        delays.append(float(command.info.delay))
        return command

    method.tracker.step = logging_step
    return delays


def row(case: Scene, family: str, servo: str) -> dict:
    """One run's figures."""
    method = campaign.make_method(family, case, plant.SERVOS[servo])
    delays = _logged(method) if family == "ours" else []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = plant.run(method, case, plant.SERVOS[servo], overtime=campaign.OVERTIME)
    outcome, reason = campaign.judge(result)
    h = 1.0 / case.rate
    late = [k * h for k, d in enumerate(delays) if d > h]
    return {
        "outcome": reason or outcome,
        "max": float(result.errors.max()),
        "path": float(plant.path_errors(case.task, result.positions).max()),
        "delay": max(delays) if delays else None,
        "caught_up": (late[-1] + h) if late else (0.0 if delays else None),
    }


def main() -> int:
    """Print the Markdown table."""
    print("| start | servo | method | outcome | max error [m] | path error [m] | max delay [s] "
          "| caught up at [s] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for name in ROBOTS:
        case = scene(name)
        for servo in SERVOS:
            for family in campaign.METHODS:
                r = row(case, family, servo)
                extra = ("—", "—") if r["delay"] is None else (f"{r['delay']:.3g}",
                                                               f"{r['caught_up']:.3g}")  # fmt: skip
                print(f"| {name} | {servo} | {family} | {r['outcome'][:60]} | {r['max']:.3g} | "
                      f"{r['path']:.3g} | {extra[0]} | {extra[1]} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
