"""Geometric path tracking: the stacked coordination equation, order by order (Eqs. 13, 39).

With the leading joint λ as independent variable, the p-th order contact between the generated
paths r_i(λ) and the desired paths R_i(s_i(λ)) of K control points reads (Eq. 12, stacked)

    Φ_{i,p-1} + J_i n̄_p = u_{ip} T_i + v_{ip} N_i + w_{ip} B_i ,    i = 1..K,

which is linear in the p-th order speed ratios n̄_p and in u_{ip}. Moving the unknowns left
gives 𝕁 x_p = Ψ_{p-1} (Eq. 39) with the same 3K × (nv-1+K) matrix 𝕁 = [J_i* | -T_i] at every
order: it is factored once per call and solved by pseudoinverse for p = 1..order.

A redundant arm (more joints than :attr:`Robot.task_rank`) leaves x_p free along null 𝕁. The
free part is chosen by :class:`.redundancy.SelfMotion`: at first order the joint motion of
least Σ (θ'_j / s_j)², s_j the joint's speed scale (its URDF velocity limit, so prismatic and
revolute joints compare and fast joints are preferred), grown near each joint's range end so
that the self-motion keeps the joints inside their ranges (:class:`.redundancy.RangeMetric`),
and above it the λ-derivatives of that rule along the joint curve, so that the self-motion is
continuous from step to step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..exceptions import GeometryError, OrderError
from ..maths.geometry import PathGeometry, known_terms
from ..maths.redundancy import SelfMotion
from ..model.robot import MAX_CURVE_ORDER, KinematicState, Robot
from ..tolerances import NORMAL_EQUATIONS_CONDITION, RANK_TOLERANCE, SINGULAR_TOLERANCE, TINY
from .lead import resolve_lead

__all__ = ["Coordination", "coordinate", "solve", "resolve_lead", "MAX_ORDER", "SINGULAR_TOLERANCE"]

#: Highest coordination order: Pinocchio's derivative terms up to 3, Taylor-mode jets above.
MAX_ORDER = MAX_CURVE_ORDER


class Coordination(NamedTuple):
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
    def order(self) -> int:
        """Number of orders solved."""
        return len(self.n)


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

    Raises:
        OrderError: ``order`` outside 1..:data:`MAX_ORDER` (listing them).
        LeadJointError, LeadJointTypeError: an unknown lead (listing the velocity names).
        GeometryError: not one geometry per control point, or one of too low an order.
        StateError: ``q`` of the wrong size or not finite.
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
    arcs = np.array([g.arc_derivatives[:order] for g in geometries])  # (K, order, 3)
    return solve(state, arcs, lead, order)


def solve(state: KinematicState, arcs: np.ndarray, lead: int, order: int,
          still: bool = False) -> Coordination:  # fmt: skip
    """:func:`coordinate` on arrays, without input checks (the tracker's hot path).

    Args:
        state: kinematics at the current configuration.
        arcs: (K, >= order, 3) arc-length derivatives d^jR_i/ds^j of the point paths.
        lead: leading joint index.
        order: highest order p.
        still: at a rank-deficient 𝕁, take the first-order solution with the points still,
            u_1 = 0 where null 𝕁 holds one (:func:`_still`): the lead then moves in null J,
            the singular motion of Sec. 2.5, and the path leaves at second order (Eq. 32).

    A redundant arm's ratios follow :mod:`.redundancy` (metric ``robot.speed_scale`` and the
    joint ranges); no state is kept between calls: that rule is continuous along the path by
    construction.
    """
    jac = state.jacobians
    k_points, _, nv = jac.shape
    rank = state.robot.task_rank
    solver = _StackedSolver(jac, arcs[:, 0], lead, rank)
    tangents = arcs[:, 0]
    pinv = solver.pinv
    n = np.zeros((order, nv))
    n[0, lead] = 1.0
    s = np.zeros((order, k_points))
    phi = np.empty((order, k_points, 3))
    rhs = np.empty((order, 3 * k_points))
    x = np.empty((order, pinv.shape[0]))
    others, split = solver.others, nv - 1
    phi[0] = jac[:, :, lead]
    rhs[0] = -phi[0].reshape(-1)  # Ψ_0 = -Φ_0 (Eq. 14)
    resolver = SelfMotion(state, solver.null, lead, others, rank) if solver.redundant else None
    for p in range(1, order + 1):
        if p > 1:
            phi[p - 1] = state.curve_derivative([*n[: p - 1], _zeros(nv)])
            known = known_terms(arcs, s, p)
            known_t = (known * tangents) @ _ONES3
            rhs[p - 1] = (known - known_t[:, None] * tangents - phi[p - 1]).reshape(-1)  # Eq. 13
        else:
            known_t = 0.0
        x[p - 1] = pinv @ rhs[p - 1]
        if still and p == 1 and solver.deficient:
            x[0] = _still(x[0], solver.null, split)
        if resolver is not None and resolver.active:  # the self-motion rule (R_p), .redundancy
            x[p - 1] = resolver.adjust(x[p - 1], n, p)
        n[p - 1, others] = x[p - 1, :split]
        s[p - 1] = x[p - 1, split:] - known_t
    return _result(solver, jac, lead, n, s, x, phi, rhs)


def _still(x: np.ndarray, null: np.ndarray, split: int) -> np.ndarray:
    """X + zᵀβ along null 𝕁 (rows z) with the least |u| = |x[split:]|: u = 0 where it can be."""
    beta = np.linalg.lstsq(null[:, split:].T, -x[split:], rcond=None)[0]
    return x + beta @ null


def _result(solver, jac, lead, n, s, x, phi, rhs) -> Coordination:
    """The :class:`Coordination` of the solved x_p: u, residuals, curve terms, the class."""
    split = jac.shape[2] - 1
    u = x[:, split:]
    misfit = x @ solver.matrix.T - rhs
    residual = np.sqrt((misfit * misfit).sum(axis=1))
    increments = n.copy()
    increments[0, lead] = 0.0
    curve = phi + (jac @ increments.T).transpose(2, 0, 1)  # r_λ^(p) = Φ_{p-1} + J n̄_p (Eq. 9)
    scale = math.sqrt(float(rhs[0] @ rhs[0]) / len(jac))  # |Φ_0| = |∂r/∂λ| per point
    singular = float(np.abs(u[0]).max()) <= SINGULAR_TOLERANCE * max(scale, TINY)
    return Coordination(n, u, s, curve, singular, residual, lead, solver.matrix, solver.deficient)


_ONES3 = np.ones(3)
_OTHERS: dict[tuple[int, int], np.ndarray] = {}
_ZEROS: dict[int, np.ndarray] = {}
_SLOTS: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _tangent_slots(k_points: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the -T_i entries of 𝕁 (Eq. 39), cached."""
    key = (k_points, nv)
    if key not in _SLOTS:
        rows = np.arange(3 * k_points)
        _SLOTS[key] = rows, nv - 1 + rows // 3
    return _SLOTS[key]


def _zeros(size: int) -> np.ndarray:
    if size not in _ZEROS:
        _ZEROS[size] = np.zeros(size)
        _ZEROS[size].setflags(write=False)
    return _ZEROS[size]


class _StackedSolver:
    """𝕁 = [J_i* | -T_i] of Eq. 39, factored once into its pseudoinverse ``pinv``.

    With full column rank (the nonredundant case) the pseudoinverse is (𝕁ᵀ𝕁)⁻¹𝕁ᵀ. Otherwise it
    comes from a truncated SVD, the minimum-norm solution, and ``null`` holds an orthonormal
    basis of null 𝕁 (one row per self-motion, plus one per stationary point): for redundant
    arms (9×9 for 7 joints, wider than tall from 8 joints on) and for control points whose
    tangent vanishes (a point on the screw axis of a pure rotation, Sec. 3), whose zero column
    then gets u_ip = 0, as deleting it would. :func:`solve` moves a redundant arm's x_p along
    ``null`` by the self-motion rule of :mod:`.redundancy`.
    ``deficient`` tells that the rank is below what these cases explain: all J* are singular,
    which happens near a non-ordinary singularity (Sec. 2.6, App. C).
    """

    def __init__(self, jac: np.ndarray, tangents: np.ndarray, lead: int, task_rank: int):
        k_points, _, nv = jac.shape
        others = _OTHERS.get((nv, lead))
        if others is None:
            others = _OTHERS[(nv, lead)] = np.array([j for j in range(nv) if j != lead], dtype=int)
        self.others = others
        cols = nv - 1 + k_points
        flat = jac.reshape(3 * k_points, nv)
        matrix = np.zeros((3 * k_points, cols))
        matrix[:, : nv - 1] = flat[:, others]
        rows, columns = _tangent_slots(k_points, nv)
        matrix[rows, columns] = -tangents.reshape(-1)
        self.matrix = matrix
        stationary = 0
        if np.count_nonzero(tangents) < tangents.size:  # maybe a point on the screw axis
            stationary = int(np.count_nonzero(~tangents.any(axis=1)))
        expected = cols - max(0, nv - task_rank) - stationary
        pinv = None
        if expected == cols and matrix.shape[0] >= cols:
            normal = matrix.T @ matrix
            try:
                inverse = np.linalg.inv(normal)
            except np.linalg.LinAlgError:
                inverse = None
            # trace(M) trace(M⁻¹) bounds cond(M) = cond(𝕁)² within a factor cols²; M is
            # positive semi-definite, so a trace(M⁻¹) <= 0 is rounding noise of a singular M
            condition = normal.trace() * inverse.trace() if inverse is not None else math.inf
            if 0.0 < condition < NORMAL_EQUATIONS_CONDITION:
                pinv = inverse @ matrix.T
        rank = cols
        self.null = np.zeros((0, cols))
        if pinv is None:
            # full V when 𝕁 is wide (nv > 2K + 1: 8+ joints and 3 points), so null 𝕁 is complete
            left, values, right_t = np.linalg.svd(matrix, full_matrices=cols > matrix.shape[0])
            # keep at most the rank that redundancy and stationary points leave: a tiny extra
            # singular value only comes from tangents that no rigid motion fits exactly
            rank = min(int(np.sum(values > RANK_TOLERANCE * values[0])), expected)
            pinv = (right_t[:rank].T / values[:rank]) @ left[:, :rank].T
            self.null = right_t[rank:]
        self.pinv = pinv
        self.deficient = rank < expected
        self.redundant = nv > task_rank
