"""speedratio-pin: speed-ratio trajectory tracking (Ambike et al. 2011) on Pinocchio."""

from .control.limits import Limits, Scaling, TimeScaler
from .control.stages import LeadPolicy, Limiter, SingularityStrategy
from .control.strategies import DEFAULT_STRATEGIES, NearSingular, NonOrdinary, Ordinary, Regular
from .control.tracker import Command, StepInfo, StepPlan, Tracker, register_fast_step
from .exceptions import (
    ControlPointError,
    ControlPointTypeError,
    FrameTypeError,
    GainsError,
    GeometryError,
    GeometryTypeError,
    JointRangeError,
    LeadDwellWarning,
    LeadJointError,
    LeadJointTypeError,
    LimitsError,
    LimitsTypeError,
    ModelError,
    ModelTypeError,
    ModelWarning,
    OrderError,
    PerformanceWarning,
    RunFileError,
    RunFileTypeError,
    SingularityError,
    SingularityTypeError,
    SpeedRatioError,
    StateError,
    StateTypeError,
    StrategyChainError,
    TaskError,
    TaskTypeError,
    TimeDomainError,
    TimeDomainTypeError,
    UnknownFrameError,
    ViewerError,
)
from .maths.geometry import PathGeometry
from .method.coordination import MAX_ORDER, Coordination, coordinate
from .method.lead import AutoLead, FixedLead
from .method.singular import Singularity
from .model.robot import KinematicState, Robot
from .paths import (
    AxisRotation,
    Circle,
    ConstantOrientation,
    Curve,
    Helix,
    Line,
    Orientation,
    ScrewMotion,
    WaypointPath,
)
from .paths.task import PolynomialTiming, Task
from .sim.paper import paper_example
from .sim.simulate import Run, simulate

__all__ = [
    "AutoLead",
    "FixedLead",
    "LeadPolicy",
    "Limiter",
    "Scaling",
    "TimeScaler",
    "Singularity",
    "SingularityStrategy",
    "DEFAULT_STRATEGIES",
    "NearSingular",
    "NonOrdinary",
    "Ordinary",
    "Regular",
    "StepPlan",
    "TimeDomainTypeError",
    "TaskTypeError",
    "StateTypeError",
    "RunFileTypeError",
    "LimitsTypeError",
    "SingularityTypeError",
    "ModelTypeError",
    "LeadJointTypeError",
    "JointRangeError",
    "StrategyChainError",
    "GeometryTypeError",
    "GainsError",
    "FrameTypeError",
    "ControlPointTypeError",
    "AxisRotation",
    "Command",
    "ConstantOrientation",
    "Curve",
    "Limits",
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
    "Orientation",
    "ScrewMotion",
    "WaypointPath",
    "ModelError",
    "ModelWarning",
    "OrderError",
    "PerformanceWarning",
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


def _compiled_step(tracker: Tracker):
    """The compiled common step (:mod:`.compiled`); numba loads on the first Tracker built."""
    from .compiled import FastStep

    return FastStep(tracker)


register_fast_step(_compiled_step)
