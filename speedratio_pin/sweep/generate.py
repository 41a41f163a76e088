"""Random tasks for campaigns, written as task files (:mod:`speedratio_pin.taskfiles.taskfile`).

A random task is a pure function of (robot, seed, index, shape, start, servo): its generator
draws from ``numpy.random.default_rng([seed, crc32(robot), index])`` and returns the text of
a TOML task file, which the run then reads with the task-file loader itself. The text is kept
in the run's record, so that any case of a campaign is a file that reproduces it.

Shapes and starts (sizes relative to the arm's reach, ten times its control-point spacing):

- regular starts: a configuration drawn inside the joint limits (10 % margin, within ±π) whose
  tool Jacobian has σ_min / σ_max >= :data:`REGULAR`; then a ``line`` (3-15 % of the reach),
  a ``screw`` (translation up to 10 %, rotation 0.1-0.6 rad about a random axis) or
  ``waypoints`` (1-3 poses, offsets of 6 %, rotations of 0.15 rad), quintic timing, 1-4 s.
- singular starts (6-DOF arms; a redundant arm has its third joint locked at 0, as
  :mod:`speedratio_pin.sim.scenarios` does for the Panda): one joint of a random configuration is
  moved, by bisection on det J, to where the 6×6 tool Jacobian loses rank; the path leaves
  along the lost twist u (the left singular vector of J): a ``line`` along its translation
  part, or a ``screw`` along u itself, 2-8 % of the reach, cubic timing (Eq. 32 needs the
  start's acceleration). Of the two directions the one the tracker can take first is kept.
  ``waypoints`` have quintic timing only, so they start regular.
"""

from __future__ import annotations

import functools
import json
import zlib

import numpy as np
import pinocchio as pin

from ..exceptions import SpeedRatioError, TaskError
from ..model import named_robots
from ..model.robot import Robot

__all__ = ["SHAPES", "STARTS", "REGULAR", "random_task_text", "combinations", "robot_for"]

SHAPES = ("line", "screw", "waypoints")
STARTS = ("regular", "singular")
#: Smallest σ_min / σ_max of the tool Jacobian at a regular start.
REGULAR = 0.05
_ATTEMPTS = 60


def combinations(shapes, starts) -> list[tuple[str, str]]:
    """The (shape, start) pairs a campaign cycles through (waypoints start regular only).

    Raises:
        TaskError: no pair left (waypoints with singular starts only).
    """
    pairs = [(s, t) for s in shapes for t in starts if not (s == "waypoints" and t == "singular")]
    if not pairs:
        raise TaskError("no task kind left: waypoints start regular only", list(shapes))
    return pairs


@functools.lru_cache(maxsize=16)
def _robot(name: str, locked_json: str) -> Robot:
    locked = json.loads(locked_json) or None
    if name in named_robots.ROBOTS:
        return Robot.from_example(name, locked=locked)
    return Robot.from_urdf(name, locked=locked)


def robot_for(name: str, start: str) -> tuple[Robot, dict]:
    """The robot (built once per process) and the joints locked for this kind of start.

    Raises:
        TaskError: a singular start on an arm that is not 6-DOF (once its third joint is locked).
        ModelError: as :meth:`.Robot.from_urdf`.
    """
    robot = _robot(name, "{}")
    locked: dict = {}
    if start == "singular" and robot.nv > 6:
        joint = robot.velocity_names[2]
        locked = {joint: float(np.clip(0.0, robot.lower[2], robot.upper[2]))}
        robot = _robot(name, json.dumps(locked))
    if start == "singular" and robot.nv != 6:
        raise TaskError(
            f"singular starts need a 6-DOF arm (or a redundant one with its third joint locked); "
            f"{name} has {robot.nv} velocity coordinates",
            name,
        )
    return robot, locked


def _reach(robot: Robot) -> float:
    if robot.num_points > 1:
        return 10.0 * float(np.linalg.norm(robot.points[1] - robot.points[0]))
    return max(float(np.linalg.norm(robot.tip_pose(robot.configuration(np.zeros(robot.nv)))
                                    .translation)), 0.1)  # fmt: skip


def _tool_jacobian(robot: Robot, angles: np.ndarray) -> np.ndarray:
    model = robot.model
    q = robot.configuration(angles)
    return pin.computeFrameJacobian(
        model, model.createData(), q, robot.tip_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )


def _bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    margin = 0.1 * (upper - lower)
    return lower + margin, upper - margin


def _regular_start(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    lower, upper = _bounds(robot)
    for _ in range(_ATTEMPTS):
        angles = rng.uniform(lower, upper)
        values = np.linalg.svd(_tool_jacobian(robot, angles), compute_uv=False)
        if values[min(5, len(values) - 1)] >= REGULAR * values[0]:
            return angles
    raise TaskError(f"no regular start found in {_ATTEMPTS} draws", robot.urdf_path)


def _roots(robot: Robot, angles: np.ndarray, joint: int, low: float, high: float) -> list:
    """Angles of ``joint`` in [low, high] where det J = 0 (sign changes, then bisection)."""

    def det(x: float) -> float:
        trial = angles.copy()
        trial[joint] = x
        return float(np.linalg.det(_tool_jacobian(robot, trial)))

    xs = np.linspace(low, high, 121)
    values = [det(x) for x in xs]
    roots = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], values[:-1], values[1:]):
        if fa == 0.0 or fa * fb < 0.0:
            for _ in range(80):
                mid = 0.5 * (a + b)
                fm = det(mid)
                a, b, fa = (mid, b, fm) if fa * fm > 0.0 else (a, mid, fa)
            roots.append(0.5 * (a + b))
    return roots


def _singular_start(robot: Robot, rng: np.random.Generator, translational: bool):
    """(angles, u): a configuration where J loses rank, and its unit lost twist (v, ω)."""
    lower, upper = _bounds(robot)
    for _ in range(_ATTEMPTS):
        angles = rng.uniform(lower, upper)
        for joint in rng.permutation(robot.nv):
            roots = _roots(robot, angles, int(joint), lower[joint], upper[joint])
            for root in rng.permutation(roots) if roots else ():
                trial = angles.copy()
                trial[joint] = root
                lost = np.linalg.svd(_tool_jacobian(robot, trial))[0][:, -1]
                if not translational or np.linalg.norm(lost[:3]) >= 0.3:
                    return trial, lost
    raise TaskError(f"no singular start found in {_ATTEMPTS} draws", robot.urdf_path)


def _fmt(value) -> str:
    """A TOML value: floats by repr (exact round trip), lists, inline tables, strings."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_fmt(v)}" for k, v in value.items()) + " }"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return "[" + ", ".join(_fmt(v) for v in value) + "]"


def to_toml(spec: dict, comment: str = "") -> str:
    """The text of a task file: top-level keys, then one table per dict value."""
    lines = [f"# {line}" if line else "#" for line in comment.splitlines()]
    tables = {k: v for k, v in spec.items() if isinstance(v, dict) and k != "locked"}
    for key, value in spec.items():
        if key not in tables:
            lines.append(f"{key} = {_fmt(value)}")
    for name, table in tables.items():
        lines.append(f"\n[{name}]")
        lines += [f"{k} = {_fmt(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _regular_path(shape: str, reach: float, rng: np.random.Generator) -> tuple[dict, dict]:
    """([path], [timing]) of a regular start."""
    if shape == "line":
        path = {"type": "line", "direction": _unit(rng), "length": rng.uniform(0.03, 0.15) * reach}
        return path, {"duration": rng.uniform(1.0, 3.0), "degree": 5}
    if shape == "screw":
        twist = np.concatenate([rng.uniform(0.0, 0.1) * reach * _unit(rng),
                                rng.uniform(0.1, 0.6) * _unit(rng)])  # fmt: skip
        return {"type": "screw", "twist": twist}, {"duration": rng.uniform(1.0, 3.0), "degree": 5}
    offsets = np.cumsum(rng.normal(scale=0.06 * reach, size=(int(rng.integers(1, 4)), 3)), axis=0)
    waypoints = [
        {"position": p, "rotation": rng.normal(scale=0.15, size=3)} for p in offsets
    ]
    return {"type": "waypoints", "waypoints": waypoints}, {"duration": rng.uniform(1.5, 4.0)}


def _singular_path(robot, angles, lost, shape, reach, sign, size) -> dict:
    """[path] leaving the singular start along the lost twist u, sign ±1."""
    if shape == "line":
        direction = lost[:3] / np.linalg.norm(lost[:3])
        return {"type": "line", "direction": sign * direction, "length": size * reach}
    pose = robot.tip_pose(robot.configuration(angles))
    points = robot.points @ pose.rotation.T  # from the tool, world axes
    speed = max(np.linalg.norm(lost[:3] + np.cross(lost[3:], p)) for p in points)
    return {"type": "screw", "twist": sign * size * reach / speed * lost}


def _header(robot_name, locked, angles, servo) -> dict:
    spec = {"robot": robot_name}
    if locked:
        spec["locked"] = locked
    spec.update(q0=angles, lead=servo.get("lead", "auto"), rate=float(servo["rate"]),
                kp=float(servo["kp"]), kv=float(servo["kv"]), order=int(servo["order"]),
                hold=int(servo["hold"]))  # fmt: skip
    return spec


def _limits(robot: Robot, servo: dict) -> dict:
    velocity = servo.get("velocity")
    velocity = robot.velocity_limit if velocity is None else velocity
    return {"velocity": velocity, "acceleration": float(servo.get("acceleration", 15.0))}


def _first_step_ok(text: str) -> bool:
    from ..taskfiles.taskfile import load_task_text

    try:
        case = load_task_text(text, "probe")
        probe = case.tracker(period=1.0 / case.rate, degrade=False)  # the exact step's side
        probe.step(0.0, case.q0, np.zeros(case.robot.nv))
    except SpeedRatioError:
        return False
    return True


@functools.lru_cache(maxsize=64)
def random_task_text(robot_name: str, seed: int, index: int, shape: str, start: str,
                     servo_json: str) -> str:  # fmt: skip
    """The TOML text of random task ``index`` of a campaign (module docstring).

    Args:
        robot_name: a registry name or a URDF path.
        seed: the campaign seed.
        index: the task's number in the campaign.
        shape: "line", "screw" or "waypoints".
        start: "regular" or "singular".
        servo_json: JSON of rate, hold, order, kp, kv, optional lead, velocity, acceleration.

    Raises:
        TaskError: an unknown shape or start (listing the valid ones), or as :func:`robot_for`.
    """
    if shape not in SHAPES or start not in STARTS:
        raise TaskError(f"unknown task kind {shape!r}/{start!r}", (shape, start), SHAPES + STARTS)
    servo = json.loads(servo_json)
    robot, locked = robot_for(robot_name, start)
    rng = np.random.default_rng([seed, zlib.crc32(robot_name.encode()), index])
    reach = _reach(robot)
    comment = f"campaign task {index} (seed {seed}): {shape}, {start} start on {robot_name}"
    if start == "regular":
        angles = _regular_start(robot, rng)
        path, timing = _regular_path(shape, reach, rng)
        spec = {**_header(robot_name, locked, angles, servo), "timing": timing,
                "limits": _limits(robot, servo), "path": path}  # fmt: skip
        return to_toml(spec, comment)
    angles, lost = _singular_start(robot, rng, translational=shape == "line")
    timing = {"duration": rng.uniform(1.0, 3.0), "degree": 3}
    size, signs = rng.uniform(0.02, 0.08), [1.0, -1.0] if rng.random() < 0.5 else [-1.0, 1.0]
    text = ""
    for sign in signs:
        path = _singular_path(robot, angles, lost, shape, reach, sign, size)
        spec = {**_header(robot_name, locked, angles, servo), "timing": timing,
                "limits": _limits(robot, servo), "path": path}  # fmt: skip
        text = to_toml(spec, comment)
        if _first_step_ok(text):
            break
    return text  # the last direction, if neither leaves: its run records why
