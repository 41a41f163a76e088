"""Hostile input at run time (issue 20, section 4): a corrupt or stale kernel cache, a 1-DOF
arm on the compiled path, absurd servo lags and delays, set-points outside the joint range,
and copies of a compiled tracker."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from speedratio_pin import Circle, Line, PolynomialTiming, Robot, Task, Tracker, simulate
from speedratio_pin.compiled import CompiledTracker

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


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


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
