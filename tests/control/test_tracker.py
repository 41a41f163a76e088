import json

import numpy as np
import pinocchio as pin
import pytest

import speedratio_pin as srp
from speedratio_pin import (
    Circle,
    Limits,
    LimitsError,
    SpeedRatioError,
    StateError,
    Task,
    TaskError,
    TimeDomainError,
    Tracker,
    paper_example,
    simulate,
)
from speedratio_pin.cli.main import main

# -- the paper's figures (Sec. 4), measured through the library ------------------------------


@pytest.mark.parametrize(
    "rate, kp, kv, order, hold, bound",
    [
        (90, 250, 70, 2, 2, 1.0e-5),  # the paper's scheme; paper: 2.6e-5
        (30, 50, 20, 2, 2, 1.0e-4),  # paper: about 1e-3
        (90, 250, 70, 3, 3, 3e-6),
        (30, 50, 20, 3, 3, 2e-5),
        (10, 20, 8, 3, 3, 1e-3),
    ],
)
def test_lamina_run_meets_the_accuracy_bar(example, rate, kp, kv, order, hold, bound):
    run = simulate(example.tracker(kp=kp, kv=kv, order=order), example.q0, rate=rate, hold=hold)
    summary = run.summary()
    assert summary["max_position_error"] <= bound
    assert summary["singular_at_start"] is True
    assert summary["max_joint_velocity"] <= 15.0
    assert summary["max_joint_acceleration"] <= 15.0
    assert run.errors.shape[0] == 10 * len(run.lead) + 1  # 10 sub-samples per interval


def test_singular_start_leaves_with_nonzero_joint_rates(example):
    command = example.tracker().step(0.0, example.q0, np.zeros(6))
    assert command.info.singular
    assert np.abs(command.dq).max() > 0.1
    # the wrist does not move at first order: the joint velocity is in the null space (Eq. 28)
    wrist_velocity = example.robot.state(example.q0).jacobians[0] @ command.dq
    assert np.linalg.norm(wrist_velocity) < 1e-9 * np.abs(command.dq).max()


# -- contact order in time: the command's polynomial against the desired trajectory ---------


def _recentered_task(robot, q, t):
    """The lamina task moved so that the desired points at time t are the robot's points."""
    base = paper_example().task
    state = robot.state(q)
    offsets = state.positions - state.positions[0]
    sigma = base.timing.derivatives(t, 0)[0]
    center = state.positions[0] - 0.94 * np.array([np.cos(sigma), np.sin(sigma), 0.0])
    return Task(Circle(center, 0.94), base.timing, offsets)


def _contact_ratios(tracker, t, q):
    robot, task = tracker.robot, tracker.task
    command = tracker.step(t, q, np.zeros(robot.nv))
    jerk = command.dddq if command.dddq is not None else np.zeros(robot.nv)
    errors = []
    for tau in (0.04, 0.02, 0.01, 0.005):
        dq = command.dq * tau + command.ddq * tau**2 / 2 + jerk * tau**3 / 6
        reached = robot.positions(pin.integrate(robot.model, q, dq))
        errors.append(np.abs(reached - task.positions(t + tau)).max())
    return np.array(errors[:-1]) / np.array(errors[1:])


@pytest.mark.parametrize("order", [2, 3])
def test_command_has_contact_of_order_plus_one_in_time(example, order):
    q = example.q0 + np.deg2rad([3.0, -4.0, -20.0, 5.0, 8.0, -6.0])
    t = 1.2
    task = _recentered_task(example.robot, q, t)
    tracker = Tracker(example.robot, task, lead=1, order=order, kp=0.0, kv=0.0)
    ratios = _contact_ratios(tracker, t, q)
    assert ratios[-1] == pytest.approx(2 ** (order + 1), rel=0.15), ratios


@pytest.mark.parametrize("order, expected", [(2, 8), (3, 16)])
def test_singular_start_contact_order(example, order, expected):
    """At the singular start the geometry is exact and acceleration, jerk are matched."""
    tracker = example.tracker(order=order, kp=0.0, kv=0.0)
    ratios = _contact_ratios(tracker, 0.0, example.q0)
    assert ratios[-1] == pytest.approx(expected, rel=0.15), ratios


# -- API and CLI agree ----------------------------------------------------------------------


def test_hand_written_loop_matches_cli(example, capsys):
    assert main(["lamina", "--json", "--rate", "30", "--kp", "50", "--kv", "20"]) == 0
    cli = json.loads(capsys.readouterr().out)

    tracker = example.tracker(kp=50.0, kv=20.0)
    robot, task = example.robot, example.task
    q, dq, h = example.q0, np.zeros(6), 1 / 30
    worst = 0.0
    for k in range(round(example.duration * 30)):
        cmd = tracker.step(k * h, q, dq)
        for tau in h * np.arange(1, 11) / 10:
            qt = robot.integrate(q, cmd.dq * tau + cmd.ddq * tau**2 / 2)
            error = np.linalg.norm(robot.positions(qt) - task.positions(k * h + tau), axis=1)
            worst = max(worst, error.max())
        q, dq = qt, cmd.dq + cmd.ddq * h
    assert cli["max_position_error"] == pytest.approx(worst, rel=1e-9)
    assert cli["final_joint_angles_deg"] == pytest.approx(np.rad2deg(q).tolist(), abs=1e-9)
    assert cli["lead_joint"] == "theta2"
    assert cli["steps"] == 105


def test_cli_writes_plots_and_run(tmp_path, capsys):
    assert main(["lamina", "--rate", "30", "--kp", "50", "--kv", "20", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "max position error" in out
    for name in ("position_error.png", "joint_velocities.png", "run.npz"):
        assert (tmp_path / name).stat().st_size > 1000
    run = srp.Run.load(tmp_path / "run.npz")
    assert run.summary()["steps"] == 105


def test_cli_reports_typed_errors(capsys):
    assert main(["lamina", "--lead", "elbow"]) == 2
    err = capsys.readouterr().err
    assert "LeadJointError" in err and "theta2" in err


# -- limits ---------------------------------------------------------------------------------


def test_limits_scale_the_command_and_keep_the_path(example):
    tracker = example.tracker(limits=Limits(velocity=0.3, acceleration=15.0))
    run = simulate(tracker, example.q0, rate=90)
    assert run.saturated.any()
    assert np.abs(run.commands[:, 0]).max() <= 0.3 + 1e-12


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), [1.0, 0.0, 1, 1, 1, 1]])
def test_limits_must_be_positive(bad):
    with pytest.raises(LimitsError):
        Limits(velocity=bad)
    with pytest.raises(LimitsError):
        Limits(acceleration=bad)


# -- bad input: typed errors, never NaN -----------------------------------------------------


def test_start_pose_off_the_path(example):
    tracker = example.tracker()
    q = example.q0 + np.deg2rad([0, 1.0, 0, 0, 0, 0])
    with pytest.raises(TaskError, match="off the desired path"):
        tracker.step(0.0, q, np.zeros(6))


def test_time_outside_the_timing_domain(example):
    with pytest.raises(TimeDomainError, match="-0.5"):
        example.tracker().step(-0.5, example.q0, np.zeros(6))
    tracker = example.tracker()
    tracker.step(1.0, _on_path(example, 1.0), np.zeros(6))
    with pytest.raises(TimeDomainError, match="backwards"):
        tracker.step(0.5, _on_path(example, 1.0), np.zeros(6))


def _on_path(example, t):
    """A configuration at the desired pose at t, from the paper's run."""
    run = simulate(example.tracker(), example.q0, rate=example.rate)
    return run.q[int(round(t * example.rate))]


def test_steps_past_the_end_hold_the_final_pose(example):
    """A controller's last samples may come after the task's end: the final pose is held."""
    run = simulate(example.tracker(), example.q0, rate=example.rate)
    tracker = example.tracker()
    q, dq, h = run.q[-1], run.dq[-1], 1 / example.rate
    tracker.step(example.duration - h, run.q[-2], run.dq[-2])
    for k in range(30):  # 0.33 s past the end
        command = tracker.step(example.duration + k * h, q, dq)
        assert command.info.task_time == example.task.t_end and command.info.delay == 0.0
        q = example.robot.integrate(q, command.dq * h + command.ddq * h**2 / 2)
        dq = command.dq + command.ddq * h
    final = np.linalg.norm(example.robot.positions(q) - example.task.positions(3.5), axis=1)
    assert final.max() <= run.final_position_error + 1e-6
    assert np.abs(dq).max() < 1e-3


@pytest.mark.parametrize("which", ["q", "dq"])
def test_non_finite_state(example, which):
    q, dq = example.q0.copy(), np.zeros(6)
    (q if which == "q" else dq)[2] = np.nan
    with pytest.raises(StateError, match=which):
        example.tracker().step(0.0, q, dq)


def test_task_and_robot_point_counts_must_agree(example):
    robot = srp.Robot.from_example("sixr", points=[[0.0, 0.0, 0.0]])
    with pytest.raises(TaskError, match="3 control points"):
        Tracker(robot, example.task, lead=1)


def test_random_states_give_finite_commands_or_typed_errors(example):
    rng = np.random.default_rng(5)
    tracker = example.tracker(start_tolerance=np.inf)
    outcomes = {"finite": 0, "typed": 0}
    for _ in range(60):
        q = example.q0 + rng.normal(scale=0.3, size=6)
        dq = rng.normal(scale=0.5, size=6)
        t = rng.uniform(0.0, example.duration)
        tracker.reset()  # each state is a new start: a step before the last one would raise
        try:
            cmd = tracker.step(t, q, dq)
        except SpeedRatioError:
            outcomes["typed"] += 1
            continue
        assert np.all(np.isfinite(cmd.dq)) and np.all(np.isfinite(cmd.ddq))
        outcomes["finite"] += 1
    assert outcomes["finite"] > 0


def test_run_round_trip(tmp_path, example):
    run = simulate(example.tracker(), example.q0, duration=0.5, rate=30)
    loaded = srp.Run.load(run.save(tmp_path / "run.npz"))
    np.testing.assert_array_equal(loaded.q, run.q)
    assert loaded.meta == run.meta and loaded.joint_names == run.joint_names


def test_corrupt_run_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a run")
    with pytest.raises(srp.RunFileError, match="corrupt"):
        srp.Run.load(bad)
    with pytest.raises(srp.RunFileError, match="not found"):
        srp.Run.load(tmp_path / "missing.npz")


def test_absurd_joint_rates_raise_a_typed_error(example):
    tracker = example.tracker(max_joint_rate=0.1, degrade=False)  # the start needs ~0.6 rad/s
    with pytest.raises(srp.SingularityError, match="max_joint_rate"):
        tracker.step(0.0, example.q0, np.zeros(6))
    command = example.tracker(max_joint_rate=0.1).step(0.0, example.q0, np.zeros(6))
    assert command.info.status == "degraded" and "max_joint_rate" in command.info.binding
    assert np.all(np.isfinite(command.ddq)) and np.abs(command.ddq).max() > 0
