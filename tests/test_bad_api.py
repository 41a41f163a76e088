"""Bad arguments through the Python API (robot, geometry, poses, task files): every one gets a
typed error that is also a ValueError or TypeError; none is accepted silently."""

import warnings

import numpy as np
import pinocchio as pin
import pytest

from speedratio_pin import Robot, SpeedRatioError
from speedratio_pin.paths import AxisRotation, Circle, Helix, Line, ScrewMotion, WaypointPath
from speedratio_pin.taskfiles.taskfile import load_task_file


@pytest.fixture(scope="module")
def toy_continuous():
    import tempfile
    from pathlib import Path

    from helpers import toy_urdf_text

    folder = Path(tempfile.mkdtemp())
    (folder / "toy.urdf").write_text(toy_urdf_text())
    return Robot.from_urdf(folder / "toy.urdf", tip="hand")


BAD_VECTORS = {
    "string": "abc",
    "dict": {"a": 1.0},
    "None": None,
    "ragged": [[0.0, 1.0], [2.0]],
    "strings": ["0", "1", "2", "3", "4", "5"],
    "nan": [0.0, np.nan, 0.0, 0.0, 0.0, 0.0],
    "inf": [0.0, np.inf, 0.0, 0.0, 0.0, 0.0],
    "complex": [0.1 + 1j, 0.0, 0.0, 0.0, 0.0, 0.0],
    "complex-array": np.zeros(6, dtype=complex),
    "booleans": [True] * 6,
    "short": [0.0] * 5,
    "2d": np.zeros((6, 1)),
    "mixed-none": [0.0, None, 0.0, 0.0, 0.0, 0.0],
}
WRONG_TYPES = {"string", "dict", "None", "strings", "complex", "complex-array", "booleans",
               "mixed-none"}  # fmt: skip
SE3 = pin.SE3.Identity()


def _robot_cases(ur5, toy):
    cases = {}
    for label, value in BAD_VECTORS.items():
        cases[f"state(q={label})"] = (lambda v=value: ur5.state(v), label in WRONG_TYPES)
        cases[f"positions(q={label})"] = (lambda v=value: ur5.positions(v), label in WRONG_TYPES)
        cases[f"check_velocity({label})"] = (
            lambda v=value: ur5.check_velocity(v),
            label in WRONG_TYPES,
        )
        cases[f"configuration({label})"] = (
            lambda v=value: ur5.configuration(v),
            label in WRONG_TYPES,
        )
    cases.update(
        {
            "toy q of 6 angles": (lambda: toy.state(np.zeros(6)), False),
            "toy q with cos, sin = (2, 0)": (lambda: toy.state([2.0, 0, 0, 0, 0, 0, 0]), False),
            "tip=5": (lambda: Robot.from_example("ur5", tip=5), True),
            "tip=[]": (lambda: Robot.from_example("ur5", tip=[]), True),
            "tip=''": (lambda: Robot.from_example("ur5", tip=""), False),
            "points='abc'": (lambda: Robot.from_example("ur5", points="abc"), True),
            "points ragged": (lambda: Robot.from_example("ur5", points=[[0, 0, 0], [1]]), False),
            "points dict": (lambda: Robot.from_example("ur5", points={"a": 1}), True),
            "points complex": (lambda: Robot.from_example("ur5", points=[[1j, 0, 0]]), True),
            "points NaN": (lambda: Robot.from_example("ur5", points=[[np.nan, 0, 0]]), False),
            "locked=[1, 2]": (lambda: Robot.from_example("ur5", locked=[1, 2]), True),
            "locked='elbow'": (lambda: Robot.from_example("ur5", locked="elbow_joint"), True),
            "locked value str": (
                lambda: Robot.from_example("ur5", locked={"elbow_joint": "0"}),
                True,
            ),
            "locked value list": (
                lambda: Robot.from_example("ur5", locked={"elbow_joint": [0.0]}),
                True,
            ),
            "locked value NaN": (
                lambda: Robot.from_example("ur5", locked={"elbow_joint": np.nan}),
                False,
            ),
            "locked out of range": (
                lambda: Robot.from_example(
                    "pr2" if False else "panda", locked={"panda_joint4": 5.0}
                ),  # fmt: skip
                False,
            ),
            "locked key 5": (lambda: Robot.from_example("ur5", locked={5: 0.0}), True),
            "from_urdf(5)": (lambda: Robot.from_urdf(5), True),
            "from_urdf(None)": (lambda: Robot.from_urdf(None), True),
            "root_joint=5": (lambda: Robot.from_example("ur5", root_joint=5), True),
            "root_joint='wheels'": (lambda: Robot.from_example("ur5", root_joint="wheels"), False),
            "velocity_index(2.5)": (lambda: ur5.velocity_index(2.5), True),
            "velocity_index(99)": (lambda: ur5.velocity_index(99), False),
            "velocity_index('nope')": (lambda: ur5.velocity_index("nope"), False),
        }
    )
    return cases


GEOMETRY = {
    "Line zero direction": (lambda: Line([0, 0, 0], [0, 0, 0]), False),
    "Line NaN point": (lambda: Line([np.nan, 0, 0], [1, 0, 0]), False),
    "Line 'abc'": (lambda: Line("abc", [1, 0, 0]), True),
    "Line short direction": (lambda: Line([0, 0, 0], [1, 0]), False),
    "Line complex": (lambda: Line([0, 0, 0], [1j, 0, 0]), True),
    "Circle radius 0": (lambda: Circle([0, 0, 0], 0.0), False),
    "Circle radius -1": (lambda: Circle([0, 0, 0], -1.0), False),
    "Circle radius NaN": (lambda: Circle([0, 0, 0], np.nan), False),
    "Circle radius '1'": (lambda: Circle([0, 0, 0], "1"), True),
    "Circle zero normal": (lambda: Circle([0, 0, 0], 1.0, [0, 0, 0]), False),
    "Helix NaN pitch": (lambda: Helix([0, 0, 0], 1.0, pitch=np.nan), False),
    "Helix center dict": (lambda: Helix({"x": 0}, 1.0), True),
}
POSES = {
    "AxisRotation NaN coefficient": (lambda: AxisRotation([0, 0, 1], [0.0, np.nan]), False),
    "AxisRotation coefficients 'abc'": (lambda: AxisRotation([0, 0, 1], "abc"), True),
    "AxisRotation empty coefficients": (lambda: AxisRotation([0, 0, 1], []), False),
    "AxisRotation zero axis": (lambda: AxisRotation([0, 0, 0], [0.0, 1.0]), False),
    "AxisRotation rotation0 not a rotation": (
        lambda: AxisRotation([0, 0, 1], [0.0, 1.0], 2 * np.eye(3)),
        False,
    ),
    "ScrewMotion twist 'abc'": (lambda: ScrewMotion("abc", SE3), True),
    "ScrewMotion NaN twist": (lambda: ScrewMotion([np.nan, 0, 0, 0, 0, 1], SE3), False),
    "ScrewMotion zero twist": (lambda: ScrewMotion(np.zeros(6), SE3), False),
    "ScrewMotion pose0 array": (lambda: ScrewMotion([0, 0, 0, 0, 0, 1], np.eye(4)), True),
    "WaypointPath of arrays": (lambda: WaypointPath([np.eye(4), np.eye(4)]), True),
    "WaypointPath of a string": (lambda: WaypointPath("ab"), True),
    "WaypointPath one pose": (lambda: WaypointPath([SE3]), False),
}
TASK_FILES = {
    "load_task_file(None)": (lambda: load_task_file(None), True),
    "load_task_file(5)": (lambda: load_task_file(5), True),
    "load_task_file(missing)": (lambda: load_task_file("/nonexistent/task.toml"), False),
}


def _outcome(call):
    """'accepted', 'untyped: ...', or the raised typed exception."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would be a silent truncation
        try:
            call()
        except SpeedRatioError as exc:
            return exc
        except Exception as exc:  # noqa: BLE001
            return f"untyped: {type(exc).__name__}: {exc}"
    return "accepted"


def _check(cases):
    untyped, accepted, wrong_kind = [], [], []
    for label, (call, type_error) in cases.items():
        outcome = _outcome(call)
        if outcome == "accepted":
            accepted.append(label)
        elif isinstance(outcome, str):
            untyped.append(f"{label}: {outcome}")
        else:
            builtin = TypeError if type_error else ValueError
            if not isinstance(outcome, builtin):
                wrong_kind.append(f"{label}: {type(outcome).__name__} is not a {builtin.__name__}")
    assert untyped == [], untyped
    assert accepted == [], accepted
    assert wrong_kind == [], wrong_kind
    return len(cases)


def test_robot_bad_arguments(ur5, toy_continuous):
    assert _check(_robot_cases(ur5, toy_continuous)) >= 70


def test_geometry_bad_arguments():
    assert _check(GEOMETRY) == len(GEOMETRY)


def test_pose_bad_arguments():
    assert _check(POSES) == len(POSES)


def test_task_file_bad_arguments():
    assert _check(TASK_FILES) == len(TASK_FILES)


def test_errors_name_the_value_and_the_choices(ur5):
    with pytest.raises(SpeedRatioError) as info:
        ur5.velocity_index("elbow")
    assert "'elbow'" in str(info.value) and "elbow_joint" in info.value.choices
    with pytest.raises(TypeError, match="'abc'"):
        ur5.state("abc")
    with pytest.raises(ValueError, match=r"shape \(6,\), got \(5,\)"):
        ur5.state(np.zeros(5))
    with pytest.raises(ValueError, match="radius"):
        Circle([0, 0, 0], -1.0)


def test_good_arguments_still_pass(ur5):
    q = ur5.configuration([0.1, -1.2, 1.0, -1.0, 1.5, 0.2])
    assert ur5.state(q).positions.shape == (3, 3)
    assert ur5.state(list(q)).positions.shape == (3, 3)
    assert ur5.state(np.asarray(q, dtype=np.float32)).positions.shape == (3, 3)
    assert Circle([0, 0, 0], 1).radius == 1.0
    assert AxisRotation([0, 0, 1], [0, 1]).derivatives(0.5, 1).shape == (2, 3, 3)


def _control_cases():
    """Task, tracker, simulate and run-file arguments: (call, is a type error)."""
    import speedratio_pin as srp

    ex = srp.paper_example()
    q0, rest = ex.q0, np.zeros(6)
    return {
        "timing NaN coefficient": (lambda: srp.PolynomialTiming((0, np.nan), 0, 1), False),
        "timing string coefficient": (lambda: srp.PolynomialTiming(("a",), 0, 1), True),
        "timing empty domain": (lambda: srp.PolynomialTiming((0, 1), 1, 1), False),
        "orientation not a rotation": (lambda: srp.ConstantOrientation(2 * np.eye(3)), False),
        "orientation string": (lambda: srp.ConstantOrientation("abc"), True),
        "task offsets string": (lambda: srp.Task(ex.task.curve, ex.task.timing, "abc"), True),
        "limits empty": (lambda: srp.Limits(velocity=[]), False),
        "limits string": (lambda: srp.Limits(velocity="fast"), True),
        "limits True": (lambda: srp.Limits(velocity=True), True),
        "limits True in a list": (lambda: srp.Limits(acceleration=[1.0, True]), True),
        "limits count_jumps string": (lambda: srp.Limits(count_jumps="yes"), True),
        "tracker robot name": (lambda: srp.Tracker("sixr", ex.task), True),
        "tracker robot None": (lambda: srp.Tracker(None, ex.task), True),
        "tracker kp string": (lambda: ex.tracker(kp="250"), True),
        "tracker kv list": (lambda: ex.tracker(kv=[70.0, 1.0]), True),
        "tracker switch_ratio string": (lambda: ex.tracker(switch_ratio="x"), True),
        "tracker switch_ratio 1": (lambda: ex.tracker(switch_ratio=1.0), False),
        "tracker start_tolerance string": (lambda: ex.tracker(start_tolerance="1e-3"), True),
        "tracker singular_tolerance string": (lambda: ex.tracker(singular_tolerance="x"), True),
        "tracker max_joint_rate None": (lambda: ex.tracker(max_joint_rate=None), True),
        "tracker period string": (lambda: ex.tracker(period="0.01"), True),
        "tracker branch True": (lambda: ex.tracker(branch=True), False),
        "tracker order 2.0": (lambda: ex.tracker(order=2.0), False),
        "tracker feedback unknown": (lambda: ex.tracker(feedback="pid"), False),
        "tracker limits dict": (lambda: ex.tracker(limits={"velocity": 1.0}), False),
        "tracker period 0": (lambda: ex.tracker(period=0.0), False),
        "tracker task string": (lambda: srp.Tracker(ex.robot, "lamina"), False),
        "step time string": (lambda: ex.tracker().step("x", q0, rest), True),
        "step time NaN": (lambda: ex.tracker().step(np.nan, q0, rest), False),
        "step q string": (lambda: ex.tracker().step(0.0, "abc", rest), True),
        "step dq complex": (lambda: ex.tracker().step(0.0, q0, rest + 1j), True),
        "simulate rate string": (lambda: srp.simulate(ex.tracker(), q0, rate="x"), True),
        "simulate rate '90'": (lambda: srp.simulate(ex.tracker(), q0, rate="90"), True),
        "simulate tolerance None": (lambda: srp.simulate(ex.tracker(), q0, tolerance=None), True),
        "simulate substeps 2.0": (lambda: srp.simulate(ex.tracker(), q0, substeps=2.0), True),
        "simulate noise string": (lambda: srp.simulate(ex.tracker(), q0, noise="x"), True),
        "simulate seed string": (lambda: srp.simulate(ex.tracker(), q0, seed="x"), True),
        "simulate seed -1": (lambda: srp.simulate(ex.tracker(), q0, seed=-1), False),
        "simulate rate 0": (lambda: srp.simulate(ex.tracker(), q0, rate=0), False),
        "simulate rate 1e9": (lambda: srp.simulate(ex.tracker(), q0, rate=1e9), False),
        "simulate duration list": (lambda: srp.simulate(ex.tracker(), q0, duration=[1]), True),
        "simulate hold 2.5": (lambda: srp.simulate(ex.tracker(), q0, hold=2.5), True),
        "simulate noise -1": (lambda: srp.simulate(ex.tracker(), q0, noise=-1), False),
        "simulate tolerance 0": (lambda: srp.simulate(ex.tracker(), q0, tolerance=0), False),
        "run file None": (lambda: srp.Run.load(None), True),
        "run file README": (lambda: srp.Run.load("README.md"), False),
        "integrate v of 5": (lambda: ex.robot.integrate(q0, np.zeros(5)), False),
        "integrate v string": (lambda: ex.robot.integrate(q0, "x"), True),
    }


def test_tracker_simulate_and_run_file_bad_arguments():
    assert _check(_control_cases()) >= 48
