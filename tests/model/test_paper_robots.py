"""The paper's robots from their DH tables (docs/design.md §4)."""

import numpy as np
import paper_robots
import pytest
from helpers import THETA0, fk_tip, load_urdf

from speedratio_pin import Robot
from speedratio_pin.model.robot import ROBOTS_DIR


@pytest.mark.parametrize("filename", ["sixr.urdf", "spatial3r.urdf"])
def test_committed_urdfs_match_the_generator_byte_for_byte(filename):
    generated = paper_robots.paper_robot_urdfs()[filename].encode()
    assert (ROBOTS_DIR / filename).read_bytes() == generated


def test_write_paper_robots_writes_the_generated_text(tmp_path):
    paths = paper_robots.write_paper_robots(tmp_path / "out")
    texts = paper_robots.paper_robot_urdfs()
    assert sorted(p.name for p in paths) == sorted(texts)
    for path in paths:
        assert path.read_text() == texts[path.name]


def test_sixr_wrist_at_the_papers_start_pose():
    robot = Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    expected = np.array([2.53717, -0.25, 1.92345])  # docs/design.md §4
    np.testing.assert_allclose(robot.positions(THETA0)[0], expected, atol=1e-5)
    np.testing.assert_allclose(fk_tip(robot, THETA0)[:3, 3], expected, atol=1e-5)


def test_sixr_wrist_matches_the_closed_form_of_the_regional_structure():
    # Planar arm in the vertical plane of theta1, offset d2 along -z1: with elbow angle theta3
    # the wrist is at reach l1 cos(t2) + l2 cos(t2 + t3), height l0 + l1 sin t2 + l2 sin(t2 + t3).
    robot = Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    rng = np.random.default_rng(11)
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, 6)
        reach = 1.2 * np.cos(q[1]) + 1.5 * np.cos(q[1] + q[2])
        height = 1.0 + 1.2 * np.sin(q[1]) + 1.5 * np.sin(q[1] + q[2])
        c1, s1 = np.cos(q[0]), np.sin(q[0])
        expected = [reach * c1 + 0.25 * s1, reach * s1 - 0.25 * c1, height]
        np.testing.assert_allclose(robot.positions(q)[0], expected, atol=1e-12)


def test_spatial3r_is_the_regional_structure_of_sixr():
    six = Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    three = Robot.from_example("spatial3r", points=[[0.0, 0.0, 0.0]])
    rng = np.random.default_rng(12)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, 6)
        np.testing.assert_allclose(three.positions(q[:3]), six.positions(q), atol=1e-12)


@pytest.mark.parametrize(("name", "count"), [("sixr", 6), ("spatial3r", 3)])
def test_joint_names_tip_and_visuals(name, count):
    robot = Robot.from_example(name)
    assert robot.joint_names == [f"theta{i}" for i in range(1, count + 1)]
    assert robot.tip == "wrist"
    urdf = load_urdf(str(robot.urdf_path))
    assert urdf.base_link == "base"
    assert "wrist" in urdf.link_map
    assert all(joint.type == "revolute" for joint in urdf.robot.joints[:count])
    for link in urdf.robot.links:
        assert link.visuals, f"link {link.name} has no visual"
        for visual in link.visuals:
            assert visual.geometry is not None
