"""Velocity, position and dynamic servos: commands, plants, sensor, limits (issue 12)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import speedratio_pin as srp
from speedratio_pin.control.servo import lag_setpoint
from speedratio_pin.exceptions import TaskError
from speedratio_pin.sim.plants import PositionLag, RigidBody, Sensor

Q0_UR5 = np.array([0.3, -1.4, 1.6, -1.8, -1.57, 0.2])
RATE = 100.0


def _line(robot, duration=2.0, displacement=(0.0, 0.1, 0.1118)):
    return srp.Task.line(robot.tip_pose(Q0_UR5), displacement, duration, robot.points)


def _tracker(robot, task, **kw):
    kw.setdefault("limits", srp.Limits(velocity=robot.velocity_limit, acceleration=15.0,
                                       count_jumps=False))  # fmt: skip
    return srp.Tracker(robot, task, period=1 / RATE, **kw)


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("servo", ["acceleration", "velocity", "position"])
def test_q_next_is_the_series_and_dq_hold_lands_on_it(ur5, order, servo):
    task = _line(ur5)
    tracker = _tracker(ur5, task, order=order, servo=servo)
    rng = np.random.default_rng(3)
    h = 1 / RATE
    q, dq = Q0_UR5.copy(), np.zeros(ur5.nv)
    for k in range(30):
        cmd = tracker.step(k * h, q, dq)
        jerk = cmd.dddq if cmd.dddq is not None else 0 * cmd.dq
        series = ur5.integrate(q, cmd.dq * h + cmd.ddq * h**2 / 2 + jerk * h**3 / 6)
        np.testing.assert_allclose(cmd.q_next, series, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ur5.integrate(q, cmd.dq_hold * h), cmd.q_next, atol=1e-14)
        q = cmd.q_next + rng.normal(0, 1e-7, ur5.nq)  # a servo that nearly lands
        dq = cmd.dq_hold


def test_velocity_servo_lands_where_the_acceleration_servo_does(ur5):
    """Noise-free, the velocity servo's feedback samples are the acceleration servo's."""
    task = _line(ur5)
    accel = srp.simulate(_tracker(ur5, task, order=3), Q0_UR5, rate=RATE, hold=3)
    tracker = _tracker(ur5, task, order=3, servo="velocity", servo_balance=False)
    velocity = srp.simulate(tracker, Q0_UR5, rate=RATE)
    assert velocity.meta["plant"] == "velocity" and velocity.status == "succeeded"
    np.testing.assert_allclose(velocity.q, accel.q, rtol=0, atol=1e-12)
    # between the samples the tool cuts chords: the error is the chord's, larger
    assert velocity.max_position_error > 10 * accel.max_position_error


def test_position_servo_with_its_lag_lands_on_the_same_samples(ur5):
    task = _line(ur5)
    accel = srp.simulate(_tracker(ur5, task, order=3), Q0_UR5, rate=RATE, hold=3)
    lag = 2 / RATE
    tracker = _tracker(ur5, task, order=3, servo="position", servo_time_constant=lag,
                       servo_balance=False)  # fmt: skip
    position = srp.simulate(tracker, Q0_UR5, rate=RATE, plant="position")
    assert position.meta["time_constant"] == pytest.approx(lag)
    np.testing.assert_allclose(position.q, accel.q, rtol=0, atol=1e-11)
    # a tracker that ignores the lag falls behind it
    blind = _tracker(ur5, task, order=3, servo="position", servo_time_constant=0.0,
                     servo_balance=False)  # fmt: skip
    behind = srp.simulate(blind, Q0_UR5, rate=RATE, plant="position", time_constant=lag)
    assert behind.max_position_error > 3 * position.max_position_error


def test_simulate_tells_the_tracker_an_unknown_lag_and_delay_for_the_run(ur5):
    tracker = _tracker(ur5, _line(ur5), servo="position")
    run = srp.simulate(tracker, Q0_UR5, rate=RATE, delay=1)
    assert run.meta["plant"] == "position" and run.meta["time_constant"] == pytest.approx(0.02)
    told = _tracker(ur5, _line(ur5), servo="position", servo_time_constant=0.02,
                    measurement_delay=1)  # fmt: skip
    same = srp.simulate(told, Q0_UR5, rate=RATE, delay=1)
    assert run.max_position_error == same.max_position_error  # it was told both
    assert tracker.servo.time_constant is None and tracker.measurement_delay is None  # forgot


def test_velocity_servo_error_is_the_chord_error(ur5):
    """Second order in h: halving the period quarters the error (the chord sag a h²/8)."""
    task = _line(ur5)
    errors = []
    for rate in (100.0, 200.0):
        tracker = srp.Tracker(ur5, task, order=3, servo="velocity", period=1 / rate,
                              servo_balance=False)  # fmt: skip
        errors.append(srp.simulate(tracker, Q0_UR5, rate=rate).max_position_error)
    assert 3.5 < errors[0] / errors[1] < 4.5
    peak = max(np.abs(task.time_derivatives(t, 2)[0, 2]).max() for t in np.linspace(0, 2, 201))
    floor = np.linalg.norm(peak) * (1 / 100.0) ** 2 / 8
    assert errors[0] < 3 * floor


@pytest.mark.parametrize("servo, lag", [("velocity", None), ("position", 0.02)])
def test_balanced_aim_halves_the_error_inside_the_period(ur5, servo, lag):
    """Aiming the samples at P - E/2 splits the servo's excursion E into ±E/2."""
    task = _line(ur5)
    runs = [
        srp.simulate(
            _tracker(ur5, task, order=3, servo=servo, servo_time_constant=lag, servo_balance=b),
            Q0_UR5, rate=RATE,
        )  # fmt: skip
        for b in (False, True)
    ]
    ratio = runs[0].max_position_error / runs[1].max_position_error
    assert 1.8 < ratio < 2.2, ratio
    assert runs[1].status == "succeeded" and runs[1].final_position_error < 1e-6
    instants = runs[1].errors[:: 10].max()  # at the feedback instants the error is about E/2
    assert 0.3 < instants / runs[1].max_position_error <= 1.0


@pytest.mark.parametrize("servo", ["velocity", "position"])
def test_limits_hold_on_velocity_and_position_servos(ur5, servo):
    """Tight limits, jumps counted: the held velocity, its change and the lag's peak hold."""
    task = _line(ur5, duration=1.0, displacement=(0.0, 0.2, 0.2))
    vmax, amax = 0.6, 4.0
    limits = srp.Limits(velocity=vmax, acceleration=amax)
    tracker = srp.Tracker(ur5, task, servo=servo, limits=limits, period=1 / RATE)
    run = srp.simulate(tracker, Q0_UR5, rate=RATE, plant=servo)
    assert run.max_delay > 0.05  # the limits bound: the task clock slowed
    assert not any(run.meta["violations"].values()), run.meta["violations"]
    assert np.abs(run.sample_dq).max() <= vmax * (1 + 1e-9)
    holds = run.commands[:, 0]  # recorded polynomial; the held velocities are checked above
    assert np.all(np.isfinite(holds))
    assert run.max_path_error < 1e-4  # the path is kept; only the timing slips


def test_sensor_delays_quantizes_and_adds_noise(ur5):
    step = 2 * math.pi / 2**19
    sensor = Sensor(ur5, delay=2, quantization=step)
    states = [(Q0_UR5 + 0.01 * k, np.full(ur5.nv, float(k))) for k in range(5)]
    measured = [sensor.observe(q, dq) for q, dq in states]
    for k, (q, dq) in enumerate(measured):
        q_true, dq_true = states[max(k - 2, 0)]
        np.testing.assert_array_equal(dq, dq_true)
        assert np.abs(q - q_true).max() <= step / 2 + 1e-15
        np.testing.assert_allclose(np.round(q / step) * step, q, atol=1e-12)
    noisy = [Sensor(ur5, noise=1e-4, seed=5).observe(Q0_UR5, 0 * Q0_UR5)[0] for _ in range(2)]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    assert 0 < np.abs(noisy[0] - Q0_UR5).max() < 1e-3


def test_lag_setpoint_lands_in_one_period(ur5):
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = Q0_UR5 + rng.normal(0, 0.3, 6)
        target = q + rng.normal(0, 0.01, 6)
        lag = PositionLag(ur5, 0.02)
        command = srp.Command(0 * q, 0 * q, None, None, lag_setpoint(ur5, q, target, 0.01, 0.02))
        motion = lag.advance(q, 0 * q, command, q, [0.005, 0.01])
        np.testing.assert_allclose(motion[-1][0], target, atol=1e-14)


def test_dynamic_plant_tracks_its_reference_and_clips_torques(ur5):
    """Computed torque on the exact model follows the command's polynomial; efforts clip."""
    q = Q0_UR5.copy()
    dq = np.array([0.2, -0.1, 0.3, 0.0, 0.1, -0.2])
    ddq = np.array([1.0, 0.5, -0.5, 0.2, 0.0, 0.3])
    command = srp.Command(dq, ddq, None, None, None)
    taus = 0.01 * np.arange(1, 21) / 20
    plant = RigidBody(ur5)
    end = plant.advance(q, dq, command, q, taus)[-1]
    reference = ur5.integrate(q, dq * 0.01 + ddq * 0.01**2 / 2)
    assert np.abs(pin.difference(ur5.model, reference, end[0])).max() < 1e-7
    np.testing.assert_allclose(end[1], dq + ddq * 0.01, atol=1e-4)
    assert plant.clipped == 0 and 0 < plant.peak_effort.max()
    weak = RigidBody(ur5, effort=np.full(6, 1.0))  # 1 N m cannot hold the arm up
    weak.advance(q, dq, command, q, taus)
    assert weak.clipped == len(taus)


def test_dynamic_plant_runs_a_line_with_a_delayed_measurement(ur5):
    run = srp.simulate(_tracker(ur5, _line(ur5)), Q0_UR5, rate=RATE, plant="dynamic", delay=1,
                       tolerance=5e-3)  # fmt: skip
    assert run.status == "succeeded", run.failure  # stable; one sample late: about v h behind
    assert run.final_position_error < 1e-4
    assert 0 < run.meta["effort_fraction"] < 1
    assert run.max_path_error < 1e-4  # the delay costs timing (≈ v h), not the path


def test_noise_delay_and_quantization_on_a_velocity_servo(ur5):
    tracker = _tracker(ur5, _line(ur5), servo="velocity")
    run = srp.simulate(tracker, Q0_UR5, rate=RATE, noise=1e-6, delay=1,
                       quantization=2 * math.pi / 2**19, tolerance=5e-3)  # fmt: skip
    assert run.status == "succeeded", run.failure
    assert run.max_path_error < 1e-4 and run.final_position_error < 1e-4


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"servo": "torque"}, "servo 'torque' is not known"),
        ({"servo": "velocity", "servo_time_constant": 0.02}, "servo_time_constant is for"),
        ({"servo": "position", "servo_time_constant": -1.0}, "servo_time_constant must be"),
    ],
)
def test_bad_servo_settings_are_typed_errors(ur5, kwargs, match):
    with pytest.raises(TaskError, match=match):
        srp.Tracker(ur5, _line(ur5), period=0.01, **kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"plant": "hydraulic"}, "plant 'hydraulic' is not known"),
        ({"delay": -1}, "delay must be"),
        ({"delay": 1.5}, "delay must be"),
        ({"quantization": -1e-6}, "quantization must be"),
        ({"plant": "position", "time_constant": 0.0}, "time_constant must be"),
    ],
)
def test_bad_plant_arguments_are_typed_errors(ur5, kwargs, match):
    with pytest.raises(TaskError, match=match):
        srp.simulate(_tracker(ur5, _line(ur5)), Q0_UR5, rate=RATE, **kwargs)


def test_the_task_clock_never_runs_ahead_of_time():
    """A plant that moves farther than commanded (the dynamic one after the singular start's
    velocity jump) must not push the task clock past t: it once ran 0.4 s ahead, 9e-3 m off."""
    from speedratio_pin.sim import scenarios

    scenario = scenarios.singular_start("panda")
    run = srp.simulate(scenario.tracker(order=3), scenario.q0, rate=scenario.rate,
                       plant="dynamic", tolerance=5e-3)  # fmt: skip
    assert np.all(run.task_time <= run.times[:-1] + 1e-12)
    # a regression separator: the clock that ran ahead left the tool 9e-3 m off; the run itself
    # is well-conditioned since the start where r_λλ vanishes takes the cubic step (4e-5 from
    # q0, q0 + 1e-12 and q0 + 1e-6 alike), and it ends "failed" on the plant's own overshoot of
    # the limits, which this test does not judge
    assert run.max_position_error < 1e-4
    clock = srp.control.clock.TaskClock(0.0, 2.0)
    state = clock.at(0.0)
    base = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    curve = np.array([[10.0, 0.0, 0.0]])  # a step that covers far more than the task's
    clock.commit_progress(0.0, state, np.array([1.0]), curve, base, 0.01)
    assert clock.at(0.01).time <= 0.01


def test_the_dynamic_plant_refuses_a_model_without_inertias():
    """The paper's 6R has no <inertial>: its mass matrix is singular, a typed error says so."""
    sixr = srp.Robot.from_example("sixr")
    with pytest.raises(srp.exceptions.ModelError, match="needs the URDF's inertias"):
        RigidBody(sixr)
    example = srp.paper_example()
    with pytest.raises(srp.exceptions.ModelError):
        srp.simulate(example.tracker(), example.q0, rate=example.rate, plant="dynamic")


def test_the_compiled_step_gives_the_same_servo_fields(ur5):
    """q_next and dq_hold from the compiled common step equal the general step's."""
    task = _line(ur5)
    fast, general = (srp.Tracker(ur5, task, order=3, period=1 / RATE) for _ in range(2))
    general._fast.reason = "compared against"  # the general path only
    q, dq, h = Q0_UR5.copy(), np.zeros(ur5.nv), 1 / RATE
    for k in range(120):
        a, b = fast.step(k * h, q, dq), general.step(k * h, q, dq)
        np.testing.assert_allclose(a.q_next, b.q_next, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(a.dq_hold, b.dq_hold, rtol=1e-10, atol=1e-14)
        q, dq = b.q_next, b.dq + b.ddq * h + b.dddq * h * h / 2
    assert fast._fast.counts[0] > 100  # the comparison ran on the compiled path
