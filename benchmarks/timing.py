"""Per-step cost: interleaved timing of every method on the same replayed states.

States (t, q, q̇) come from a closed-loop run of ours on the scene. Every repeat walks the states
once and, at each state, calls every timed function once in a random order (a new permutation
per state, fixed seed), each call timed alone with ``time.perf_counter_ns``; so slow phases of a
noisy machine hit all methods alike and no function always runs right after another (warm
caches). Warm-up calls come first and are not counted. Reports median and p95 per function [µs].

The floor is exactly the Pinocchio calls one general ``Tracker.step`` makes on the scene (traced
on a replayed state, then replayed on a private Data): no ``updateFramePlacements``, which the
tracker never calls; for a redundant arm it includes the self-motion rule's calls. Beside it:
``floor_core`` (the 3K + 3 calls of orders 2-3 without the redundancy's) and ``floor_kernel``
(the one call the compiled step makes, ``computeJointJacobians``, and the points' joint pose).

Ours is timed as a user calls it: ``Tracker.step`` itself, returning its ``Command`` (the
compiled trackers' with a lazy ``info``), for the general-path trackers and the compiled ones
alike, not through the benchmark's ``SpeedRatio.step`` (which copies the command into the
methods' own named tuple). Each timed call first resets the task clock (``clock.reset()``, a
few tens of ns, the same for every tracker) so that every replayed state starts the clock at its
own t. The baselines are timed through their ``step`` methods.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from time import perf_counter_ns

import numpy as np
import pinocchio as pin
import plant
from baselines_fast import CompiledDLS, NumpyDLS
from methods import PinkIK, ResolvedAccelerationDLS, ResolvedRateDLS, SpeedRatio, pink_available
from plant import run
from scenes import Scene

import speedratio_pin as srp
from speedratio_pin.compiled import CompiledTracker

__all__ = [
    "states", "interleaved", "floor_step", "traced_floor", "step_functions", "passes",
    "coordinate_functions", "first_call_latency", "compiled_fraction", "fraction_table",
]  # fmt: skip

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The paper's per-step time, MATLAB 2009a on 2011 hardware [s] (docs/design.md §4).
PAPER_STEP_S = 0.01


def states(scene: Scene, every: int = 1) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Measured (t, q, q̇) at every ``every``-th feedback instant of a run of ours (order 2)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = run(SpeedRatio(scene, 2), scene, substeps=1)  # sample k = feedback instant k
    if log.failure:
        raise RuntimeError(f"ours failed on {scene.name}: {log.failure}")
    return [(log.times[k], log.q[k], log.dq[k]) for k in range(0, len(log.times) - 1, every)]


def interleaved(
    functions: dict[str, Callable], inputs: list, repeats: int, warmup: int = 20, tick=None
) -> dict[str, dict]:
    """Median, p95 and count [µs] of each function over ``repeats`` passes of ``inputs``."""
    names = list(functions)
    for args in (inputs * (1 + warmup // max(len(inputs), 1)))[:warmup]:
        for name in names:
            functions[name](*args)
    samples = {name: [] for name in names}
    rng = np.random.default_rng(14)
    for _ in range(repeats):
        for args in inputs:
            for index in rng.permutation(len(names)):
                name = names[index]
                start = perf_counter_ns()
                functions[name](*args)
                samples[name].append(perf_counter_ns() - start)
        if tick:
            tick()
    return {
        name: {
            "median_us": float(np.median(v) / 1e3),
            "p95_us": float(np.percentile(v, 95) / 1e3),
            "calls": len(v),
        }
        for name, v in samples.items()
    }


def floor_step(robot: srp.Robot) -> Callable:
    """The core Pinocchio calls of one nonredundant step (order 3), on a private Data."""
    model, data = robot.model, robot.model.createData()
    frames, joint, placements = robot.frame_ids, robot.tip_joint, robot.point_frame_placements

    def call(t, q, dq, a=None, order: int = 3):
        a = dq if a is None else a
        pin.computeJointJacobians(model, data, q)
        for f in frames:
            pin.getFrameJacobian(model, data, f, _LWA)
        pin.forwardKinematics(model, data, q, dq, a)
        for f in frames:
            pin.getFrameClassicalAcceleration(model, data, f, _LWA)
        if order == 3:
            pin.computeForwardKinematicsDerivatives(model, data, q, dq, a)
            for placement in placements:
                pin.getPointClassicAccelerationDerivatives(model, data, joint, placement, _LWA)

    return call


_TRACED = (
    "computeJointJacobians", "getFrameJacobian", "forwardKinematics",
    "getFrameClassicalAcceleration", "computeForwardKinematicsDerivatives",
    "getPointClassicAccelerationDerivatives", "computeJointJacobiansTimeVariation",
    "getFrameJacobianTimeVariation", "updateFramePlacements", "framesForwardKinematics",
)  # fmt: skip


def traced_floor(tracker: srp.Tracker, state: tuple) -> tuple[Callable, list[str]]:
    """Replay of exactly the Pinocchio calls ``tracker.step`` makes at ``state``.

    The calls are recorded with their arguments during one general step; the replay makes the
    same calls with the state's q in place of the recorded configuration, on a private Data.
    """
    robot = tracker.robot
    calls: list[tuple[str, tuple]] = []
    originals = {name: getattr(pin, name) for name in _TRACED}

    def recorder(name, function):
        def wrapped(*args, **kwargs):
            calls.append((name, tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)))
            return function(*args, **kwargs)

        return wrapped

    t, q, dq = state
    saved = (tracker.clock._last, tracker._last_rate, tracker.lead)
    tracker.clock.reset()
    try:
        for name, function in originals.items():
            setattr(pin, name, recorder(name, function))
        tracker.general_step(t, q, dq)  # the general path
    finally:
        for name, function in originals.items():
            setattr(pin, name, function)
        tracker.clock._last, tracker._last_rate, tracker.lead = saved
    data = robot.model.createData()
    plan = []
    for name, args in calls:
        slots = [i for i, a in enumerate(args) if isinstance(a, np.ndarray) and a.shape == q.shape
                 and np.array_equal(a, q)]  # fmt: skip
        fixed = [data if a is robot.data else a for a in args]
        plan.append((originals[name], fixed, slots[0] if slots else None))

    def call(t, q, dq):
        for function, args, slot in plan:
            if slot is not None:
                args[slot] = q
            function(*args)

    return call, [name for name, _ in calls]


def kernel_floor(robot: srp.Robot) -> Callable:
    """The Pinocchio work of the compiled step: ``computeJointJacobians`` and one joint pose."""
    model, data, joint = robot.model, robot.model.createData(), robot.tip_joint
    compute = pin.computeJointJacobians

    def call(t, q, dq):
        compute(model, data, q)
        return data.oMi[joint].homogeneous

    return call


def _replayed(tracker: srp.Tracker) -> Callable:
    """tracker.step on replayed states: the task clock starts at each state's t (no delay)."""
    clock, step = tracker.clock, tracker.step

    def call(t, q, dq):
        clock.reset()
        return step(t, q, dq)

    return call


def step_functions(scene: Scene, inputs: list) -> tuple[dict[str, Callable], list[str], dict]:
    """Timed per-step functions on ``scene``, notes on what was left out, and the floors' calls.

    ``ours_order{2,3}``: ``Tracker.step`` by the general path only; ``ours_compiled_order{2,3}``:
    the :class:`~speedratio_pin.compiled.CompiledTracker`'s ``step`` (the same commands); both
    timed as :meth:`Tracker.step` itself (module docstring); ``dls_rate``: the
    methods.py DLS; ``dls_numpy``, ``dls_compiled``: the efficient ones of baselines_fast.py.
    """
    notes = []
    ours2, ours3 = SpeedRatio(scene, 2), SpeedRatio(scene, 3)
    for ours in (ours2, ours3):
        ours.tracker._fast = None  # the general path only (Tracker(compiled=False))
    compiled = {}
    for order in (2, 3):
        method = SpeedRatio(scene, order)
        method.tracker = scene_tracker(scene, order)
        compiled[order] = method
    start = (scene.task.t_start, scene.q0, np.zeros(scene.robot.nv))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ours in (ours2, ours3, *compiled.values()):  # pass the start check once
            ours.step(*start)
    probe = inputs[len(inputs) // 2]
    floor3, calls3 = traced_floor(ours3.tracker, probe)
    floor2, calls2 = traced_floor(ours2.tracker, probe)
    core = floor_step(scene.robot)
    gain = 0.5 * scene.rate
    functions = {
        "ours_order2": _replayed(ours2.tracker),
        "ours_order3": _replayed(ours3.tracker),
        "ours_compiled_order2": _replayed(compiled[2].tracker),
        "ours_compiled_order3": _replayed(compiled[3].tracker),
        "dls_rate": ResolvedRateDLS(scene, 1e-2, gain).step,
        "dls_numpy": NumpyDLS(scene, 1e-2, gain).step,
        "dls_compiled": CompiledDLS(scene, 1e-2, gain).step,
        "dls_accel": ResolvedAccelerationDLS(scene, 1e-2).step,
        "floor": floor3,
        "floor_order2": floor2,
        "floor_core": core,
        "floor_core_order2": lambda t, q, dq: core(t, q, dq, order=2),
        "floor_kernel": kernel_floor(scene.robot),
    }
    missing = pink_available()
    if missing is None:
        functions["pink"] = PinkIK(scene, 1e-6).step
    else:
        notes.append(f"pink skipped: {missing}")
    traced = {"floor": calls3, "floor_order2": calls2}
    return functions, notes, traced


def scene_tracker(scene: Scene, order: int) -> srp.Tracker:
    """The scene's tracker at ``order`` as a CompiledTracker (same settings as SpeedRatio)."""
    settings = dict(
        lead=scene.lead, order=order, kp=scene.kp, kv=scene.kv, limits=scene.limits,
        period=1.0 / scene.rate,
    )  # fmt: skip
    return CompiledTracker(scene.robot, scene.task, **settings)


_ARRAYS = ("dq", "ddq", "dddq", "q_next", "dq_hold")  # the commands' arrays (not ``info``)


def check_same(functions: dict[str, Callable], inputs: list) -> dict[str, float]:
    """Largest relative command difference of each fast variant from its reference.

    The commands' arrays are compared by name (``Tracker.step``'s Command also has ``info``).
    """
    pairs = {
        "ours_compiled_order2": "ours_order2", "ours_compiled_order3": "ours_order3",
        "dls_numpy": "dls_rate", "dls_compiled": "dls_rate",
    }  # fmt: skip
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for fast, reference in pairs.items():
            worst = 0.0
            for args in inputs:
                a, b = functions[reference](*args), functions[fast](*args)
                for name in _ARRAYS:
                    x, y = getattr(a, name, None), getattr(b, name, None)
                    if x is not None and y is not None:
                        scale = max(float(np.abs(x).max()), 1e-300)
                        worst = max(worst, float(np.abs(x - y).max()) / scale)
            out[fast] = worst
    return out


def first_call_latency() -> dict:
    """First-call latency in fresh processes: warm numba cache, then an empty (cold) one.

    Timed apart: the imports; building the ``Tracker``, which loads the kernels (compiles them
    with a cold cache); its first step (the general path: the start check); its first compiled
    step. ``first_step_total_s`` is the sum of all four: a fresh process's first command. The
    replayed states come from a run of a ``Tracker(compiled=False)`` made after these.
    """
    script = (
        "import time; t0 = time.perf_counter(); import warnings\n"
        "from speedratio_pin import Tracker, paper_example, simulate\n"
        "t1 = time.perf_counter(); s = paper_example()\n"
        "kw = dict(lead=s.lead, order=3, kp=s.kp, kv=s.kv, limits=s.limits, period=1/s.rate)\n"
        "t2 = time.perf_counter(); tr = Tracker(s.robot, s.task, **kw); t3 = time.perf_counter()\n"
        "run = simulate(Tracker(s.robot, s.task, compiled=False, **kw), s.q0, rate=s.rate,\n"
        "               hold=3, duration=0.1)\n"
        "warnings.simplefilter('ignore'); t4 = time.perf_counter()\n"
        "tr.step(run.times[0], run.q[0], run.dq[0]); t5 = time.perf_counter()\n"
        "tr.step(run.times[1], run.q[1], run.dq[1]); t6 = time.perf_counter()\n"
        "assert tr._fast.counts[0] == 1, tr._fast.summary\n"
        "print(t1 - t0, t3 - t2, t5 - t4, t6 - t5)\n"
    )
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    out = {}
    with tempfile.TemporaryDirectory() as cold:
        for label, extra in (("warm", {}), ("cold", {"NUMBA_CACHE_DIR": cold}), ("warm", {})):
            result = subprocess.run(
                [sys.executable, "-c", script], capture_output=True, text=True,
                env={**env, **extra}, cwd=root, check=True,
            )  # fmt: skip
            imports, tracker, first, compiled = map(float, result.stdout.split())
            out[label] = {
                "import_s": imports, "tracker_s": tracker, "first_step_s": first,
                "first_compiled_step_s": compiled,
                "first_step_total_s": imports + tracker + first + compiled,
            }  # fmt: skip
    return out


def passes(functions: dict[str, Callable]) -> dict[str, list[str]]:
    """The interleaved passes, each in a random order per state.

    ``steps``: every per-step function (ours general and compiled, the baselines, the floors);
    ``hot``: the compiled steps, the floors and the efficient DLS steps alone, the figures of
    the targets, without 0.3 ms general steps or pink flushing the caches between calls;
    ``growth``: coordinate() at orders 1-6 (up to ms each) with the floors and compiled steps.
    """
    steps = [n for n in functions if not n.startswith(("coordinate_order", "kinematic_state"))]
    floors = ["floor", "floor_order2", "floor_core", "floor_core_order2", "floor_kernel"]
    compiled = ["ours_compiled_order2", "ours_compiled_order3"]
    hot = compiled + floors + ["dls_numpy", "dls_compiled"]
    growth = [n for n in functions if n.startswith(("coordinate_order", "kinematic_state"))]
    return {"steps": steps, "hot": hot, "growth": growth + compiled + floors}


def coordinate_functions(scene: Scene, inputs: list) -> dict[str, Callable]:
    """coordinate() at orders 1, 2, 3 on a precomputed state, plus the state itself.

    Called with (t, q, dq) like the step functions. The path geometries and kinematic state of
    every input are computed beforehand, so only the solve is timed.
    """
    robot, task = scene.robot, scene.task
    lead = srp.method.coordination.resolve_lead(robot, scene.lead)
    top = srp.MAX_ORDER  # orders above 3 come from the Taylor-mode jets
    prepared = {t: (task.path_geometries(t, top), robot.state(q)) for t, q, _ in inputs}

    def order_fn(order: int):
        def call(t, q, dq):
            geometries, state = prepared[t]
            return srp.coordinate(robot, state, geometries, lead, order)

        return call

    functions = {f"coordinate_order{p}": order_fn(p) for p in range(1, top + 1)}
    functions["kinematic_state"] = lambda t, q, dq: robot.state(q)
    return functions


def compiled_fraction(scene: Scene, servo, order: int, learned: bool = False) -> dict:
    """The share of a closed-loop run's steps that took the compiled path (issue 23).

    Ours on ``scene`` with ``servo``'s plant (:func:`plant.run`), from the tracker's counters
    (``compiled_steps``, ``general_steps``, ``fallback_reasons``); ``learned``: a tracker built
    without ``period=``, which learns it from the step times.
    """
    method = SpeedRatio(scene, order, servo)
    if learned:
        method.tracker.period = None  # learn it from the steps, as in a user's own loop
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = run(method, scene, servo)
    tracker = method.tracker
    total = tracker.compiled_steps + tracker.general_steps
    return {
        "fraction": tracker.compiled_steps / total if total else None,
        "compiled": tracker.compiled_steps, "general": tracker.general_steps,
        "reasons": dict(tracker.fallback_reasons.most_common()),
        "failure": log.failure or None,
    }  # fmt: skip


def fraction_table(built: dict[str, Scene], servos: list) -> dict:
    """:func:`compiled_fraction` per scene, servo, order (2, 3), with and without ``period=``."""
    table: dict = {}
    for name, scene in built.items():
        for servo in servos:
            if plant.unavailable(servo, scene):
                continue
            row = {}
            for order in (2, 3):
                row[f"order{order}"] = compiled_fraction(scene, servo, order)
                row[f"order{order}_learned"] = compiled_fraction(scene, servo, order, True)
            table.setdefault(name, {})[servo.name] = row
    return table


def fraction_markdown(table: dict) -> str:
    """The compiled-fraction table in Markdown, with the commonest reasons of the general path."""
    lines = [
        "## Compiled fraction (steps that took the compiled path)", "",
        "| scene | servo | order 2 | order 3 | order 2, no period= | order 3, no period= "
        "| commonest general-path reasons (order 2) |",
        "|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for name, by_servo in table.items():
        for servo, row in by_servo.items():
            cells = [_percent(row[k]["fraction"]) for k in
                     ("order2", "order3", "order2_learned", "order3_learned")]  # fmt: skip
            reasons = ", ".join(f"{r} ({n})" for r, n in list(row["order2"]["reasons"].items())[:3])
            lines.append(f"| {name} | {servo} | {' | '.join(cells)} | {reasons} |")
    return "\n".join(lines)


def _percent(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} %"
