"""speedratio-pin: speed-ratio trajectory tracking (Ambike et al. 2011) on Pinocchio."""

from .coordination import MAX_ORDER, Coordination, coordinate
from .exceptions import (
    ControlPointError,
    GeometryError,
    LeadJointError,
    LimitsError,
    ModelError,
    OrderError,
    RunFileError,
    SingularityError,
    SpeedRatioError,
    StateError,
    TaskError,
    TimeDomainError,
    UnknownFrameError,
)
from .geometry import Circle, Helix, Line, PathGeometry
from .robot import KinematicState, Robot

__all__ = [
    "MAX_ORDER",
    "Circle",
    "ControlPointError",
    "Coordination",
    "GeometryError",
    "Helix",
    "KinematicState",
    "LeadJointError",
    "LimitsError",
    "Line",
    "ModelError",
    "OrderError",
    "PathGeometry",
    "Robot",
    "RunFileError",
    "SingularityError",
    "SpeedRatioError",
    "StateError",
    "TaskError",
    "TimeDomainError",
    "UnknownFrameError",
    "coordinate",
]
