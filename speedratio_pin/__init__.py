"""speedratio-pin: speed-ratio trajectory tracking (Ambike et al. 2011) on Pinocchio."""

from .coordination import MAX_ORDER, Coordination, coordinate
from .example import PaperExample, paper_example
from .exceptions import (
    ControlPointError,
    GeometryError,
    LeadDwellWarning,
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
    ViewerError,
)
from .geometry import Circle, Helix, Line, PathGeometry
from .limits import Limits
from .robot import KinematicState, Robot
from .simulate import Run, simulate
from .task import ConstantOrientation, PolynomialTiming, Task
from .tracker import Command, StepInfo, Tracker

__all__ = [
    "Command",
    "ConstantOrientation",
    "Limits",
    "PaperExample",
    "PolynomialTiming",
    "Run",
    "StepInfo",
    "Task",
    "Tracker",
    "paper_example",
    "simulate",
    "MAX_ORDER",
    "Circle",
    "ControlPointError",
    "Coordination",
    "GeometryError",
    "LeadDwellWarning",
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
    "ViewerError",
    "coordinate",
]
