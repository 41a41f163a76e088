"""Ready tracking problems by name: the paper's lamina and singular starts and ends on real arms.

A :class:`Scenario` is a robot, a task, a start pose and the settings to run it with. One
registry, :data:`SCENARIOS`, names them; the command line (``speedratio-pin scenario NAME``),
the sweeps (``{"kind": "scenario", "name": ...}``) and the benchmarks read it::

    from speedratio_pin import scenarios

    scenarios.names()               # ['lamina', 'ur5-singular-start', ...]
    scenarios.get("ur5-singular-start")          # a Scenario, built
    scenarios.entry("ur5-singular-end").summary  # one line on it

    @scenarios.register("my-task", summary="...")
    def my_task() -> scenarios.Scenario: ...

Names are lowercase words joined by hyphens. ``singular_start(name)`` starts at rest in a
singular configuration of a named robot (:data:`SINGULAR_POSES`) and moves the end effector
along the screw the arm cannot produce at first order there: the left singular vector of the
tool Jacobian for its zero singular value. The paper's Eqs. 32-33 take it out of the
singularity with finite joint rates. ``singular_end(name)`` runs that motion backwards: it
starts where the first run ends and approaches the singular pose, to rest.

Singular configurations [rad]:

- ur5: elbow straight, ``elbow_joint = 0``: q = [0, -1.2, 0, -1.0, 1.57, 0].
- panda: joint 3 locked at 0, so that the arm is nonredundant as the paper's method assumes
  (a 7-DOF arm has a two-dimensional null space at a singularity, and the minimum-norm speed
  ratios there need not leave it well), and q = [q1, q2, q4, q5, q6, q7] =
  [0, 0.5, -2, 0, 3.24308437, 0], where q6 is the value at which the 6×6 tool Jacobian loses
  rank (found by minimizing its smallest singular value over q6: 4e-13 there). All joints
  are inside their limits.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..control.limits import Limits
from ..exceptions import ModelError, SpeedRatioError
from ..model.robot import Robot
from ..paths import ScrewMotion
from ..paths.task import PolynomialTiming, Task
from ..registry import Registry
from .paper import paper_example
from .scenario import Scenario

__all__ = [
    "Scenario",
    "ScenarioEntry",
    "SingularPose",
    "SCENARIOS",
    "SINGULAR_POSES",
    "entry",
    "get",
    "names",
    "register",
    "singular_start",
    "singular_end",
]


@dataclass(frozen=True)
class ScenarioEntry:
    """A registered scenario: how to build it, and one line on what it is."""

    build: Callable[[], Scenario]
    summary: str = ""


#: The scenarios, by name.
SCENARIOS: Registry[ScenarioEntry] = Registry("scenario", ModelError)


def register(name: str, summary: str = "") -> Callable[[Callable[[], Scenario]], Callable]:
    """Decorator: register a scenario builder (no arguments, returns a :class:`Scenario`).

    Raises:
        ModelError: ``name`` is taken or empty.
    """

    def add(build: Callable[[], Scenario]) -> Callable[[], Scenario]:
        SCENARIOS.register(name, ScenarioEntry(build, summary))
        return build

    return add


def names() -> list[str]:
    """The registered scenario names, in registration order."""
    return SCENARIOS.names()


def entry(name: str) -> ScenarioEntry:
    """The :class:`ScenarioEntry` of ``name``, not built.

    Raises:
        ModelError: an unknown name, listing the registered ones.
    """
    return SCENARIOS.get(name)


def get(name: str) -> Scenario:
    """The scenario registered under ``name``, built.

    Raises:
        ModelError: an unknown name, listing the registered ones.
        SpeedRatioError: the scenario's own build fails (e.g. a missing robot package).
    """
    return entry(name).build()


@dataclass(frozen=True)
class SingularPose:
    """A singular rest pose of a named robot, and the motion that leaves it.

    Attributes:
        q: (nq,) the singular configuration [rad].
        label: how tables name the pose.
        travel: how far the fastest control point moves [m].
        duration: motion time [s].
        locked: joints held fixed (:meth:`Robot.from_urdf`), e.g. to make the arm nonredundant.
    """

    q: np.ndarray
    label: str
    travel: float
    duration: float
    locked: dict[str, float] = field(default_factory=dict)


#: Singular rest poses of named robots, by robot name (the ``*-singular-*`` scenarios).
SINGULAR_POSES: Registry[SingularPose] = Registry("singular pose", ModelError)
SINGULAR_POSES.register(
    "ur5", SingularPose(np.array([0.0, -1.2, 0.0, -1.0, 1.57, 0.0]), "UR5 elbow straight", 0.1, 2.0)
)
SINGULAR_POSES.register(
    "panda",
    SingularPose(
        np.array([0.0, 0.5, -2.0, 0.0, 3.2430843683760813, 0.0]),
        "Panda joint 3 locked (6 DOF)",
        0.05,
        3.0,
        {"panda_joint3": 0.0},
    ),
)


def _tool_pose_and_lost_twist(robot: Robot, q: np.ndarray) -> tuple[pin.SE3, np.ndarray]:
    """Tool pose and the unit world twist (v at the world origin, ω) outside col J."""
    model = robot.model
    jac = pin.computeFrameJacobian(
        model, model.createData(), q, robot.tip_frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    pose = robot.tip_pose(q)
    lost = np.linalg.svd(jac)[0][:, -1]  # (v at the tool, ω), world axes
    v_origin = lost[:3] - np.cross(lost[3:], pose.translation)
    return pose, np.concatenate([v_origin, lost[3:]])


def _scenario(robot, q0, screw, name, duration) -> Scenario:
    task = Task(
        screw.position,
        PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree=3),
        robot.points,
        screw.orientation,
    )
    # the paper's ideal servo: the singular start leaves with a velocity jump (Eq. 32)
    limits = Limits(velocity=robot.velocity_limit, acceleration=15.0, count_jumps=False)
    return Scenario(
        robot=robot, task=task, q0=q0, lead="auto", kp=250.0, kv=70.0, rate=100.0,
        duration=duration, limits=limits, name=name,
    )  # fmt: skip


def singular_start(name: str) -> Scenario:
    """Start at rest at the singular pose of robot ``name`` (:data:`SINGULAR_POSES`).

    Raises:
        ModelError: no singular pose for ``name`` (listing the robots that have one), or no
            direction out of it that the tracker accepts.
    """
    return _leave(name)[0]


def _leave(name: str) -> tuple[Scenario, ScrewMotion]:
    """:func:`singular_start` and the screw motion it follows."""
    pose_spec = SINGULAR_POSES.get(name)
    robot = Robot.from_example(name, locked=pose_spec.locked or None)
    q0 = pose_spec.q
    pose, lost = _tool_pose_and_lost_twist(robot, q0)
    points_world = robot.points @ pose.rotation.T + pose.translation
    speed = max(np.linalg.norm(lost[:3] + np.cross(lost[3:], p)) for p in points_world)
    for sign in (1.0, -1.0):  # one direction leaves the reachable side of the singularity
        screw = ScrewMotion(sign * pose_spec.travel / speed * lost, pose)
        scenario = _scenario(robot, q0, screw, f"{name}-singular-start", pose_spec.duration)
        try:
            scenario.tracker(degrade=False).step(0.0, q0, np.zeros(robot.nv))  # Eq. 32's side
        except SpeedRatioError:
            continue
        return scenario, screw
    raise ModelError(f"no feasible direction out of the singular configuration of {name}")


def singular_end(name: str) -> Scenario:
    """Approach the singular pose of robot ``name``: :func:`singular_start` run backwards.

    Raises:
        ModelError: as :func:`singular_start`.
    """
    from .simulate import simulate

    start, screw = _leave(name)
    run = simulate(start.tracker(), start.q0, rate=start.rate)
    robot = start.robot
    q0 = run.q[-1]
    pose = robot.tip_pose(q0)
    return _scenario(
        robot, q0, ScrewMotion(-screw.twist, pose), f"{name}-singular-end", start.duration
    )


@register("lamina", "the paper's 6R lamina-following run (Sec. 4), singular start, 90 Hz")
def _lamina() -> Scenario:
    return paper_example()


_MOTIONS = {
    "start": ("from rest at the singular pose, along the screw lost there", singular_start),
    "end": ("that screw backwards, to rest at the singular pose", singular_end),
}
for _robot in SINGULAR_POSES:
    for _which, (_motion, _make) in _MOTIONS.items():
        register(
            f"{_robot}-singular-{_which}", f"{SINGULAR_POSES.get(_robot).label}: {_motion}"
        )(functools.partial(_make, _robot))
