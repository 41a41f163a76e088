"""A new path type is one class (plus one registration to name it in task files).

The parabola below lives in this file only: a Task takes it as it is (it answers
``derivatives(σ, m)``, the Curve protocol), a Tracker tracks it, and a registered builder makes
``type = "parabola"`` a task-file path type.
"""

from __future__ import annotations

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.taskfiles import values as taskfile_values
from speedratio_pin.taskfiles.paths import PATH_TYPES, path_type
from speedratio_pin.taskfiles.taskfile import load_task_file

Q0 = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2]


class Parabola:
    """R(σ) = start + σ u + bend σ² w: a planar parabola with analytic derivatives."""

    def __init__(self, start, along, bend, normal):
        self.start = np.asarray(start, float)
        self.along = np.asarray(along, float)
        self.bend = float(bend)
        self.normal = np.asarray(normal, float)

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        out = np.zeros((m + 1, 3))
        out[0] = self.start + sigma * self.along + self.bend * sigma**2 * self.normal
        if m >= 1:
            out[1] = self.along + 2 * self.bend * sigma * self.normal
        if m >= 2:
            out[2] = 2 * self.bend * self.normal
        return out


def _parabola_task(table, pose, duration, degree, offsets) -> srp.Task:
    """``type = "parabola"``: ``length`` along x from the tool, bending by ``bend`` along z."""
    length = taskfile_values.number(table, "length", section="path", positive=True)
    bend = taskfile_values.number(table, "bend", 0.0, section="path")
    curve = Parabola(pose.translation, [1.0, 0.0, 0.0], bend, [0.0, 0.0, 1.0])
    timing = srp.PolynomialTiming.rest_to_rest(duration, 0.0, length, degree)
    return srp.Task(curve, timing, offsets, srp.ConstantOrientation(pose.rotation))


@pytest.fixture
def parabola_type():
    path_type("parabola", ("length", "bend"))(_parabola_task)
    yield PATH_TYPES.get("parabola")
    PATH_TYPES.unregister("parabola")


def test_the_parabola_is_a_curve():
    assert isinstance(Parabola([0, 0, 0], [1, 0, 0], 1.0, [0, 0, 1]), srp.Curve)


def test_a_task_takes_the_new_path_and_a_tracker_tracks_it():
    robot = srp.Robot.from_example("ur5")
    q0 = np.array(Q0)
    pose = robot.tip_pose(q0)
    curve = Parabola(pose.translation, [0.0, 1.0, 0.0], 2.0, [0.0, 0.0, 1.0])
    timing = srp.PolynomialTiming.rest_to_rest(2.0, 0.0, 0.1)
    task = srp.Task(curve, timing, robot.points, srp.ConstantOrientation(pose.rotation))
    run = srp.simulate(srp.Tracker(robot, task, kp=250.0, kv=70.0), q0, rate=100.0)
    assert run.status == "succeeded", run.failure
    assert run.max_position_error < 1e-5
    np.testing.assert_allclose(run.positions[-1], task.positions(task.t_end), atol=1e-5)


def test_a_registered_path_type_reads_from_a_task_file(parabola_type, tmp_path):
    file = tmp_path / "parabola.toml"
    file.write_text(
        f'robot = "ur5"\nq0 = {Q0}\nrate = 100.0\n[timing]\nduration = 2.0\n'
        '[path]\ntype = "parabola"\nlength = 0.1\nbend = 1.5\n'
    )
    case = load_task_file(file)
    assert isinstance(case.task.curve, Parabola) and case.task.curve.bend == 1.5
    run = srp.simulate(case.tracker(), case.q0, case.duration, rate=case.rate)
    assert run.status == "succeeded", run.failure
    assert run.max_position_error < 1e-5


def test_the_path_type_keys_are_checked(parabola_type, tmp_path):
    file = tmp_path / "typo.toml"
    file.write_text(
        f'robot = "ur5"\nq0 = {Q0}\n[timing]\nduration = 2.0\n'
        '[path]\ntype = "parabola"\nlenght = 0.1\n'
    )
    with pytest.raises(srp.TaskError, match="did you mean 'length'"):
        load_task_file(file)


def test_an_unregistered_type_lists_the_registered_ones(tmp_path):
    file = tmp_path / "parabola.toml"
    file.write_text(
        f'robot = "ur5"\nq0 = {Q0}\n[timing]\nduration = 2.0\n[path]\ntype = "parabola"\n'
    )
    with pytest.raises(srp.TaskError, match="unknown path type") as info:
        load_task_file(file)
    assert info.value.choices == PATH_TYPES.names() and "parabola" not in PATH_TYPES
