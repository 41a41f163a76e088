"""The tracker: one feedback step from measured (q, q̇) to a joint command (paper Sec. 4).

Per step: kinematics at q → errors e_i, ė_i → corrected accelerations
P̈*_i = P̈_i - k_v ė_i - k_p e_i → local geometry of each point (tangent kept from the desired
motion, curvature from P̈*) → speed ratios (Eq. 39) → leading-joint rates (Eqs. 20-22, or
32-33 at a singularity) → limits, by time scaling of those rates → joint command (Eqs. 23-25).

At a singularity Eqs. 32-33 give two branches, λ̇ = ±sqrt(...). Eq. 34 cannot choose between
them when λ̈ comes from Eq. 33 (both give the same arc length to third order), so the branch
is a documented rule instead: ``branch="auto"`` keeps the sign of the measured lead velocity,
+1 from rest; ``branch=+1`` or ``-1`` picks one.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .coordination import Coordination, resolve_lead, solve
from .exceptions import (
    ControlPointError,
    LeadJointError,
    LimitsError,
    OrderError,
    SingularityError,
    TaskError,
)
from .geometry import PathGeometry, regular_arc_derivatives
from .lead import LeadSelector, check_dwell, initial_lead
from .limits import JointLimiter, Limits
from .robot import Robot
from .singular import Singularity, classify, coordinate_nonordinary
from .task import Task
from .temporal import joint_derivatives, lead_rates, singular_lead_rates

__all__ = ["StepInfo", "Command", "Tracker"]

_ONES3 = np.ones(3)


def _positive(name, value, error, zero=False, inf=False) -> float:
    """``value`` as a float > 0 (>= 0 with ``zero``; inf allowed with ``inf``), else ``error``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if not ((number >= 0 if zero else number > 0) and (inf or math.isfinite(number))):
        raise error(
            f"{name} must be a {'non-negative' if zero else 'positive'} number, got {value!r}",
            value,
        )
    return number


class StepInfo(NamedTuple):
    """What one step saw and decided.

    Attributes:
        lead: leading joint index; lead_name its name.
        singularity: "nonsingular", "ordinary" or "non-ordinary" (Sec. 2.5, App. C).
        singular: True at a singular configuration (ordinary or not).
        errors: (K, 3) position errors e_i = r_i - P_i [m]; error_rates: (K, 3) ė_i [m/s].
        coordination: speed ratios and arc-length derivatives (Eq. 39).
        lead_rates: λ̇, λ̈ (, λ⃛) after limits.
        saturated: True when a joint limit scaled the command; velocity_scale the λ̇ factor.
        temporal_point: index of the control point that timed the lead.
        dwell: True when a fixed lead passed through a dwell at this step (Sec. 2.6).
    """

    lead: int
    lead_name: str
    singularity: str
    singular: bool
    errors: np.ndarray
    error_rates: np.ndarray
    coordination: Coordination
    lead_rates: np.ndarray
    saturated: bool
    velocity_scale: float
    temporal_point: int
    dwell: bool = False


class Command(NamedTuple):
    """Joint command for the interval until the next feedback instant.

    Attributes:
        dq: (nv,) joint velocities [rad/s]; ddq: (nv,) accelerations [rad/s²];
        dddq: (nv,) jerks [rad/s³] at order 3, else None.
        info: a :class:`StepInfo`.
    """

    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray | None
    info: StepInfo


class Tracker:
    """Speed-ratio trajectory tracker with resolved-acceleration feedback (Sec. 4).

    Args:
        robot: the robot; its control points must match the task's.
        task: the timed rigid-body task.
        lead: leading joint, by index or name, or "auto" (Sec. 2.6, :mod:`.lead`). A fixed
            lead that dwells warns or raises, as ``on_dwell`` says.
        order: 2 for the paper's scheme (second-order command, third-order coordination only at
            singular configurations), 3 for third-order commands with jerk everywhere.
        kp, kv: feedback gains [1/s²], [1/s].
        limits: joint velocity and acceleration limits (:class:`Limits`), default none.
        branch: sign of λ̇ at a singularity (Eqs. 32-33): +1, -1, or "auto" (keep the sign of
            the measured lead velocity, +1 from rest).
        start_tolerance: largest position error accepted at the first step [m].
        temporal_point: the control point whose trajectory times the lead (Eqs. 20-22), or
            "auto": the fastest one along its path (a point on the screw axis never leads).
        switch_ratio: with ``lead="auto"``, the speed ratio that triggers a switch (Sec. 2.6).
        max_joint_rate: a commanded |q̇| above this [rad/s] raises a :class:`SingularityError`:
            the desired motion passes through or near a singularity at a speed no joint rate
            can follow (the paper's tracking needs the path speed to vanish there).
        period: feedback period [s], if known: the limits then also bound the joint velocity
            reached at the end of the period (``simulate`` sets it when unset).
        on_dwell: what a dwell of a fixed lead does: "warn" (a :class:`LeadDwellWarning`, and
            ``info.dwell``) or "raise" (a :class:`LeadJointError`).
    """

    def __init__(
        self,
        robot: Robot,
        task: Task,
        lead: int | str = 0,
        order: int = 2,
        kp: float = 0.0,
        kv: float = 0.0,
        limits: Limits | None = None,
        branch: int | str = "auto",
        start_tolerance: float = 1e-6,
        temporal_point: int | str = "auto",
        switch_ratio: float = 2.0,
        on_dwell: str = "warn",
        period: float | None = None,
        max_joint_rate: float = 100.0,
    ):
        if task.num_points != robot.num_points:
            raise TaskError(
                f"task has {task.num_points} control points, robot {robot.num_points}",
                task.num_points,
                [robot.num_points],
            )
        if (
            isinstance(order, bool)
            or not isinstance(order, (int, np.integer))
            or order not in (2, 3)
        ):
            raise OrderError(f"tracker order {order!r} is not supported", order, [2, 3])
        if branch not in (1, -1, "auto"):
            raise SingularityError(f"branch {branch!r} is not valid", branch, [1, -1, "auto"])
        points = ["auto", *range(robot.num_points)]
        if temporal_point != "auto" and (
            isinstance(temporal_point, bool)
            or not isinstance(temporal_point, (int, np.integer))
            or not 0 <= temporal_point < robot.num_points
        ):
            raise ControlPointError(f"temporal_point {temporal_point!r} is not valid", None, points)
        kp, kv = (
            _positive("kp", kp, TaskError, zero=True),
            _positive("kv", kv, TaskError, zero=True),
        )
        start_tolerance = _positive("start_tolerance", start_tolerance, TaskError, inf=True)
        max_joint_rate = _positive("max_joint_rate", max_joint_rate, LimitsError, inf=True)
        self.robot, self.task = robot, task
        self.auto_lead = lead == "auto"
        self.lead = None if self.auto_lead else resolve_lead(robot, lead)
        self.selector = LeadSelector(switch_ratio)
        if on_dwell not in ("warn", "raise"):
            raise LeadJointError(f"on_dwell {on_dwell!r} is not valid", on_dwell, ["warn", "raise"])
        self.on_dwell = on_dwell
        self._last_rate: float | None = None
        self.max_joint_rate = max_joint_rate
        self.order, self.kp, self.kv = order, kp, kv
        self.limits = limits or Limits()
        self.limiter = JointLimiter(self.limits, robot.nv)
        self.period = period
        self.branch = branch
        self.start_tolerance = start_tolerance
        self.temporal_point = temporal_point
        self._started = False

    @property
    def period(self) -> float | None:
        """Feedback period [s] the limits look ahead over (None: only the instant)."""
        return self.limiter.period

    @period.setter
    def period(self, value: float | None) -> None:
        if value is not None:
            value = _positive("period", value, LimitsError)
        if value is not None and not (np.isfinite(value) and value > 0):
            raise LimitsError(f"period must be positive, got {value!r}", value)
        self.limiter.period = None if value is None else float(value)

    def reset(self) -> None:
        """Forget the run: the next step checks the start pose again (and picks the lead)."""
        self._started = False
        self._last_rate = None
        if self.auto_lead:
            self.lead = None

    def step(self, t: float, q, dq) -> Command:
        """Joint command at time t from the measured configuration q and velocity dq."""
        robot = self.robot
        q = robot.check_configuration(q)
        dq = robot.check_velocity(dq)
        desired = self.task.time_derivatives(t, 3)  # (K, 4, 3): P, Ṗ, P̈, P⃛
        state = robot.state(q)
        errors = state.positions - desired[:, 0]
        if not self._started:
            self._check_start(t, errors)
        error_rates = state.jacobians @ dq - desired[:, 1]
        corrected = desired.copy()
        corrected[:, 2] -= self.kv * error_rates + self.kp * errors  # P̈* (Sec. 4)
        arcs = self._arcs(t, corrected)
        coordination, singularity = self._coordinate(state, arcs, corrected)
        point = self._temporal_point(coordination)
        targets = corrected[point, 1:]
        curve = coordination.curve[:, point]
        if singularity is Singularity.ORDINARY:
            rates = singular_lead_rates(curve[:3], targets[:3], self._branch(dq))[: self.order]
        else:
            rates = lead_rates(curve[: self.order], targets[: self.order])
        dwell = False
        if not self.auto_lead and singularity is Singularity.NONSINGULAR:
            dwell = check_dwell(
                coordination, robot.joint_names, t, rates[0], self._last_rate, self.on_dwell
            )
        self._last_rate = float(rates[0])
        rates, scale, saturated = self.limiter.apply(coordination.n, rates)
        ratios = coordination.n[: self.order]
        if len(ratios) < self.order:  # App. C gives two orders; the third is left at zero
            ratios = np.vstack([ratios, np.zeros((self.order - len(ratios), robot.nv))])
        joint = joint_derivatives(ratios, rates)
        if not math.isfinite(joint.sum()):
            raise SingularityError(
                f"non-finite joint command at t = {t} (speed ratios {coordination.n[0]}): the "
                "leading joint may dwell or the singularity is not ordinary"
            )
        fastest = float(np.abs(joint[0]).max())
        if fastest > self.max_joint_rate:
            raise SingularityError(
                f"joint rate {fastest:.3g} rad/s at t = {t:.4g} s exceeds max_joint_rate "
                f"({self.max_joint_rate:g}): the desired path passes through or near a "
                "singularity at non-zero speed; slow the timing there, or set joint limits",
                fastest,
            )
        info = StepInfo(
            coordination.lead,
            robot.joint_names[coordination.lead],
            singularity.value,
            singularity is not Singularity.NONSINGULAR,
            errors,
            error_rates,
            coordination,
            rates,
            saturated,
            scale,
            point,
            dwell,
        )
        return Command(joint[0], joint[1], joint[2] if self.order == 3 else None, info)

    def _check_start(self, t: float, errors: np.ndarray) -> None:
        worst = float(np.max(np.linalg.norm(errors, axis=1)))
        if not worst <= self.start_tolerance:  # NaN fails too
            raise TaskError(
                f"start pose is {worst:.3g} m off the desired path at t = {t} (tolerance "
                f"{self.start_tolerance:g} m): move the robot onto the path first",
                worst,
            )
        self._started = True

    def _coordinate(self, state, arcs, corrected) -> tuple[Coordination, Singularity]:
        """Speed ratios with the current lead (switching it in auto mode) and the class."""
        robot = self.robot
        geometries = None
        if self.lead is None:
            geometries = self._as_geometries(arcs, corrected)
            self.lead = initial_lead(state, geometries)
        coordination = solve(state, arcs, self.lead, self.order)
        if self.auto_lead:
            better = self.selector.propose(coordination)
            if better is not None:
                self.lead = better
                coordination = solve(state, arcs, better, self.order)
        singularity = Singularity.NONSINGULAR
        if coordination.singular or coordination.deficient:
            geometries = geometries or self._as_geometries(arcs, corrected)
            singularity = classify(robot, state, geometries)
            if coordination.singular and singularity is Singularity.NONSINGULAR:
                singularity = Singularity.ORDINARY  # u_1 = 0 (Sec. 2.5): r_λ vanishes anyway
        if singularity is Singularity.ORDINARY and coordination.order < 3:
            coordination = solve(state, arcs, self.lead, 3)  # Eq. 33 needs u_3
        elif singularity is Singularity.NON_ORDINARY:
            coordination = coordinate_nonordinary(robot, state, geometries[0], self.lead)
        return coordination, singularity

    @staticmethod
    def _as_geometries(arcs: np.ndarray, corrected: np.ndarray) -> list[PathGeometry]:
        return [PathGeometry(p[0], a) for p, a in zip(corrected, arcs)]

    def _temporal_point(self, coordination: Coordination) -> int:
        """The point that times the lead: the given one, or the fastest (first within 1%)."""
        if self.temporal_point != "auto":
            return self.temporal_point
        if coordination.singular:
            speed = np.linalg.norm(coordination.curve[1], axis=1)  # |r_λλ|
        else:
            speed = np.abs(coordination.u[0])
        return int(np.argmax(speed >= 0.99 * speed.max()))

    def _arcs(self, t: float, corrected: np.ndarray) -> np.ndarray:
        """(K, 3, 3) arc-length derivatives of each point's local path.

        From (Ṗ, P̈*, P⃛) while the point moves, else from the path (at rest, or for a point on
        the screw axis).

        Keeping the tangent of the desired motion and taking the curvature from the corrected
        acceleration P̈* is how the paper's feedback reaches the geometry (Sec. 4).
        """
        velocity = corrected[:, 1]
        speed_sq = (velocity * velocity) @ _ONES3
        accel = corrected[:, 2]
        moving = speed_sq > 1e-18 * (1.0 + (accel * accel) @ _ONES3)
        if moving.all():
            return regular_arc_derivatives(corrected)
        path = np.array([g.arc_derivatives for g in self.task.path_geometries(t, 3)])
        if moving.any():
            path[moving] = regular_arc_derivatives(corrected[moving])
        return path

    def _branch(self, dq: np.ndarray) -> int:
        if self.branch != "auto":
            return int(self.branch)
        return -1 if dq[self.lead] < 0 else 1
