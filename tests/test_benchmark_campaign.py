"""benchmarks/campaign.py: the one success rule, and a tiny campaign that writes and resumes.

The rule's cases are small synthetic :class:`plant.Result` objects (a run that leaves the
velocity limit, one that misses the end, a good one) and the limit check of ``plant.run``
itself on a real run with a limit set below what the task needs.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import campaign  # noqa: E402
import methods  # noqa: E402
import plant  # noqa: E402
import report  # noqa: E402
import scenes  # noqa: E402

pytestmark = pytest.mark.closed_loop

TOL = campaign.TOLERANCE


def _result(errors, violations=None, failure=None, **extra) -> plant.Result:
    """A run of 3 samples with the given errors [m] and limit report."""
    errors = np.asarray(errors, float)
    zeros = np.zeros((len(errors), 6))
    return plant.Result(
        method="m", params={}, times=np.arange(len(errors)) * 0.01, q=zeros,
        positions=np.zeros((len(errors), 1, 3)), errors=errors, dq=zeros, ddq=zeros,
        jumps=np.zeros(len(errors) - 1), failure=failure, rate=100.0, reach_tolerance=TOL,
        hold=2, violations=violations or {}, **extra,
    )  # fmt: skip


def test_the_rule_accepts_a_run_within_tolerance_and_limits():
    good = _result([0.0, 0.5 * TOL, TOL])  # ≤ tolerance is inside, at the bound too
    assert campaign.judge(good) == ("succeeded", "")


def test_the_rule_rejects_a_run_that_leaves_the_velocity_limit():
    over = {"velocity": {"samples": 2, "joint": "elbow_joint"}}
    outcome, reason = campaign.judge(_result([0.0, 1e-9, 1e-9], over))
    assert outcome == "failed" and reason == "limit: velocity of joint elbow_joint"
    assert not _result([0.0, 1e-9, 1e-9], over).reached  # the accuracy tables' pick too


def test_the_rule_rejects_a_run_that_misses_the_end_or_the_timing():
    outcome, reason = campaign.judge(_result([0.0, 1e-4, 2 * TOL]))
    assert outcome == "failed" and reason.startswith("missed: end")
    outcome, reason = campaign.judge(_result([0.0, 2 * TOL, 1e-6]))
    assert outcome == "failed" and reason.startswith("missed: max error")


def test_a_typed_error_at_the_first_step_is_a_refusal_later_a_failure():
    stopped = {"failure": "t=0.000s JointRangeError: q0 outside", "error_type": "JointRangeError"}
    first = _result([0.0], **stopped, error_step=0, typed_error=True)
    assert campaign.judge(first) == ("refused", "error: JointRangeError: q0 outside")
    later = _result([0.0, 0.0], **stopped, error_step=5, typed_error=True)
    assert campaign.judge(later)[0] == "failed"
    assert report.reason_class(campaign.judge(later)[1]) == "error: JointRangeError"


def test_plant_run_reports_a_velocity_limit_the_method_was_not_told():
    """Ours under the scene's limits, then checked against half its own peak speed."""
    scene = scenes.build("ur5-line")
    result = plant.run(methods.SpeedRatio(scene, 2), scene)
    assert result.reached and not result.violations
    peak = float(np.abs(result.dq).max())
    tight = replace(scene, limits=replace(scene.limits, velocity=0.5 * peak))
    checked = plant._violations(tight, plant.ACCELERATION, _Plant(), result, [])
    assert set(checked) == {"velocity"} and checked["velocity"]["samples"] > 0


class _Plant:
    counts_own_acceleration = True


def test_a_two_task_campaign_writes_its_records_and_resumes(tmp_path):
    out = tmp_path / "campaign.jsonl"
    records = campaign.campaign(["ur5"], 2, 0, out, methods=("ours",), workers=1, show=False)
    assert len(records) == 2 * len(campaign.SERVO_NAMES)
    assert {r["key"] for r in records} == {
        f"seed0/ur5#{i}/ours/{s}" for i in range(2) for s in campaign.SERVO_NAMES
    }
    for r in records:
        assert r["outcome"] in ("succeeded", "refused", "failed") and "reason" in r
        if r["outcome"] != "refused":
            assert r["max_path_error"] <= r["max_position_error"] * (1 + 1e-6) + 1e-12
            assert isinstance(r["statuses"], dict)
    lines = out.read_text().splitlines()
    again = campaign.campaign(["ur5"], 2, 0, out, methods=("ours",), workers=1, show=False)
    assert out.read_text().splitlines() == lines  # nothing run twice
    assert sorted(r["key"] for r in again) == sorted(r["key"] for r in records)
    table = report.campaign_markdown(again)
    assert "| ur5 | regular | velocity | 1 |" in table and "task-servo pairs" in table
