"""Checks of the tracker's settings: each bad value gets a typed error naming the choices."""

from __future__ import annotations

import numpy as np

from ..checks import scalar, short
from ..exceptions import (
    ControlPointError,
    LeadJointError,
    LimitsError,
    ModelTypeError,
    OrderError,
    SingularityError,
    TaskError,
)

__all__ = ["check_settings", "positive"]


def positive(name: str, value, error, zero: bool = False, inf: bool = False) -> float:
    """``value`` as a float > 0 (>= 0 with ``zero``; inf allowed with ``inf``).

    Raises:
        The ``...TypeError`` twin of ``error``: not a real number (a string, None, a bool).
        error: NaN, out of range, or inf without ``inf`` (:func:`.checks.scalar`).
    """
    return scalar(value, name, error, closed=zero, inf=inf)


def _integer(value) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))


def check_settings(robot, task, given: dict) -> dict:
    """Validate the :class:`~.tracker.Tracker` arguments in ``given``; the checked numbers.

    Raises:
        ModelTypeError: ``robot`` is not a Robot (a name: make it with Robot.from_example).
        TaskError, OrderError, SingularityError, ControlPointError, LeadJointError,
        LimitsError: a bad setting, naming the value and the valid choices (their
            ``...TypeError`` twins for a value that is not a number).
    """
    from ..paths.task import Task

    _check_robot(robot)
    if not isinstance(task, Task):
        raise TaskError(f"task must be a Task, got {type(task).__name__}", task)
    if task.num_points != robot.num_points:
        raise TaskError(
            f"task has {task.num_points} control points, robot {robot.num_points}",
            task.num_points,
            [robot.num_points],
        )
    _check_choices(robot, given)
    delay = given["measurement_delay"]
    if delay is not None and (not _integer(delay) or delay < 0):
        raise TaskError(
            f"measurement_delay must be a whole number of periods >= 0, got {delay!r}", delay
        )
    return {
        "measurement_delay": delay,
        "kp": None if given["kp"] is None else positive("kp", given["kp"], TaskError, zero=True),
        "kv": None if given["kv"] is None else positive("kv", given["kv"], TaskError, zero=True),
        "start_tolerance": positive(
            "start_tolerance", given["start_tolerance"], TaskError, inf=True
        ),
        "singular_tolerance": positive(
            "singular_tolerance", given["singular_tolerance"], SingularityError, zero=True
        ),
        "max_joint_rate": positive(
            "max_joint_rate", given["max_joint_rate"], LimitsError, inf=True
        ),
        "max_deviation": None if given["max_deviation"] is None
        else positive("max_deviation", given["max_deviation"], TaskError, inf=True),
        "max_lag": None if given["max_lag"] is None
        else positive("max_lag", given["max_lag"], TaskError, inf=True),
        "max_stall": positive("max_stall", given["max_stall"], TaskError, zero=True, inf=True),
    }


def _check_robot(robot) -> None:
    """A :class:`~.robot.Robot`, else a ModelTypeError saying how to make one."""
    from ..model import named_robots
    from ..model.robot import Robot

    if isinstance(robot, Robot):
        return
    if isinstance(robot, str):
        how = f"srp.Robot.from_example({short(robot)})"
    else:
        how = "srp.Robot.from_example(name)"
    raise ModelTypeError(
        f"robot must be a Robot, got {short(robot)}: use {how} or srp.Robot.from_urdf(path)",
        robot,
        sorted(named_robots.names()),
    )


def _check_choices(robot, given: dict) -> None:
    """The settings that take one of a few values: order, branch, point, dwell, limits, compiled."""
    from .limits import Limits

    order = given["order"]
    if not _integer(order) or order not in (2, 3):
        raise OrderError(f"tracker order {order!r} is not supported", order, [2, 3])
    branch = given["branch"]
    if isinstance(branch, (bool, np.bool_)) or branch not in (1, -1, "auto"):
        raise SingularityError(f"branch {branch!r} is not valid", branch, [1, -1, "auto"])
    point = given["temporal_point"]
    if point != "auto" and (not _integer(point) or not 0 <= point < robot.num_points):
        raise ControlPointError(
            f"temporal_point {point!r} is not valid", point, ["auto", *range(robot.num_points)]
        )
    if given["on_dwell"] not in ("warn", "raise"):
        raise LeadJointError(
            f"on_dwell {given['on_dwell']!r} is not valid", given["on_dwell"], ["warn", "raise"]
        )
    limits = given["limits"]
    if limits is not None and not isinstance(limits, Limits):
        raise LimitsError(f"limits must be a Limits, got {type(limits).__name__}", limits)
    _check_stages(given)
    if given.get("lookahead", False) not in (True, False, "auto"):
        raise TaskError(f"lookahead {given['lookahead']!r} is not valid", given["lookahead"],
                        [True, False, "auto"])  # fmt: skip
    for flag in ("compiled", "degrade"):
        if not isinstance(given.get(flag, True), (bool, np.bool_)):
            raise TaskError(f"{flag} must be True or False, got {given[flag]!r}", given[flag])


def _check_stages(given: dict) -> None:
    """A limiter and strategies of the caller's have the methods of :mod:`.stages`."""
    limiter = given.get("limiter")
    if limiter is not None:
        if given["limits"] is not None:
            raise LimitsError("give limits or a limiter, not both (the limiter holds its own)")
        if not all(callable(getattr(limiter, m, None)) for m in ("apply", "for_servo")):
            raise LimitsError(
                f"limiter {limiter!r} is not a Limiter (speedratio_pin.control.stages): it needs "
                "apply(...) and for_servo(...)",
                limiter,
            )
    strategies = given.get("singularity_strategies")
    if strategies is None:
        return
    methods = ("claims", "coordinate", "lead_rates")
    bad = [s for s in strategies if not all(callable(getattr(s, m, None)) for m in methods)]
    if bad or not len(strategies):
        raise SingularityError(
            f"singularity_strategies must be a non-empty sequence of SingularityStrategy "
            f"(speedratio_pin.control.stages: {', '.join(methods)}); got {bad or strategies!r}",
            strategies,
        )
