"""Error metrics of a run: path error and limit violations (docs/design.md §5).

The *trajectory* error is |r_i(t) - P_i(t)|, against the task's timing. The *path* error is the
distance from r_i(t) to the desired curve P_i(σ), whatever the timing: the geometric promise
of the method, and what time scaling keeps when the limits slow the motion.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import LIMIT_SLACK, TINY

__all__ = ["path_errors", "count_violations"]

_GRIDS: dict[int, tuple] = {}
#: Path grids kept (the oldest goes first), about 1 MB each.
GRID_CACHE = 8


def _grid(task, size: int):
    """Path samples P_i(σ_j) with dP/dσ and d²P/dσ² on a uniform σ grid (cached per task)."""
    key = id(task)
    if key not in _GRIDS or _GRIDS[key][0] is not task:
        ends = [task.timing.derivatives(t, 0)[0] for t in (task.t_start, task.t_end)]
        sigma = np.linspace(min(ends), max(ends), size)
        derivs = np.array([task.path_derivatives(s, 2) for s in sigma])  # (G, K, 3, 3)
        while len(_GRIDS) >= GRID_CACHE:  # bounded: a campaign sees thousands of tasks
            _GRIDS.pop(next(iter(_GRIDS)))
        _GRIDS[key] = (task, sigma, derivs)
    return _GRIDS[key][1:]


def path_errors(task, positions: np.ndarray, size: int = 4000) -> np.ndarray:
    """(M,) max over points of the distance from r_i to the desired curve P_i(σ) [m].

    Nearest point of a dense σ grid over the traversed part of the path, then Newton on the
    local second-order Taylor model P + P'δ + P''δ²/2 within one grid step (model error
    ~ (Δσ)³|P'''|, far below the errors measured here).
    """
    sigma, derivs = _grid(task, size)
    step = sigma[1] - sigma[0]
    out = np.zeros(len(positions))
    for i in range(positions.shape[1]):
        points = positions[:, i]
        curve = derivs[:, i, 0]
        nearest = np.empty(len(points), dtype=int)
        curve_sq = np.sum(curve * curve, axis=1)
        for lo in range(0, len(points), 1024):  # |p - c|² without the (M, G, 3) array
            chunk = points[lo : lo + 1024]
            nearest[lo : lo + 1024] = np.argmin(curve_sq[None] - 2.0 * chunk @ curve.T, axis=1)
        p0, p1, p2 = (derivs[nearest, i, j] for j in range(3))
        delta = np.zeros(len(points))
        for _ in range(6):
            offset = p0 + p1 * delta[:, None] + 0.5 * p2 * delta[:, None] ** 2 - points
            tangent = p1 + p2 * delta[:, None]
            grad = np.sum(offset * tangent, axis=1)
            hess = np.sum(tangent * tangent + offset * p2, axis=1)
            delta = np.clip(delta - grad / np.maximum(hess, TINY), -step, step)
        # no extrapolation past the ends of the traversed path
        at_start, at_end = nearest == 0, nearest == len(sigma) - 1
        delta = np.where(at_start, np.maximum(delta, 0.0), delta)
        delta = np.where(at_end, np.minimum(delta, 0.0), delta)
        model = p0 + p1 * delta[:, None] + 0.5 * p2 * delta[:, None] ** 2
        distance = np.linalg.norm(model - points, axis=1)
        out = np.maximum(out, np.minimum(distance, np.linalg.norm(p0 - points, axis=1)))
    return out


def count_violations(samples_dq, samples_ddq, jumps, positions, limits, slack=LIMIT_SLACK) -> dict:
    """Samples whose motion leaves a limit, per kind, with a relative ``slack``.

    Args:
        samples_dq: (M, nv) joint velocity along the plant [rad/s].
        samples_ddq: (M, nv) joint acceleration along the plant [rad/s²].
        jumps: (N, nv) velocity jump at each feedback instant divided by the period [rad/s²]
            (zeros where jumps are not counted).
        positions: (M, nv) joint positions per velocity coordinate [rad or m].
        limits: an object with (nv,) ``velocity``, ``acceleration``, ``lower``, ``upper``.
        slack: relative slack (rounding).
    """

    def over(values, bound):
        return int(np.sum(np.any(np.abs(values) > bound * (1 + slack) + slack, axis=1)))

    low, high = limits.lower, limits.upper
    span = np.where(np.isfinite(high - low), np.abs(high) + np.abs(low), 0.0)
    outside = (positions > high + slack * (1 + span)) | (positions < low - slack * (1 + span))
    return {
        "velocity": over(samples_dq, limits.velocity),
        "acceleration": over(samples_ddq, limits.acceleration),
        "jump": over(jumps, limits.acceleration),
        "position": int(np.sum(np.any(outside, axis=1))),
    }
