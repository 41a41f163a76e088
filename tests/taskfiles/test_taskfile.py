"""TOML task files and the ``speedratio-pin track`` command (taskfile.py, cli.py)."""

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import TOY_CHAIN, angles_to_q, toy_urdf_text

from speedratio_pin import Robot, simulate
from speedratio_pin.cli.main import main
from speedratio_pin.taskfiles.taskfile import PATH_TYPES, load_task_file

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.toml"))
UR5_Q0 = "[0.3, -1.4, 1.6, -1.8, -1.57, 0.2]"


def _track(argv, capsys):
    code = main(["track", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _write(tmp_path, text, name="task.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_examples_are_there():
    assert {p.name for p in EXAMPLES} >= {
        "panda_circle.toml",
        "ur5_elbow_singular.toml",
        "ur5_waypoints.toml",
    }


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_task_files_run_through_the_cli(path, capsys):
    code, out, err = _track(["--task", str(path), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["status"] == "succeeded", summary["failure"]
    # the singular start ramps up within the acceleration limit (Δq̇/h counted): the path is
    # kept to this bar, the trajectory lags by the delay and stays within the tolerance
    assert summary["max_path_error"] <= 1e-4
    assert summary["max_position_error"] <= summary["tolerance"]
    assert all(v == 0 for v in summary["limit_violations"].values())
    assert np.all(np.isfinite(summary["final_joint_angles_deg"]))
    scenario = load_task_file(path)
    # a delayed run goes on until the task's clock has reached its end
    assert summary["steps"] >= round(scenario.duration * scenario.rate)
    assert summary["lead_joint"] in scenario.robot.joint_names
    velocity = np.max(np.asarray(scenario.limits.velocity, float))
    assert summary["max_joint_velocity"] <= velocity * (1 + 1e-9)
    if path.stem == "ur5_elbow_singular":
        assert summary["singular_at_start"] is True


def test_cli_json_agrees_with_the_library(capsys):
    path = next(p for p in EXAMPLES if p.stem == "ur5_elbow_singular")
    code, out, _ = _track(["--task", str(path), "--json"], capsys)
    assert code == 0
    scenario = load_task_file(path)
    run = simulate(scenario.tracker(), scenario.q0, scenario.duration, rate=scenario.rate)
    summary = json.loads(out)
    assert summary["max_position_error"] == pytest.approx(run.max_position_error, rel=1e-9)
    np.testing.assert_allclose(summary["final_joint_angles_deg"], np.rad2deg(run.q[-1]), atol=1e-9)


def test_load_task_file_reads_the_settings(tmp_path):
    path = _write(
        tmp_path,
        f"""
robot = "ur5"
q0 = {UR5_Q0}
lead = "elbow_joint"
rate = 60.0
kp = 90.0
kv = 19.0
[timing]
duration = 1.5
degree = 3
[limits]
velocity = 2.0
acceleration = 9.0
[path]
type = "line"
direction = [0.0, 0.0, 2.0]
length = 0.05
""",
    )
    scenario = load_task_file(path)
    assert (scenario.lead, scenario.rate, scenario.kp, scenario.kv) == ("elbow_joint", 60, 90, 19)
    assert scenario.duration == 1.5
    assert (scenario.limits.velocity, scenario.limits.acceleration) == (2.0, 9.0)
    np.testing.assert_allclose(scenario.q0, json.loads(UR5_Q0))
    start, end = scenario.task.positions(0.0), scenario.task.positions(1.5)
    np.testing.assert_allclose(start, scenario.robot.positions(scenario.q0), atol=1e-12)
    np.testing.assert_allclose(end - start, [[0.0, 0.0, 0.05]] * 3, atol=1e-12)  # unit direction
    assert scenario.task.timing.derivatives(0.0, 2)[2] != 0.0  # the cubic


def test_a_screw_task_file_runs(tmp_path, capsys):
    path = _write(
        tmp_path,
        f"""
robot = "ur5"
q0 = {UR5_Q0}
[timing]
duration = 1.0
[path]
type = "screw"
twist = [0.02, -0.01, 0.03, 0.1, 0.2, -0.1]
""",
    )
    scenario = load_task_file(path)
    pose_change = scenario.task.positions(1.0) - scenario.task.positions(0.0)
    assert np.linalg.norm(pose_change, axis=1).max() > 0.01
    code, out, err = _track(["--task", str(path), "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["max_position_error"] <= 1e-4


def test_robot_option_overrides_the_file(tmp_path, capsys):
    path = _write(
        tmp_path,
        """
robot = "r2d2"
q0 = [0.1, 0.3, -0.6, 0.4, 0.5, -0.2]
[timing]
duration = 1.0
[path]
type = "line"
direction = [0.0, 1.0, 0.0]
length = 0.05
""",
    )
    code, _, err = _track(["--task", str(path), "--json"], capsys)
    assert code == 2 and "ModelError" in err and "r2d2" in err
    code, out, err = _track(["--task", str(path), "--json", "--robot", "sixr"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["lead_joint"] in Robot.from_example("sixr").joint_names
    assert len(summary["final_joint_angles_deg"]) == 6
    assert summary["max_position_error"] <= 1e-4


def test_robot_option_takes_a_urdf_path(tmp_path, capsys):
    urdf = _write(tmp_path, toy_urdf_text(), "toy6.urdf")
    robot = Robot.from_urdf(urdf, tip="hand")
    q0 = angles_to_q(robot, [2.5, 0.4, 1.2, -0.5, -1.3, 0.2])  # continuous pan: cos, sin
    path = _write(
        tmp_path,
        f"""
tip = "hand"
q0 = {q0.tolist()}
[timing]
duration = 1.0
[path]
type = "circle"
center = [0.0, 0.05, 0.0]
normal = [0.0, 0.0, 1.0]
angle = 1.0
""",
    )
    code, _, err = _track(["--task", str(path), "--json"], capsys)
    assert code == 2 and "TaskError" in err and "robot" in err  # no robot anywhere
    code, out, err = _track(["--task", str(path), "--json", "--robot", str(urdf)], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert summary["lead_joint"] in TOY_CHAIN
    assert summary["max_position_error"] <= 1e-4


@pytest.mark.parametrize(
    ("text", "error", "words"),
    [
        ('robot = "ur5"\nq0 = [0.0, 1.0\n', "TaskError", ["not valid TOML"]),
        (
            f'robot = "ur5"\nq0 = {UR5_Q0}\n[timing]\nduration = 1.0\n[path]\ntype = "spline"\n',
            "TaskError",
            ["spline", *PATH_TYPES],
        ),
        (
            'robot = "ur5"\nq0 = [0.0, 0.1, 0.2]\n[path]\ntype = "line"\n',
            "StateError",
            ["(6,)", "(3,)"],
        ),
        (
            f'robot = "ur5"\nq0 = {UR5_Q0}\n[timing]\nduration = 1.0\ndegree = 3\n'
            '[path]\ntype = "waypoints"\nwaypoints = [{position = [0.1, 0.0, 0.0]}]\n',
            "TaskError",
            ["degree = 5"],
        ),
        (
            f'robot = "ur5"\nq0 = {UR5_Q0}\n[timing]\nduration = 1.0\n'
            '[path]\ntype = "line"\ndirection = [1.0, 0.0]\nlength = 0.1\n',
            "TaskError",
            ["direction"],
        ),
    ],
    ids=["malformed-toml", "unknown-path-type", "wrong-q0-size", "cubic-waypoints", "bad-vector"],
)
def test_bad_task_files_exit_2_with_a_typed_error(tmp_path, capsys, text, error, words):
    path = _write(tmp_path, text)
    code, out, err = _track(["--task", str(path), "--json"], capsys)
    assert code == 2
    assert out == ""
    assert f"{error}:" in err
    for word in words:
        assert word in err


def test_missing_task_file_exits_2(tmp_path, capsys):
    code, _, err = _track(["--task", str(tmp_path / "nope.toml")], capsys)
    assert code == 2
    assert "TaskError" in err and "not found" in err and "nope.toml" in err
