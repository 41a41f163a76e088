"""The tracker's guarantees outside the laboratory case (limits, status, noise, feedback).

Each test states one promise and checks it where it is hard: random tasks under tight limits,
other rates and gains, encoder noise, near-singular starts, knocks, joint ranges.
"""

from dataclasses import replace

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.exceptions import GainsError, JointRangeError
from speedratio_pin.paths import ScrewMotion
from speedratio_pin.sim.scenarios import singular_start

NO_VIOLATIONS = {"velocity": 0, "acceleration": 0, "jump": 0, "position": 0}


def _screw_task(robot, q0, twist, duration=2.0, degree=5):
    screw = ScrewMotion(twist, robot.tip_pose(q0))
    timing = srp.PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree=degree)
    return srp.Task(screw.position, timing, robot.points, screw.orientation)


def _random_twist(rng, pose):
    v = rng.uniform(0.02, 0.1) * rng.normal(size=3) / np.sqrt(3)
    omega = rng.uniform(0.0, 0.5) * rng.normal(size=3) / np.sqrt(3)
    return np.concatenate([v - np.cross(omega, pose.translation), omega])


@pytest.mark.parametrize("name", ["sixr", "ur5"])
def test_random_tasks_never_leave_the_limits_and_never_fail_silently(name):
    robot = srp.Robot.from_example(name)
    rng = np.random.default_rng(3)
    low, high = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    statuses = []
    for _ in range(12):
        q0 = robot.configuration(rng.uniform(low, high))
        task = _screw_task(robot, q0, _random_twist(rng, robot.tip_pose(q0)))
        tracker = srp.Tracker(robot, task, limits=srp.Limits(velocity=3.14, acceleration=15.0))
        run = srp.simulate(tracker, q0, rate=100.0)
        assert run.meta["violations"] == NO_VIOLATIONS
        jumps = np.abs(run.commands[:, 0] - run.dq[:-1]) * 100.0
        assert jumps.max() <= 15.0 * (1 + 1e-9) + 1e-9
        assert np.all(robot.lower - 1e-9 <= run.q) and np.all(run.q <= robot.upper + 1e-9)
        if run.status == "succeeded":
            assert run.max_position_error <= 1e-3 and run.failure == ""
        else:
            assert run.failure  # every failure says why
        statuses.append(run.status)
    assert "succeeded" in statuses


@pytest.mark.parametrize("rate", [30.0, 45.0, 60.0])
def test_the_paper_gains_track_at_low_rates_within_every_limit(example, rate):
    """Below 80 Hz the paper's own law diverges with k_p 250, k_v 70; the reference law not."""
    limits = replace(example.limits, count_jumps=True)
    run = srp.simulate(example.tracker(limits=limits), example.q0, rate=rate)
    assert run.status == "succeeded", run.failure
    assert run.meta["violations"] == NO_VIOLATIONS
    assert run.max_path_error <= 1e-4
    with pytest.raises(GainsError, match="stable for kv <"):
        srp.simulate(example.tracker(feedback="paper"), example.q0, rate=rate)


def test_leaving_the_singular_rest_pose_ramps_along_the_path(example):
    """With Δq̇/h counted the start cannot jump (Eq. 32): the clock slips, the path is kept."""
    limits = replace(example.limits, count_jumps=True)
    run = srp.simulate(example.tracker(limits=limits), example.q0, rate=example.rate)
    assert run.status == "succeeded", run.failure
    assert run.max_path_error <= 1e-5
    assert 0.0 < run.max_delay < 0.05
    assert run.delay[-1] == 0.0  # caught up before the end
    jumps = np.abs(run.commands[:, 0] - run.dq[:-1]) * example.rate
    assert jumps.max() <= 15.0 * (1 + 1e-9)


@pytest.mark.parametrize(("sigma", "bar"), [(1e-6, 1e-5), (1e-5, 1e-4)])
def test_encoder_noise_at_the_singular_start(example, sigma, bar):
    errors = [
        srp.simulate(example.tracker(), example.q0, rate=90.0, noise=sigma, seed=seed)
        for seed in range(3)
    ]
    assert all(run.singular[0] for run in errors)  # noise does not flip the class
    assert np.median([run.max_position_error for run in errors]) <= bar


@pytest.mark.parametrize("delta", [1e-6, 1e-4])
def test_near_singular_start_takes_the_singular_branch(delta):
    start = singular_start("ur5")
    robot = start.robot
    q0 = start.q0.copy()
    q0[robot.model.joints[robot.model.getJointId("elbow_joint")].idx_q] += delta
    task = _screw_task(robot, q0, start.task.curve.screw.twist, start.duration, degree=3)
    tracker = srp.Tracker(robot, task, kp=250.0, kv=70.0, limits=start.limits)
    run = srp.simulate(tracker, q0, rate=100.0)
    assert run.singular[0]
    assert run.status == "succeeded" and run.max_position_error <= 1e-5
    assert run.meta["violations"] == NO_VIOLATIONS


def test_a_knock_decays_at_the_gains_rate(example):
    """The reference law corrects at its k_e (the loop's prediction); the paper's at 0.78 /s."""
    decays = {}
    for law in ("reference", "paper"):
        tracker = example.tracker(feedback=law)
        q, dq, h = example.q0.copy(), np.zeros(6), 1 / 90
        errors = []
        for k in range(135):
            if k == 90:
                q[1] += 1e-3  # θ2 knocked at t = 1 s
            command = tracker.step(k * h, q, dq)
            errors.append(np.linalg.norm(command.info.errors, axis=1).max())
            q = example.robot.integrate(q, command.dq * h + command.ddq * h * h / 2)
            dq = command.dq + command.ddq * h
        after = np.log(errors[90:100])
        decays[law] = -np.polyfit(np.arange(10) * h, after, 1)[0]
        assert decays[law] == pytest.approx(tracker.stability.decay, rel=0.1)
    slow_root = (70 - np.sqrt(70**2 - 4 * 250)) / 2
    assert decays["reference"] > slow_root > decays["paper"]


def test_a_path_out_of_a_joint_range_stops_on_the_path_and_says_so():
    robot = srp.Robot.from_example("sixr")
    upper = robot.upper.copy()
    q0 = robot.configuration(np.array([0.2, 0.6, 0.8, 0.3, 0.4, 0.1]))
    upper[0] = 0.25  # theta1 may not pass 0.25 rad
    task = _screw_task(robot, q0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))  # about z: theta1
    limits = srp.Limits(velocity=3.0, acceleration=15.0, upper=upper)
    run = srp.simulate(srp.Tracker(robot, task, limits=limits), q0, rate=100.0)
    assert run.status == "failed" and isinstance(run.error, JointRangeError)
    assert "theta1" in run.failure
    assert run.q[:, 0].max() <= 0.25 + 1e-9
    assert run.max_path_error <= 1e-4  # stopped on the path


def test_a_target_out_of_reach_fails(example):
    robot = srp.Robot.from_example("ur5")
    q0 = robot.configuration(np.array([0.0, -1.2, 1.5, -1.0, 1.2, 0.3]))
    task = _screw_task(robot, q0, np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    tracker = srp.Tracker(robot, task, limits=srp.Limits(velocity=3.14, acceleration=15.0))
    run = srp.simulate(tracker, q0, rate=100.0)
    assert run.status == "failed" and run.failure
    assert run.meta["violations"] == NO_VIOLATIONS


@pytest.mark.parametrize("twist", [[0.0, 0.0, 0.1, 0.0, 0.0, 0.0], [0.0, 0.0, 0.1, 0.0, 0.3, 0.0]])
def test_a_start_at_a_non_ordinary_singularity_degrades_and_reports_its_outcome(twist):
    """The exact method refuses it (App. C for three points); the tracker degrades instead.

    Not asserted: that it then tracks within 1 mm. On these screws the wrist stays straight
    (q5 = 0) the whole way, the degraded and exact steps alternate along the singular set, and
    the outcome hangs on rounding: 4.4e-5 m with one BLAS, 0.16 m with another (the first
    screw). What holds on any CPU: it starts degraded, stays within the limits it has, emits
    finite commands, and its status says whether it tracked (issue 22, still open).
    """
    robot = srp.Robot.from_example("ur5")
    q0 = robot.configuration(np.array([0.0, -1.2, 1.5, -1.0, 0.0, 0.3]))  # wrist_2 = 0
    task = _screw_task(robot, q0, np.array(twist), degree=3)
    with pytest.raises(srp.SingularityError, match="non-ordinary"):
        srp.simulate(srp.Tracker(robot, task, degrade=False), q0, rate=100.0)
    run = srp.simulate(srp.Tracker(robot, task), q0, rate=100.0)
    assert run.step_status[0] == "degraded"
    assert np.all(np.isfinite(run.commands)) and run.meta["violations"] == NO_VIOLATIONS
    tracked = run.max_position_error <= 1e-3 and run.final_position_error <= 1e-3
    assert (run.status == "succeeded") == tracked  # a run that ends off the path says so
    assert tracked or run.failure


def test_unstable_gains_name_a_stable_range(example):
    with pytest.raises(GainsError, match=r"kv < 27\.9") as info:
        example.tracker(feedback="paper").set_period(1 / 30)
    assert info.value.value == (250.0, 70.0)
    # the reference law takes the fastest root of s² + k_v s + k_p that the period allows
    tracker = srp.Tracker(example.robot, example.task, kp=1e6, kv=3e3, period=1 / 30)
    assert tracker.feedback.decay_rate == pytest.approx(30.0)
    assert tracker.stability.radius < 1.0
