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
  at most :data:`~.taskfile_values.MAX_MAGNITUDE` in size, gains at most
  :data:`~.taskfile_values.MAX_GAIN`.

The values are read by :mod:`.taskfile_values`, the ``[path]`` table by the path type's
builder (:mod:`.taskfile_paths`, where more path types can be registered).
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import is_file, short, short_path
from ..control.limits import Limits
from ..exceptions import StateError, TaskError, TaskTypeError
from ..method.lead import resolve_lead
from ..model import named_robots
from ..model.robot import Robot
from ..sim.scenarios import Scenario
from ..tolerances import RANGE_SLACK
from .paths import PATH_TYPES, build_task, path_type_keys
from .values import (
    FORMAT_KEYS,
    MAX_GAIN,
    check_keys,
    finite,
    integer,
    number,
    read_toml,
    string,
    table,
)

__all__ = ["load_task_file", "load_task_text", "TaskFile", "PATH_TYPES", "MAX_STEPS", "check_steps"]

#: Most feedback steps (duration × rate) a task file may ask for.
MAX_STEPS = 1_000_000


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
    """Number of feedback steps of a run, or a :class:`TaskError` above :data:`MAX_STEPS`.

    Raises:
        TaskError: more than :data:`MAX_STEPS` steps, or less than one.
    """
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
            f"task file: 'robot' must be a robot name or a URDF path, got {short(name)}",
            name,
            sorted(named_robots.names()),
        )
    kwargs: dict[str, Any] = {
        "tip": string(spec, "tip"),
        "points": spec.get("points"),
        "locked": spec.get("locked"),
        "root_joint": string(spec, "root_joint"),
    }
    if kwargs["locked"] is not None and not isinstance(kwargs["locked"], dict):
        raise TaskError(
            f"task file: 'locked' must be a table of joint values, got {short(kwargs['locked'])}",
            kwargs["locked"],
        )
    if isinstance(name, str) and name in named_robots.ROBOTS:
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
        raise TaskError(f"task file: 'q0' must be a list of numbers, got {short(value)}", value)
    if not all(finite(x) for x in value):
        raise TaskError(f"task file: 'q0' must be finite, got {short(value)}", value)
    if len(value) == arm.nq and arm.nq != arm.nv:
        q0 = arm.check_configuration(value)  # the (cos, sin) form
        angles = arm.angles(q0)
    elif len(value) == arm.nv:
        angles = np.array(value, dtype=float)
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
        x > 0 and (finite(x) or x == math.inf) for x in numbers
    )  # (inf: no limit; an int too large for a float is refused)
    if not ok or (isinstance(value, list) and len(value) != nv):
        raise TaskError(
            f"task file: '[limits].{key}' must be a positive number or {nv} of them, "
            f"got {short(value)}",
            value,
        )
    return np.array(value, dtype=float) if isinstance(value, list) else float(value)


def load_task_file(path: str | Path, robot: str | None = None) -> TaskFile:
    """Read a TOML task file (format above) into a :class:`TaskFile`.

    Args:
        path: the task file.
        robot: a robot name or URDF path that replaces the file's ``robot``.

    Raises:
        TaskTypeError: ``path`` is not a string or a Path.
        TaskError: the file is missing, unreadable or not valid TOML, or a key or value is
            not in the format (each naming the key and what it must be).
        StateError: ``q0`` of the wrong length.
        ModelError, LeadJointError, ControlPointError: the robot, lead or points are refused.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TaskTypeError(f"task file path must be a string or a Path, got {short(path)}", path)
    path = Path(path)
    if not is_file(path):
        raise TaskError(f"task file not found: {short_path(path)}", str(path))
    spec = read_toml(path)
    places = path_type_keys()
    check_keys(spec, "", FORMAT_KEYS[""], places)
    timing_spec, limits_spec, _ = (table(spec, key) for key in ("timing", "limits", "path"))
    check_keys(timing_spec, "timing", FORMAT_KEYS["timing"], places)
    check_keys(limits_spec, "limits", FORMAT_KEYS["limits"], places)
    settings = _settings(spec)
    arm = _robot(spec, robot, path.parent)
    if settings["lead"] != "auto":
        resolve_lead(arm, settings["lead"])
    velocity, acceleration = (_limit(limits_spec, k, arm.nv) for k in FORMAT_KEYS["limits"])
    q0 = _start(spec, arm)
    timing_spec, path_spec = table(spec, "timing", True), table(spec, "path", True)
    duration = number(timing_spec, "duration", section="timing", positive=True)
    check_steps(duration, settings["rate"], f"task file {path.name}")
    task = build_task(path_spec, arm.tip_pose(q0), timing_spec, arm.points)
    return TaskFile(
        robot=arm, task=task, q0=q0, duration=task.timing.duration,
        limits=Limits(velocity, acceleration), name=path.stem, source=str(path), **settings,
    )  # fmt: skip


def _settings(spec: dict) -> dict:
    """The file's rate, gains, orders and lead (checked, with their defaults)."""
    lead = spec.get("lead", "auto")
    if isinstance(lead, bool) or not isinstance(lead, (str, int)):
        raise TaskError(
            f"task file: 'lead' must be a joint name or 'auto', got {short(lead)}", lead
        )
    return {
        "rate": number(spec, "rate", 100.0, positive=True),
        "kp": number(spec, "kp", 250.0, low=0.0, high=MAX_GAIN),
        "kv": number(spec, "kv", 70.0, low=0.0, high=MAX_GAIN),
        "order": integer(spec, "order", 2, (2, 3)),
        "hold": integer(spec, "hold", 2, (2, 3)),
        "lead": lead,
    }


def load_task_text(text: str, name: str) -> TaskFile:
    """A task file's text, read by :func:`load_task_file` itself (a written file reproduces it).

    ``name`` names the temporary file (characters outside ``[A-Za-z0-9_.-]`` become ``_``).

    Raises:
        TaskError: as :func:`load_task_file`.
    """
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}.toml"
        path.write_text(text, encoding="utf-8")
        return load_task_file(path)
