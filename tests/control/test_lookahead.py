"""The look-ahead (issue 22): the task clock's timing planned by TOPP-RA before the motion.

The case is campaign task 56 of seed 1 on the Panda (a line from a singular start): the
per-step scaler alone ends in "no command follows the path within the limits even with the
task clock stopped" at t = 0.48 s; with the plan the run follows the whole path.
"""

import json
import warnings

import numpy as np
import pytest

from speedratio_pin import Limits, LimitsError, simulate
from speedratio_pin.control.lookahead import MARGIN, attach_plan, plan_timing
from speedratio_pin.sweep.generate import random_task_text
from speedratio_pin.taskfiles.taskfile import load_task_text

pytest.importorskip("toppra")

SERVO = {"rate": 100.0, "hold": 2, "order": 2, "kp": 250.0, "kv": 70.0, "acceleration": 15.0}

#: Slack of the finite-difference oracle over the limits the plan was made with (MARGIN of
#: the given ones): toppra holds the constraints at its gridpoints with ṡ² linear in s between
#: them, while the oracle differentiates the sampled q(t) across two or three gridpoints; on
#: the period's grid (10 ms) that first-order difference error is well below 1 %.
SLACK = 0.01


@pytest.fixture(scope="module")
def case():
    """The campaign task that the per-step scaler cannot finish."""
    text = random_task_text("panda", 1, 56, "line", "singular", json.dumps(SERVO, sort_keys=True))
    return load_task_text(text, "lookahead56")


def _run(case, plan: bool, **overrides):
    tracker = case.tracker(**overrides)
    if plan:
        tracker.lookahead = True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = simulate(tracker, case.q0, case.duration, rate=case.rate, hold=case.hold)
    return run, tracker


def _planned(case, **overrides):
    tracker = case.tracker(**overrides)
    tracker.set_period(1.0 / case.rate)
    return tracker, plan_timing(tracker, case.q0)


def test_plan_respects_the_limits_along_the_sampled_path(case):
    tracker, plan = _planned(case)
    assert plan is not None and plan.path.complete
    t, q = plan.times(), plan.path.positions
    velocity = np.diff(q, axis=0) / np.diff(t)[:, None]
    middle = (t[2:] - t[:-2]) / 2
    acceleration = np.diff(velocity, axis=0) / middle[:, None]
    v_max = tracker.limiter.velocity * MARGIN
    a_max = tracker.limiter.acceleration * MARGIN
    assert np.all(np.abs(velocity) <= v_max * (1 + SLACK))
    assert np.all(np.abs(acceleration) <= a_max * (1 + SLACK))
    assert np.abs(velocity).max() > 0.9 * v_max.min()  # the limits do bind on this path


def test_plan_rate_at_most_one_and_the_bound_above_it(case):
    tracker, plan = _planned(case)
    assert np.all(plan.profile <= 1.0 + 1e-9)
    assert np.all(plan.bound >= plan.profile - 1e-12)
    assert np.all(plan.bound <= tracker.clock.max_rate**2 + 1e-9)
    rate, _ = plan.rate(0.5 * (plan.gridpoints[0] + plan.end))
    assert 0.0 <= rate <= 1.0
    assert plan.slow_from is not None and plan.rate(plan.slow_from + 0.1)[0] < 1.0


def test_slow_task_plan_is_nominal_and_the_run_unchanged(case):
    loose = Limits(velocity=1e3, acceleration=1e4)
    _, plan = _planned(case, limits=loose)
    assert plan is not None and plan.slow_from is None
    assert np.allclose(plan.profile, 1.0) and plan.free(plan.gridpoints[0], plan.end)
    without, _ = _run(case, False, limits=loose)
    with_plan, tracker = _run(case, True, limits=loose)
    assert tracker.clock.plan is not None
    assert np.array_equal(without.q, with_plan.q) and np.array_equal(without.delay, with_plan.delay)


def test_scaler_alone_fails_and_the_plan_completes_within_the_limits(case):
    alone, _ = _run(case, False, degrade=False)  # the exact step with the per-step scaler
    assert isinstance(alone.error, LimitsError)
    assert "even with the task clock stopped" in str(alone.error)
    planned, tracker = _run(case, True, degrade=False)
    assert tracker.clock.plan is not None
    assert planned.error is None
    assert not any(planned.meta["violations"].values())
    assert planned.max_path_error < 1e-5
    assert planned.task_time[-1] >= case.task.t_end - 1e-9  # the whole path was followed


def test_attach_plan_needs_finite_limits(case):
    tracker = case.tracker(limits=Limits(velocity=np.inf, acceleration=np.inf))
    tracker.set_period(1.0 / case.rate)
    assert attach_plan(tracker, case.q0) is None and tracker.clock.plan is None
