"""A ready tracking problem: robot, task, start pose, lead, gains, rate and limits.

:mod:`.scenarios` names them (the registry, the singular starts and ends), :mod:`.paper` builds
the paper's; both build on this type, which imports neither.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.limits import Limits
from ..control.tracker import Tracker
from ..model.robot import Robot
from ..paths.task import Task

__all__ = ["Scenario"]


@dataclass(frozen=True)
class Scenario:
    """A ready tracking problem: robot, task, start pose, lead, gains, rate, limits."""

    robot: Robot
    task: Task
    q0: np.ndarray
    lead: str
    kp: float
    kv: float
    rate: float
    duration: float
    limits: Limits
    name: str = ""

    def tracker(self, **overrides) -> Tracker:
        """A :class:`Tracker` with the scenario's settings; keyword arguments override them.

        Raises:
            SpeedRatioError: as :class:`Tracker` (bad settings, each naming the valid choices).
        """
        settings: dict[str, Any] = dict(
            lead=self.lead, order=2, kp=self.kp, kv=self.kv, limits=self.limits,
            period=1.0 / self.rate,
        )  # fmt: skip
        settings.update(overrides)
        return Tracker(self.robot, self.task, **settings)
