"""What a task asks that no joint motion of the arm gives, checked before the first step.

A planar arm (every revolute axis along one normal n, every prismatic one normal to it) moves
each of its points in a plane normal to n at every configuration (``Robot.motion_normal``): a
structural rank deficiency, not a singularity (``Robot.task_rank``). A task that leaves that
plane is out of reach everywhere, so the tracker refuses it at construction.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import TaskError
from ..model.robot import Robot
from ..paths.task import Task

__all__ = ["check_in_plane"]


def check_in_plane(robot: Robot, task: Task, tolerance: float) -> None:
    """A :class:`TaskError` for a task that leaves the plane a planar arm moves its points in.

    No joint motion moves a point of a planar arm off its plane (``Robot.motion_normal``), so
    no method follows a path that leaves it; its least-squares steps would report the
    in-plane part as exact while the error grows.
    """
    normal = robot.motion_normal
    if normal is None:
        return
    off = task.plane_excursion(normal)
    if not off <= tolerance:
        raise TaskError(
            f"the task leaves the plane the arm's points move in by {off:.3g} m (beyond "
            f"start_tolerance {tolerance:g} m): every joint of this planar arm moves its points "
            f"in planes normal to {np.round(normal, 6).tolist()}, so no joint motion follows "
            "it; give a path in that plane",
            off,
        )
