"""A planar arm's plane (``Robot.motion_normal``) and the task that leaves it (method/reach.py)."""

from pathlib import Path

import numpy as np
import pytest

import speedratio_pin as srp

DATA = Path(__file__).resolve().parents[1] / "data"
Q0 = [0.4, -0.7, 0.9, -0.5, 0.6]  # issue 22's planar 5R start


def _planar(points=([0.0, 0.0, 0.0],)):
    return srp.Robot.from_urdf(DATA / "planar5r.urdf", points=[list(p) for p in points])


@pytest.mark.parametrize("points", [[[0, 0, 0]], [[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]]])
def test_a_planar_arm_moves_every_point_normal_to_its_plane(points):
    robot = _planar(points)
    normal = robot.motion_normal
    assert normal is not None and np.isclose(np.linalg.norm(normal), 1.0)
    rng = np.random.default_rng(3)
    for _ in range(5):  # configurations other than the ones it was found at
        jac = robot.state(robot.configuration(rng.uniform(-2, 2, robot.nv))).jacobians
        scale = np.abs(jac).max()
        assert np.abs(np.einsum("c,kcj->kj", normal, jac)).max() <= 1e-12 * scale


@pytest.mark.parametrize("name", ["ur5", "panda", "spatial3r"])
def test_a_spatial_arm_has_no_plane(name):
    assert srp.Robot.from_example(name).motion_normal is None


def _line(robot, direction):
    q0 = robot.configuration(Q0)
    line = srp.Line(robot.positions(q0)[0], np.asarray(direction, float))
    timing = srp.PolynomialTiming.rest_to_rest(2.0, 0.0, 0.15)
    return q0, srp.Task(line, timing, robot.points)


def test_a_task_out_of_a_planar_arms_plane_is_refused_at_construction():
    """A line with a component along the arm's normal is out of reach at every configuration;
    it was tracked in the plane with every step "exact" and the lead switching every step."""
    robot = _planar()
    normal = robot.motion_normal
    in_plane = np.cross(normal, [0.3, 0.1, 0.2])
    _, task = _line(robot, in_plane / np.linalg.norm(in_plane) + 0.1 * normal)
    with pytest.raises(srp.TaskError, match="leaves the plane") as caught:
        srp.Tracker(robot, task)
    assert "in planes normal to" in str(caught.value)


def test_an_in_plane_task_is_tracked():
    robot = _planar()
    in_plane = np.cross(robot.motion_normal, [0.3, 0.1, 0.2])
    q0, task = _line(robot, in_plane / np.linalg.norm(in_plane))
    run = srp.simulate(srp.Tracker(robot, task, period=0.01), q0, rate=100)
    assert run.status == "succeeded"
