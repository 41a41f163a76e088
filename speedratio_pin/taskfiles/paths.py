"""The path types of task files, by name: ``[path] type = "line"`` and the others.

One registry, :data:`PATH_TYPES`, maps a name to a :class:`PathType`: its own keys of the
``[path]`` table and a builder of the :class:`~.task.Task` from that table, the start pose of
the tool (paths are given from it), the timing and the control points. A new path type is a
:class:`~.paths.Curve` (and an :class:`~.paths.Orientation` if it turns) plus one
registration::

    @path_type("parabola", ("height",))
    def parabola_task(table, pose, duration, degree, offsets) -> Task:
        height = taskfile_values.number(table, "height", section="path")
        ...

``tests/paths/test_extension_path.py`` does exactly this, and a task file then says
``type = "parabola"``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..checks import short
from ..exceptions import TaskError
from ..paths import ConstantOrientation, Line, ScrewMotion
from ..paths.task import PolynomialTiming, Task
from ..registry import Registry
from ..tolerances import ZERO_LENGTH
from .values import FORMAT_KEYS, MAX_MAGNITUDE, check_keys, integer, number, vector

__all__ = ["PATH_TYPES", "MAX_WAYPOINTS", "PathType", "build_task", "path_type", "path_type_keys"]

#: Most waypoints in one file.
MAX_WAYPOINTS = 1000

#: A builder: (the [path] table, the tool's start pose, duration [s], timing degree (3 or 5),
#: (K, 3) control points in the tool frame) -> the Task.
Builder = Callable[[dict, pin.SE3, float, int, np.ndarray], Task]


@dataclass(frozen=True)
class PathType:
    """A task-file path type: its own keys of the ``[path]`` table and its task builder."""

    keys: tuple[str, ...]
    build: Builder


#: The task-file path types, by name.
PATH_TYPES: Registry[PathType] = Registry("path type", TaskError)


def path_type(name: str, keys: tuple[str, ...] = ()) -> Callable[[Builder], Builder]:
    """Decorator: register a builder as the path type ``name`` with its ``[path]`` ``keys``.

    Raises:
        TaskError: ``name`` is taken or empty.
    """

    def add(build: Builder) -> Builder:
        PATH_TYPES.register(name, PathType(tuple(keys), build))
        return build

    return add


def path_type_keys() -> dict[str, tuple[str, ...]]:
    """Each registered path type's own keys, by name (for the hints of unknown keys)."""
    return {name: PATH_TYPES.get(name).keys for name in PATH_TYPES}


def build_task(path: dict, pose: pin.SE3, timing: dict, offsets: np.ndarray) -> Task:
    """The task of a ``[path]`` and a ``[timing]`` table, from the tool's start ``pose``.

    Raises:
        TaskError: an unknown path type (listing the registered ones), an unknown key, or a
            value the path type refuses.
    """
    kind = path.get("type")
    if not isinstance(kind, str) or kind not in PATH_TYPES:
        raise TaskError(f"task file: unknown path type {short(kind)}", kind, PATH_TYPES.names())
    entry = PATH_TYPES.get(kind)
    check_keys(path, "path", ("type", *entry.keys), path_type_keys())
    duration = number(timing, "duration", section="timing", positive=True)
    degree = integer(timing, "degree", 5, (3, 5), section="timing")
    return entry.build(path, pose, duration, degree, offsets)


@path_type("waypoints", ("waypoints",))
def _waypoints_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "waypoints"``: the start pose, then the offset and rotated waypoints."""
    waypoints = path.get("waypoints")
    if not isinstance(waypoints, list) or not 1 <= len(waypoints) <= MAX_WAYPOINTS:
        raise TaskError(
            f"task file: '[path].waypoints' must be a list of 1 to {MAX_WAYPOINTS} tables "
            f"{{position = [...], rotation = [...]}}, got {short(waypoints)}",
            waypoints,
        )
    poses = [pose]
    for i, waypoint in enumerate(waypoints):
        if not isinstance(waypoint, dict):
            raise TaskError(f"task file: waypoint {i} must be a table, got {short(waypoint)}")
        check_keys(waypoint, "waypoint", FORMAT_KEYS["waypoint"], path_type_keys())
        rotation = vector(waypoint, "rotation", default=[0, 0, 0], section="waypoint")
        offset = vector(waypoint, "position", default=[0, 0, 0], section="waypoint")
        poses.append(pin.SE3(pin.exp3(rotation) @ pose.rotation, pose.translation + offset))
    if degree != 5:
        raise TaskError("task file: waypoint tasks use the quintic timing (degree = 5)")
    return Task.from_waypoints(poses, duration, offsets)


@path_type("line", ("direction", "length"))
def _line_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "line"``: ``length`` along ``direction`` from the tool, orientation fixed."""
    direction = vector(path, "direction", nonzero=True)
    curve = Line(pose.translation, direction / np.linalg.norm(direction))
    length = number(path, "length", section="path", nonzero=True,
                     low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)  # fmt: skip
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, length, degree)
    return Task(curve, timing, offsets, ConstantOrientation(pose.rotation))


@path_type("circle", ("center", "normal", "angle"))
def _circle_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "circle"``: ``angle`` about the axis through ``center``, orientation fixed."""
    offset = vector(path, "center")
    normal = vector(path, "normal", default=[0, 0, 1], nonzero=True)
    normal = normal / np.linalg.norm(normal)  # σ is then the angle swept [rad]
    radius = float(np.linalg.norm(offset - (offset @ normal) * normal))
    if not radius > ZERO_LENGTH:
        raise TaskError(
            f"task file: the circle's axis passes through the tool (radius {radius:g} m): "
            "'[path].center' must be off the tool along a direction not parallel to 'normal'",
            offset.tolist(),
        )
    center = pose.translation + offset
    screw = ScrewMotion(np.concatenate([-np.cross(normal, center), normal]), pose)
    angle = number(path, "angle", section="path", nonzero=True,
                    low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)  # fmt: skip
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, angle, degree)
    return Task(screw.position, timing, offsets, ConstantOrientation(pose.rotation))


@path_type("screw", ("twist",))
def _screw_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "screw"``: the tool pose moved by ``twist`` (at the tool) through σ ∈ [0, 1]."""
    twist = vector(path, "twist", size=6, nonzero=True)
    v_origin = twist[:3] - np.cross(twist[3:], pose.translation)
    screw = ScrewMotion(np.concatenate([v_origin, twist[3:]]), pose)
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree)
    orientation = screw.orientation if np.any(twist[3:]) else ConstantOrientation(pose.rotation)
    return Task(screw.position, timing, offsets, orientation)
