"""Which path ran: the tracker's counters, the reasons, the PerformanceWarning (issue 23)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.compiled.fast import GENERAL_PATH, PERSISTENT
from speedratio_pin.compiled.layout import STATUS
from speedratio_pin.sim import scenarios


@pytest.fixture(scope="module")
def lamina():
    return scenarios.get("lamina")


def _run(tracker, scene, steps=40, h=None):
    """``steps`` steps of ``tracker`` on an ideal acceleration plant; the warnings raised."""
    h = h or 1.0 / scene.rate
    q, dq = scene.q0.copy(), np.zeros(scene.robot.nv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for k in range(steps):
            c = tracker.step(scene.task.t_start + k * h, q, dq)
            q, dq = q + c.dq * h + c.ddq * h * h / 2, c.dq + c.ddq * h
    return [w for w in caught if issubclass(w.category, srp.PerformanceWarning)]


def _tracker(scene, **kw):
    return srp.Tracker(scene.robot, scene.task, lead=scene.lead, period=1 / scene.rate, **kw)


def test_the_counters_add_up_and_name_the_first_step(lamina):
    tracker = _tracker(lamina)
    assert _run(tracker, lamina) == []
    assert tracker.compiled_steps + tracker.general_steps == 40
    assert tracker.fallback_reasons["first step"] == 1
    assert tracker.compiled_steps >= 36
    summary = tracker._fast.summary  # the kernel's own statuses are the reasons' names
    for name, count in tracker.fallback_reasons.items():
        if name in STATUS:
            assert summary[name] == count


def test_compiled_false_is_counted_and_not_warned(lamina):
    tracker = _tracker(lamina, compiled=False)
    assert _run(tracker, lamina, steps=5) == []
    assert tracker.fallback_reasons == {"compiled=False": 5} and tracker.compiled_steps == 0


class _OwnScaler(srp.TimeScaler):
    """A limiter of the user's own (a subclass: the kernel cannot know what it changes)."""


def test_a_stage_of_the_users_own_warns_once_naming_it(lamina):
    robot = lamina.robot
    joints = srp.control.tracker.JointMap(robot)
    limiter = _OwnScaler(lamina.limits, joints.names, joints.lower, joints.upper)
    tracker = srp.Tracker(robot, lamina.task, lead=lamina.lead, period=1 / lamina.rate,
                          limiter=limiter)  # fmt: skip
    caught = _run(tracker, lamina, steps=6)
    assert len(caught) == 1 and "a stage of the user's own: limiter" in str(caught[0].message)
    assert caught[0].filename == __file__  # points at the user's call
    assert tracker.fallback_reasons == {"a stage of the user's own: limiter": 6}
    tracker.reset()
    assert _run(tracker, lamina, steps=2) == []  # once per tracker, a new run included


def test_a_robot_the_kernel_cannot_express_warns_once(lamina):
    tracker = _tracker(lamina)
    tracker._fast.reason = "joint kind JointModelSpherical"  # as unsupported() would say
    caught = _run(tracker, lamina, steps=5)
    assert len(caught) == 1 and "unsupported: joint kind JointModelSpherical" in str(
        caught[0].message
    )
    assert tracker.general_steps == 5 and tracker.compiled_steps == 0


def test_every_reason_is_listed_with_why():
    assert {"first step", "unsupported", "a stage of the user's own"} <= set(GENERAL_PATH)
    assert set(STATUS[1:]) <= set(GENERAL_PATH)
    assert "compiled=False" not in PERSISTENT and "unsupported" in PERSISTENT
    assert all(isinstance(why, str) and why for _, why in GENERAL_PATH.values())


def test_the_python_only_modules_keep_the_kernel_cache(tmp_path):
    """An edit of fast.py (or of the other Python-side modules) does not recompile the kernels;
    they hold no jitted code, so numba compiles nothing from them."""
    from speedratio_pin.compiled.cache import HERE, PYTHON_ONLY, sources_digest

    for name in PYTHON_ONLY:
        text = (HERE / name).read_text()
        assert "jit(" not in text.replace("cached_jit(**options)", "") or name == "cache.py"
    (tmp_path / "step.py").write_text("x = 1\n")
    (tmp_path / "fast.py").write_text("y = 1\n")
    before = sources_digest(tmp_path)
    (tmp_path / "fast.py").write_text("y = 2\n")
    assert sources_digest(tmp_path) == before
    (tmp_path / "step.py").write_text("x = 2\n")
    assert sources_digest(tmp_path) != before


def _knocked(compiled: bool):
    """Issue 22's knock (lamina, limits 15/15, θ4 -0.2 rad at 1 s): statuses and commands."""
    scene = scenarios.get("lamina")
    tracker = scene.tracker(limits=srp.Limits(15.0, 15.0), compiled=compiled)
    robot, h = scene.robot, 1 / 90
    q, dq, statuses, commands = scene.q0.copy(), np.zeros(robot.nv), [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(int(round(scene.task.timing.duration * 90))):
            if k == 90:
                q[3] -= 0.2
            command = tracker.step(k * h, q, dq)
            statuses.append(str(command.info.status))
            commands.append(np.concatenate([command.dq, command.ddq]))
            q = robot.integrate(q, command.dq * h + command.ddq * h * h / 2)
            dq = command.dq + command.ddq * h
    return tracker, statuses, np.array(commands)


def test_recovering_exact_steps_are_compiled_with_the_general_paths_status():
    """After the degraded steps of a knock, the exact steps of the episode ("recovering") take
    the compiled path; the run is the general path's, status by status."""
    fast, fast_statuses, fast_commands = _knocked(True)
    plain, plain_statuses, plain_commands = _knocked(False)
    assert fast_statuses == plain_statuses
    assert "degraded" in fast_statuses and "recovering" in fast_statuses
    scale = np.abs(plain_commands).max()
    # through the lamina's θ2 dwell (n up to 1e3) a step's rounding difference grows to 1e-6
    # of the command scale in closed loop (test_compiled.py::test_simulate_compiled_against_plain)
    assert np.abs(fast_commands - plain_commands).max() <= 1e-5 * scale
    degraded = fast_statuses.count("degraded")
    # the episode holds the general path for its degraded steps (and at most the first exact
    # one after them), not for its recovering ones (12 here, and the exact ones until recovered)
    assert degraded <= fast.fallback_reasons["degraded episode"] <= degraded + 1
