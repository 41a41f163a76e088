"""Typed errors of speedratio-pin.

Every error derives from :class:`SpeedRatioError` and carries the offending value, and,
where there is a list of valid choices, the choices, so that callers can react in code
and users read what went wrong in the message.

Each subclass is also the built-in exception a Python user would expect: a bad value is a
:class:`ValueError` (a :class:`SingularityError` too, like numpy's ``LinAlgError``), a value of
the wrong type is a :class:`TypeError` (the ``...TypeError`` classes below, which are also their
domain class: ``StateTypeError`` is a ``StateError``), and a viewer that cannot start is a
:class:`RuntimeError` (a missing optional dependency an :class:`ImportError`).
``except ValueError`` around a call therefore still catches a ``ModelError``, and
``except StateError`` catches both a NaN and a string given for ``q``.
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


class UnknownFrameError(SpeedRatioError, ValueError):
    """A frame (tip link, joint) name that the model does not contain."""


class ModelError(SpeedRatioError, ValueError):
    """A URDF that cannot be loaded or has no usable kinematic chain."""


class ControlPointError(SpeedRatioError, ValueError):
    """Wrong number of control points, or three collinear points."""


class StateError(SpeedRatioError, ValueError):
    """A joint configuration or velocity of the wrong size, or with NaN/inf entries."""


class LeadJointError(SpeedRatioError, ValueError):
    """A leading joint that is out of range, unknown, or dwelling (Sec. 2.6)."""


class LeadDwellWarning(UserWarning):
    """A fixed leading joint passed through a dwell (its velocity reversed, Sec. 2.6)."""


class RecordsWarning(UserWarning):
    """A sweep's records file had unreadable lines, moved into ``OUT.rejected`` on resume."""


class PerformanceWarning(UserWarning):
    """A tracker's steps take the general path for a reason that persists (named once)."""


class ModelWarning(UserWarning):
    """A model that loads but holds something a user likely did not mean (an empty range)."""


class KernelCacheWarning(RuntimeWarning):
    """numba's cache of the compiled kernels was corrupt: the bad entries were rebuilt."""


class OrderError(SpeedRatioError, ValueError):
    """A coordination order below 1 or above the highest supported order."""


class GeometryError(SpeedRatioError, ValueError):
    """A desired path whose derivatives cannot define a Frenet-Serret frame (zero tangent)."""


class TaskError(SpeedRatioError, ValueError):
    """A task that does not fit the robot: wrong point count, start pose off the path, ..."""


class TimeDomainError(SpeedRatioError, ValueError):
    """A time outside the domain of the task's timing law."""


class LimitsError(SpeedRatioError, ValueError):
    """Joint velocity or acceleration limits that are not positive and finite."""


class SingularityError(SpeedRatioError, ValueError):
    """A configuration the tracker cannot handle, e.g. a non-ordinary singularity (App. C)."""


class ViewerError(SpeedRatioError, RuntimeError):
    """The meshcat server could not be started or stopped."""


class RunFileError(SpeedRatioError, ValueError):
    """A run log file that is missing or corrupt."""


class GainsError(SpeedRatioError, ValueError):
    """Feedback gains that make the discrete error loop unstable at the feedback rate."""


class StrategyChainError(SingularityError):
    """A chain of singularity strategies in which none claims a step (a setting, not a pose)."""


class JointRangeError(LimitsError):
    """The path leaves a joint's position range: the robot is stopped on the path before it."""


class OptionError(SpeedRatioError, ValueError):
    """A command-line option with a bad value or an output path that cannot be written."""


class DependencyError(SpeedRatioError, ImportError):
    """An optional dependency (an extra such as ``[sweep]``) that is not installed."""


# A value of the wrong type (a string, a dict or None where numbers or a name are expected):
# TypeError, and still the domain error.


class ModelTypeError(ModelError, TypeError):
    """A URDF path, root joint or locked-joint table of the wrong type."""


class FrameTypeError(UnknownFrameError, TypeError):
    """A frame or joint name that is not a string (``tip=5``)."""


class ControlPointTypeError(ControlPointError, TypeError):
    """Control points that are not numbers (``points="abc"``)."""


class StateTypeError(StateError, TypeError):
    """A configuration or velocity that is not real numbers (strings, dicts, complex)."""


class GeometryTypeError(GeometryError, TypeError):
    """Curve parameters that are not real numbers."""


class LeadJointTypeError(LeadJointError, TypeError):
    """A leading joint that is neither a name nor an index (``lead=1.5``)."""


class TaskTypeError(TaskError, TypeError):
    """Pose or path parameters that are not of the expected type."""


class TimeDomainTypeError(TimeDomainError, TypeError):
    """A time that is not a real number (``tracker.step("x", ...)``)."""


class RunFileTypeError(RunFileError, TypeError):
    """A run-file path that is not a str or a Path (``Run.load(None)``)."""


class LimitsTypeError(LimitsError, TypeError):
    """A limit, period or rate that is not a real number (``Limits(velocity=True)``)."""


class SingularityTypeError(SingularityError, TypeError):
    """A singularity setting that is not a real number (``singular_tolerance="x"``)."""


def type_error_of(error: type[SpeedRatioError]) -> type[SpeedRatioError]:
    """The ``...TypeError`` twin of a domain error (``TaskError`` → ``TaskTypeError``).

    The twin is the subclass of ``error`` that is also a :class:`TypeError`; ``error`` itself
    when it is one already or has none.
    """
    if issubclass(error, TypeError):
        return error
    twins = [c for c in error.__subclasses__() if issubclass(c, TypeError)]
    return twins[0] if twins else error
