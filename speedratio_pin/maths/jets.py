"""Control-point derivatives of any order along a joint curve, by Taylor-mode propagation.

Pinocchio gives d^p r/dλ^p up to p = 3 (docs/design.md §3). Above that, the chain is propagated as
truncated Taylor series in λ (paper App. A): with δθ_j(λ) = Σ_k θ_j^(k) λ^k/k!, each joint
contributes ^{i-1}M_i(q) exp(δθ_j(λ) Ŝ_j), whose series follows from
d^m/dφ^m exp(φ Ŝ) = Ŝ^m exp(φ Ŝ) and Faà di Bruno's formula; the world placement of the last
joint is the Cauchy product of these series, and the points follow from it.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import pinocchio as pin

from . import series

__all__ = ["point_jets"]


def _twist_matrix(motion: np.ndarray) -> np.ndarray:
    """4×4 matrix of a twist (linear, angular)."""
    v, w = motion[:3], motion[3:]
    return np.array(
        [
            [0.0, -w[2], w[1], v[0]],
            [w[2], 0.0, -w[0], v[1]],
            [-w[1], w[0], 0.0, v[2]],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )


def point_jets(model: pin.Model, data: pin.Data, q, points_in_joint, jet) -> np.ndarray:
    """d^k r_i/dλ^k, k = 1..p, of points fixed to the model's last joint.

    Args:
        model: a Pinocchio chain (every joint supports the last one).
        data: a Data of ``model``.
        q: (nq,) configuration.
        points_in_joint: (K, 3) points in the last joint's frame [m].
        jet: (p, nv) joint-curve derivatives θ', θ'', ..., θ^(p).

    Returns:
        (p, K, 3) [m].
    """
    jet = np.asarray(jet, dtype=float)
    p = len(jet)
    pin.forwardKinematics(model, data, q)
    inverse_factorials = 1.0 / np.array([factorial(k) for k in range(p + 1)])
    placement = np.zeros((p + 1, 4, 4))  # normalized Taylor coefficients of oM_last(λ)
    placement[0] = np.eye(4)
    for j in range(1, model.njoints):
        local = placement @ data.liMi[j].homogeneous
        twist = _twist_matrix(np.asarray(data.joints[j].S, dtype=float).ravel())
        powers = np.array([np.linalg.matrix_power(twist, m) for m in range(p + 1)])
        angle = jet[:, model.joints[j].idx_v]
        chain = series.chain_matrix(angle)  # d^k exp(φ Ŝ)/dλ^k = Σ_m chain[k, m] Ŝ^m
        motion = np.einsum("km,mab->kab", chain, powers) * inverse_factorials[:, None, None]
        placement = np.array(
            [np.einsum("iab,ibc->ac", local[: k + 1], motion[k::-1]) for k in range(p + 1)]
        )
    homogeneous = np.hstack([points_in_joint, np.ones((len(points_in_joint), 1))])
    coefficients = np.einsum("kab,ib->kia", placement[1:, :3], homogeneous)
    return coefficients / inverse_factorials[1:, None, None]
