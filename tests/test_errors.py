"""Typed errors: the right subclass, the bad value and the valid choices in the message."""

import re

import numpy as np
import pinocchio as pin
import pytest

from speedratio_pin import (
    MAX_ORDER,
    ControlPointError,
    GeometryError,
    LeadJointError,
    Line,
    ModelError,
    OrderError,
    PathGeometry,
    Robot,
    SpeedRatioError,
    StateError,
    UnknownFrameError,
    coordinate,
)
from speedratio_pin.model.named_robots import urdf_path


@pytest.fixture(scope="module")
def sixr():
    return Robot.from_example("sixr")


@pytest.fixture(scope="module")
def lines(sixr):
    q = np.zeros(6)
    return [
        PathGeometry.from_derivatives(Line(p, d).derivatives(0.0, 3))
        for p, d in zip(sixr.positions(q), np.eye(3))
    ]


def test_every_error_is_a_speed_ratio_error():
    for error in (
        ControlPointError,
        GeometryError,
        LeadJointError,
        ModelError,
        OrderError,
        StateError,
        UnknownFrameError,
    ):
        assert issubclass(error, SpeedRatioError)
    error = LeadJointError("bad lead", 7, [0, 1])
    assert (error.value, error.choices) == (7, [0, 1])
    assert str(error) == "bad lead; valid choices: 0, 1"


def test_unknown_tip_lists_the_frames():
    with pytest.raises(UnknownFrameError, match="'nope'") as info:
        Robot.from_example("sixr", tip="nope")
    assert info.value.value == "nope"
    assert "wrist" in info.value.choices and "link3" in info.value.choices
    assert "wrist" in str(info.value)


def test_unknown_tip_in_a_prebuilt_model():
    model = pin.buildModelFromUrdf(str(urdf_path("spatial3r")))
    with pytest.raises(UnknownFrameError, match="'tool'") as info:
        Robot(model, "tool")
    assert "wrist" in info.value.choices


def test_unknown_locked_joint():
    with pytest.raises(UnknownFrameError, match="nojoint") as info:
        Robot.from_example("ur5", locked={"nojoint": 0.0})
    assert "elbow_joint" in info.value.choices


@pytest.mark.parametrize("shape", [(2, 3), (4, 3), (3, 2), (3, 3, 1)])
def test_wrong_number_of_control_points(shape):
    with pytest.raises(ControlPointError, match=re.escape(str(shape))):
        Robot.from_example("sixr", points=np.ones(shape))


def test_collinear_and_non_finite_control_points():
    collinear = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.5, 0.0, 0.0]]
    with pytest.raises(ControlPointError, match="collinear") as info:
        Robot.from_example("sixr", points=collinear)
    assert "2.5" in str(info.value)
    with pytest.raises(ControlPointError, match="nan"):
        Robot.from_example("sixr", points=[[0.0, 0.0, np.nan]])


def test_coincident_control_points_are_rejected():
    with pytest.raises(ControlPointError):
        Robot.from_example("sixr", points=[[0.1, 0.2, 0.3]] * 3)


@pytest.mark.parametrize("q", [np.zeros(5), np.zeros(7), np.zeros((2, 3))])
def test_configuration_of_the_wrong_size(sixr, q):
    with pytest.raises(StateError, match=r"\(6,\)") as info:
        sixr.state(q)
    assert str(np.shape(q)) in str(info.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_configuration(sixr, lines, bad):
    q = np.zeros(6)
    q[2] = bad
    with pytest.raises(StateError, match=str(bad)):
        sixr.state(q)
    with pytest.raises(StateError):
        coordinate(sixr, q, lines, 0, 1)


@pytest.mark.parametrize("lead", [True, 1.0])
def test_lead_of_the_wrong_type(sixr, lines, lead):
    with pytest.raises(LeadJointError, match="name or an index") as info:
        coordinate(sixr, np.zeros(6), lines, lead, 1)
    assert isinstance(info.value, TypeError)
    assert info.value.choices == sixr.velocity_names


@pytest.mark.parametrize("lead", [6, -1, 10])
def test_lead_index_out_of_range(sixr, lines, lead):
    with pytest.raises(LeadJointError, match=re.escape(f"index {lead!r} out of range")) as info:
        coordinate(sixr, np.zeros(6), lines, lead, 1)
    assert info.value.choices == list(range(6))
    assert "0, 1, 2, 3, 4, 5" in str(info.value)


def test_unknown_lead_name(sixr, lines):
    with pytest.raises(LeadJointError, match="'theta9'") as info:
        coordinate(sixr, np.zeros(6), lines, "theta9", 1)
    assert info.value.choices == sixr.joint_names
    assert "theta6" in str(info.value)


@pytest.mark.parametrize("order", [0, -1, MAX_ORDER + 1, 2.0, True])
def test_unsupported_order(sixr, lines, order):
    with pytest.raises(OrderError, match=re.escape(f"order {order!r} is not supported")) as info:
        coordinate(sixr, np.zeros(6), lines, 0, order)
    assert info.value.choices == list(range(1, MAX_ORDER + 1))


def test_zero_tangent():
    derivs = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(GeometryError, match=r"\[0\.0, 0\.0, 0\.0\]"):
        PathGeometry.from_derivatives(derivs)
    # q = t^2 at t = 0 is not a regular parameter either
    t = 0.0
    with pytest.raises(GeometryError, match="vanishes"):
        PathGeometry.from_derivatives([[t**2, 0, 0], [2 * t, 0, 0], [2.0, 0, 0]])


@pytest.mark.parametrize("derivs", [np.zeros((1, 3)), np.zeros((3, 2)), np.zeros(3)])
def test_malformed_path_derivatives(derivs):
    with pytest.raises(GeometryError, match=re.escape(f"got {np.shape(derivs)}")):
        PathGeometry.from_derivatives(derivs)


def test_bad_direction_and_non_finite_derivatives():
    derivs = Line([0, 0, 0], [1, 0, 0]).derivatives(0.0, 2)
    with pytest.raises(GeometryError, match="got 0") as info:
        PathGeometry.from_derivatives(derivs, direction=0)
    assert info.value.choices == [1, -1]
    derivs[2, 1] = np.nan
    with pytest.raises(GeometryError, match="NaN"):
        PathGeometry.from_derivatives(derivs)


def test_geometry_count_must_match_the_points(sixr, lines):
    with pytest.raises(GeometryError, match="2 geometries given for 3 control points"):
        coordinate(sixr, np.zeros(6), lines[:2], 0, 1)
    one_point = Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    with pytest.raises(GeometryError, match="3 geometries given for 1 control points"):
        coordinate(one_point, np.zeros(6), lines, 0, 1)


def test_geometry_of_too_low_order(sixr, lines):
    short = PathGeometry.from_derivatives(Line([0, 0, 0], [1, 0, 0]).derivatives(0.0, 1))
    with pytest.raises(GeometryError, match="geometry 1 has 1 path derivatives; order 2"):
        coordinate(sixr, np.zeros(6), [lines[0], short, lines[2]], 0, 2)
    with pytest.raises(GeometryError, match="order 2"):
        short.known_term(np.zeros(1), 2)


def test_missing_urdf(tmp_path):
    missing = tmp_path / "missing.urdf"
    with pytest.raises(ModelError, match="missing.urdf") as info:
        Robot.from_urdf(missing)
    assert info.value.value == str(missing)
    with pytest.raises(ModelError, match="not found"):
        Robot.from_urdf(tmp_path)  # a directory is not a URDF file


@pytest.mark.parametrize(
    "text",
    [
        "<robot name='x'><link name='a'>",
        "this is not xml",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
        "<child link='nowhere'/></joint></robot>",
    ],
)
def test_malformed_urdf(tmp_path, text):
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match="broken.urdf"):
        Robot.from_urdf(path)


def test_urdf_without_movable_joint(tmp_path):
    path = tmp_path / "rigid.urdf"
    path.write_text(
        "<robot name='rigid'><link name='a'/><link name='b'/><joint name='j' type='fixed'>"
        "<parent link='a'/><child link='b'/></joint></robot>"
    )
    with pytest.raises(ModelError, match="no movable joint"):
        Robot.from_urdf(path)


def test_unknown_example_robot():
    with pytest.raises(ModelError, match="'kuka'") as info:
        Robot.from_example("kuka")
    assert {"sixr", "ur5", "panda"} <= set(info.value.choices)


def test_model_with_joints_outside_the_chain():
    model = pin.buildModelFromUrdf(str(urdf_path("panda")))  # fingers hang off the hand
    with pytest.raises(ModelError, match="outside the chain"):
        Robot(model, "panda_hand_tcp")
