"""Per-step cost: interleaved timing of every method on the same replayed states.

States (t, q, q̇) come from a closed-loop run of ours on the scene. Every repeat walks the states
once and, at each state, calls every timed function once in a rotating order, each call timed
alone with ``time.perf_counter_ns``; so slow phases of a noisy machine hit all methods alike.
Warm-up calls come first and are not counted. Reports median and p95 per function [µs].
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from time import perf_counter_ns

import numpy as np
import pinocchio as pin
from methods import PinkIK, ResolvedAccelerationDLS, ResolvedRateDLS, SpeedRatio, pink_available
from plant import run
from scenes import Scene

import speedratio_pin as srp

__all__ = ["states", "interleaved", "floor_step", "step_functions", "coordinate_functions"]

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
    for r in range(repeats):
        for i, args in enumerate(inputs):
            shift = (r + i) % len(names)
            for name in names[shift:] + names[:shift]:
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
    """The Pinocchio calls alone that one step of ours (order 3) makes, on a private Data."""
    model, data = robot.model, robot.model.createData()
    frames, joint, placements = robot.frame_ids, robot.point_joint, robot.point_placements

    def call(t, q, dq, a=None, order: int = 3):
        a = dq if a is None else a
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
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


def _replayed(ours: SpeedRatio) -> Callable:
    """ours.step on replayed states: the task clock starts at each state's t (no delay)."""
    clock = ours.tracker.clock

    def step(t, q, dq):
        clock.reset()
        return ours.step(t, q, dq)

    return step


def step_functions(scene: Scene) -> tuple[dict[str, Callable], list[str]]:
    """Timed per-step functions on ``scene`` and notes on what was left out."""
    notes = []
    ours2, ours3 = SpeedRatio(scene, 2), SpeedRatio(scene, 3)
    start = (scene.task.t_start, scene.q0, np.zeros(scene.robot.nv))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ours in (ours2, ours3):  # pass the start check once
            ours.step(*start)
    floor = floor_step(scene.robot)
    functions = {
        "ours_order2": _replayed(ours2),
        "ours_order3": _replayed(ours3),
        "dls_rate": ResolvedRateDLS(scene, 1e-2, 0.5 * scene.rate).step,
        "dls_accel": ResolvedAccelerationDLS(scene, 1e-2).step,
        "floor": floor,
        "floor_order2": lambda t, q, dq: floor(t, q, dq, order=2),
    }
    missing = pink_available()
    if missing is None:
        functions["pink"] = PinkIK(scene, 1e-6).step
    else:
        notes.append(f"pink skipped: {missing}")
    return functions, notes


def coordinate_functions(scene: Scene, inputs: list) -> dict[str, Callable]:
    """coordinate() at orders 1, 2, 3 on a precomputed state, plus the state itself.

    Called with (t, q, dq) like the step functions. The path geometries and kinematic state of
    every input are computed beforehand, so only the solve is timed.
    """
    robot, task = scene.robot, scene.task
    lead = srp.coordination.resolve_lead(robot, scene.lead)
    top = min(srp.MAX_ORDER, 5)  # orders above 3 come from the Taylor-mode jets
    prepared = {t: (task.path_geometries(t, top), robot.state(q)) for t, q, _ in inputs}

    def order_fn(order: int):
        def call(t, q, dq):
            geometries, state = prepared[t]
            return srp.coordinate(robot, state, geometries, lead, order)

        return call

    functions = {f"coordinate_order{p}": order_fn(p) for p in range(1, top + 1)}
    functions["kinematic_state"] = lambda t, q, dq: robot.state(q)
    return functions
