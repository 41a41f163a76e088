"""Meshes come only from a URDF's package roots (speedratio_pin.meshes), never from elsewhere."""

from pathlib import Path

import pytest

from speedratio_pin.meshes import resolve_mesh
from speedratio_pin.named_robots import example_robot_data_dir


@pytest.fixture
def tree(tmp_path):
    """tmp/work/pkg/{urdf/arm.urdf, meshes/a.stl}; tmp/work/other/b.stl; tmp/secret.stl."""
    work = tmp_path / "work"
    for name in ("pkg/urdf/arm.urdf", "pkg/meshes/a.stl", "other/b.stl", "../secret.stl"):
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("solid x\nendsolid x\n")
    return work, work / "pkg/urdf/arm.urdf"


def test_package_uris_resolve_inside_their_package(tree, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    work, urdf = tree
    assert resolve_mesh("package://pkg/meshes/a.stl", urdf) == work / "pkg/meshes/a.stl"
    assert resolve_mesh("../meshes/a.stl", urdf) == work / "pkg/urdf/../meshes/a.stl"


def test_nothing_outside_the_roots_is_read(tree, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    work, urdf = tree
    assert resolve_mesh("package://other/b.stl", urdf) is None  # not a parent of the URDF
    assert resolve_mesh("package://pkg/../../secret.stl", urdf) is None  # leaves the package
    assert resolve_mesh("../../../secret.stl", urdf) is None
    assert resolve_mesh(str(work.parent / "secret.stl"), urdf) is None  # absolute, outside
    assert resolve_mesh("file://" + str(work / "other/b.stl"), urdf) is None


def test_ros_package_path_and_given_folders_add_roots(tree, monkeypatch):
    work, urdf = tree
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(work))
    assert resolve_mesh("package://other/b.stl", urdf) == work / "other/b.stl"
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    assert resolve_mesh("package://other/b.stl", urdf, [work / "other"]) == work / "other/b.stl"
    assert resolve_mesh(str(work / "other/b.stl"), urdf, [work]) == work / "other/b.stl"


def test_example_robot_data_meshes_resolve():
    robots = example_robot_data_dir()
    urdf = robots / "ur_description/urdf/ur5_robot.urdf"
    uri = "package://example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae"
    found = resolve_mesh(uri, urdf)
    assert found is not None and found.is_file()
    assert Path(found).resolve().is_relative_to(robots.parent.resolve())
