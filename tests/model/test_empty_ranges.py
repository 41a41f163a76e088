"""A joint whose URDF range is empty (``<limit>`` without lower and upper: [0, 0]) is named."""

import warnings

import pytest

import speedratio_pin as srp

URDF = """<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
</robot>
"""


def test_an_empty_range_warns_once_naming_the_joint(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(URDF)
    with pytest.warns(srp.ModelWarning, match=r"j1 \[0, 0\]") as caught:
        robot = srp.Robot.from_urdf(path, tip="l2", points=[[0.1, 0.0, 0.0]])
    assert len(caught) == 1 and "j2" not in str(caught[0].message)
    assert caught[0].filename == __file__  # the user's call, not the package's
    assert list(robot.lower) == [0.0, -1.0]  # the URDF's range is kept


def test_an_arm_with_ranges_loads_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", srp.ModelWarning)
        srp.Robot.from_example("ur5")
