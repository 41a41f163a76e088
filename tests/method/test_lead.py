"""Leading joint choice (paper Sec. 2.6): dwell detection, automatic switching, conversion."""

import re
import warnings

import numpy as np
import pytest
from helpers import (
    convert_lead,
    fastest_joint,
    random_configuration,
    random_unit,
    skew,
    well_conditioned,
)

from speedratio_pin import LeadJointError, PathGeometry, Robot, coordinate, simulate
from speedratio_pin.exceptions import LeadDwellWarning
from speedratio_pin.method.lead import LeadSelector


@pytest.fixture(scope="module")
def auto_run(example):
    return simulate(example.tracker(lead="auto"), example.q0, rate=90)


def _reversal_time(run, joint):
    """First feedback instant after t = 0.1 s at which the measured joint velocity flips sign."""
    velocity = run.dq[:, joint]
    later = np.flatnonzero(run.times > 0.1)
    for k in later[:-1]:
        if velocity[k] * velocity[k + 1] < 0:
            return run.times[k + 1]
    return None


def test_fixed_dwelling_lead_raises_with_its_name_and_time(example, auto_run):
    tracker = example.tracker(lead="theta3", on_dwell="raise")
    run = simulate(tracker, example.q0, rate=90)  # the error ends the run, which says so
    assert run.status == "failed" and "LeadJointError" in run.failure
    assert isinstance(run.error, LeadJointError) and run.error.value == "theta3"
    found = re.search(r"t = ([0-9.]+) s", str(run.error))
    assert found, str(run.error)
    # θ3 reverses where the (identical, auto-led) motion has its θ3 velocity change sign
    reversal = _reversal_time(auto_run, 2)
    assert reversal is not None
    assert float(found.group(1)) == pytest.approx(reversal, abs=2.5 / 90)


def test_fixed_dwelling_lead_warns_and_is_logged(example):
    tracker = example.tracker(lead="theta3", on_dwell="warn")
    with pytest.warns(LeadDwellWarning, match="theta3") as record:
        run = simulate(tracker, example.q0, rate=90)
    summary = run.summary()
    assert len(summary["lead_dwells"]) >= 1
    assert summary["lead_dwells"] == [float(t) for t in run.times[:-1][run.dwell]]
    assert all(0.0 < t < example.duration for t in summary["lead_dwells"])
    assert len(record) >= len(summary["lead_dwells"])
    assert summary["lead_switches"] == []  # a fixed lead never switches


def test_bad_on_dwell_value(example):
    with pytest.raises(LeadJointError, match="on_dwell"):
        example.tracker(on_dwell="ignore")


def test_auto_lead_tracks_the_lamina(example, auto_run):
    summary = auto_run.summary()
    assert summary["max_position_error"] <= 2e-5
    assert summary["singular_at_start"] is True
    switches = summary["lead_switches"]
    assert len(switches) >= 1
    names = example.robot.joint_names
    previous = names[int(auto_run.lead[0])]
    for switch in switches:
        assert switch["from"] in names and switch["to"] in names
        assert switch["from"] != switch["to"]
        assert switch["from"] == previous  # the log chains: each switch leaves the last lead
        assert 0.0 < switch["t"] < example.duration
        previous = switch["to"]
    assert previous == summary["lead_joint"]
    assert summary["lead_dwells"] == []


@pytest.mark.parametrize("switch_ratio", [2.0, 1.5])
def test_auto_lead_bounds_the_first_order_ratios(example, switch_ratio):
    tracker = example.tracker(lead="auto", switch_ratio=switch_ratio)
    robot, h = example.robot, 1.0 / 90
    q, dq, lead, switches = example.q0, np.zeros(robot.nv), None, 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", LeadDwellWarning)  # auto mode never dwells
        for k in range(round(example.duration * 90)):
            command = tracker.step(k * h, q, dq)
            info = command.info
            ratios = np.abs(info.coordination.n[0])
            assert ratios[info.lead] == 1.0
            if not info.singular:
                assert ratios.max() <= switch_ratio + 1e-12, (k, ratios)
            if lead is not None and info.lead != lead:
                switches += 1
                assert ratios.max() <= 1.0 + 1e-9, (k, ratios)  # the new lead is the fastest
            lead = info.lead
            q = robot.integrate(q, command.dq * h + command.ddq * h**2 / 2)
            dq = command.dq + command.ddq * h
    assert switches >= 1


class _Ratios:
    """The two fields LeadSelector reads from a Coordination: first-order ratios and lead."""

    def __init__(self, motion, lead):
        self.n = np.atleast_2d(motion / motion[lead])
        self.lead = lead


@pytest.mark.parametrize("switch_ratio", [2.0, 1.2])
def test_a_switch_back_needs_the_ratio_to_change_by_the_switch_ratio_squared(switch_ratio):
    """Sec. 2.6 hysteresis: j -> i -> j needs |v_j / v_i| grown by more than r² in between."""
    selector, rng = LeadSelector(switch_ratio), np.random.default_rng(81)
    checked = 0
    for _ in range(2000):
        v, lead = rng.normal(size=6), int(rng.integers(6))
        best = selector.propose(_Ratios(v, lead))
        if best is None:
            assert np.abs(v).max() <= switch_ratio * abs(v[lead])
            continue
        assert best == int(np.argmax(np.abs(v))) and abs(v[best]) > switch_ratio * abs(v[lead])
        assert selector.propose(_Ratios(v, best)) is None  # right after a switch: all within 1
        later = v * np.exp(rng.normal(scale=1.0, size=6))  # any later joint motion
        if selector.propose(_Ratios(later, best)) == lead:
            grown = abs(later[lead] / later[best]) / abs(v[lead] / v[best])
            assert grown > switch_ratio**2
            checked += 1
    assert checked > 10


def test_switch_ratio_must_exceed_one():
    with pytest.raises(LeadJointError):
        LeadSelector(1.0)


def _screw_geometries(robot, q, rng):
    points = robot.positions(q)
    omega, pitch = random_unit(rng), rng.uniform(-0.3, 0.3)
    center = points.mean(axis=0) + rng.normal(scale=0.3, size=3)
    k = skew(omega)
    rows = np.array([[d, k @ d + pitch * omega, k @ k @ d, k @ k @ k @ d] for d in points - center])
    rows[:, 0] += center
    return [PathGeometry.from_derivatives(r) for r in rows], rows[:, 1]


@pytest.mark.parametrize("name", ["sixr", "ur5"])
def test_lead_conversion_agrees_with_re_solving(name):
    """Sec. 2.6: converting the ratios to another lead equals solving with that lead."""
    robot = Robot.from_example(name)
    rng = np.random.default_rng(26)
    for _ in range(3):
        q = well_conditioned(robot, rng, lambda r: random_configuration(robot, r))
        geometries, velocities = _screw_geometries(robot, q, rng)
        old = fastest_joint(robot, q, velocities)
        base = coordinate(robot, q, geometries, old, 3)
        assert not base.singular and not base.deficient
        for new in range(robot.nv):
            if new == old or abs(base.n[0, new]) < 0.05:  # a nearly dwelling joint cannot lead
                continue
            direct = coordinate(robot, q, geometries, new, 3)
            converted = convert_lead(base.n, new)
            for p in range(3):
                scale = max(1.0, np.abs(direct.n[p]).max())
                np.testing.assert_allclose(
                    converted[p], direct.n[p], atol=1e-8 * scale, err_msg=f"order {p + 1}"
                )
