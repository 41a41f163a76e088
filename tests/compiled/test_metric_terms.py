"""The kernel's redundancy metric (compiled.metric_terms) against redundancy.RangeMetric.series:
W^(0), W^(1), W^(2) along random joint curves from random configurations, in and out of the
range zones, at the clamp near a range end too."""

from __future__ import annotations

import numpy as np
import pytest

from speedratio_pin import Robot
from speedratio_pin.compiled.layout import IP, work_layout
from speedratio_pin.compiled.metric_terms import metric_terms, weighted
from speedratio_pin.compiled.parameters import _metric_block
from speedratio_pin.maths.redundancy import NEAREST, range_metric


def _kernel_terms(robot, q):
    """(3, nv) rows W^(0), F1, F2 as the kernel fills them."""
    nv = robot.nv
    blocks, rows, width = work_layout(nv, robot.num_points, 3)
    ip = np.zeros(IP["n_ip"], dtype=np.int64)
    ip[IP["nv"]], ip[IP["w_metric"]], ip[IP["o_w"]] = nv, blocks["w_metric"], 0
    W = np.full((rows, width), np.nan)
    metric_terms(ip, _metric_block(robot), q, W)
    return W[blocks["w_metric"] : blocks["w_metric"] + 3, :nv]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_metric_terms_give_the_range_metric_series(seed):
    robot = Robot.from_example("panda")
    metric, nv = range_metric(robot), robot.nv
    rng = np.random.default_rng(seed)
    lower, upper, zone = metric.ends()
    for _ in range(20):
        q = rng.uniform(lower, upper)
        near = rng.random(nv) < 0.5  # half the joints inside a zone, at either end
        depth = rng.uniform(0.0, 1.0, nv) * zone
        clamp = rng.random(nv) < 0.1
        depth[clamp] = 0.3 * NEAREST * zone[clamp]  # within the clamp: the weight held
        q = np.where(near, np.where(rng.random(nv) < 0.5, lower + depth, upper - depth), q)
        jet = rng.normal(size=(2, nv))
        expected = metric.series(1.0 / robot.speed_scale**2, q, jet)
        terms = _kernel_terms(robot, q)
        first = terms[1] * jet[0]
        second = terms[1] * jet[1] + terms[2] * jet[0] ** 2
        scale = np.abs(expected).max(axis=1, keepdims=True)
        got = np.array([terms[0], first, second])
        assert np.all(np.abs(got - expected) <= 1e-12 * np.maximum(scale, 1e-300))


def test_weighted_is_the_leibniz_sum_of_the_metric_and_the_ratios():
    rng = np.random.default_rng(4)
    metric, N, current = rng.normal(size=(3, 5)), rng.normal(size=(3, 5)), rng.normal(size=5)
    w1 = metric[1] * N[0]
    w2 = metric[1] * N[1] + metric[2] * N[0] ** 2
    for p in (1, 2, 3):
        n = N.copy()
        n[p - 1] = current
        expected = [metric[0] * n[0], metric[0] * n[1] + w1 * n[0],
                    metric[0] * n[2] + 2 * w1 * n[1] + w2 * n[0]]  # fmt: skip
        for m in range(p):
            got = np.array([weighted(metric, N, current, m, p, j) for j in range(5)])
            assert np.allclose(got, expected[m], rtol=1e-14, atol=1e-14)
