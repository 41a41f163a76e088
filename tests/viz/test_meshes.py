"""Meshes come only from a URDF's package roots (speedratio_pin.viz.meshes), nowhere else."""

from pathlib import Path

import pytest

from speedratio_pin.model.named_robots import example_robot_data_dir
from speedratio_pin.viz.meshes import package_root, resolve_mesh


def _files(work: Path, *names: str) -> None:
    for name in names:
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("solid x\nendsolid x\n")


@pytest.fixture
def tree(tmp_path):
    """tmp/work/pkg/{package.xml, urdf/arm.urdf, meshes/a.stl}; tmp/work/other/b.stl;
    tmp/secret.stl."""
    work = tmp_path / "work"
    _files(work, "pkg/urdf/arm.urdf", "pkg/meshes/a.stl", "other/b.stl", "../secret.stl")
    (work / "pkg/package.xml").write_text("<package><name>pkg</name></package>")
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


def test_an_ancestor_folder_named_like_the_package_is_not_its_root(tmp_path, monkeypatch):
    """Without a package.xml the URDF's own folder is its package: ../ and package://<an
    ancestor's name> do not reach above it."""
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    _files(tmp_path, "pkg/urdf/arm.urdf", "pkg/meshes/a.stl", "pkg/urdf/here.stl")
    urdf = tmp_path / "pkg/urdf/arm.urdf"
    assert resolve_mesh("package://pkg/meshes/a.stl", urdf) is None
    assert resolve_mesh(f"package://{tmp_path.name}/pkg/meshes/a.stl", urdf) is None
    assert resolve_mesh("../meshes/a.stl", urdf) is None
    assert resolve_mesh("here.stl", urdf) == tmp_path / "pkg/urdf/here.stl"
    assert resolve_mesh("package://urdf/here.stl", urdf) == tmp_path / "pkg/urdf/here.stl"


def test_a_urdf_in_a_top_level_folder_does_not_open_the_whole_disk(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    assert package_root(Path("/top/arm.urdf")) == Path("/top")
    assert package_root(Path("/arm.urdf")) is None  # a filesystem root is no package root
    for target in ("/etc/hostname", "/etc/passwd"):
        if Path(target).is_file():
            assert resolve_mesh(target, Path("/top/arm.urdf")) is None
            assert resolve_mesh("file://" + target, Path("/arm.urdf")) is None
            uri = f"package://etc/{Path(target).name}"  # /etc: an ancestor, not the package
            assert resolve_mesh(uri, Path("/etc/sub/x.urdf")) is None


def test_a_symbolic_link_out_of_the_package_is_refused(tree, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    work, urdf = tree
    (work / "pkg/meshes/link.stl").symlink_to(work.parent / "secret.stl")
    (work / "pkg/meshes/inner.stl").symlink_to(work / "pkg/meshes/a.stl")
    assert resolve_mesh("package://pkg/meshes/link.stl", urdf) is None
    assert resolve_mesh("../meshes/link.stl", urdf) is None
    assert resolve_mesh("package://pkg/meshes/inner.stl", urdf) == work / "pkg/meshes/inner.stl"


def test_the_package_xml_name_names_the_package(tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    _files(tmp_path, "arm_src/urdf/deep/arm.urdf", "arm_src/meshes/a.stl")
    (tmp_path / "arm_src/package.xml").write_text("<package>\n <name> arm </name>\n</package>")
    urdf = tmp_path / "arm_src/urdf/deep/arm.urdf"
    assert resolve_mesh("package://arm/meshes/a.stl", urdf) == tmp_path / "arm_src/meshes/a.stl"
    assert resolve_mesh("package://arm_src/meshes/a.stl", urdf) == tmp_path / "arm_src/meshes/a.stl"
    assert resolve_mesh("../../meshes/a.stl", urdf) == urdf.parent / "../../meshes/a.stl"
