"""Speed ratios of a redundant arm: a weighted minimum norm, continuous along the path (Eq. 39).

An arm with more joints than its task needs (``nv > robot.task_rank``: a 7-DOF arm and three
control points, an arm on a lifting torso, a planar 5R in its plane) leaves the stacked system
𝕁 x_p = Ψ_{p-1} of Eq. 39 free along null 𝕁 at every order p. :class:`SelfMotion` fixes that
freedom by one rule, stated on the joint curve θ(λ) rather than order by order:

**Metric.** Joint motion is measured by |θ'|²_W = Σ_j (θ'_j / s_j)², with s_j the joint's speed
scale (:attr:`Robot.speed_scale`: its URDF velocity limit [rad/s or m/s], see
:func:`default_speed_scale` for joints without one). A joint's motion counts as the fraction of
its top speed it takes, so metres and radians compare and a fast joint is preferred to a slow
one: the PR2's torso (0.013 m/s) barely moves, its arm joints (2-3.6 rad/s) take the motion.

**Joint ranges** (issue 22). Near a range end the metric grows: W_j(θ) = g(d_j) / s_j², d_j the
distance of θ_j to the nearer end of its URDF range, g = 1 outside a zone of
:data:`RANGE_ZONE` of the range at each end and g = 1 + (δ/d - 1)⁴ inside it
(:class:`RangeMetric`). The least-motion choice then moves a joint less the nearer it is to its
end, for a null space of any dimension; W is C³ in θ (no jump in q̇ or q̈ where a joint
enters its zone) and its λ-derivatives along the curve enter (R_p) below, so every order keeps
its contact. Joints without a finite range (continuous, planar or free-flyer bases) keep g = 1.

**First order** (Eq. 14 with Eq. 39). Among the joint motions that move every control point along
its desired tangent (J_i θ' = u_i T_i), the one of least W-norm: θ' W-orthogonal to the
self-motions Z = null J' (the stacked K-point Jacobian), Zᵀ W θ' = 0. Its lead entry scaled to 1
gives n̄_1 (the rule does not depend on the lead).

**Higher orders.** θ(λ) is the curve whose tangent keeps that property all along:
Zᵀ(λ) W θ'(λ) ≡ 0, with Z(λ) a smooth basis of null J'(θ(λ)). Its (p-1)-th derivative is one
condition per self-motion on n_p,

    Σ_{k=0}^{p-1} C(p-1, k) Z^(k)ᵀ (W n_1)^(p-1-k) = 0,                           (R_p)

    (W n_1)^(m) = Σ_{b=0}^{m} C(m, b) W^(b) n_{m-b+1}   (W^(b) = 0 for b > 0 off the zones),

with Z^(k) from differentiating J' Z = 0:  Z^(k) = -J'⁺ Σ_{m<k} C(k, m) J'^(k-m) Z^(m), and
W^(b) the λ-derivatives of W(θ(λ)) (Faà di Bruno on g, from n_1..n_b). n_p enters (R_p) only
through Zᵀ W n_p, so each order is still one linear condition per self-motion.
x_p is the minimum-norm solution of Eq. 39 plus the null 𝕁 component that meets (R_p), so
every order keeps its contact (Eqs. 12-13) and n_1, n_2, ... are the λ-derivatives of the
first-order rule along the path. On the robot, q̇ = n_1 λ̇ at every step is a smooth function
of the measured state, and q̈ = n_1 λ̈ + n_2 λ̇² (Eqs. 23-24) is its time derivative: the self-motion
does not restart from step to step, so the command has no jumps from it (no state is kept).

J'^(j) w, the j-th λ-derivative of J' w along the curve, is exact from the curve derivatives
(:meth:`KinematicState.curve_derivative`): along θ(λ) + cλw the (j+1)-th derivative of r is a
polynomial in c whose linear coefficient is (j+1) J'^(j) w.

Where J' itself is singular (rank below the task rank) the self-motions are not defined by the
rule; there the minimum-norm x of Eq. 39 is kept, as before the rule existed.
"""

from __future__ import annotations

import weakref
from math import comb

import numpy as np
import pinocchio as pin

from ..tolerances import ANGULAR_ZERO, RANK_TOLERANCE
from .series import compose

__all__ = [
    "NEAREST", "POWER", "RangeMetric", "SelfMotion", "default_speed_scale", "linear_coordinates",
    "metric_weight", "range_metric", "RANGE_ZONE",
]  # fmt: skip

#: Fraction of a joint's range, at each end, in which the range term of the metric acts.
RANGE_ZONE = 0.1
#: Closest approach to a range end, as a fraction of the zone, the weight is computed at.
NEAREST = 1e-3
#: Power of the range term: the weight grows as (δ/d)^4 and joins 1 with 3 zero derivatives.
POWER = 4


def linear_coordinates(model: pin.Model) -> np.ndarray:
    """(nv,) True where a velocity coordinate is a translation [m] (prismatic, base x/y, ...).

    Read from each joint's motion subspace S at the neutral configuration: a coordinate
    whose column has no angular part translates.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    linear = np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nv == 0 or joint.shortname() == "JointModelMimic":
            continue
        subspace = np.asarray(data.joints[j].S, dtype=float).reshape(6, joint.nv)
        angular = np.abs(subspace[3:]).max(axis=0)
        linear[joint.idx_v : joint.idx_v + joint.nv] = angular <= ANGULAR_ZERO
    return linear


def default_speed_scale(velocity_limit: np.ndarray, linear: np.ndarray) -> np.ndarray:
    """(nv,) speed scales s_j [rad/s or m/s] of the redundancy metric, from URDF limits.

    A coordinate with a positive, finite URDF velocity limit takes it. One without (the URDF
    gives none, or 0, as URDFs write "unspecified"; a planar or free-flyer base) takes the median
    limit of the coordinates of its kind (translations [m/s] or rotations [rad/s]) that have one,
    and 1 [m/s or rad/s] when none has: such a joint is taken as fast as its peers, neither free
    (an infinite scale would make it carry every motion) nor frozen.
    """
    limit = np.asarray(velocity_limit, dtype=float)
    known = np.isfinite(limit) & (limit > 0)
    scale = np.where(known, limit, 1.0)
    for kind in (linear, ~linear):
        peers = known & kind
        if peers.any():
            scale[~known & kind] = float(np.median(limit[peers]))
    return scale


class RangeMetric:
    """The joint-range term of the metric: W_j(θ) = g(d_j) / s_j², d_j the distance to a range end.

    For a joint with a finite range [lo, hi] (a revolute or prismatic joint, nq = nv = 1), let
    δ = :data:`RANGE_ZONE` (hi - lo) and d the distance from θ_j to the nearer end. Inside the
    zone d < δ, g(d) = 1 + (δ/d - 1)⁴; elsewhere g = 1. g joins 1 with three zero derivatives
    at d = δ (the weight is C³: q̇ and q̈ of the rule have no jumps) and grows as (δ/d)⁴ near
    the end, so the least-|θ'|_W motion moves a joint ever less as it nears its end, and
    d' ~ -d⁴ never reaches 0: the self-motion keeps every joint inside its range (as long as
    the task leaves the other joints enough freedom). d is taken at least ``1e-3 δ``.
    """

    def __init__(self, robot):
        model, nv = robot.model, robot.nv
        lower, upper = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
        q_index = np.full(nv, -1)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            v = joint.idx_v
            if joint.nq == 1 and joint.nv == 1 and np.isfinite(lower[v]) and np.isfinite(upper[v]):
                q_index[v] = joint.idx_q
        self.ranged = np.flatnonzero((q_index >= 0) & (upper > lower))
        self.q_index = q_index[self.ranged]
        self.lower, self.upper = lower[self.ranged], upper[self.ranged]
        self.zone = RANGE_ZONE * (self.upper - self.lower)
        self.nv = nv

    def ends(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(nv,) each joint's range ends and zone δ (±1e300 and 0 for a joint without a range)."""
        lower, upper, zone = np.full(self.nv, -1e300), np.full(self.nv, 1e300), np.zeros(self.nv)
        ranged = self.ranged
        lower[ranged], upper[ranged], zone[ranged] = self.lower, self.upper, self.zone
        return lower, upper, zone

    def series(self, base: np.ndarray, q: np.ndarray, jet: np.ndarray) -> np.ndarray:
        """(m+1, nv) W^(b), b = 0..m, along θ(λ) = q ⊕ Σ jet[k-1] λ^k / k! (m = len(jet)).

        ``base`` is 1/s², the metric without the range term.
        """
        m = len(jet)
        out = np.zeros((m + 1, self.nv))
        out[0] = base
        theta = q[self.q_index]
        near_low, near_high = theta - self.lower, self.upper - theta
        for i in np.flatnonzero(np.minimum(near_low, near_high) < self.zone):
            j, zone = self.ranged[i], self.zone[i]
            low_end = near_low[i] <= near_high[i]
            distance, sign = (near_low[i], 1.0) if low_end else (near_high[i], -1.0)
            clamped = distance < NEAREST * zone
            outer = _zone_derivatives(max(distance, NEAREST * zone), zone, m)
            out[0, j] = base[j] * outer[0]
            if m and not clamped:
                signs = sign ** np.arange(1, m + 1)
                out[1:, j] = base[j] * compose(outer[1:] * signs, jet[:, j])
        return out


def _zone_derivatives(distance: float, zone: float, m: int) -> np.ndarray:
    """(m+1,) d^k g/dd^k, k = 0..m, of g(d) = 1 + (δ/d - 1)⁴ = 1 + Σ_i C(4,i) (-1)^(4-i) δ^i/d^i."""
    out = np.zeros(m + 1)
    out[0] = 1.0
    for i in range(POWER + 1):
        coefficient = comb(POWER, i) * (-1.0) ** (POWER - i) * zone**i
        rising = 1.0
        for k in range(m + 1):
            out[k] += coefficient * (-1.0) ** k * rising * distance ** (-i - k)
            rising *= i + k
    return out


_METRICS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def range_metric(robot) -> RangeMetric:
    """The :class:`RangeMetric` of ``robot``, built once per robot."""
    metric = _METRICS.get(robot)
    if metric is None:
        metric = _METRICS[robot] = RangeMetric(robot)
    return metric


def metric_weight(robot, q: np.ndarray) -> np.ndarray:
    """(nv,) the metric's diagonal W(q) = g / s² (speed scales and the range term)."""
    return range_metric(robot).series(1.0 / robot.speed_scale**2, q, np.zeros((0, robot.nv)))[0]


class SelfMotion:
    """The self-motion rule of this module for one configuration of a redundant arm.

    Args:
        state: kinematics at the configuration.
        null: (d', nv-1+K) orthonormal basis of null 𝕁 (Eq. 39), rows in x = (n̄ without the
            lead, u) order.
        lead: leading joint index; others: the other velocity indices, in x's order.
        rank: the task rank (:attr:`Robot.task_rank`).

    Attributes:
        active: False where J' is singular (the minimum-norm x is then kept).
    """

    def __init__(self, state, null: np.ndarray, lead: int, others: np.ndarray, rank: int):
        robot = state.robot
        nv = robot.nv
        self.state, self.lead, self.nullspace, self._others = state, lead, null, others
        flat = state.jacobians.reshape(-1, nv)
        left, values, right_t = np.linalg.svd(flat)
        self.active = (
            0 < rank < nv
            and len(values) >= rank
            and values[rank - 1] > RANK_TOLERANCE * values[0]  # J' singular: no rule
            and len(null) > 0
        )
        if not self.active:
            return
        self._pinv_j = (right_t[:rank].T / values[:rank]) @ left[:, :rank].T  # J'⁺
        self._metric, self._base = range_metric(robot), 1.0 / robot.speed_scale**2
        self._weights = self._metric.series(self._base, state.q, np.zeros((0, nv)))
        self._weight = self._weights[0]  # W = diag(g / s²) at θ(0)
        self._varying = bool(np.any(self._weight != self._base))  # a joint in a range zone
        joint_null = np.zeros((len(null), nv))
        joint_null[:, others] = null[:, : nv - 1]
        self._basis = [right_t[rank:].T]  # Z^(0): (nv, d)
        self._rate: np.ndarray | None = None  # dJ'/dλ along n_1, once n_1 is known
        conditions = (self._basis[0].T * self._weight) @ joint_null.T  # Zᵀ W N: (d, d')
        self._solve = np.linalg.pinv(conditions, rcond=RANK_TOLERANCE)  # a dwelling lead

    def adjust(self, x: np.ndarray, n: np.ndarray, p: int) -> np.ndarray:
        """x_p of Eq. 39 moved along null 𝕁 to meet (R_p).

        Args:
            x: (nv-1+K,) the minimum-norm solution at order p.
            n: (>= p, nv) speed ratios, rows 0..p-2 final (row p-1 is read from ``x``).
            p: the order.
        """
        ratios = n[:p].copy()
        ratios[p - 1, self._others] = x[: len(self._others)]  # the lead's entry: 1 or 0
        weights = self.weights(p - 1, ratios)
        wanted = np.zeros(self._basis[0].shape[1])
        for k in range(p):  # -Σ_k C(p-1, k) Z^(k)ᵀ (W n_1)^(p-1-k), n_p its minimum-norm part
            weighted = _product(weights, ratios, p - 1 - k)
            wanted -= comb(p - 1, k) * (self.basis(k, ratios).T @ weighted)
        return x + (self._solve @ wanted) @ self.nullspace

    def weights(self, m: int, n: np.ndarray) -> np.ndarray:
        """(m+1, nv) W^(b), b = 0..m, along the curve, from n_1..n_m (W^(b>0) = 0 off the zones)."""
        if not self._varying or m == 0:
            out = np.zeros((m + 1, len(self._weight)))
            out[0] = self._weight
            return out
        return self._metric.series(self._base, self.state.q, n[:m])

    def basis(self, k: int, n: np.ndarray) -> np.ndarray:
        """Z^(k): (nv, d), the k-th λ-derivative of the self-motion basis along the curve.

        Needs n_1..n_k (rows of ``n``); computed once per k.
        """
        while len(self._basis) <= k:
            m = len(self._basis)
            total = sum(
                comb(m, i) * self.jacobian_derivative(m - i, self._basis[i], n) for i in range(m)
            )
            self._basis.append(-self._pinv_j @ total)
        return self._basis[k]

    def jacobian_derivative(self, j: int, vectors: np.ndarray, n: np.ndarray) -> np.ndarray:
        """J'^(j) w for each column w of ``vectors``: (3K, columns).

        The j-th λ-derivative of J'(θ(λ)) w along the joint curve θ^(k) = n[k-1], k <= j,
        from the linear-in-c coefficient of d^(j+1) r/dλ^(j+1) along θ(λ) + cλw, exact: that
        coefficient is (j+1) J'^(j) w, and the odd part of a degree-(j+1) polynomial is fit
        exactly at c = ±σ, ±2σ, ...
        """
        if j == 1:  # J'^(1) w = ∂²r[θ', w]: Pinocchio's Jacobian time variation
            if self._rate is None:
                self._rate = self.state.jacobian_rate(n[0]).reshape(-1, len(n[0]))
            return self._rate @ vectors
        odd = (j + 2) // 2  # odd powers c, c³, ... up to degree j + 1
        sigma = max(float(np.linalg.norm(n[0])), 1.0)
        steps = sigma * np.arange(1, odd + 1)
        vandermonde = steps[:, None] ** (2 * np.arange(odd))[None, :]  # c^(2i) at each step
        first_row = np.linalg.inv(vandermonde)[0]  # a1 from the odd part divided by c
        out = np.empty((3 * self.state.jacobians.shape[0], vectors.shape[1]))
        zero = np.zeros_like(n[0])
        for column, w in enumerate(vectors.T):
            size = float(np.linalg.norm(w))
            if size == 0.0:
                out[:, column] = 0.0
                continue
            unit = w / size
            odd_parts = []
            for c in steps:
                plus = [n[0] + c * unit, *n[1:j], zero]
                minus = [n[0] - c * unit, *n[1:j], zero]
                difference = self.state.curve_derivative(plus) - self.state.curve_derivative(minus)
                odd_parts.append(difference.reshape(-1) / (2.0 * c))
            linear = first_row @ np.array(odd_parts)
            out[:, column] = size * linear / (j + 1)
        return out


def _product(weights: np.ndarray, n: np.ndarray, m: int) -> np.ndarray:
    """(W n_1)^(m) = Σ_b C(m, b) W^(b) n_{m-b+1} (Leibniz); rows of ``n``: n_1, n_2, ..."""
    total = weights[0] * n[m]
    for b in range(1, m + 1):
        if weights[b].any():
            total = total + comb(m, b) * weights[b] * n[m - b]
    return total
