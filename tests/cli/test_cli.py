"""The speedratio-pin command: help, version, errors, the files of --out, closed pipes."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import speedratio_pin as srp
from speedratio_pin import Run
from speedratio_pin.cli.main import main
from speedratio_pin.cli.sweep import main as sweep_main
from speedratio_pin.model import named_robots
from speedratio_pin.taskfiles import examples as example_tasks

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
FAST = ["--rate", "30", "--kp", "50", "--kv", "20"]  # 105 steps


def _module(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """``python -m speedratio_pin ARGS`` from this checkout."""
    return subprocess.run(
        [sys.executable, "-m", "speedratio_pin", *args],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        **kwargs,
    )


def _help(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", ["", "lamina", "track", "scenario", "view"])
def test_help_is_plain_text_with_a_description(command, capsys):
    text = _help(capsys, *command.split())
    assert "``" not in text and ":func:" not in text and ":class:" not in text
    usage, description = text.split("\n\n")[:2]
    assert usage.startswith("usage: speedratio-pin") and len(description) > 60
    assert max(len(line) for line in text.splitlines()) <= 100


def test_help_shows_the_defaults(capsys):
    lamina = _help(capsys, "lamina")
    for default in ("90.0", "250.0", "70.0", "theta2"):
        assert f"(default: {default})" in lamina
    track = _help(capsys, "track")
    assert "(default: the task file's)" in track and "(default: None)" not in track
    assert "line, circle, screw or waypoints" in " ".join(track.split())
    assert 'type = "line"' in track
    scenario = _help(capsys, "scenario")
    assert "ur5-singular-start" in scenario and "(default: the scenario's)" in scenario
    top = _help(capsys)
    assert "|r_i - P_i|" in top  # the one error definition


def test_version_and_python_dash_m():
    result = _module("--version")
    assert result.returncode == 0 and result.stdout.startswith("speedratio-pin 0.")
    result = _module("lamina", "--json", *FAST)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["steps"] == 105


@pytest.mark.parametrize("where", ["option", "task file"])
def test_unknown_robot_lists_the_known_names(where, tmp_path, capsys):
    task = ROOT / "examples" / "ur5_waypoints.toml"
    if where == "option":
        argv = ["track", "--robot", "iiwa", "--task", str(task)]
    else:
        task = tmp_path / "task.toml"
        task.write_text(
            'robot = "iiwa"\nq0 = [0, 0, 0]\n[timing]\nduration = 1.0\n'
            '[path]\ntype = "line"\ndirection = [1, 0, 0]\nlength = 0.1\n'
        )
        argv = ["track", "--task", str(task)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "ModelError" in err and "'iiwa' is neither a URDF file nor a known robot name" in err
    assert all(name in err for name in named_robots.names())


def test_missing_urdf_path_is_still_reported(capsys):
    argv = ["track", "--robot", "/no/such/arm.urdf", "--task", "examples/ur5_waypoints.toml"]
    assert main(argv) == 2
    assert "/no/such/arm.urdf" in capsys.readouterr().err


@pytest.fixture(scope="module")
def lamina_out(tmp_path_factory):
    """``speedratio-pin lamina --out DIR`` with the paper's settings, and what it printed."""
    out = tmp_path_factory.mktemp("lamina")
    result = _module("lamina", "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out, result.stdout


def test_out_has_every_artefact_and_the_summary(lamina_out):
    out, printed = lamina_out
    names = ["position_error.png", "joint_velocities.png", "run.npz", "replay.html"]
    names += ["summary.txt", "summary.json"]
    for name in names:
        assert (out / name).stat().st_size > 100, name
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(Path(f).name for f in summary["files"]) == sorted(names)
    run = Run.load(out / "run.npz")
    assert summary["max_position_error"] == pytest.approx(run.max_position_error, rel=1e-12)
    assert (summary["robot"], summary["task"], summary["rate"]) == ("sixr", "lamina", 90.0)
    assert (summary["kp"], summary["kv"], summary["lead"]) == (250.0, 70.0, "theta2")
    assert summary["lead_dwells"] == [pytest.approx(1.7556, abs=1e-3)]
    assert "|r_i - P_i|" in summary["position_error_definition"]
    text = (out / "summary.txt").read_text()
    assert printed.startswith(text)  # the printed table and notes, then the files written
    assert run.meta["robot"] == "sixr" and run.meta["task"] == "lamina"
    assert run.meta["limits"]["velocity"] == [15.0] * 6


def test_the_table_labels_the_final_lead_and_explains_the_dwell(lamina_out):
    _, printed = lamina_out
    assert "final lead joint                  theta2 (fixed)" in printed
    assert "the fixed lead theta2 dwells at t = 1.756 s" in printed
    assert "The paper has theta2 lead the entire motion" in printed
    example = srp.paper_example()
    run = srp.simulate(example.tracker(), example.q0, rate=example.rate)
    assert f"max position error                {run.max_position_error:.3g}" in printed
    assert "status                            succeeded" in printed


def test_auto_lead_shows_where_it_started(capsys):
    assert main(["lamina", "--lead", "auto", *FAST]) == 0
    printed = capsys.readouterr().out
    assert "final lead joint" in printed and "(auto, from theta" in printed
    assert "dwells" not in printed


def test_closed_pipe_exits_cleanly():
    """``speedratio-pin lamina | head -1``: the reader leaves, no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "speedratio_pin", "lamina", *FAST],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    first = proc.stdout.readline()
    proc.stdout.close()  # like head -1
    _, err = proc.communicate(timeout=300)
    assert first.startswith(b"status")
    assert proc.returncode == 0, err.decode()
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err.decode()


def test_closed_pipe_before_any_output_exits_cleanly():
    shell = f"{sys.executable} -m speedratio_pin lamina {' '.join(FAST)} | true"
    result = subprocess.run(
        ["bash", "-o", "pipefail", "-c", shell], env=ENV, capture_output=True, timeout=300
    )
    assert result.returncode == 0 and b"Traceback" not in result.stderr, result.stderr.decode()


@pytest.mark.parametrize("command", ["sweep", "campaign", "track", "lamina", "view"])
def test_no_sphinx_markup_in_any_help(command, capsys):
    text = _help(capsys, command)
    assert not re.search(r":[a-z]+:`|``", text), text
    assert "in the repository" not in text
    with pytest.raises(SystemExit):
        sweep_main(["--help"])
    assert not re.search(r":[a-z]+:`|``", capsys.readouterr().out)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["lamina", "--rate", "-5"], "--rate must be a positive number of Hz, got -5"),
        (["lamina", "--rate", "inf"], "--rate must be a positive number of Hz, got inf"),
        (["lamina", "--kp", "-1"], "--kp must be a non-negative number of 1/s^2, got -1"),
        (["lamina", "--kv", "nan"], "--kv must be a non-negative number of 1/s, got nan"),
        (["lamina", "--tolerance", "0"], "--tolerance must be a positive number of metres"),
        (["lamina", "--noise", "-1"], "--noise must be a non-negative number of radians"),
        (["lamina", "--seed", "-1"], "--seed must be a non-negative integer, got -1"),
        (["sweep", "--kp", "100,-5"], "--kp must be a non-negative number of 1/s^2, got -5"),
        (["sweep", "--kv", "abc"], "--kv must be a non-negative number of 1/s, got 'abc'"),
        (["sweep", "--rate", "0:90:3"], "--rate must be a positive number of Hz, got 0"),
        (["sweep", "--hold", "2,4"], "--hold must be one of 2, 3, got 4"),
        (["sweep", "--feedback", "pd"], "--feedback must be one of reference, paper, got 'pd'"),
        (["sweep", "--kp", "1:3:4:x"], "--kp: axis '1:3:4:x'"),
        (["sweep", "--chunk", "0"], "--chunk must be a positive integer, got 0"),
        (["campaign", "--tasks", "0"], "--tasks must be a positive integer, got 0"),
        (["campaign", "--acceleration", "-1"], "--acceleration must be a positive number"),
    ],
)
def test_bad_numbers_name_the_option(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"OptionError: {message}" in err and len(err.splitlines()) == 1, err


def test_order_outside_its_choices_names_the_option(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["lamina", "--order", "5"])
    assert exit_.value.code == 2 and "argument --order" in capsys.readouterr().err


@pytest.mark.parametrize("command", [["lamina"], ["sweep"], ["campaign"], ["view", "run.npz"]])
def test_output_paths_are_checked_before_running(command, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    options = {"lamina": ["--out", "--html"], "sweep": ["--out", "--report"],
               "campaign": ["--out", "--report"], "view": ["--html"]}[command[0]]
    for option in options:
        assert main([*command, option, str(blocker / "sub" / "x.jsonl")]) == 2
        err = capsys.readouterr().err
        assert f"OptionError: {option} {blocker / 'sub'}" in err, err
        assert len(err.splitlines()) == 1 and "records" not in err
    if "--html" in options:
        assert main([*command, "--html", str(tmp_path)]) == 2
        assert f"--html {tmp_path} is a folder" in capsys.readouterr().err


def test_out_folder_is_created_before_the_run(tmp_path, capsys):
    out = tmp_path / "new" / "deeper"
    assert main(["lamina", *FAST, "--out", str(out), "--html", str(tmp_path / "h" / "r.html")]) == 0
    capsys.readouterr()
    assert (out / "summary.json").is_file() and (tmp_path / "h" / "r.html").is_file()


def test_example_task_files_ship_and_run_by_name(capsys):
    assert example_tasks.names() == sorted(p.stem for p in (ROOT / "examples").glob("*.toml"))
    track = " ".join(_help(capsys, "track").split())
    assert "example:NAME" in track and all(name in track for name in example_tasks.names())
    assert main(["track", "--task", "example:ur5_no_such", "--json"]) == 2
    err = capsys.readouterr().err
    assert "no example task 'example:ur5_no_such'" in err and "example:ur5_waypoints" in err
    assert main(["track", "--task", "example:ur5_elbow_singular", "--json", "--rate", "30"]) == 0
    assert json.loads(capsys.readouterr().out)["robot"] == "ur5"
