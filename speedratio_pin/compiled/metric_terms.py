"""The redundancy metric in the compiled step: W(θ) and its λ-derivatives (redundancy.py).

:func:`metric_terms` fills the rows W^(0), F1, F2 of the block ``w_metric`` from the measured
θ, as :class:`~speedratio_pin.maths.redundancy.RangeMetric` does: W^(0)_j = g(d_j) / s_j², and
for a joint inside its range zone (and not within ``NEAREST`` of its end, where the weight is
held), F1_j = g'(d_j) σ_j / s_j² and F2_j = g''(d_j) / s_j² (σ_j = +1 at the low end, -1 at
the high end). Along the joint curve W^(1) = F1 n_1 and W^(2) = F1 n_2 + F2 n_1² entrywise
(Faà di Bruno, orders <= 2: the rule (R_p) of order 3 needs no more); off the zones both are 0
and the metric is the constant 1/s². :func:`weighted` gives (W n_1)^(m) of (R_p) from them.
"""

from __future__ import annotations

from ..maths.redundancy import NEAREST, POWER
from .layout import I_NV, P_O_W, W_METRIC, accessor, block, entry, jit

__all__ = ["metric_terms", "weighted"]

_BINOMIAL = (1.0, 4.0, 6.0, 4.0, 1.0)  # C(POWER, i)
assert len(_BINOMIAL) == POWER + 1


@jit
def _zone_derivative(distance, zone, k):
    """d^k g / dd^k of g(d) = 1 + (δ/d - 1)⁴ = 1 + Σ_i C(4, i) (-1)^(4-i) δ^i / d^i.

    The sums of ``redundancy._zone_derivatives``, term by term.
    """
    total = 1.0 if k == 0 else 0.0
    for i in range(POWER + 1):
        coefficient = _BINOMIAL[i] * (-1.0) ** (POWER - i) * zone**i
        rising = 1.0
        for r in range(k):
            rising *= i + r
        total += coefficient * (-1.0) ** k * rising * distance ** (-i - k)
    return total


@entry
def metric_terms(ip, fp, q, W):
    """The rows W^(0), F1, F2 (nv each) of the metric at θ = q (module docstring)."""
    nv = ip[I_NV]
    metric, rows = fp[ip[P_O_W] :], block(W, ip, W_METRIC, 3, nv)
    for j in range(nv):
        base = metric[j]
        rows[0, j], rows[1, j], rows[2, j] = base, 0.0, 0.0
        zone = metric[3 * nv + j]
        near_low, near_high = q[j] - metric[nv + j], metric[2 * nv + j] - q[j]
        if not min(near_low, near_high) < zone:
            continue
        low_end = near_low <= near_high
        distance, sign = (near_low, 1.0) if low_end else (near_high, -1.0)
        held = distance < NEAREST * zone  # held at its closest value, no derivatives
        at = NEAREST * zone if held else distance
        for m in range(1 if held else 3):  # m not a constant: one compile of _zone_derivative
            rows[m, j] = base * _zone_derivative(at, zone, m) * (sign if m == 1 else 1.0)


@accessor
def weighted(metric, N, current, m, p, j):
    """(W n_1)^(m)_j = Σ_b C(m, b) W^(b)_j n_{m-b+1, j}, n_p = ``current`` (m < p <= 3)."""
    top = current[j] if m + 1 == p else N[m, j]
    total = metric[0, j] * top
    if m >= 1:
        total += m * (metric[1, j] * N[0, j]) * N[m - 1, j]
    if m >= 2:
        total += (metric[1, j] * N[1, j] + metric[2, j] * N[0, j] ** 2) * N[0, j]
    return total
