"""``speedratio-pin compile``: compile (or load) the compiled step's kernels ahead of time.

numba compiles the kernels of :mod:`speedratio_pin.compiled` at their first use, inside the
first ``Tracker()`` of a process (tens of seconds with an empty cache), and caches them on disk
(:mod:`speedratio_pin.compiled.cache`: ``$NUMBA_CACHE_DIR`` when set, else the package's
``compiled/__pycache__``, else numba's user cache). Run once after installing (or upgrading),
this command fills the cache, so that the first ``Tracker()`` of a control program only loads
them. It builds one tracker per servo and order on a 6R (the lamina) and a redundant 7R
(the Panda), whose construction loads the kernels (``FastStep``'s warm-up), and prints
the time it took and where the cache lives.
"""

from __future__ import annotations

import json
import time

__all__ = ["DESCRIPTION", "add_command", "compile_kernels", "warm_up"]

_SCENES = ("lamina", "panda-singular-start")  # 6R and a redundant 7R: the kernels' cases
DESCRIPTION = (
    "Compile (or load from the cache) the compiled step's kernels now, instead of inside the "
    "first Tracker() of a control program (tens of seconds with an empty cache). Run it once "
    "after installing or upgrading. The cache is $NUMBA_CACHE_DIR when set, else the package's "
    "compiled/__pycache__ when writable, else numba's user cache; a change of the kernels' "
    "sources compiles them again."
)
_SERVOS = ("acceleration", "velocity", "position")


def add_command(commands, add) -> None:
    """Register ``compile`` with ``add(commands, name, summary, description)`` of main.py."""
    parser = add(commands, "compile", "compile (or load) the compiled step's kernels now",
                 DESCRIPTION)  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.set_defaults(handler=compile_kernels)


def _dispatchers() -> list:
    """Every numba dispatcher of :mod:`speedratio_pin.compiled`'s modules."""
    import sys

    from numba.core.dispatcher import Dispatcher

    from .. import compiled  # noqa: F401 (drops a stale cache, imports the kernels)

    found: dict[int, object] = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("speedratio_pin.compiled.") and module is not None:
            for value in vars(module).values():
                if isinstance(value, Dispatcher):
                    found[id(value)] = value
    return list(found.values())


def warm_up() -> int:
    """Build a tracker per scene, servo and order (loading the kernels); how many were built."""
    import warnings

    from ..control.tracker import Tracker
    from ..sim import scenarios

    built = 0
    with warnings.catch_warnings():  # a servo left to the general path: not this command's
        warnings.simplefilter("ignore")
        for name in _SCENES:
            scene = scenarios.get(name)
            for servo in _SERVOS:
                for order in (2, 3):
                    Tracker(scene.robot, scene.task, lead=scene.lead, order=order, servo=servo,
                            period=1.0 / scene.rate)  # fmt: skip
                    built += 1
    return built


def compile_kernels(args) -> int:
    """``speedratio-pin compile``: load or compile the kernels; print the time and the cache."""
    start = time.perf_counter()
    dispatchers = _dispatchers()
    imported = time.perf_counter()
    trackers = warm_up()
    done = time.perf_counter()
    compiled = sum(sum(d.stats.cache_misses.values()) for d in dispatchers)
    loaded = sum(sum(d.stats.cache_hits.values()) for d in dispatchers)
    paths = sorted({d.stats.cache_path for d in dispatchers if d.stats.cache_path})
    figures = {
        "seconds": done - start, "import_s": imported - start, "trackers": trackers,
        "compiled": compiled, "loaded": loaded, "cache": paths,
    }  # fmt: skip
    if getattr(args, "json", False):
        print(json.dumps(figures))
        return 0
    what = (f"compiled {compiled} kernel specializations" if compiled
            else f"loaded {loaded} kernel specializations from the cache")  # fmt: skip
    print(f"speedratio-pin compile: {what} in {done - start:.1f} s ({trackers} trackers built)")
    print(f"cache: {', '.join(paths) or '(none: NUMBA_DISABLE_JIT?)'}")
    print("(NUMBA_CACHE_DIR moves it; a change of the kernels' sources compiles them again)")
    return 0
