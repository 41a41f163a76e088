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
from .geometry import PathGeometry, known_terms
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
        stacked: the 3K × (nv-1+K) matrix 𝕁 of Eq. 39.
        deficient: 𝕁 has lower rank than redundancy and stationary points explain: the
            configuration is near a non-ordinary singularity, or the lead dwells (Sec. 2.6).
    """

    n: np.ndarray
    u: np.ndarray
    s: np.ndarray
    curve: np.ndarray
    singular: bool
    residual: np.ndarray
    lead: int
    stacked: np.ndarray
    deficient: bool = False

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of 𝕁 (Eq. 39), largest first."""
        return np.linalg.svd(self.stacked, compute_uv=False)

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
    others = _OTHERS.get((nv, lead))
    if others is None:
        others = _OTHERS[(nv, lead)] = np.array([j for j in range(nv) if j != lead], dtype=int)
    arcs = np.array([g.arc_derivatives[:order] for g in geometries])  # (K, order, 3)
    tangents = arcs[:, 0]
    solver = _StackedSolver(jac, tangents, others)
    n = np.zeros((order, nv))
    n[0, lead] = 1.0
    s = np.zeros((order, k_points))
    phi = np.empty((order, k_points, 3))
    rhs = np.empty((order, 3 * k_points))
    x = np.empty((order, solver.matrix.shape[1]))
    zero = np.zeros(nv)
    for p in range(1, order + 1):
        phi[p - 1] = jac[:, :, lead] if p == 1 else state.curve_derivative([*n[: p - 1], zero])
        known = known_terms(arcs, s, p)
        known_t = np.sum(known * tangents, axis=1)
        rhs[p - 1] = (known - known_t[:, None] * tangents - phi[p - 1]).reshape(-1)  # Eq. 13
        x[p - 1] = solver.pinv @ rhs[p - 1]
        n[p - 1, others] = x[p - 1, : nv - 1]
        s[p - 1] = x[p - 1, nv - 1 :] - known_t
    u = x[:, nv - 1 :]
    residual = np.linalg.norm(x @ solver.matrix.T - rhs, axis=1)
    increments = n.copy()
    increments[0, lead] = 0.0
    curve = phi + np.moveaxis(jac @ increments.T, 2, 0)  # r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9)
    column_scale = np.sqrt(np.max(np.sum(jac * jac, axis=1)))
    singular = bool(np.max(np.abs(u[0])) <= SINGULAR_TOLERANCE * max(column_scale, 1e-300))
    return Coordination(n, u, s, curve, singular, residual, lead, solver.matrix, solver.deficient)


_OTHERS: dict[tuple[int, int], np.ndarray] = {}


class _StackedSolver:
    """𝕁 = [J_i* | -T_i] of Eq. 39, factored once into its pseudoinverse ``pinv``.

    With full column rank (the nonredundant case) the pseudoinverse is (𝕁ᵀ𝕁)⁻¹𝕁ᵀ. Otherwise it
    comes from a truncated SVD, the minimum-norm solution: for redundant arms (9×9 with a null
    space) and for control points whose tangent vanishes (a point on the screw axis of a pure
    rotation, Sec. 3), whose zero column then gets u_ip = 0, as deleting it would.
    ``deficient`` tells that the rank is below what these cases explain: all J* are singular,
    which happens near a non-ordinary singularity (Sec. 2.6, App. C).
    """

    def __init__(self, jac: np.ndarray, tangents: np.ndarray, others: np.ndarray):
        k_points, _, nv = jac.shape
        cols = len(others) + k_points
        matrix = np.zeros((3 * k_points, cols))
        matrix[:, : len(others)] = jac[:, :, others].reshape(3 * k_points, len(others))
        rows = np.arange(3 * k_points)
        matrix[rows, len(others) + rows // 3] = -tangents.reshape(-1)
        self.matrix = matrix
        stationary = int(np.sum(np.sum(tangents * tangents, axis=1) == 0.0))
        expected = cols - max(0, nv - (3 if k_points == 1 else 6)) - stationary
        pinv = None
        if expected == cols and matrix.shape[0] >= cols:
            try:
                pinv = np.linalg.inv(matrix.T @ matrix) @ matrix.T
            except np.linalg.LinAlgError:
                pinv = None
            if pinv is not None and np.abs(pinv @ matrix - np.eye(cols)).max() > 1e-8:
                pinv = None  # ill-conditioned normal equations: use the SVD
        rank = cols
        if pinv is None:
            left, values, right_t = np.linalg.svd(matrix, full_matrices=False)
            rank = int(np.sum(values > RANK_TOLERANCE * values[0]))
            pinv = (right_t[:rank].T / values[:rank]) @ left[:, :rank].T
        self.pinv = pinv
        self.deficient = rank < expected
