"""The reproducible singular examples of issue 22, as benchmark scenes, and a table of runs.

Every case starts at (or 1e-3 rad off) a singular pose found the same way, the campaign's
(:mod:`speedratio_pin.sweep.generate`): from a regular random pose (seeded), one joint is moved
by bisection on det J to where J loses rank. J is the 6×6 tool Jacobian (LOCAL_WORLD_ALIGNED)
of a 6-DOF arm, the stacked point Jacobian of a leg with one point at its foot. The lost
direction is the left singular vector u of the smallest singular value (its translational
part for a line), the line goes to the side the null motion reaches (the sign of uᵀ ẍ along
the right singular vector). "near" starts :data:`OFFSET` rad off on the bisected joint,
"clean"/"singular" at the bisected pose. Lines are :data:`LENGTH` long in :data:`DURATION`,
cubic from rest; 100 Hz, the URDF's velocity limits, 15 rad/s², jumps counted, 1 mm.

Cases (:func:`names`): ``z1_near_line``, ``xarm6_near_line`` (pybullet_data's xarm6),
``solo12_fl_knee_line`` (the FL leg, knee straight), ``b1z1_singular_line`` (the z1 arm on
the b1), and the UR5 with the wrist straight (q5 = 0): ``ur5_wrist_±x``, ``±y``, ``±z``
(world axes) and ``ur5_wrist_screw`` (0.5 rad about the tool axis)::

    python tools/singular_cases.py [--servos velocity acceleration] [--names ...]

runs each with ours, pink and DLS through ``benchmarks/plant.run`` and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
for _folder in (ROOT / "benchmarks", ROOT):  # the worktree's package and its benchmarks
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

import campaign  # noqa: E402
import methods  # noqa: E402
import plant  # noqa: E402
from scenes import Scene  # noqa: E402

from speedratio_pin.control.feedback import default_gains  # noqa: E402
from speedratio_pin.control.limits import Limits  # noqa: E402
from speedratio_pin.exceptions import TaskError  # noqa: E402
from speedratio_pin.model import named_robots  # noqa: E402
from speedratio_pin.model.robot import Robot  # noqa: E402
from speedratio_pin.paths.task import Task  # noqa: E402
from speedratio_pin.sweep.generate import (  # noqa: E402
    _bounds,
    _limits,
    _regular_start,
    _roots,
    _singular_path,
    _tool_jacobian,
)

__all__ = ["Case", "cases", "build", "names", "task_jacobian", "lost_direction", "run_case"]

RATE = 100.0
DURATION = 1.5  # [s]
LENGTH = 0.03  # [m]
OFFSET = 1e-3  # [rad] on the bisected joint, for the "near" cases
TOLERANCE = 1e-3  # [m]
SCREW_ANGLE = 0.5  # [rad] about the tool axis
_ATTEMPTS = 60


@dataclass(frozen=True)
class Case(Scene):
    """A benchmark Scene and how its start was found.

    Attributes:
        joint: the bisected velocity coordinate.
        singular_angles: (nv,) the bisected (singular) pose [rad]; q0 is it plus ``offset``
            on ``joint``.
        offset: [rad], 0 for a clean start.
        direction: (3,) the line's unit direction (world), None for a screw.
        along_lost: the line follows the lost direction (else a fixed one, the UR5 wrist).
    """

    joint: int = -1
    singular_angles: np.ndarray | None = None
    offset: float = 0.0
    direction: np.ndarray | None = None
    along_lost: bool = True


def task_jacobian(robot: Robot, angles) -> np.ndarray:
    """The 6×6 tool Jacobian of a 6-DOF arm, else the stacked 3K × nv point Jacobian."""
    angles = np.asarray(angles, float)
    if robot.nv == 6:
        return _tool_jacobian(robot, angles)
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, robot.configuration(angles))
    pin.updateFramePlacements(model, data)
    frames = robot.frame_ids
    return np.vstack(
        [pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in frames]
    )


def lost_direction(robot: Robot, angles) -> np.ndarray:
    """The unit left singular vector of the smallest singular value of :func:`task_jacobian`."""
    return np.linalg.svd(task_jacobian(robot, angles))[0][:, -1]


def _point_roots(robot: Robot, angles: np.ndarray, joint: int, low: float, high: float):
    """As generate's ``_roots`` (scan, then bisection) on det of the square point Jacobian."""

    def det(x: float) -> float:
        trial = angles.copy()
        trial[joint] = x
        return float(np.linalg.det(task_jacobian(robot, trial)))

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


def singular_pose(robot: Robot, seed: int, joint: int, prefer: float | None = None):
    """(angles, u): ``joint`` of a regular random pose bisected to det J = 0, and u there.

    The root nearest ``prefer`` (else the first) whose u has a translational part >= 0.3.

    Raises:
        TaskError: no such root in :data:`_ATTEMPTS` regular poses.
    """
    rng = np.random.default_rng(seed)
    lower, upper = _bounds(robot)
    roots_of = _roots if robot.nv == 6 else _point_roots
    for _ in range(_ATTEMPTS):
        angles = _regular_start(robot, rng)
        roots = roots_of(robot, angles, joint, lower[joint], upper[joint])
        if prefer is not None:
            roots = sorted(roots, key=lambda r: abs(r - prefer))
        for root in roots:
            trial = angles.copy()
            trial[joint] = root
            lost = lost_direction(robot, trial)
            if np.linalg.norm(lost[:3]) >= 0.3:
                return trial, lost
    raise TaskError(f"no singular pose along joint {joint} in {_ATTEMPTS} draws", robot.tip)


def _displacement(robot: Robot, angles, start) -> np.ndarray:
    """From pose ``start`` to ``angles``: the tool's (Δp, log(R R₀ᵀ)) at 6 DOF, else Δpoints."""
    q, q0 = robot.configuration(angles), robot.configuration(start)
    if robot.nv != 6:
        return (robot.positions(q) - robot.positions(q0)).ravel()
    pose, pose0 = robot.tip_pose(q), robot.tip_pose(q0)
    rotation = pin.log3(pose.rotation @ pose0.rotation.T)
    return np.concatenate([pose.translation - pose0.translation, rotation])


def reachable_sign(robot: Robot, angles, lost, step: float = 1e-2) -> float:
    """±1: the side of u the null motion v reaches, the sign of uᵀ(Δx(εv) + Δx(-εv))."""
    angles = np.asarray(angles, float)
    null = np.linalg.svd(task_jacobian(robot, angles))[2][-1]
    second = sum(_displacement(robot, angles + s * step * null, angles) for s in (1.0, -1.0))
    return 1.0 if float(lost @ second) >= 0.0 else -1.0


def _example(relative: str, tip: str, points=None) -> Callable[[], Robot]:
    """A loader of an example-robot-data URDF (``relative`` to its robots/ folder)."""
    return lambda: Robot.from_urdf(named_robots.example_robot_data_dir() / relative, tip, points)


def _xarm6() -> Robot:
    """pybullet_data's xarm6 (ImportError without pybullet)."""
    import pybullet_data

    return Robot.from_urdf(Path(pybullet_data.getDataPath()) / "xarm" / "xarm6_robot.urdf")


@cache
def _robot(name: str) -> Robot:
    """The robots of the cases, each loaded once."""
    loaders = {
        "z1": _example("z1_description/urdf/z1.urdf", "gripperStator"),
        "b1z1": _example("b1_description/urdf/b1-z1.urdf", "gripperStator"),
        "solo12_fl": _example("solo_description/robots/solo12.urdf", "FL_FOOT", [[0.0] * 3]),
        "xarm6": _xarm6,
        "ur5": lambda: Robot.from_example("ur5"),
    }
    return loaders[name]()


class _Lost(NamedTuple):
    """A line along the lost direction: robot, seed, bisected joint, preferred root, offset."""

    robot: str
    seed: int
    joint: int
    prefer: float | None
    offset: float
    what: str


LOST_LINES = {
    "z1_near_line": _Lost("z1", 22, 1, None, OFFSET, "z1, joint2 bisected, +1e-3 rad"),
    "xarm6_near_line": _Lost("xarm6", 22, 2, None, OFFSET, "xarm6, joint3 bisected, +1e-3 rad"),
    "solo12_fl_knee_line": _Lost("solo12_fl", 22, 2, 0.0, 0.0, "solo12 FL foot, knee straight"),
    "b1z1_singular_line": _Lost("b1z1", 23, 1, None, 0.0, "b1 + z1 arm, joint2 bisected"),
}
#: The UR5 wrist cases: world-axis lines and the screw about the tool axis.
UR5_WRIST = ("+x", "-x", "+y", "-y", "+z", "-z", "screw")


def _case(name: str, robot: Robot, angles, task: Task, description: str, **fields) -> Case:
    """The case's Scene: 100 Hz, default gains, URDF velocity limits, 15 rad/s², 1 mm."""
    kp, kv = default_gains(1.0 / RATE)
    limits = Limits(**_limits(robot, {}), count_jumps=True)
    return Case(
        robot=robot, task=task, q0=robot.configuration(angles), lead="auto", kp=kp, kv=kv,
        rate=RATE, duration=DURATION, limits=limits, name=name, description=description,
        reach_tolerance=TOLERANCE, **fields,
    )  # fmt: skip


def _lost_line(name: str) -> Case:
    """A :data:`LOST_LINES` case: a line along the lost direction, to the reachable side."""
    spec = LOST_LINES[name]
    robot = _robot(spec.robot)
    singular, lost = singular_pose(robot, spec.seed, spec.joint, spec.prefer)
    sign = reachable_sign(robot, singular, lost)
    path = _singular_path(robot, singular, lost, "line", 1.0, sign, LENGTH)
    angles = singular.copy()
    angles[spec.joint] += spec.offset
    start = robot.tip_pose(robot.configuration(angles))
    task = Task.line(start, path["length"] * path["direction"], DURATION, robot.points, 3)
    description = f"{spec.what}: {LENGTH * 100:g} cm along the lost direction in {DURATION:g} s"
    fields = {"joint": spec.joint, "singular_angles": singular, "offset": spec.offset}
    return _case(name, robot, angles, task, description, direction=path["direction"], **fields)


def _ur5_wrist(motion: str) -> Case:
    """The UR5 with q5 bisected to 0: a 3 cm world-axis line, or 0.5 rad about the tool axis."""
    robot = _robot("ur5")
    singular, _ = singular_pose(robot, 22, 4, prefer=0.0)
    start = robot.tip_pose(robot.configuration(singular))
    direction = None
    if motion == "screw":
        twist = np.concatenate([np.zeros(3), SCREW_ANGLE * start.rotation[:, 2]])
        task = Task.screw(start, twist, DURATION, robot.points, 3)
        what = f"screw {SCREW_ANGLE:g} rad about the tool axis"
    else:
        direction = float(motion[0] + "1") * np.eye(3)["xyz".index(motion[1])]
        task = Task.line(start, LENGTH * direction, DURATION, robot.points, 3)
        what = f"{LENGTH * 100:g} cm line along {motion} (world)"
    name = f"ur5_wrist_{motion}"
    fields = {"joint": 4, "singular_angles": singular, "along_lost": False}
    description = f"UR5 wrist straight (q5 = 0): {what}"
    return _case(name, robot, singular, task, description, direction=direction, **fields)


def names() -> list[str]:
    """The case names, in table order."""
    return list(LOST_LINES) + [f"ur5_wrist_{m}" for m in UR5_WRIST]


def build(name: str) -> Case:
    """The case ``name``.

    Raises:
        KeyError: an unknown name (the known ones are listed).
        ImportError: xarm6 without pybullet installed.
    """
    if name in LOST_LINES:
        return _lost_line(name)
    if name.startswith("ur5_wrist_") and name[len("ur5_wrist_") :] in UR5_WRIST:
        return _ur5_wrist(name[len("ur5_wrist_") :])
    raise KeyError(f"unknown case {name!r}; known: {names()}")


def cases() -> list[Case]:
    """Every case (:func:`names`)."""
    return [build(name) for name in names()]


# --- the runs -------------------------------------------------------------------------------


def run_case(case: Case, servo_name: str) -> dict[str, dict]:
    """Each method's closed loop, judged as the campaign judges (``benchmarks/campaign.py``).

    The same methods with the same settings (:func:`campaign.make_method`), 1.5 T of overtime
    and one success rule: no limit left, max and final error <= 1 mm.
    """
    servo = plant.SERVOS[servo_name]
    rows = {}
    for family in campaign.METHODS:
        if family == "pink" and methods.pink_available() is not None:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = plant.run(campaign.make_method(family, case, servo), case, servo,
                               overtime=campaign.OVERTIME)  # fmt: skip
        outcome, reason = campaign.judge(result)
        finite = result.errors[np.isfinite(result.errors)]
        path = plant.path_errors(case.task, result.positions)
        rows[family] = {
            "outcome": reason or outcome, "succeeded": outcome == "succeeded",
            "max": float(finite.max()) if len(finite) else float("nan"),
            "path": float(np.max(path)) if len(path) else float("nan"),
        }  # fmt: skip
    return rows


def _outcome(text: str) -> str:
    """A run's failure "t=…s Class: message" as "Class at t …s: message" (60 characters)."""
    time, _, rest = text.partition(" ")
    if not time.startswith("t="):
        return text
    kind, _, message = rest.partition(": ")
    short = message if len(message) <= 60 else message[:57] + "..."
    return f"{kind} at {time[2:]}: {short}".rstrip(": ")


def _cell(row: dict | None) -> str:
    """Outcome and max / path error [mm] of one method's run ("n/a": not installed)."""
    if row is None:
        return "n/a | n/a"
    errors = f"{row['max'] * 1e3:.3g} / {row['path'] * 1e3:.3g}"
    return f"{_outcome(row['outcome']).replace('|', '/')} | {errors}"


def table(case_names, servo_names) -> str:
    """The Markdown table of every case on every servo."""
    header = "| case | servo | " + " | ".join(
        f"{m} outcome | {m} max / path [mm]" for m in ("ours", "pink", "DLS")
    )
    lines = [header + " |", "|" + "---|" * 8]
    for name in case_names:
        case = build(name)
        for servo in servo_names:
            rows = run_case(case, servo)
            cells = " | ".join(_cell(rows.get(m)) for m in ("ours", "pink", "DLS"))
            lines.append(f"| {name} | {servo} | {cells} |")
            print(lines[-1], file=sys.stderr, flush=True)
    return "\n".join(lines)


def main(argv=None) -> int:
    """Command line: the table of the chosen cases and servos."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--servos", nargs="+", default=["velocity", "acceleration"],
                        choices=list(plant.SERVOS))  # fmt: skip
    parser.add_argument("--names", nargs="+", default=names(), choices=names())
    args = parser.parse_args(argv)
    print(table(args.names, args.servos))
    return 0


if __name__ == "__main__":
    sys.exit(main())
