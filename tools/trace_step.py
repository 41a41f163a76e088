"""Follow one measured configuration q through ``Tracker.general_step``: the modules it visits.

    python tools/trace_step.py [--at 90] [--servo acceleration|velocity|position]

Steps the paper's lamina run (``srp.paper_example()``, the general path) on its own measured
states up to step ``--at``, then traces that step: with ``sys.setprofile``, every call of a
function of the package that receives q itself (the same array) and every return from one.
Prints the modules where q is, in order, and counts the moves up a layer (the layers of
``tests/test_architecture.py``): the calls into a higher layer, and the returns to a caller in
a higher layer, which are the tracker taking a stage's result back to hand it on.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # this checkout's package and layers
from test_architecture import layer_of  # noqa: E402

import speedratio_pin as srp  # noqa: E402

PACKAGE = Path(srp.__file__).resolve().parent


def module_of(filename: str) -> str | None:
    """The package-relative module of a source file, or None outside the package."""
    path = Path(filename).resolve()
    if PACKAGE not in path.parents:
        return None
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts) or "__init__"


def trace(tracker, t: float, q: np.ndarray, dq: np.ndarray, follow_q: bool) -> list[tuple]:
    """(module, how) in order for one general step, how = "call" or "return".

    ``follow_q``: only the calls that receive q itself (the same array) and their returns;
    else every call between the package's functions. Consecutive repeats are merged.
    """
    stack: list[tuple[int, str]] = []  # the traced frames: (id, module)
    visits: list[tuple] = []

    def profile(frame, event, arg):
        if event not in ("call", "return"):
            return
        module = module_of(frame.f_code.co_filename)
        if module is None:
            return
        if event == "call":
            if follow_q and not any(value is q for value in frame.f_locals.values()):
                return
            stack.append((id(frame), module))
            visits.append((module, "call"))
        elif stack and stack[-1][0] == id(frame):
            stack.pop()
            if stack:
                visits.append((stack[-1][1], "return"))

    sys.setprofile(profile)
    try:
        tracker.general_step(t, q, dq)
    finally:
        sys.setprofile(None)
    return [v for i, v in enumerate(visits) if i == 0 or v[0] != visits[i - 1][0]]


def main() -> None:
    """Trace step --at of the lamina run and print the modules and the moves up a layer."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--at", type=int, default=90, help="the step to trace (default 90)")
    parser.add_argument("--servo", default="acceleration",
                        choices=["acceleration", "velocity", "position"])  # fmt: skip
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    example = srp.paper_example()
    servo = {"servo": args.servo}
    if args.servo == "position":
        servo["servo_time_constant"] = 2.0 / example.rate
    run = srp.simulate(example.tracker(compiled=False, **servo), example.q0, rate=example.rate,
                       plant=args.servo)  # fmt: skip
    tracker = example.tracker(compiled=False, **servo)
    for k in range(args.at):
        tracker.general_step(run.times[k], run.q[k], run.dq[k])
    k = args.at
    state = (run.times[k], np.array(run.q[k]), np.array(run.dq[k]))
    for follow_q in (True, False):
        visits = trace(tracker, *state, follow_q)
        tracker.reset()
        for j in range(k):
            tracker.general_step(run.times[j], run.q[j], run.dq[j])
        moves = list(zip(visits, visits[1:]))
        up = [(a[0], b[0], b[1]) for a, b in moves if layer_of(b[0]) > layer_of(a[0])]
        calls = [m for m in up if m[2] == "call"]
        print("q itself:" if follow_q else "every call of the step:")
        print("  " + " → ".join(v[0] for v in visits))
        print(f"  {len({v[0] for v in visits})} modules, {len(moves)} moves, {len(up)} up a "
              f"layer: {len(calls)} calls into a higher layer, {len(up) - len(calls)} returns")
        for a, b, how in calls:
            print(f"    call up: {a} → {b}")


if __name__ == "__main__":
    main()
