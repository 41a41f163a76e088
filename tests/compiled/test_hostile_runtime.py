"""Hostile input at run time (issue 20, section 4): a corrupt or stale kernel cache, a 1-DOF
arm on the compiled path, absurd servo lags and delays, set-points outside the joint range,
and copies of a compiled tracker."""

from __future__ import annotations

import copy
import json
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core import config
from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

from speedratio_pin import (
    Circle,
    Limits,
    Line,
    PolynomialTiming,
    Robot,
    Task,
    TaskError,
    Tracker,
    paper_example,
    simulate,
)
from speedratio_pin.compiled import CompiledTracker, cache, kernels
from speedratio_pin.control.servo import MAX_LAG_PERIODS, Servo

ROOT = Path(__file__).resolve().parents[2]

#: numba caches only what it compiles: with NUMBA_DISABLE_JIT=1 there is no kernel cache
needs_jit = pytest.mark.skipif(config.DISABLE_JIT, reason="no kernel cache without numba's JIT")

TIGHT = 1e-10  # relative agreement of compiled and general commands (as in test_compiled.py)

ONE_DOF_URDF = """<?xml version="1.0"?>
<robot name="one_{kind}">
  <link name="base"/><link name="link1"/><link name="tool"/>
  <joint name="joint1" type="{kind}"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="{axis}"/>
    <limit lower="{lower}" upper="{upper}" effort="10" velocity="3"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link1"/><child link="tool"/>
    <origin xyz="0.5 0 0"/></joint>
</robot>
"""


def one_dof(tmp_path, kind: str = "revolute"):
    """A 1-DOF arm (one control point at the tool) and a task on its reachable set.

    Revolute about z at height 0.1 with a 0.5 m link: the tool's circle, 0.3 -> 1.3 rad.
    Prismatic along x: the tool's line, 0.5 + 0.1 -> 0.5 + 0.4 m.
    """
    axis, lower, upper = ("0 0 1", -3.1, 3.1) if kind == "revolute" else ("1 0 0", -0.5, 0.5)
    path = tmp_path / f"one_{kind}.urdf"
    path.write_text(ONE_DOF_URDF.format(kind=kind, axis=axis, lower=lower, upper=upper))
    robot = Robot.from_urdf(path, tip="tool", points=[[0.0, 0.0, 0.0]])
    if kind == "revolute":
        q0 = np.array([0.3])
        curve, timing = Circle([0.0, 0.0, 0.1], 0.5), PolynomialTiming.rest_to_rest(1.0, 0.3, 1.3)
    else:
        q0 = np.array([0.1])
        curve, timing = (
            Line([0.5, 0.0, 0.1], [1.0, 0.0, 0.0]),
            PolynomialTiming.rest_to_rest(1.0, 0.1, 0.4),
        )
    task = Task(curve, timing, robot.points)
    assert np.abs(task.positions(0.0) - robot.positions(q0)).max() < 1e-12  # on the path
    return robot, task, q0


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


# -- item 3: a 1-DOF arm on the compiled path -----------------------------------------------


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_one_dof_arm_takes_the_compiled_path_with_the_general_commands(tmp_path, kind, order):
    """Pinocchio gives a 1-DOF model's Jacobian as (6,), not (6, 1): the kernel raised numba's
    TypingError at every Tracker() (and order 3's general path a matmul ValueError)."""
    robot, task, q0 = one_dof(tmp_path, kind)
    rate = 100.0
    run = simulate(Tracker(robot, task, order=order), q0, rate=rate, hold=order)
    assert run.status == "succeeded", run.meta["failure"]
    plain = Tracker(robot, task, order=order, compiled=False)
    fast = CompiledTracker(robot, task, order=order)
    for tracker in (plain, fast):
        tracker.set_period(1.0 / rate, order)
        tracker.reset()
    for k in range(len(run.lead)):
        a = plain.step(run.times[k], run.q[k], run.dq[k])
        b = fast.step(run.times[k], run.q[k], run.dq[k])
        parts = ("dq", "ddq", "q_next", "dq_hold") + (("dddq",) if order == 3 else ())
        for name in parts:
            assert _rel(getattr(a, name), getattr(b, name)) <= TIGHT, (k, name)
        assert plain.clock._last == fast.clock._last and plain.lead == fast.lead
    assert fast._fast.reason is None
    assert fast._fast.counts[0] == len(run.lead) - 1  # all but the first (start check)


# -- items 1, 2: the kernels' on-disk cache -------------------------------------------------


def _run_python(code: str, env: dict, cwd) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter that imports this worktree's package."""
    full = {**os.environ, **env, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-c", code], env=full, cwd=cwd, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip


CORRUPT_RUN = """
import json
import warnings
warnings.simplefilter("always")
from speedratio_pin import Tracker, paper_example, simulate
scenario = paper_example()
with warnings.catch_warnings(record=True) as caught:
    tracker = Tracker(scenario.robot, scenario.task, period=1 / 90)
run = simulate(tracker, scenario.q0, duration=0.2)
steps = len(run.lead)
print(json.dumps([[type(w.message).__name__ for w in caught], run.status, steps,
                  int(tracker._fast.counts[0])]))
"""


@needs_jit
@pytest.mark.parametrize("part", ["index", "data"])
def test_a_corrupt_kernel_cache_is_rebuilt_with_one_warning(tmp_path, part):
    """Garbage in a kernel's cache files raised UnpicklingError (or ValueError, EOFError, ...)
    at every Tracker() until the cache was deleted; now the bad entries are rebuilt, once.

    A copy of this process's cache in a private NUMBA_CACHE_DIR, so only ``clock_at`` (small)
    compiles again and the real cache is not touched.
    """
    scenario = paper_example()
    Tracker(scenario.robot, scenario.task, period=1 / 90)  # this process's cache is complete
    numba_dir = tmp_path / "numba"
    location = numba_dir / UserProvidedCacheLocator.get_suitable_cache_subpath(
        str(cache.HERE / "layout.py")
    )
    shutil.copytree(kernels.clock_at._cache.cache_path, location)
    # every data file: which one this process loads depends on its CPU (NUMBA_CPU_NAME)
    name = "task_terms.clock_at-*.py*." + ("nbi" if part == "index" else "*.nbc")
    bad = sorted(location.glob(name))
    assert bad, name
    for path in bad:
        path.write_bytes(np.random.default_rng(3).bytes(300))
    env = {"NUMBA_CACHE_DIR": str(numba_dir), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    for warned in (["KernelCacheWarning"], []):  # then rebuilt: it loads, without a warning
        done = _run_python(CORRUPT_RUN, env, tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        caught, status, steps, compiled = json.loads(done.stdout)
        assert caught == warned and status == "succeeded" and compiled == steps - 1


def _stale_sources(folder):
    folder.mkdir(parents=True)
    (folder / "step.py").write_text("x = 1\n")
    (folder / "solves.py").write_text("y = 2\n")


def _numba_locations(folder) -> list:
    """Where numba's own locators (numba.core.caching) cache a function of ``folder``."""

    def function():
        pass

    source = str(folder / "step.py")
    return [
        Path(locator(function, source).get_cache_path())
        for locator in (UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator)
    ]


@needs_jit
def test_stale_kernels_are_dropped_in_every_cache_location(tmp_path, monkeypatch):
    """NUMBA_CACHE_DIR's subfolder, the __pycache__ and numba's user-wide directory: each is
    checked (the old check cleaned the __pycache__ only, and numba used NUMBA_CACHE_DIR)."""
    folder = tmp_path / "src" / "compiled"
    _stale_sources(folder)
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    locations = _numba_locations(folder)
    assert cache.cache_locations(folder) == locations  # numba's order, too
    assert len(set(locations)) == 3 and all(str(tmp_path) in str(p) for p in locations)
    assert not cache.drop_stale(folder)  # nothing cached yet: the location in use is stamped
    assert (locations[0] / cache.STAMP).exists() and not locations[1].exists()
    stale = []
    for location in locations:
        location.mkdir(parents=True, exist_ok=True)
        stale += [
            location / "step.step_kernel-1.py311.nbi",
            location / "step.step_kernel-1.py311.1.nbc",
        ]
    for path in stale:
        path.write_bytes(b"old")
    assert cache.drop_stale(folder)  # two locations without a record of their sources
    assert [p.exists() for p in stale] == [True, True] + [False] * 4
    for path in stale:
        path.write_bytes(b"new")
    assert not cache.drop_stale(folder) and all(p.exists() for p in stale)  # same sources
    (folder / "solves.py").write_text("y = 3\n")  # a callee's file only
    assert cache.drop_stale(folder) and not any(p.exists() for p in stale)


KERNEL_A = """import numba
from kernel_b import g

@numba.njit(cache=True)
def f():
    return g() + 1
"""
KERNEL_B = """import numba

@numba.njit(cache=True)
def g():
    return {value}
"""
EDITED_RUN = """import sys
from pathlib import Path
sys.path.insert(0, {folder!r})
if sys.argv[-1] == "checked":
    from speedratio_pin.compiled.cache import drop_stale
    drop_stale(Path({folder!r}))
import kernel_a
print(kernel_a.f())
"""


@needs_jit
def test_an_edited_callee_is_compiled_again_with_numba_cache_dir(tmp_path):
    """End to end: numba caches f with g compiled in, keyed on f's file only; with
    NUMBA_CACHE_DIR set an edit of g's file ran the old g until drop_stale looked there."""
    folder = tmp_path / "kernels"
    folder.mkdir()
    (folder / "kernel_a.py").write_text(KERNEL_A)
    (folder / "kernel_b.py").write_text(KERNEL_B.format(value=1))
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}

    def run(mode: str) -> str:
        code = EDITED_RUN.format(folder=str(folder)) + f"# {mode}\n"
        done = subprocess.run(
            [sys.executable, "-c", code, mode], env={**os.environ, **env,
            "PYTHONPATH": str(ROOT)}, cwd=tmp_path, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout.strip()

    assert run("checked") == "2"
    (folder / "kernel_b.py").write_text(KERNEL_B.format(value=5))
    assert run("unchecked") == "2"  # numba alone: the stale g inside the cached f
    assert run("checked") == "6"
    assert not (folder / "__pycache__").exists() or not list((folder / "__pycache__").glob("*.nb?"))


# -- item 4: a position servo's set-points, absurd lags and delays --------------------------


def _position_run(lag: float, upper_first: float):
    """The paper's lamina on a position servo of lag ``lag``, joint 1 ranged to ``upper_first``."""
    scenario = paper_example()
    upper = np.full(6, np.pi)
    upper[0] = upper_first
    limits = Limits(velocity=15.0, acceleration=15.0, lower=-np.full(6, np.pi), upper=upper)
    tracker = Tracker(
        scenario.robot, scenario.task, servo="position", servo_time_constant=lag,
        lead=scenario.lead, kp=scenario.kp, kv=scenario.kv, limits=limits,
    )  # fmt: skip
    return tracker, simulate(tracker, scenario.q0, rate=scenario.rate)


def test_setpoints_outside_the_joint_range_are_violations(monkeypatch):
    """A lag of 0.3 s (27 periods) puts q_next about T q̇ ahead: joint 1 stops at 0.348 rad, and
    set-points placed without that lead pass 0.35; they were not checked, and the run said
    succeeded. Here the tracker is made to forget the lead (Servo.setpoint_lead = 1)."""
    monkeypatch.setattr(Servo, "setpoint_lead", lambda self, period: 1.0)
    tracker, run = _position_run(0.3, 0.35)
    motion = np.array([tracker.joints.positions(q) for q in run.q])
    assert motion[:, 0].max() < 0.35  # the motion itself stays in the range
    assert run.meta["violations"]["position"] > 0 and run.status == "failed"
    assert "left the limits" in run.failure
    _, roomy = _position_run(0.3, 0.4)  # set-points inside the range: nothing counted
    assert roomy.meta["violations"]["position"] == 0 and roomy.status == "succeeded"


def test_a_lagging_servos_setpoints_stay_inside_the_joint_range():
    """The same run with the lead counted: the braking bound counts the set-point's 1 / (1 -
    e^(-h/T)) steps ahead, so no set-point leaves the range. Joint 1 must then crawl near 0.35
    (q̇ <= room / T): the path needs more, the steps degrade, and the run fails on its error,
    not on a limit. With room to spare it succeeds as before."""
    tracker, run = _position_run(0.3, 0.35)
    assert not any(run.meta["violations"].values())
    assert run.status == "failed" and "max error" in run.failure
    assert run.status_counts().get("degraded", 0) > 0
    _, roomy = _position_run(0.3, 0.4)
    assert not any(roomy.meta["violations"].values()) and roomy.status == "succeeded"


def test_absurd_servo_lags_are_refused():
    """servo_time_constant=1e9 made q_next 1e8 rad and the run succeeded; now T must be finite,
    at most the task's duration and at most MAX_LAG_PERIODS feedback periods."""
    scenario = paper_example()
    robot, task = scenario.robot, scenario.task
    for lag in (1e9, np.inf, np.nan, -0.1, task.timing.duration * 1.01):
        with pytest.raises(TaskError, match="servo_time_constant must be"):
            Tracker(robot, task, servo="position", servo_time_constant=lag)
    lag = 2.0  # within the task's duration (3.5 s): too slow for a 1 ms period only
    with pytest.raises(TaskError, match="at most 1000 feedback periods"):
        Tracker(robot, task, servo="position", servo_time_constant=lag, period=1e-3)
    tracker = Tracker(robot, task, servo="position", servo_time_constant=lag, period=0.01)
    with pytest.raises(TaskError, match="at most 1000 feedback periods"):
        tracker.set_period(1e-3)
    assert tracker.period == 0.01  # refused: nothing changed
    assert MAX_LAG_PERIODS * 0.01 >= lag  # the bound the accepted one is within


def test_simulate_refuses_absurd_plant_lags_and_delays():
    scenario = paper_example()
    tracker = Tracker(scenario.robot, scenario.task, servo="position", lead=scenario.lead)
    for lag in (1e9, 20.0):  # 1e9: > the task's 3.5 s; 20 s also > 1000 periods of 1/90 s
        with pytest.raises(TaskError, match="time_constant must be at most"):
            simulate(tracker, scenario.q0, rate=scenario.rate, time_constant=lag)
    assert tracker.servo.time_constant is None  # not told anything
    steps = round(scenario.task.timing.duration * scenario.rate)
    for delay in (10**9, steps):
        with pytest.raises(TaskError, match="delay must be shorter than the run"):
            simulate(tracker, scenario.q0, rate=scenario.rate, delay=delay)
    assert tracker.measurement_delay is None
    run = simulate(tracker, scenario.q0, rate=scenario.rate, delay=89, duration=1.0)  # 90 steps
    assert run.meta["delay_samples"] == 89 and run.failure == ""
    with pytest.raises(TaskError, match=r"delay must be shorter than the run \(90 samples"):
        simulate(tracker, scenario.q0, rate=scenario.rate, delay=90, duration=1.0)


# -- item 5: copies of a compiled tracker ---------------------------------------------------


def _pickled(tracker):
    return pickle.loads(pickle.dumps(tracker))


@pytest.mark.parametrize("make_copy", [copy.deepcopy, _pickled], ids=["deepcopy", "pickle"])
def test_a_copied_compiled_tracker_is_independent_and_steps_alike(make_copy):
    """copy.deepcopy and pickle raised TypeError (a Boost.Python function in the compiled
    step). The copy, made mid-run, steps to the very same commands, and stepping it through
    the rest of the run first leaves the original where it was."""
    scenario = paper_example()
    settings = dict(lead=scenario.lead, kp=scenario.kp, kv=scenario.kv, limits=scenario.limits)
    run = simulate(Tracker(scenario.robot, scenario.task, **settings), scenario.q0)
    original = Tracker(scenario.robot, scenario.task, period=1 / 90, **settings)
    states = list(zip(run.times, run.q, run.dq))
    for state in states[:20]:
        original.step(*state)
    twin = make_copy(original)
    assert twin._fast is not original._fast and twin._fast.tracker is twin
    assert np.array_equal(twin._fast.counts, original._fast.counts)
    ahead = [twin.step(*state) for state in states[20:]]
    behind = [original.step(*state) for state in states[20:]]
    for a, b in zip(ahead, behind):
        for name in ("dq", "ddq", "q_next", "dq_hold"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.info.task_time == b.info.task_time and a.info.lead == b.info.lead
    assert np.array_equal(twin._fast.counts, original._fast.counts)
    assert original._fast.counts[0] >= 0.9 * len(states)  # both on the compiled path
