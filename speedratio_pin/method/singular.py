"""Singularity classes and the non-ordinary case for one point (paper Sec. 2.5, 3, App. C).

A configuration is *nonsingular* when the point Jacobian J' has full rank (6 for three points,
3 for one, or nv if smaller), *ordinary* when the rank drops and the desired motion P' is not
in col J' (Eq. 37: rank [J' P'] = rank J' + 1), and *non-ordinary* when P' ∈ col J' (App. C;
for one point rank [J T] = rank J). P' is the stack of the points' dP_i/dσ with ONE shared
parameter σ (Eq. 37's column, the ratios dq_i/dq_1 of Eq. 38 included): the velocity field of
the desired rigid motion at the points, tested as one column, not as one free-rate tangent
column per point (:func:`body_motion` takes it from the task's time derivatives).
"""

from __future__ import annotations

import enum

import numpy as np

from ..exceptions import LeadJointError, SingularityError, TaskError
from ..maths.geometry import PathGeometry
from ..model.robot import KinematicState, Robot
from ..tolerances import (
    C1_RESIDUAL,
    RANK_TOLERANCE,
    REAL_ROOT,
    REST_FRACTION,
    REST_SPEED,
    TANGENT_IN_RANGE,
    TINY,
)
from .coordination import Coordination, resolve_lead

__all__ = [
    "Singularity",
    "body_motion",
    "check_leavable",
    "classify",
    "coordinate_nonordinary",
    "near_singular",
]


class Singularity(str, enum.Enum):
    """Class of a configuration with respect to a desired motion (a str: its value)."""

    NONSINGULAR = "nonsingular"
    ORDINARY = "ordinary"
    NON_ORDINARY = "non-ordinary"

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)


def _column_space(matrix: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) of col ``matrix`` at its numerical rank (Eq. 37).

    A singular value counts when it exceeds :data:`RANK_TOLERANCE` times the largest, so the
    rank depends on neither the units nor the scale of ``matrix``.
    """
    left, values, _ = np.linalg.svd(matrix, full_matrices=False)
    rank = int(np.sum(values > RANK_TOLERANCE * max(values[0], TINY)))
    return left[:, :rank]


def near_singular(
    state: KinematicState,
    coordination: Coordination,
    arcs: np.ndarray,
    desired: np.ndarray,
    dq: np.ndarray,
    tolerance: float,
    period: float | None,
) -> bool:
    """True when the configuration is singular for all practical purposes (Sec. 2.5).

    Exactly at an ordinary singularity u_1 = 0; a configuration a little off it (encoder
    noise, a start "near" the singular pose) has a tiny u_1, and the nonsingular temporal
    solution (Eqs. 20-22) then needs λ̈ = s̈/u_1, a Taylor series in t whose radius is far below
    one period. So the singular branch (Eqs. 32-33) is taken when

    - the desired and the measured (``dq``) motion are at rest along the path (below
      :data:`REST_FRACTION` of the speed the desired acceleration reaches in one period), and
      the desired one speeds up: Eq. 32 leaves from rest; arriving at rest is the regular end
      of a motion;
    - |u_1| <= ``tolerance`` · |∂r/∂λ| for every point: about ``tolerance`` radians from the
      singular pose (u_1 grows like the lever arm times the distance in joint space).
    """
    if coordination.order < 2 or not period:
        return False
    tangents = arcs[:, 0]
    speed = np.abs(np.einsum("ij,ij->i", desired[:, 1], tangents))
    moving = np.abs(np.einsum("ij,ij->i", np.einsum("kab,b->ka", state.jacobians, dq), tangents))
    accel = np.einsum("ij,ij->i", desired[:, 2], tangents)  # > 0: speeding up along T
    i = int(np.argmax(accel))
    rest = REST_FRACTION * accel[i] * period
    if accel[i] <= 0.0 or max(speed[i], moving[i]) > rest:
        return False  # moving along the path, or arriving at rest: Eqs. 20-22 hold
    u1 = np.abs(coordination.u[0])
    scale = np.linalg.norm(state.jacobians[:, :, coordination.lead], axis=1)
    return bool(np.all(u1 <= tolerance * scale))


def body_motion(derivatives) -> np.ndarray:
    """The body's desired motion at the points with one shared parameter, (K, 3) (Eq. 37).

    Eq. 37's column P' stacks dP_i/dq_1 = (dP_i/dq_i)(dq_i/dq_1) (Eq. 38): the velocity field
    of the desired rigid motion at the control points, all at one rate. With the task's time
    derivatives that is P'_i = dP_i/dτ wherever the task moves. Where it starts from rest (the
    largest |P'_i| at most :data:`REST_SPEED`, as in ``Clock.commit_progress``), P' = 0 says
    nothing, and the motion leaves along the first derivative that does not vanish:
    P''_i = σ̈ dP_i/dσ from rest, or P'''_i when σ̈ = 0 as well. One order is chosen for all
    points, so a point at rest in a moving body (on a rotation axis) keeps its zero.

    Args:
        derivatives: (K, m+1, 3) P, P', P'', ... of each point (``Task.time_derivatives``).

    Returns:
        (K, 3): the first of P', P'', ... whose largest row exceeds :data:`REST_SPEED`; zeros
        when the motion is at rest to order m.
    """
    derivatives = np.asarray(derivatives, dtype=float)
    for order in range(1, derivatives.shape[1]):
        motion = derivatives[:, order]
        if np.linalg.norm(motion, axis=1).max(initial=0.0) > REST_SPEED:
            return motion
    return np.zeros_like(derivatives[:, 0])


def check_leavable(robot: Robot, state: KinematicState, derivatives, t: float) -> None:
    """A :class:`SingularityError` for a start the three-point method cannot leave.

    At a non-ordinary singularity (App. C) the body's desired motion lies in the column space
    of the rank-deficient Jacobian (Eq. 37: rank [J' P'] = rank J'), and the speed ratios are
    not unique; App. C is implemented for one point on a 3-DOF arm only
    (:func:`coordinate_nonordinary`).

    Args:
        robot: the robot.
        state: its kinematics at the start pose.
        derivatives: (K, m+1, 3) the task's P, P', P'', ... at the start (m >= 1); the rigid
            motion tested is their :func:`body_motion`.
        t: the start time (for the message).

    Raises:
        SingularityError: a three-point start at a non-ordinary singularity.
    """
    if robot.num_points == 1 or robot.nv > robot.task_rank:
        return
    if classify(robot, state, body_motion(derivatives)) is Singularity.NON_ORDINARY:
        raise SingularityError(
            f"the start at t = {t} is a non-ordinary singularity (App. C): the body's desired "
            "motion lies in the column space of the rank-deficient Jacobian (rank [J' P'] = "
            "rank J', Eq. 37), so the speed ratios are not unique; App. C is implemented for "
            "one point on a 3-DOF arm. Start away from the singular pose, or move along a "
            "direction the singular arm cannot make (an ordinary singularity, Eq. 37)",
            t,
        )


def classify(robot: Robot, q, motion) -> Singularity:
    """Classify ``q`` for the body's desired motion ``motion`` (Eq. 37, App. C).

    NONSINGULAR when J' has full rank; else ORDINARY when rank [J' P'] = rank J' + 1 (P' has a
    component outside col J' that the arm cannot make at first order, Sec. 2.5) and
    NON_ORDINARY when P' ∈ col J' (App. C; for one point rank [J T] = rank J). Both ranks are
    relative: a singular value of J' counts above :data:`RANK_TOLERANCE` times the largest,
    and P' leaves col J' when its residual after the projection on col J' exceeds
    :data:`TANGENT_IN_RANGE` times |P'|, so neither units nor speeds decide. A motion at rest
    (P' = 0) has no direction in col J' to follow: ORDINARY (u_1 = 0, the arm holds).

    Args:
        robot: the robot.
        q: the configuration, or its :class:`KinematicState`.
        motion: (K, 3) the stacked P'_i of Eq. 37: the points' velocities in the desired rigid
            motion with ONE shared parameter (:func:`body_motion`), not per-point unit
            tangents; any common scale.

    Raises:
        StateError: ``q`` of the wrong size or not finite (when ``q`` is not a KinematicState).
        TaskError: ``motion`` is not K × 3 finite numbers.
    """
    state = q if isinstance(q, KinematicState) else robot.state(q)
    k_points = robot.num_points
    column = np.asarray(motion, dtype=float)
    if column.shape != (k_points, 3) or not np.all(np.isfinite(column)):
        raise TaskError(
            f"the motion to classify must be ({k_points}, 3) finite numbers, got shape "
            f"{column.shape}"
        )
    basis = _column_space(state.jacobians.reshape(3 * k_points, robot.nv))
    if basis.shape[1] >= min(robot.nv, robot.task_rank):
        return Singularity.NONSINGULAR
    column = column.reshape(3 * k_points)
    size = float(np.linalg.norm(column))
    residual = float(np.linalg.norm(column - basis @ (basis.T @ column)))
    leaves = size <= TINY or residual > TANGENT_IN_RANGE * size
    return Singularity.ORDINARY if leaves else Singularity.NON_ORDINARY


def _c1_line(
    robot: Robot, jac: np.ndarray, tangent: np.ndarray, lead: int, others: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """The line n̄_p + ξ d of first-order ratios that Eq. C1, [T]× J n̄_1 = 0, leaves.

    Args:
        robot: the robot (for the joint names of the error).
        jac: the point Jacobian J (3, 3), rank-deficient.
        tangent: the path's unit tangent T.
        lead: the leading joint, whose ratio is 1 in n̄_p and 0 in d.
        others: the other two joints.

    Returns:
        (particular, direction): n̄_p and d, both (3,).

    Raises:
        LeadJointError: Eq. C1 has no solution with ``lead`` leading (it dwells).
    """
    cross = np.cross(tangent, jac.T).T  # [T]× J, rank 1 at a non-ordinary singularity
    a_part = cross[:, others]
    particular = np.zeros(3)
    particular[lead] = 1.0
    particular[others] = np.linalg.lstsq(a_part, -cross[:, lead], rcond=None)[0]
    if np.linalg.norm(cross @ particular) > C1_RESIDUAL * max(1.0, np.abs(jac).max()):
        raise LeadJointError(
            f"joint {robot.velocity_names[lead]!r} dwells at this non-ordinary singularity "
            "(Eq. C1 has no solution with it leading); use another leading joint",
            robot.velocity_names[lead],
            [robot.velocity_names[j] for j in others],
        )
    _, _, right_t = np.linalg.svd(a_part)
    direction = np.zeros(3)
    direction[others] = right_t[-1]
    return particular, direction


def _c3_first_order(
    jac: np.ndarray, geometry: PathGeometry, phi, particular: np.ndarray, direction: np.ndarray
) -> np.ndarray:
    """The first-order ratios n̄_1 = n̄_p + ξ d whose ξ solves the quadratic of Eq. C3.

    Args:
        jac: the point Jacobian J (3, 3), rank-deficient.
        geometry: the path's geometry at the point (T, N, κ).
        phi: Φ_1 as a function of the first-order ratios (d²r/dλ² along them).
        particular: n̄_p of :func:`_c1_line`.
        direction: d of :func:`_c1_line`.

    Returns:
        n̄_1 (3,): of the real roots with u_1 > 0, the one with the smallest joint rates.

    Raises:
        SingularityError: no real root gives u_1 > 0.
    """
    tangent, normal, kappa = geometry.T, geometry.N, geometry.kappa
    column_normal = np.linalg.svd(jac)[0][:, -1]  # e ⊥ col J
    a0, a2 = phi(particular), phi(direction)
    a1 = phi(particular + direction) - a0 - a2
    u_p, u_d = tangent @ jac @ particular, tangent @ jac @ direction
    c = kappa * (column_normal @ normal)
    coefficients = [
        column_normal @ a2 - c * u_d**2,
        column_normal @ a1 - 2 * c * u_p * u_d,
        column_normal @ a0 - c * u_p**2,
    ]
    roots = [r.real for r in np.roots(coefficients) if abs(r.imag) < REAL_ROOT * (1 + abs(r))]
    candidates = [r for r in roots if u_p + r * u_d > 0]
    if not candidates:
        raise SingularityError(
            f"no real first-order solution with u_1 > 0 at the non-ordinary singularity "
            f"(quadratic coefficients {np.round(coefficients, 6).tolist()})",
            coefficients,
        )
    xi = min(candidates, key=lambda r: np.linalg.norm(particular + r * direction))
    return particular + xi * direction


def _c3_second_order(
    jac: np.ndarray,
    geometry: PathGeometry,
    n1: np.ndarray,
    phi1: np.ndarray,
    lead: int,
    others: list[int],
) -> Coordination:
    """The :class:`Coordination` with the minimum-norm second-order ratios (App. C).

    Args:
        jac: the point Jacobian J (3, 3), rank-deficient.
        geometry: the path's geometry at the point (T, N, κ).
        n1: the first-order ratios n̄_1 of :func:`_c3_first_order`.
        phi1: Φ_1 along ``n1``.
        lead: the leading joint (second-order ratio 0).
        others: the other two joints.

    Returns:
        The ratios, with ``singular`` False (u_1 ≠ 0).
    """
    tangent, normal, kappa = geometry.T, geometry.N, geometry.kappa
    u1 = float(tangent @ jac @ n1)
    stacked = np.column_stack([jac[:, others], -tangent])
    rhs = kappa * u1**2 * normal - phi1
    x = np.linalg.pinv(stacked) @ rhs
    n2 = np.zeros(3)
    n2[others] = x[:2]
    n = np.array([n1, n2])
    u = np.array([[u1], [x[2]]])
    curve = np.array([[jac @ n1], [phi1 + jac @ n2]])
    residual = np.array(
        [np.linalg.norm(np.cross(tangent, jac @ n1)), np.linalg.norm(stacked @ x - rhs)]
    )
    return Coordination(n, u, u.copy(), curve, False, residual, lead, stacked)


def coordinate_nonordinary(
    robot: Robot, q, geometry: PathGeometry, lead: int | str
) -> Coordination:
    """First- and second-order ratios at a non-ordinary singularity of a 3-DOF arm (App. C).

    Eq. C1, [T]× J n̄_1 = 0, leaves a line of first-order ratios n̄_1(ξ) = n̄_p + ξ d, with
    u_1(ξ) = T·J n̄_1(ξ) (Eq. C2). The second-order equation (Eq. 12, p = 2) projected on the
    normal e of col J reads e·Φ_1(ξ) = κ (e·N) u_1(ξ)² (the e-component of Eq. C3); Φ_1 is
    quadratic in ξ, so ξ solves a quadratic. Of its real roots we keep those with u_1 > 0
    (App. C: the end effector progresses along the path) and, among them, the smallest joint
    rates. The second-order ratios keep one free parameter (App. C): the minimum-norm one is
    returned. ``singular`` is False in the result, since u_1 ≠ 0.

    Raises:
        SingularityError: not one point on a 3-DOF arm, or no real first-order solution with
            u_1 > 0.
        LeadJointError: the lead dwells at this singularity (Eq. C1 has no solution with it).
    """
    if robot.num_points != 1 or robot.nv != 3:
        raise SingularityError(
            "App. C is implemented for one point on a 3-DOF arm; at a non-ordinary singularity "
            f"of this robot (nv = {robot.nv}, {robot.num_points} points) tracking cannot proceed"
        )
    lead = resolve_lead(robot, lead)
    state = q if isinstance(q, KinematicState) else robot.state(q)
    jac = state.jacobians[0]
    others = [j for j in range(3) if j != lead]
    particular, direction = _c1_line(robot, jac, geometry.T, lead, others)
    zero = np.zeros(3)

    def phi(v):
        return state.curve_derivative([v, zero])[0]

    n1 = _c3_first_order(jac, geometry, phi, particular, direction)
    return _c3_second_order(jac, geometry, n1, phi(n1), lead, others)
