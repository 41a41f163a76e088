"""Task files for ``speedratio-pin track``: a TOML description of a tracking problem.

Paths are given relative to the tool pose at ``q0``, so that the start is on the path::

    robot = "ur5"                  # a name of Robot.from_example, or a URDF path
    tip = "tool0"                  # optional; points, locked (table) optional too
    q0 = [0.0, -1.2, 1.0, -1.0, 1.57, 0.0]   # start configuration [rad]
    lead = "auto"                  # or a joint name
    rate = 100.0                   # feedback rate [Hz]; kp, kv, order, hold optional
    [timing]
    duration = 3.0                 # [s]; degree = 5 (default) or 3
    [limits]                       # optional [rad/s], [rad/s²]
    velocity = 3.0
    acceleration = 15.0
    [path]
    type = "waypoints"             # or "line", "circle", "screw"
    waypoints = [{position = [0.1, 0.0, 0.0], rotation = [0.0, 0.0, 0.3]}]

Path types (offsets [m] and rotation vectors [rad] in world axes, from the start pose):
``waypoints`` (the start pose is the first waypoint), ``line`` (``direction``, ``length``),
``circle`` (``center`` offset, ``normal``, ``angle`` [rad], constant orientation),
``screw`` (``twist`` = [v at the tool, ω], moved through σ ∈ [0, 1]).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from .example import Scenario
from .exceptions import TaskError
from .geometry import Line
from .limits import Limits
from .poses import ScrewMotion
from .robot import EXAMPLE_ROBOTS, Robot
from .task import ConstantOrientation, PolynomialTiming, Task

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_task_file", "PATH_TYPES"]

PATH_TYPES = ("waypoints", "line", "circle", "screw")


def _vector(table: dict, key: str, size: int = 3, default=None, nonzero=False) -> np.ndarray:
    value = table.get(key, default)
    try:
        arr = np.asarray(value, dtype=float) if value is not None else None
    except (TypeError, ValueError):
        arr = None
    if (
        arr is None
        or arr.shape != (size,)
        or not np.all(np.isfinite(arr))
        or (nonzero and not arr.any())
    ):
        need = "non-zero " if nonzero else ""
        raise TaskError(f"task file: {key!r} must be {size} finite {need}numbers, got {value!r}")
    return arr


def _number(table: dict, key: str, default=None) -> float:
    value = table.get(key, default) if isinstance(table, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise TaskError(f"task file: {key!r} must be a finite number, got {value!r}", value)
    return float(value)


def _table(spec: dict, key: str) -> dict:
    value = spec.get(key, {})
    if not isinstance(value, dict):
        raise TaskError(f"task file: [{key}] must be a table, got {value!r}", value)
    return value


def _robot(spec: dict, robot: str | None) -> Robot:
    name = robot or spec.get("robot")
    if not name:
        raise TaskError(
            "task file: no robot (set robot = ... or pass --robot)", None, sorted(EXAMPLE_ROBOTS)
        )
    kwargs = {"tip": spec.get("tip"), "points": spec.get("points"), "locked": spec.get("locked")}
    if name in EXAMPLE_ROBOTS:
        return Robot.from_example(name, **kwargs)
    return Robot.from_urdf(name, **kwargs)


def _task(path: dict, pose: pin.SE3, timing_spec: dict, offsets: np.ndarray) -> Task:
    kind = path.get("type")
    duration = _number(timing_spec, "duration")
    degree = int(_number(timing_spec, "degree", 5))
    if kind == "waypoints":
        poses = [pose] + [
            pin.SE3(
                pin.exp3(_vector(w, "rotation", default=[0, 0, 0])) @ pose.rotation,
                pose.translation + _vector(w, "position", default=[0, 0, 0]),
            )
            for w in path.get("waypoints", [])
        ]
        if degree != 5:
            raise TaskError("task file: waypoint tasks use the quintic timing (degree = 5)")
        return Task.from_waypoints(poses, duration, offsets)
    if kind == "line":
        direction = _vector(path, "direction", nonzero=True)
        curve = Line(pose.translation, direction / np.linalg.norm(direction))
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, _number(path, "length"), degree)
        return Task(curve, timing, offsets, ConstantOrientation(pose.rotation))
    if kind == "circle":
        center = pose.translation + _vector(path, "center")
        normal = _vector(path, "normal", default=[0, 0, 1], nonzero=True)
        normal = normal / np.linalg.norm(normal)  # σ is then the angle swept [rad]
        screw = ScrewMotion(np.concatenate([-np.cross(normal, center), normal]), pose)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, _number(path, "angle"), degree)
        return Task(screw.position, timing, offsets, ConstantOrientation(pose.rotation))
    if kind == "screw":
        twist = _vector(path, "twist", size=6)
        v_origin = twist[:3] - np.cross(twist[3:], pose.translation)
        screw = ScrewMotion(np.concatenate([v_origin, twist[3:]]), pose)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree)
        orientation = screw.orientation if np.any(twist[3:]) else ConstantOrientation(pose.rotation)
        return Task(screw.position, timing, offsets, orientation)
    raise TaskError(f"task file: unknown path type {kind!r}", kind, PATH_TYPES)


def load_task_file(path: str | Path, robot: str | None = None) -> Scenario:
    """Read a TOML task file (format above) into a :class:`~.example.Scenario`."""
    path = Path(path)
    if not path.is_file():
        raise TaskError(f"task file not found: {str(path)!r}", str(path))
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise TaskError(f"task file {str(path)!r} is not valid TOML: {exc}", str(path)) from exc
    arm = _robot(spec, robot)
    q0 = arm.check_configuration(spec.get("q0", pin.neutral(arm.model)))
    pose = arm.tip_pose(q0)
    task = _task(_table(spec, "path"), pose, _table(spec, "timing"), arm.points)
    limits = _table(spec, "limits")
    return Scenario(
        robot=arm,
        task=task,
        q0=q0,
        lead=spec.get("lead", "auto"),
        kp=_number(spec, "kp", 250.0),
        kv=_number(spec, "kv", 70.0),
        rate=_number(spec, "rate", 100.0),
        duration=task.timing.duration,
        limits=Limits(limits.get("velocity", np.inf), limits.get("acceleration", np.inf)),
        name=path.stem,
    )
