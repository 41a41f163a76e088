"""Typed errors of speedratio-pin.

Every error derives from :class:`SpeedRatioError` and carries the offending value, and,
where there is a list of valid choices, the choices, so that callers can react in code
and users read what went wrong in the message.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class SpeedRatioError(Exception):
    """Base class of every error raised by speedratio-pin."""

    def __init__(self, message: str, value: Any = None, choices: Sequence[Any] | None = None):
        if choices is not None:
            message = f"{message}; valid choices: {', '.join(map(str, choices))}"
        super().__init__(message)
        self.value = value
        self.choices = list(choices) if choices is not None else None


class UnknownFrameError(SpeedRatioError):
    """A frame (tip link, joint) name that the model does not contain."""


class ModelError(SpeedRatioError):
    """A URDF that cannot be loaded or has no usable kinematic chain."""


class ControlPointError(SpeedRatioError):
    """Wrong number of control points, or three collinear points."""


class StateError(SpeedRatioError):
    """A joint configuration or velocity of the wrong size, or with NaN/inf entries."""


class LeadJointError(SpeedRatioError):
    """A leading joint that is out of range, unknown, or dwelling (Sec. 2.6)."""


class LeadDwellWarning(UserWarning):
    """A fixed leading joint passed through a dwell (its velocity reversed, Sec. 2.6)."""


class OrderError(SpeedRatioError):
    """A coordination order below 1 or above the highest supported order."""


class GeometryError(SpeedRatioError):
    """A desired path whose derivatives cannot define a Frenet-Serret frame (zero tangent)."""


class TaskError(SpeedRatioError):
    """A task that does not fit the robot: wrong point count, start pose off the path, ..."""


class TimeDomainError(SpeedRatioError):
    """A time outside the domain of the task's timing law."""


class LimitsError(SpeedRatioError):
    """Joint velocity or acceleration limits that are not positive and finite."""


class SingularityError(SpeedRatioError):
    """A configuration the tracker cannot handle, e.g. a non-ordinary singularity (App. C)."""


class ViewerError(SpeedRatioError):
    """The meshcat server could not be started or stopped."""


class RunFileError(SpeedRatioError):
    """A run log file that is missing or corrupt."""


class GainsError(SpeedRatioError):
    """Feedback gains that make the discrete error loop unstable at the feedback rate."""


class JointRangeError(LimitsError):
    """The path leaves a joint's position range: the robot is stopped on the path before it."""
