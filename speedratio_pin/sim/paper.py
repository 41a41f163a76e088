"""The paper's run (Sec. 4) as a ready :class:`~.scenarios.Scenario`: the 6R and its lamina.

Registered as the scenario ``"lamina"`` (:mod:`.scenarios`).

Reconstruction (docs/design.md §4): the sixr robot at θ0 = [0, 20, 0, 40, 20, -60]° (elbow
straight, an ordinary singularity), control points P1 = wrist, P2 = P1 + [0.5, 0, -0.25],
P3 = P1 + [0.5, 0, 0.25] at constant orientation, P1 on the circle c + 0.94 [cos σ, sin σ, 0]
with σ(t) = 0.0456 t³ - 0.2394 t² + 3.7068 on [0, 3.5] s (the paper calls σ q). The printed
center is off the robot by 2.7 mm, so c is taken from the initial pose:
c = r1(θ0) - 0.94 [cos σ(0), sin σ(0), 0].
"""

from __future__ import annotations

import numpy as np

from ..control.limits import Limits
from ..model.robot import Robot
from ..paths import Circle
from ..paths.task import PolynomialTiming, Task
from .scenario import Scenario

__all__ = ["paper_example", "LAMINA_OFFSETS", "THETA0_DEG"]

THETA0_DEG = (0.0, 20.0, 0.0, 40.0, 20.0, -60.0)
#: Lamina control points relative to the wrist, world axes [length units].
LAMINA_OFFSETS = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, -0.25], [0.5, 0.0, 0.25]])
RADIUS = 0.94
TIMING = (3.7068, 0.0, -0.2394, 0.0456)  # σ(t) coefficients, increasing powers
DURATION = 3.5


def paper_example() -> Scenario:
    """The paper's 6R lamina-following example (Sec. 4) at 90 Hz, k_p = 250, k_v = 70."""
    q0 = np.deg2rad(THETA0_DEG)
    robot = Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    pose = robot.tip_pose(q0)
    robot = robot.with_points(LAMINA_OFFSETS @ pose.rotation)  # R0ᵀ·offset, tip frame
    sigma0 = TIMING[0]
    center = pose.translation - RADIUS * np.array([np.cos(sigma0), np.sin(sigma0), 0.0])
    timing = PolynomialTiming(TIMING, 0.0, DURATION)
    task = Task(Circle(center, RADIUS), timing, LAMINA_OFFSETS)
    return Scenario(
        name="lamina",
        robot=robot,
        task=task,
        q0=q0,
        lead="theta2",
        kp=250.0,
        kv=70.0,
        rate=90.0,
        duration=DURATION,
        # the paper's ideal servo leaves the singular rest pose with a velocity jump (Eq. 32)
        limits=Limits(velocity=15.0, acceleration=15.0, count_jumps=False),
    )
