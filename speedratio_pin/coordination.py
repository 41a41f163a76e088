"""Geometric path tracking: the stacked coordination equation, order by order (Eqs. 13, 39).

With the leading joint λ as independent variable, the p-th order contact between the generated
paths r_i(λ) and the desired paths R_i(s_i(λ)) of K control points reads (Eq. 12, stacked)

    Φ_{i,p-1} + J_i n̄_p = u_{ip} T_i + v_{ip} N_i + w_{ip} B_i ,    i = 1..K,

which is linear in the p-th order speed ratios n̄_p and in u_{ip}. Moving the unknowns left
gives 𝕁 x_p = Ψ_{p-1} (Eq. 39) with the same 3K × (nv-1+K) matrix 𝕁 = [J_i* | -T_i] at every
order: it is factored once per call and solved by pseudoinverse for p = 1..order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .exceptions import GeometryError, LeadJointError, OrderError
from .geometry import PathGeometry
from .robot import MAX_CURVE_ORDER, KinematicState, Robot

__all__ = ["Coordination", "coordinate", "resolve_lead", "MAX_ORDER", "SINGULAR_TOLERANCE"]

#: Highest coordination order available (Pinocchio gives derivative terms up to order 3).
MAX_ORDER = MAX_CURVE_ORDER
#: |u_1| / (largest Jacobian column norm) below which a configuration is singular (Sec. 2.5).
SINGULAR_TOLERANCE = 1e-8
#: Singular values below this fraction of the largest are truncated in the pseudoinverse.
RANK_TOLERANCE = 1e-10


@dataclass(frozen=True)
class Coordination:
    """Speed ratios and arc-length derivatives at one configuration.

    Attributes:
        n: (order, nv) speed ratios, n[k-1] = d^kθ/dλ^k; the lead's entry is 1 at k=1, else 0.
        u: (order, K) tangential coefficients u_k of Eqs. 10-11, one column per point.
        s: (order, K) arc-length derivatives d^k s_i/dλ^k.
        curve: (order, K, 3) generated path derivatives d^k r_i/dλ^k = Φ_{k-1} + J n̄_k [m].
        singular: True at an ordinary singularity, where u_1 = 0 (Sec. 2.5).
        residual: (order,) norm of 𝕁 x - Ψ per order; zero for a rigid-body-consistent task.
        lead: index of the leading joint (velocity order).
        singular_values: singular values of the stacked matrix 𝕁 (Eq. 39).
    """

    n: np.ndarray
    u: np.ndarray
    s: np.ndarray
    curve: np.ndarray
    singular: bool
    residual: np.ndarray
    lead: int
    singular_values: np.ndarray

    @property
    def order(self) -> int:
        """Number of orders solved."""
        return len(self.n)


def resolve_lead(robot: Robot, lead: int | str) -> int:
    """Index (velocity order) of the leading joint given by index or name."""
    if isinstance(lead, str):
        if lead not in robot.joint_names:
            raise LeadJointError(f"unknown leading joint {lead!r}", lead, robot.joint_names)
        return robot.joint_names.index(lead)
    if (
        isinstance(lead, bool)
        or not isinstance(lead, (int, np.integer))
        or not (0 <= lead < robot.nv)
    ):
        raise LeadJointError(
            f"leading joint index {lead!r} out of range", lead, list(range(robot.nv))
        )
    return int(lead)


def coordinate(
    robot: Robot,
    q: np.ndarray | KinematicState,
    geometries: Sequence[PathGeometry],
    lead: int | str,
    order: int,
) -> Coordination:
    """Solve the coordination equations of orders 1..``order`` (Eqs. 13-16, 39).

    Args:
        robot: the robot, with K control points.
        q: (nq,) configuration, or a :class:`KinematicState` of ``robot`` already computed.
        geometries: one :class:`PathGeometry` per control point, each of order >= ``order``.
        lead: leading joint, by index (velocity order) or name.
        order: highest coordination order p, 1 <= p <= :data:`MAX_ORDER`.
    """
    if (
        isinstance(order, bool)
        or not isinstance(order, (int, np.integer))
        or not (1 <= order <= MAX_ORDER)
    ):
        raise OrderError(f"order {order!r} is not supported", order, list(range(1, MAX_ORDER + 1)))
    lead = resolve_lead(robot, lead)
    if len(geometries) != robot.num_points:
        raise GeometryError(
            f"{len(geometries)} geometries given for {robot.num_points} control points",
            len(geometries),
            [robot.num_points],
        )
    for i, geometry in enumerate(geometries):
        if geometry.order < order:
            raise GeometryError(
                f"geometry {i} has {geometry.order} path derivatives; order {order} needs {order}"
            )
    state = q if isinstance(q, KinematicState) else robot.state(q)
    nv, k_points = robot.nv, robot.num_points
    jac = state.jacobians
    others = np.array([j for j in range(nv) if j != lead], dtype=int)
    tangents = np.array([g.T for g in geometries])

    stacked = np.zeros((3 * k_points, nv - 1 + k_points))
    for i in range(k_points):
        stacked[3 * i : 3 * i + 3, : nv - 1] = jac[i][:, others]
        stacked[3 * i : 3 * i + 3, nv - 1 + i] = -tangents[i]
    left, values, right_t = np.linalg.svd(stacked, full_matrices=False)
    rank = int(np.sum(values > RANK_TOLERANCE * values[0]))
    left_r, scale_r, right_r = left[:, :rank], 1.0 / values[:rank], right_t[:rank].T

    n = np.zeros((order, nv))
    u = np.zeros((order, k_points))
    s = np.zeros((order, k_points))
    curve = np.zeros((order, k_points, 3))
    residual = np.zeros(order)
    for p in range(1, order + 1):
        if p == 1:
            phi = jac[:, :, lead]
        else:
            phi = state.curve_derivative([*n[: p - 1], np.zeros(nv)])
        known = np.array([g.known_term(s[: p - 1, i], p) for i, g in enumerate(geometries)])
        known_t = np.einsum("ij,ij->i", known, tangents)
        rhs = (known - known_t[:, None] * tangents - phi).reshape(-1)  # Ψ_{p-1}, Eq. 13
        x = right_r @ (scale_r * (left_r.T @ rhs))
        residual[p - 1] = np.linalg.norm(stacked @ x - rhs)
        n[p - 1, others] = x[: nv - 1]
        if p == 1:
            n[0, lead] = 1.0
        u[p - 1] = x[nv - 1 :]
        s[p - 1] = u[p - 1] - known_t
        curve[p - 1] = phi + jac @ (n[p - 1] if p > 1 else n[0] - np.eye(nv)[lead])
    column_scale = np.max(np.linalg.norm(jac, axis=1))
    singular = bool(np.max(np.abs(u[0])) <= SINGULAR_TOLERANCE * max(column_scale, 1e-300))
    return Coordination(n, u, s, curve, singular, residual, lead, values)
