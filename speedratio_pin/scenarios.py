"""Singular start and end tasks on real arms (UR5, Panda) from example-robot-data.

``singular_start(name)`` starts at rest in a singular configuration and moves the end effector
along the screw the arm cannot produce at first order there: the left singular vector of the
tool Jacobian for its zero singular value. The paper's Eqs. 32-33 take it out of the
singularity with finite joint rates. ``singular_end(name)`` runs that motion backwards: it
starts where the first run ends and approaches the singular pose, to rest.

Singular configurations [rad]:

- ur5: elbow straight, ``elbow_joint = 0``: q = [0, -1.2, 0, -1.0, 1.57, 0].
- panda: joint 3 locked at 0, so that the arm is nonredundant as the paper's method assumes
  (a 7-DOF arm has a two-dimensional null space at a singularity, and the minimum-norm speed
  ratios there need not leave it well; see the closing notes), and
  q = [q1, q2, q4, q5, q6, q7] = [0, 0.5, -2, 0, 3.24308437, 0], where q6 is the value at which
  the 6×6 tool Jacobian loses rank (found by minimizing its smallest singular value over q6:
  4e-13 there). All joints are inside their limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .example import Scenario
from .exceptions import ModelError, SpeedRatioError
from .limits import Limits
from .paths import ScrewMotion
from .robot import Robot
from .task import PolynomialTiming, Task

__all__ = ["SINGULAR_CONFIGURATIONS", "singular_start", "singular_end"]

SINGULAR_CONFIGURATIONS = {
    "ur5": np.array([0.0, -1.2, 0.0, -1.0, 1.57, 0.0]),
    "panda": np.array([0.0, 0.5, -2.0, 0.0, 3.2430843683760813, 0.0]),
}
LOCKED = {"panda": {"panda_joint3": 0.0}}
#: (how far the fastest control point travels [m], duration [s]) per robot
MOTION = {"ur5": (0.1, 2.0), "panda": (0.05, 3.0)}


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
        robot=robot,
        task=task,
        q0=q0,
        lead="auto",
        kp=250.0,
        kv=70.0,
        rate=100.0,
        duration=duration,
        limits=limits,
        name=name,
    )


def singular_start(name: str) -> Scenario:
    """Start at rest at the singular configuration of ``name`` ("ur5" or "panda")."""
    if not isinstance(name, str) or name not in SINGULAR_CONFIGURATIONS:
        raise ModelError(
            f"no singular scenario for {name!r}", name, sorted(SINGULAR_CONFIGURATIONS)
        )
    robot = Robot.from_example(name, locked=LOCKED.get(name))
    q0 = SINGULAR_CONFIGURATIONS[name]
    displacement, duration = MOTION[name]
    pose, lost = _tool_pose_and_lost_twist(robot, q0)
    points_world = robot.points @ pose.rotation.T + pose.translation
    speed = max(np.linalg.norm(lost[:3] + np.cross(lost[3:], p)) for p in points_world)
    for sign in (1.0, -1.0):  # one direction leaves the reachable side of the singularity
        screw = ScrewMotion(sign * displacement / speed * lost, pose)
        scenario = _scenario(robot, q0, screw, f"{name}-singular-start", duration)
        try:
            scenario.tracker().step(0.0, q0, np.zeros(robot.nv))
        except SpeedRatioError:
            continue
        return scenario
    raise ModelError(f"no feasible direction out of the singular configuration of {name}")


def singular_end(name: str) -> Scenario:
    """Approach the singular configuration of ``name``: ``singular_start`` run backwards."""
    from .simulate import simulate

    start = singular_start(name)
    run = simulate(start.tracker(), start.q0, rate=start.rate)
    robot = start.robot
    q0 = run.q[-1]
    pose = robot.tip_pose(q0)
    screw = start.task.curve.screw
    return _scenario(
        robot, q0, ScrewMotion(-screw.twist, pose), f"{name}-singular-end", start.duration
    )
