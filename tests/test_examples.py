"""examples/*.py and the README's Python blocks run, and print the figures the README states."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.cli.main import main
from speedratio_pin.model.named_robots import example_robot_data_dir, urdf_path

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = sorted((ROOT / "examples").glob("*.py"))
README = (ROOT / "README.md").read_text(encoding="utf-8")
KINOVA = example_robot_data_dir() / "kinova_description" / "robots" / "kinova.urdf"


def _run_script(script: Path, cwd: Path, *args: str) -> str:
    """Run an example as a user does, with this checkout's package first on the path."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    result = subprocess.run(
        [sys.executable, str(script), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def _error(output: str) -> float:
    return float(re.search(r"max position error (\S+)", output)[1])


def _readme_block(heading: str) -> str:
    """The first ```python block after a README heading."""
    section = README[README.index(heading) :]
    return re.search(r"```python\n(.*?)```", section, re.S)[1]


def test_the_examples_are_there_and_short():
    names = {p.name for p in SCRIPTS}
    assert names >= {"paper_lamina.py", "ur5_line.py", "panda_screw.py", "own_urdf.py"}
    for script in SCRIPTS:
        lines = script.read_text(encoding="utf-8").splitlines()
        assert len(lines) <= 30, f"{script.name} has {len(lines)} lines"
        assert script.name.replace(".py", "") in README or script.name in README


@pytest.mark.parametrize(
    "name, bound, files",
    [
        ("paper_lamina", 1e-5, ["replay.html", "position_error.png", "joint_velocities.png"]),
        ("ur5_line", 1e-5, ["replay.html"]),
        ("panda_screw", 1e-5, ["replay.html"]),
        ("own_urdf", 1e-5, ["replay.html"]),
    ],
)
def test_example_runs(name, bound, files, tmp_path, capsys):
    out = _run_script(ROOT / "examples" / f"{name}.py", tmp_path)
    error = _error(out)
    assert 0 < error < bound, out
    for file in files:
        assert (tmp_path / "out" / name / file).stat().st_size > 1000
    stated = re.search(rf"`examples/{name}\.py[^|]*\|[^|]*\|\s*(\S+?)( m)?\s*\|", README)
    assert stated and float(stated[1]) == pytest.approx(error, rel=5e-3), "README's table"
    if name == "paper_lamina":  # the CLI's figure, and the dwell explained in the README
        assert "theta2 dwells at t = [1.7555" in out and "singular start: True" in out
        text = (ROOT / "examples" / "paper_lamina.py").read_text(encoding="utf-8")
        assert not re.search(r"\d\.\d+e-\d+", text), "a figure in the text drifts from the run"
        assert "as `speedratio-pin lamina` prints" in text
        assert main(["lamina", "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert f"{summary['max_position_error']:.3g}" == f"{error:.3g}"


@pytest.mark.skipif(not KINOVA.is_file(), reason="example-robot-data has no kinova.urdf")
def test_own_urdf_example_takes_a_path_and_a_tip(tmp_path):
    """A third-party URDF (Kinova Jaco 2, continuous joints, .dae meshes) from its path."""
    out = _run_script(
        ROOT / "examples" / "own_urdf.py", tmp_path, str(KINOVA), "j2s6s200_end_effector"
    )
    assert "kinova.urdf" in out and "j2s6s200_end_effector" in out
    assert _error(out) < 1e-5
    assert (tmp_path / "out" / "own_urdf" / "replay.html").is_file()


def _exec(code: str, cwd: Path) -> str:
    stdout = io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(stdout), warnings.catch_warnings():
            warnings.simplefilter("ignore", srp.LeadDwellWarning)
            exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    finally:
        os.chdir(old)
    return stdout.getvalue()


def test_readme_loop_prints_the_clis_max_position_error(tmp_path, capsys):
    printed = _exec(_readme_block("## The loop in your controller"), tmp_path)
    ex = srp.paper_example()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", srp.LeadDwellWarning)
        run = srp.simulate(ex.tracker(), ex.q0, rate=ex.rate)
    assert printed.strip() == f"{run.max_position_error:.3g}"
    table = re.search(r"max position error\s+(\S+)", README)[1]  # the README's CLI output
    assert table == printed.strip()
    assert main(["lamina", "--json"]) == 0
    assert f"{json.loads(capsys.readouterr().out)['max_position_error']:.3g}" == table


def test_readme_own_arm_block_runs_as_written(tmp_path):
    code = _readme_block("## Your own arm in five lines")
    body = [
        line
        for line in code.splitlines()
        if line.strip() and not line.startswith(("import", "from"))
    ]
    assert len(body) == 5, body
    printed = _exec(code.replace('"my_arm.urdf"', repr(str(urdf_path("ur5")))), tmp_path)
    assert printed == ""
    assert (tmp_path / "out" / "my_arm.html").stat().st_size > 1000


def test_readme_servo_loops_print_what_simulate_gives(tmp_path):
    printed = dict(
        line.split() for line in _exec(_readme_block("### Velocity and position servos"), tmp_path)
        .strip().splitlines()
    )  # fmt: skip
    robot = srp.Robot.from_example("ur5")
    q0 = np.array([0.3, -1.4, 1.6, -1.8, -1.57, 0.2])
    task = srp.Task.line(robot.tip_pose(q0), [0.0, 0.1, 0.1118], 2.0, robot.points)
    for servo, lag in (("velocity", None), ("position", 0.02)):
        tracker = srp.Tracker(robot, task, order=3, period=0.01, servo=servo,
                              servo_time_constant=lag)  # fmt: skip
        run = srp.simulate(tracker, q0, rate=100.0)
        assert printed[servo] == f"{run.max_position_error:.2g}"
        assert f"{servo} {printed[servo]}" in README  # the figure the README states
