"""The shipped URDFs are in every install: wheel, sdist and editable (pyproject.toml, robots/).

Built from a copy of the project's files: the sdist with the installed setuptools, the wheels
and the editable install by pip, as users get them (isolated builds, whose backend pip takes
from the package index). ``.ci/run`` also installs the wheel with its dependencies in a fresh
virtual environment and runs ``speedratio-pin lamina --out`` there.
"""

from __future__ import annotations

import importlib.resources
import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from speedratio_pin.model import named_robots
from speedratio_pin.model.robot import ROBOTS_DIR, Robot

ROOT = Path(__file__).resolve().parent.parent
URDFS = sorted(p.name for p in (ROOT / "robots").glob("*.urdf"))
TASKS = sorted(p.name for p in (ROOT / "examples").glob("*.toml"))


def _run(*command, cwd=None) -> str:
    result = subprocess.run(
        [str(c) for c in command], cwd=cwd, capture_output=True, text=True, timeout=900
    )
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return result.stdout


def _pip(*args):
    return (sys.executable, "-m", "pip", "--disable-pip-version-check", *args)


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the files a build reads (a fresh clone has nothing more that matters)."""
    tree = tmp_path_factory.mktemp("project")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for name in ("speedratio_pin", "robots", "examples"):
        shutil.copytree(ROOT / name, tree / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, tree / name)
    return tree


@pytest.fixture(scope="module")
def sdist(tree) -> Path:
    code = "import sys; from setuptools import build_meta as b; print(b.build_sdist(sys.argv[1]))"
    out = _run(sys.executable, "-c", code, tree / "dist", cwd=tree)
    return tree / "dist" / out.split()[-1]


def _wheel(source: Path, folder: Path) -> Path:
    """Build a wheel as pip does for users (isolated, with the pyproject's build backend)."""
    _run(*_pip("wheel", "--no-deps", "-q", "-w", folder, source))
    (wheel,) = folder.glob("speedratio_pin-*.whl")
    return wheel


def test_the_paper_robots_are_shipped():
    assert URDFS == ["sixr.urdf", "spatial3r.urdf"]
    assert sorted(p.name for p in ROBOTS_DIR.glob("*.urdf")) == URDFS
    for name in named_robots.names():
        if named_robots.get(name).source == "speedratio-pin":
            assert named_robots.urdf_path(name).is_file()
            assert Robot.from_example(name).nv in (3, 6)


def test_robots_dir_is_the_package_data_when_installed():
    try:
        files = importlib.resources.files("speedratio_pin.robots")
    except ModuleNotFoundError:  # a checkout whose editable install predates the mapping
        pytest.skip("speedratio_pin.robots is not installed (reinstall with pip install -e .)")
    assert Path(str(files)) == ROBOTS_DIR
    assert sorted(f.name for f in files.iterdir() if f.name.endswith(".urdf")) == URDFS


def test_wheel_ships_the_urdfs(tree):
    wheel = _wheel(tree, tree / "wheel")
    names = zipfile.ZipFile(wheel).namelist()
    for urdf in URDFS:
        assert f"speedratio_pin/robots/{urdf}" in names
    assert TASKS and all(f"speedratio_pin/examples/{task}" in names for task in TASKS)
    assert not any(n.startswith("robots/") for n in names), "robots/ must live in the package"
    assert "speedratio_pin/py.typed" in names  # the type information (PEP 561)
    package = ROOT / "speedratio_pin"
    for module in package.rglob("*.py"):  # every module and subpackage of the checkout
        assert f"speedratio_pin/{module.relative_to(package).as_posix()}" in names, module


def test_sdist_ships_the_urdfs_and_builds_a_wheel_with_them(sdist, tmp_path):
    with tarfile.open(sdist) as archive:
        names = archive.getnames()
    top = names[0].split("/")[0]
    for urdf in URDFS:
        assert f"{top}/robots/{urdf}" in names
    assert all(f"{top}/examples/{task}" in names for task in TASKS)
    names = zipfile.ZipFile(_wheel(sdist, tmp_path)).namelist()
    assert all(f"speedratio_pin/robots/{urdf}" in names for urdf in URDFS)
    assert all(f"speedratio_pin/examples/{task}" in names for task in TASKS)


def test_the_wheels_example_tasks_run_by_name(tree, tmp_path):
    """``--task example:NAME`` finds the task files inside the installed wheel."""
    built = sorted((tree / "wheel").glob("speedratio_pin-*.whl"))  # the test above built it
    wheel = built[0] if built else _wheel(tree, tree / "wheel")
    zipfile.ZipFile(wheel).extractall(tmp_path / "site")
    code = ("from speedratio_pin.taskfiles import examples as e; "
            "print(e.path('example:ur5_waypoints')); print(e.names())")  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "site")}  # before the editable install
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    path, names = result.stdout.splitlines()
    site = tmp_path / "site" / "speedratio_pin" / "examples"
    assert Path(path) == site / "ur5_waypoints.toml"
    assert names == str([Path(t).stem for t in TASKS])


def test_editable_install_finds_the_urdfs(tree, tmp_path):
    """pip install -e in a fresh venv: speedratio_pin.robots maps to the checkout's robots/."""
    venv = tmp_path / "venv"
    _run(sys.executable, "-m", "venv", "--without-pip", venv)
    python = venv / "bin" / "python"
    _run(*_pip("--python", python, "install", "-q", "--no-deps", "-e", tree))
    code = (  # ask the import system for the subpackage without importing its parent
        "import sys; specs = [f.find_spec('speedratio_pin.robots', None) for f in sys.meta_path"
        " if hasattr(f, 'find_spec')]; print([s for s in specs if s][0].origin)"
    )
    result = subprocess.run(
        [python, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert Path(result.stdout.strip()) == tree / "robots" / "__init__.py"
