"""Task.line, Task.circle, Task.screw: tasks that start at a given pose (task.py)."""

import numpy as np
import pinocchio as pin
import pytest

from speedratio_pin import Task, TaskError
from speedratio_pin.taskfiles.taskfile import load_task_file

OFFSETS = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
START = pin.SE3(pin.exp3(np.array([0.3, -0.2, 0.5])), np.array([0.4, -0.1, 0.6]))


def _points(start: pin.SE3) -> np.ndarray:
    return OFFSETS @ start.rotation.T + start.translation


@pytest.mark.parametrize(
    "task",
    [
        Task.line(START, [0.0, 0.0, 0.1], 2.0, OFFSETS),
        Task.circle(START, [0.0, 0.1, 0.0], 1.0, 2.0, OFFSETS),
        Task.screw(START, [0.05, 0.0, 0.05, 0.0, 0.0, 0.5], 2.0, OFFSETS, degree=3),
        Task.line(START.homogeneous, [0.1, 0.0, 0.0], 1.0, OFFSETS),
    ],
    ids=["line", "circle", "screw", "line-4x4"],
)
def test_tasks_start_at_the_pose_at_rest(task):
    np.testing.assert_allclose(task.positions(task.t_start), _points(START), atol=1e-12)
    np.testing.assert_allclose(task.time_derivatives(task.t_start, 1)[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(task.time_derivatives(task.t_end, 1)[:, 1], 0.0, atol=1e-12)


def test_line_ends_displaced_at_the_start_orientation():
    task = Task.line(START, [0.0, 0.05, 0.1], 2.0, OFFSETS)
    np.testing.assert_allclose(task.positions(2.0), _points(START) + [0.0, 0.05, 0.1], atol=1e-12)


def test_circle_turns_about_the_axis_and_keeps_the_orientation():
    task = Task.circle(START, [0.0, 0.1, 0.0], np.pi / 2, 2.0, OFFSETS, normal=[0, 0, 2.0])
    axis = START.translation + [0.0, 0.1, 0.0]
    turned = pin.exp3(np.array([0.0, 0.0, np.pi / 2])) @ (START.translation - axis) + axis
    expected = _points(pin.SE3(START.rotation, turned))
    np.testing.assert_allclose(task.positions(2.0), expected, atol=1e-12)


def test_screw_ends_at_exp_of_the_twist():
    twist = np.array([0.05, 0.0, 0.05, 0.0, 0.3, 0.5])
    task = Task.screw(START, twist, 2.0, OFFSETS)
    v_origin = twist[:3] - np.cross(twist[3:], START.translation)
    end = pin.exp6(pin.Motion(v_origin, twist[3:])) * START
    np.testing.assert_allclose(task.positions(2.0), _points(end), atol=1e-12)


@pytest.mark.parametrize("kind", ["line", "circle", "screw"])
def test_helpers_agree_with_task_files(kind, tmp_path):
    paths = {
        "line": ('type = "line"\ndirection = [0, 0, 1]\nlength = 0.1', ([0, 0, 0.1],)),
        "circle": ('type = "circle"\ncenter = [0, 0.1, 0]\nangle = 1.0', ([0, 0.1, 0], 1.0)),
        "screw": (
            'type = "screw"\ntwist = [0.05, 0, 0.05, 0, 0, 0.5]',
            ([0.05, 0, 0.05, 0, 0, 0.5],),
        ),
    }
    toml, args = paths[kind]
    file = tmp_path / "task.toml"
    file.write_text(
        'robot = "ur5"\nq0 = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2]\n'
        f"[timing]\nduration = 2.0\n[path]\n{toml}\n"
    )
    scenario = load_task_file(file)
    robot = scenario.robot
    task = getattr(Task, kind)(robot.tip_pose(scenario.q0), *args, 2.0, robot.points)
    for t in np.linspace(0.0, 2.0, 7):
        np.testing.assert_allclose(
            task.time_derivatives(t, 3), scenario.task.time_derivatives(t, 3), atol=1e-12
        )


@pytest.mark.parametrize(
    "make",
    [
        lambda: Task.line(START, [0.0, 0.0, 0.0], 1.0, OFFSETS),
        lambda: Task.line(START, [0.0, np.nan, 1.0], 1.0, OFFSETS),
        lambda: Task.line(np.eye(3), [0.0, 0.0, 1.0], 1.0, OFFSETS),
        lambda: Task.line(START, [0.0, 0.0, 1.0], -1.0, OFFSETS),
        lambda: Task.circle(START, [0.0, 0.1, 0.0], 0.0, 1.0, OFFSETS),
        lambda: Task.circle(START, [0.0, 0.1, 0.0], 1.0, 1.0, OFFSETS, normal=[0, 0, 0]),
        lambda: Task.screw(START, np.zeros(6), 1.0, OFFSETS),
        lambda: Task.screw(START, [1.0, 0.0, 0.0], 1.0, OFFSETS),
    ],
)
def test_bad_input_is_a_task_error(make):
    with pytest.raises(TaskError):
        make()
