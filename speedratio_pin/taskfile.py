"""Task files for ``speedratio-pin track``: a TOML description of a tracking problem.

Paths are given relative to the tool pose at ``q0``, so that the start is on the path::

    robot = "ur5"                  # a name of Robot.from_example, or a URDF path
    tip = "tool0"                  # optional; points, locked (table), root_joint optional too
    q0 = [0.0, -1.2, 1.0, -1.0, 1.57, 0.0]   # start: one angle per joint [rad]
    lead = "auto"                  # or a joint name (a velocity coordinate, e.g. "base_x")
    rate = 100.0                   # feedback rate [Hz]
    kp = 250.0                     # optional gains [1/s²], [1/s]
    kv = 70.0
    order = 2                      # optional: 2 (the paper's scheme) or 3 (jerk too)
    hold = 2                       # optional: plant hold order, 2 or 3
    [timing]
    duration = 3.0                 # [s]
    degree = 5                     # optional: 5 (default) or 3, an integer
    [limits]                       # optional: a number or one per joint [rad/s], [rad/s²]
    velocity = 3.0
    acceleration = 15.0
    [path]
    type = "waypoints"             # or "line", "circle", "screw"
    waypoints = [{position = [0.1, 0.0, 0.0], rotation = [0.0, 0.0, 0.3]}]

Path types (offsets [m] and rotation vectors [rad] in world axes, from the start pose):
``waypoints`` (the start pose is the first waypoint), ``line`` (``direction``, non-zero
``length``), ``circle`` (``center`` offset of a point on the axis, ``normal``, non-zero
``angle`` [rad], constant orientation), ``screw`` (``twist`` = [v at the tool, ω], moved
through σ ∈ [0, 1]).

Rules:

- A key that is not in this format is an error naming the closest valid key (a typo such as
  ``kpp``, or a key in the wrong table such as ``[timing].hold``).
- ``q0`` has one angle per velocity coordinate (:attr:`Robot.velocity_names`; a continuous
  joint takes its angle). The configuration form with (cos, sin) per continuous joint is still
  read when its length (nq) tells it apart from the angles (nv); each pair must then have unit
  norm. Missing: every angle 0. The angles must lie inside the joint limits.
- ``order`` and ``hold`` are returned in the :class:`TaskFile` (``order`` is its tracker's
  default; ``hold`` is for the simulation).
- duration × rate is at most :data:`MAX_STEPS` feedback steps; lengths, offsets and angles are
  at most :data:`MAX_MAGNITUDE` in size, gains at most :data:`MAX_GAIN`.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import named_robots
from .checks import is_file
from .exceptions import StateError, TaskError, TaskTypeError
from .lead import resolve_lead
from .limits import Limits
from .paths import ConstantOrientation, Line, ScrewMotion
from .robot import Robot
from .scenarios import Scenario
from .task import PolynomialTiming, Task
from .tolerances import RANGE_SLACK, ZERO_LENGTH

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["load_task_file", "TaskFile", "PATH_TYPES", "MAX_STEPS", "check_steps"]

PATH_TYPES = ("waypoints", "line", "circle", "screw")
#: Most feedback steps (duration × rate) a task file may ask for.
MAX_STEPS = 1_000_000
#: Largest |length|, |offset| [m] and |angle| [rad] a task file may give.
MAX_MAGNITUDE = 1e3
#: Largest kp [1/s²] and kv [1/s].
MAX_GAIN = 1e6
#: Most waypoints in one file.
MAX_WAYPOINTS = 1000

_KEYS = {
    "": (
        "robot", "tip", "points", "locked", "root_joint", "q0", "lead", "rate", "kp", "kv",
        "order", "hold", "timing", "limits", "path",
    ),
    "timing": ("duration", "degree"),
    "limits": ("velocity", "acceleration"),
    "path": ("type",),
    "waypoint": ("position", "rotation"),
}  # fmt: skip
_PATH_KEYS = {
    "waypoints": ("waypoints",),
    "line": ("direction", "length"),
    "circle": ("center", "normal", "angle"),
    "screw": ("twist",),
}


@dataclass(frozen=True)
class TaskFile(Scenario):
    """A :class:`~.scenarios.Scenario` read from a task file, with its ``order`` and ``hold``.

    Attributes:
        order: tracker order (2 or 3); :meth:`tracker` uses it unless overridden.
        hold: plant hold order (2 or 3) for :func:`~.simulate.simulate`.
        source: the task file.
    """

    order: int = 2
    hold: int = 2
    source: str = ""

    def tracker(self, **overrides):
        """A :class:`~.tracker.Tracker` with the file's settings; keywords override them."""
        overrides.setdefault("order", self.order)
        return super().tracker(**overrides)


def check_steps(duration: float, rate: float, where: str = "task") -> int:
    """Number of feedback steps of a run, or a :class:`TaskError` above :data:`MAX_STEPS`."""
    steps = duration * rate
    if not steps <= MAX_STEPS:
        raise TaskError(
            f"{where}: duration × rate = {duration:g} s × {rate:g} Hz = {steps:.3g} feedback "
            f"steps, more than {MAX_STEPS:,}; shorten the task or lower the rate",
            steps,
        )
    if steps < 1:
        raise TaskError(
            f"{where}: duration × rate = {duration:g} s × {rate:g} Hz is less than one "
            "feedback step; raise the rate",
            steps,
        )
    return round(steps)


def _where(section: str, key: str) -> str:
    return f"[{section}].{key}" if section else key


def _check_keys(table: dict, section: str, valid: tuple[str, ...]) -> None:
    for key in table:
        if key in valid:
            continue
        elsewhere = [s or "top level" for s, keys in _KEYS.items() if key in keys and s != section]
        elsewhere += [f"[path] of type {t!r}" for t, keys in _PATH_KEYS.items() if key in keys]
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        if elsewhere and section != "path":
            hint += f" ({key!r} belongs to {elsewhere[0]})"
        raise TaskError(
            f"task file: unknown key {_where(section, key)!r}{hint}", key, sorted(valid)
        )


def _table(spec: dict, key: str, required: bool = False) -> dict:
    if key not in spec:
        if required:
            raise TaskError(f"task file: no [{key}] table", key)
        return {}
    value = spec[key]
    if not isinstance(value, dict):
        raise TaskError(f"task file: [{key}] must be a table, got {value!r}", value)
    return value


def _number(table: dict, key: str, default=None, section: str = "", low=-math.inf,
            high=math.inf, positive=False, nonzero=False) -> float:  # fmt: skip
    value = table.get(key, default)
    where = _where(section, key)
    if value is None:
        raise TaskError(f"task file: {where!r} is missing", key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TaskError(f"task file: {where!r} must be a finite number, got {value!r}", value)
    if (positive and not value > 0) or (nonzero and value == 0) or not low <= value <= high:
        need = "positive" if positive else "non-zero" if nonzero else "within"
        raise TaskError(
            f"task file: {where!r} must be {need} [{low:g}, {high:g}], got {value!r}", value
        )
    return float(value)


def _integer(table: dict, key: str, default: int, choices: tuple[int, ...], section="") -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value not in choices:
        raise TaskError(
            f"task file: {_where(section, key)!r} must be an integer, one of "
            f"{', '.join(map(str, choices))}; got {value!r}",
            value,
            choices,
        )
    return value


def _vector(table: dict, key: str, size: int = 3, default=None, nonzero=False,
            section: str = "path", bound: float = MAX_MAGNITUDE) -> np.ndarray:  # fmt: skip
    value = table.get(key, default)
    ok = (
        isinstance(value, list)
        and len(value) == size
        and all(not isinstance(x, bool) and isinstance(x, (int, float)) for x in value)
    )
    arr = np.array(value, dtype=float) if ok else None
    if (
        arr is None
        or not np.all(np.isfinite(arr))
        or np.abs(arr).max() > bound
        or (nonzero and not arr.any())
    ):
        need = "non-zero " if nonzero else ""
        raise TaskError(
            f"task file: {_where(section, key)!r} must be {size} finite {need}numbers of size "
            f"at most {bound:g}, got {value!r}",
            value,
        )
    return arr


def _string(spec: dict, key: str) -> str | None:
    value = spec.get(key)
    if value is not None and not isinstance(value, str):
        raise TaskError(f"task file: {key!r} must be a string, got {value!r}", value)
    return value


def _robot(spec: dict, robot: str | None, folder: Path) -> Robot:
    name = robot if robot is not None else spec.get("robot")
    if not name:
        raise TaskError(
            "task file: no robot (set robot = ... or pass --robot)",
            None,
            sorted(named_robots.names()),
        )
    if not isinstance(name, (str, os.PathLike)):
        raise TaskError(
            f"task file: 'robot' must be a robot name or a URDF path, got {name!r}",
            name,
            sorted(named_robots.names()),
        )
    kwargs = {
        "tip": _string(spec, "tip"),
        "points": spec.get("points"),
        "locked": spec.get("locked"),
        "root_joint": _string(spec, "root_joint"),
    }
    if kwargs["locked"] is not None and not isinstance(kwargs["locked"], dict):
        raise TaskError(
            f"task file: 'locked' must be a table of joint values, got {kwargs['locked']!r}",
            kwargs["locked"],
        )
    if name in named_robots.ROBOTS:
        return Robot.from_example(name, **kwargs)
    path = Path(name)
    if robot is None and not path.is_absolute() and is_file(folder / path):
        path = folder / path  # a URDF beside the task file
    return Robot.from_urdf(path, **kwargs)


def _start(spec: dict, arm: Robot) -> np.ndarray:
    """q0 from its angles (or from the (cos, sin) configuration form), inside the limits."""
    if "q0" not in spec:
        return arm.configuration(np.zeros(arm.nv))
    value = spec["q0"]
    if not (
        isinstance(value, list)
        and all(not isinstance(x, bool) and isinstance(x, (int, float)) for x in value)
    ):
        raise TaskError(f"task file: 'q0' must be a list of numbers, got {value!r}", value)
    if len(value) == arm.nq and arm.nq != arm.nv:
        q0 = arm.check_configuration(value)  # the (cos, sin) form
        angles = arm.angles(q0)
    elif len(value) == arm.nv:
        angles = np.array(value, dtype=float)
        if not np.all(np.isfinite(angles)):
            raise TaskError(f"task file: 'q0' must be finite, got {value!r}", value)
        q0 = arm.configuration(angles)
    else:
        other = f" (or the {arm.nq} entries of q)" if arm.nq != arm.nv else ""
        raise StateError(
            f"task file: q0 must have {arm.nv} angles, shape ({arm.nv},){other}, one per "
            f"coordinate {arm.velocity_names}; got shape ({len(value)},)",
            len(value),
        )
    outside = [
        f"{name} = {a:g} not in [{lo:g}, {hi:g}]"
        for name, a, lo, hi in zip(arm.velocity_names, angles, arm.lower, arm.upper)
        if lo <= hi and not lo - RANGE_SLACK <= a <= hi + RANGE_SLACK
    ]
    if outside:
        raise TaskError(f"task file: q0 is outside the joint limits: {'; '.join(outside)}", value)
    return q0


def _limit(table: dict, key: str, nv: int):
    value = table.get(key, math.inf)
    numbers = value if isinstance(value, list) else [value]
    ok = all(not isinstance(x, bool) and isinstance(x, (int, float)) for x in numbers) and all(
        x > 0 for x in numbers
    )
    if not ok or (isinstance(value, list) and len(value) != nv):
        raise TaskError(
            f"task file: '[limits].{key}' must be a positive number or {nv} of them, got {value!r}",
            value,
        )
    return np.array(value, dtype=float) if isinstance(value, list) else float(value)


def _waypoints_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "waypoints"``: the start pose, then the offset and rotated waypoints."""
    waypoints = path.get("waypoints")
    if not isinstance(waypoints, list) or not 1 <= len(waypoints) <= MAX_WAYPOINTS:
        raise TaskError(
            f"task file: '[path].waypoints' must be a list of 1 to {MAX_WAYPOINTS} tables "
            f"{{position = [...], rotation = [...]}}, got {waypoints!r}",
            waypoints,
        )
    poses = [pose]
    for i, waypoint in enumerate(waypoints):
        if not isinstance(waypoint, dict):
            raise TaskError(f"task file: waypoint {i} must be a table, got {waypoint!r}")
        _check_keys(waypoint, "waypoint", _KEYS["waypoint"])
        rotation = _vector(waypoint, "rotation", default=[0, 0, 0], section="waypoint")
        offset = _vector(waypoint, "position", default=[0, 0, 0], section="waypoint")
        poses.append(pin.SE3(pin.exp3(rotation) @ pose.rotation, pose.translation + offset))
    if degree != 5:
        raise TaskError("task file: waypoint tasks use the quintic timing (degree = 5)")
    return Task.from_waypoints(poses, duration, offsets)


def _line_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "line"``: ``length`` along ``direction`` from the tool, orientation fixed."""
    direction = _vector(path, "direction", nonzero=True)
    curve = Line(pose.translation, direction / np.linalg.norm(direction))
    length = _number(path, "length", section="path", nonzero=True,
                     low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)  # fmt: skip
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, length, degree)
    return Task(curve, timing, offsets, ConstantOrientation(pose.rotation))


def _circle_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "circle"``: ``angle`` about the axis through ``center``, orientation fixed."""
    offset = _vector(path, "center")
    normal = _vector(path, "normal", default=[0, 0, 1], nonzero=True)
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
    angle = _number(path, "angle", section="path", nonzero=True,
                    low=-MAX_MAGNITUDE, high=MAX_MAGNITUDE)  # fmt: skip
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, angle, degree)
    return Task(screw.position, timing, offsets, ConstantOrientation(pose.rotation))


def _screw_task(
    path: dict, pose: pin.SE3, duration: float, degree: int, offsets: np.ndarray
) -> Task:
    """``type = "screw"``: the tool pose moved by ``twist`` (at the tool) through σ ∈ [0, 1]."""
    twist = _vector(path, "twist", size=6, nonzero=True)
    v_origin = twist[:3] - np.cross(twist[3:], pose.translation)
    screw = ScrewMotion(np.concatenate([v_origin, twist[3:]]), pose)
    timing = PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree)
    orientation = screw.orientation if np.any(twist[3:]) else ConstantOrientation(pose.rotation)
    return Task(screw.position, timing, offsets, orientation)


_PATH_TASKS = {
    "waypoints": _waypoints_task,
    "line": _line_task,
    "circle": _circle_task,
    "screw": _screw_task,
}


def _task(path: dict, pose: pin.SE3, timing_spec: dict, offsets: np.ndarray) -> Task:
    kind = path.get("type")
    if kind not in PATH_TYPES:
        raise TaskError(f"task file: unknown path type {kind!r}", kind, PATH_TYPES)
    _check_keys(path, "path", ("type", *_PATH_KEYS[kind]))
    duration = _number(timing_spec, "duration", section="timing", positive=True)
    degree = _integer(timing_spec, "degree", 5, (3, 5), section="timing")
    return _PATH_TASKS[kind](path, pose, duration, degree, offsets)


def _read(path: Path) -> dict:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TaskError(f"cannot read task file {str(path)!r}: {exc}", str(path)) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaskError(
            f"task file {str(path)!r} is not UTF-8 text (byte {exc.start}: "
            f"{raw[exc.start : exc.start + 1]!r})",
            str(path),
        ) from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskError(f"task file {str(path)!r} is not valid TOML: {exc}", str(path)) from exc
    except RecursionError as exc:
        raise TaskError(f"task file {str(path)!r} nests too deeply", str(path)) from exc


def load_task_file(path: str | Path, robot: str | None = None) -> TaskFile:
    """Read a TOML task file (format above) into a :class:`TaskFile`.

    Args:
        path: the task file.
        robot: a robot name or URDF path that replaces the file's ``robot``.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TaskTypeError(f"task file path must be a string or a Path, got {path!r}", path)
    path = Path(path)
    if not is_file(path):
        raise TaskError(f"task file not found: {str(path)!r}", str(path))
    spec = _read(path)
    _check_keys(spec, "", _KEYS[""])
    timing_spec, limits_spec = _table(spec, "timing"), _table(spec, "limits")
    path_spec = _table(spec, "path")
    _check_keys(timing_spec, "timing", _KEYS["timing"])
    _check_keys(limits_spec, "limits", _KEYS["limits"])
    rate = _number(spec, "rate", 100.0, positive=True)
    kp = _number(spec, "kp", 250.0, low=0.0, high=MAX_GAIN)
    kv = _number(spec, "kv", 70.0, low=0.0, high=MAX_GAIN)
    order = _integer(spec, "order", 2, (2, 3))
    hold = _integer(spec, "hold", 2, (2, 3))
    lead = spec.get("lead", "auto")
    if isinstance(lead, bool) or not isinstance(lead, (str, int)):
        raise TaskError(f"task file: 'lead' must be a joint name or 'auto', got {lead!r}", lead)
    arm = _robot(spec, robot, path.parent)
    if lead != "auto":
        resolve_lead(arm, lead)
    velocity, acceleration = (_limit(limits_spec, k, arm.nv) for k in _KEYS["limits"])
    q0 = _start(spec, arm)
    timing_spec, path_spec = _table(spec, "timing", True), _table(spec, "path", True)
    duration = _number(timing_spec, "duration", section="timing", positive=True)
    check_steps(duration, rate, f"task file {path.name}")
    task = _task(path_spec, arm.tip_pose(q0), timing_spec, arm.points)
    return TaskFile(
        robot=arm,
        task=task,
        q0=q0,
        lead=lead,
        kp=kp,
        kv=kv,
        rate=rate,
        duration=task.timing.duration,
        limits=Limits(velocity, acceleration),
        name=path.stem,
        order=order,
        hold=hold,
        source=str(path),
    )
