"""Registry of benchmark scenes: a :class:`speedratio_pin.sim.scenario.Scenario` and report fields.

Every method in :mod:`methods` runs on the same :class:`Scene` with the same plant
(:mod:`plant`), rate and limits, so their numbers compare. The accuracy scenes are first the
package's own registry (``speedratio_pin.sim.scenarios.names()``: the paper's lamina and the UR5 and
Panda singular start and end tasks), under the same names, then the benchmark's own. Add a
scene by decorating a builder::

    @scene("ur5-singular-start-ramped", accuracy=True)
    def ur5_singular_start_ramped() -> Scene:
        return Scene.from_scenario(scenarios.singular_start("ur5"), description="...")
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace

import numpy as np
import pinocchio as pin

from speedratio_pin import (
    ConstantOrientation,
    Limits,
    Line,
    PolynomialTiming,
    Robot,
    Task,
    paper_example,
)
from speedratio_pin.control.feedback import default_gains
from speedratio_pin.sim import scenarios
from speedratio_pin.sim.scenarios import Scenario

__all__ = ["Scene", "SCENES", "scene", "build", "names"]


@dataclass(frozen=True)
class Scene(Scenario):
    """A Scenario (robot, task, q0, lead, kp, kv, rate, duration, limits, name) to benchmark.

    Attributes:
        description: one line for tables and plot titles.
        reach_tolerance: a run "reaches the end" when its final position error is below this [m].
    """

    description: str = ""
    reach_tolerance: float = 1e-3

    @classmethod
    def from_scenario(cls, scenario: Scenario, **extra) -> Scene:
        """The scene of ``scenario``; ``extra`` sets the Scene fields or overrides its own."""
        settings = {f.name: getattr(scenario, f.name) for f in fields(Scenario)}
        return cls(**(settings | extra))


@dataclass(frozen=True)
class _Entry:
    builder: Callable[[], Scene]
    accuracy: bool
    timing: bool


#: name -> builder and the benchmark parts the scene takes part in.
SCENES: dict[str, _Entry] = {}


def scene(name: str, accuracy: bool = False, timing: bool = False):
    """Decorator: register a scene builder under ``name``."""

    def register(builder: Callable[[], Scene]) -> Callable[[], Scene]:
        SCENES[name] = _Entry(builder, accuracy, timing)
        return builder

    return register


def names(kind: str) -> list[str]:
    """Registered scene names taking part in ``kind`` ("accuracy" or "timing")."""
    return [n for n, e in SCENES.items() if getattr(e, kind)]


def build(name: str) -> Scene:
    """Build the scene registered under ``name``."""
    if name not in SCENES:
        raise KeyError(f"unknown scene {name!r}; registered: {sorted(SCENES)}")
    return SCENES[name].builder()


def _register_package(name: str) -> None:
    """The package's scenario ``name`` as an accuracy scene (the lamina also times)."""
    entry = scenarios.entry(name)

    def build_scene() -> Scene:
        return Scene.from_scenario(entry.build(), name=name, description=entry.summary)

    build_scene.__doc__ = f"{entry.summary} (speedratio_pin.sim.scenarios)"
    scene(name, accuracy=True, timing=name == "lamina")(build_scene)


for _name in scenarios.names():
    _register_package(_name)


@scene("lamina-ramped", accuracy=True)
def lamina_ramped() -> Scene:
    """The lamina with Δq̇/h counted against 15 rad/s²: the singular start ramps up."""
    example = paper_example()
    description = "sixr lamina, Δq̇/h counted: the start ramps along the path (time scaling)"
    limits = replace(example.limits, count_jumps=True)
    return Scene.from_scenario(
        example, name="lamina-ramped", description=description, limits=limits
    )


@scene("ur5-singular-start-ramped", accuracy=True)
def ur5_singular_start_ramped() -> Scene:
    """The UR5 singular start with Δq̇/h counted against 15 rad/s²."""
    scenario = scenarios.singular_start("ur5")
    description = scenarios.entry("ur5-singular-start").summary + ", Δq̇/h counted"
    limits = replace(scenario.limits, count_jumps=True)
    return Scene.from_scenario(
        scenario, name="ur5-singular-start-ramped", description=description, limits=limits
    )


#: Settings of the timing-only line scenes: the paper's gains, rate and limits.
LINE_SETTINGS = {
    "kp": 250.0,
    "kv": 70.0,
    "rate": 90.0,
    "limits": Limits(velocity=15.0, acceleration=15.0),
}


def _line(name: str, description: str, robot: Robot, q0, direction, lead: str) -> Scene:
    """The robot's points moving 0.2 m along ``direction`` in 2 s (quintic), fixed orientation."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q0, float))
    pose = data.oMf[robot.model.getFrameId(robot.tip)]
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    timing = PolynomialTiming.rest_to_rest(2.0, 0.0, 0.2)
    task = Task(
        Line(pose.translation, unit), timing, robot.points, ConstantOrientation(pose.rotation)
    )
    return Scene(
        robot=robot, task=task, q0=np.asarray(q0, float), lead=lead, duration=2.0,
        name=name, description=description, **LINE_SETTINGS,
    )  # fmt: skip


@scene("panda-line", timing=True)
def panda_line() -> Scene:
    """Panda (7 joints) from its ready pose, default 3 points on a 0.2 m line in 2 s."""
    q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)  # "ready", nonsingular
    description = "Panda ready pose, straight line, quintic (timing only)"
    robot = Robot.from_example("panda")
    return _line("panda-line", description, robot, q0, (0.3, 0.5, -0.4), "panda_joint1")


#: The regular scenes' poses (nonsingular) and motions: 15 cm lines and screws in 2 s, quintic.
REGULAR = {
    "ur5": (
        (0.3, -1.4, 1.6, -1.8, -1.57, 0.2),
        (0.0, 0.1, 0.1118),
        (0.05, 0.1, 0.05, 0.3, 0.0, 0.4),
    ),
    "panda": (
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),  # "ready"
        (0.063, 0.106, -0.085),
        (0.05, 0.08, -0.06, 0.0, 0.4, 0.3),
    ),
}


def _regular(robot_name: str, kind: str) -> Scene:
    """A nonsingular line or screw at 100 Hz, URDF velocity limits, jumps counted."""
    robot = Robot.from_example(robot_name)
    q0, line, twist = REGULAR[robot_name]
    name = f"{robot_name}-{kind}" if robot_name == "ur5" else f"{robot_name}-ready-{kind}"
    start = robot.tip_pose(np.asarray(q0, float))
    if kind == "line":
        task = Task.line(start, line, 2.0, robot.points)
    else:
        task = Task.screw(start, twist, 2.0, robot.points)
    rate = 100.0
    kp, kv = default_gains(1.0 / rate)
    limits = Limits(velocity=robot.velocity_limit, acceleration=15.0)
    what = "15 cm line" if kind == "line" else "screw (10 cm, 0.5 rad)"
    return Scene(
        robot=robot, task=task, q0=np.asarray(q0, float), lead="auto", kp=kp, kv=kv,
        rate=rate, duration=2.0, limits=limits, name=name,
        description=f"{robot_name} regular pose, {what} in 2 s, quintic (accuracy)",
    )  # fmt: skip


def _register_regular(robot: str, kind: str) -> None:
    def build_scene() -> Scene:
        return _regular(robot, kind)

    build_scene.__doc__ = f"{robot} from a regular pose, {kind}, 100 Hz (regular task)"
    name = f"{robot}-{kind}" if robot == "ur5" else f"{robot}-ready-{kind}"
    scene(name, accuracy=True)(build_scene)


for _robot in REGULAR:
    for _kind in ("line", "screw"):
        _register_regular(_robot, _kind)


@scene("spatial3r-line", timing=True)
def spatial3r_line() -> Scene:
    """Spatial 3R with one point (3 joints) on a short line, for the growth table."""
    q0 = np.deg2rad([10.0, 30.0, -60.0])
    description = "spatial 3R, one point, straight line (growth only)"
    robot = Robot.from_example("spatial3r", points=[[0.0, 0.0, 0.0]])
    return _line("spatial3r-line", description, robot, q0, (0.2, 0.4, -0.3), "theta1")
