"""The feedback period learned from the times of the steps (issue 23, control/period.py)."""

from __future__ import annotations

import numpy as np
import pytest

import speedratio_pin as srp
from speedratio_pin.control.feedback import default_gains
from speedratio_pin.control.period import CHANGE_STEPS, DEADBAND, WINDOW, PeriodLearner
from speedratio_pin.sim import scenarios


@pytest.fixture(scope="module")
def lamina():
    return scenarios.get("lamina")


def _loop(tracker, scene, times, servo="acceleration"):
    """Step ``tracker`` at ``times`` on an ideal plant; the commands."""
    q, dq, commands = scene.q0.copy(), np.zeros(scene.robot.nv), []
    for k, t in enumerate(times):
        command = tracker.step(float(t), q, dq)
        commands.append(command)
        h = times[k + 1] - t if k + 1 < len(times) else 0.0
        if servo == "acceleration":
            q, dq = q + command.dq * h + command.ddq * h * h / 2, command.dq + command.ddq * h
        else:
            q, dq = q + command.dq_hold * h, command.dq_hold.copy()
    return commands


def test_the_second_step_learns_the_period_and_the_default_gains(lamina):
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead)
    assert tracker.period is None and tracker.period_source is None
    t0, h = lamina.task.t_start, 0.01
    _loop(tracker, lamina, [t0])
    assert tracker.period is None and tracker.kp == 0.0  # the first step: no feedback yet
    _loop(tracker, lamina, [t0, t0 + h][1:])
    assert tracker.period == pytest.approx(h) and tracker.period_source == "learned"
    assert (tracker.kp, tracker.kv) == pytest.approx(default_gains(h))
    assert tracker.stability is not None


def test_the_paper_law_at_45_hz_raises_at_the_learning_step(lamina):
    """Issue 23's loop: kp 250, kv 70 at 45 Hz diverged with no error; now the second step."""
    tracker = srp.Tracker(lamina.robot, lamina.task, feedback="paper", kp=250, kv=70)
    t0, h = lamina.task.t_start, 1 / 45
    first = tracker.step(t0, lamina.q0, np.zeros(6))
    q = lamina.q0 + first.dq * h + first.ddq * h * h / 2
    for _ in range(2):  # refused again: nothing learned or committed by a refused step
        with pytest.raises(srp.GainsError, match="unstable at 45 Hz"):
            tracker.step(t0 + h, q, first.dq + first.ddq * h)
    assert tracker.period is None and tracker.general_steps == 1
    with pytest.raises(srp.GainsError, match="unstable at 45 Hz"):
        srp.Tracker(lamina.robot, lamina.task, feedback="paper", kp=250, kv=70, period=h)


@pytest.mark.parametrize("gains", [{"kp": 250.0, "kv": 30.0}, {}])
def test_learned_commands_match_the_given_period(lamina, gains):
    """From the second step on, a learned period commands as period= does (the first step's
    feedback is off with default gains: the start is on the path, the difference is tiny)."""
    times = lamina.task.t_start + 0.01 * np.arange(40)
    given = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, period=0.01, **gains)
    learned = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, **gains)
    a, b = _loop(given, lamina, times), _loop(learned, lamina, times)
    for x, y in zip(a, b):
        np.testing.assert_allclose(y.ddq, x.ddq, rtol=1e-7, atol=1e-9)
    assert learned.compiled_steps == given.compiled_steps >= 30


def test_a_jittered_clock_uses_the_median_of_the_recent_intervals(lamina):
    rng = np.random.default_rng(3)
    intervals = 0.01 * (1 + rng.uniform(-0.15, 0.15, 30))
    times = lamina.task.t_start + np.concatenate([[0.0], np.cumsum(intervals)])
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, kp=100.0, kv=20.0)
    _loop(tracker, lamina, times)
    median = float(np.median(intervals[-WINDOW:]))
    assert tracker.period == pytest.approx(median, rel=DEADBAND)


def test_one_late_step_moves_nothing_a_change_of_rate_is_followed():
    learner, t = PeriodLearner(), 0.0
    for dt in [0.0] + [0.01] * 8:
        t += dt
        learner.commit(learner.propose(t) or learner.period)
    assert learner.period == 0.01
    for dt in (0.03, 0.01):  # one late step (a missed deadline or two), then on time
        t += dt
        assert learner.propose(t) is None
        learner.commit(learner.period)
    proposed = []
    for _ in range(CHANGE_STEPS):  # the loop now runs at 2/3 of the rate
        t += 0.015
        proposed.append(learner.propose(t))
        learner.commit(proposed[-1] or learner.period)
    assert proposed[:-1] == [None] * (CHANGE_STEPS - 1)
    assert proposed[-1] == pytest.approx(0.015) and learner.period == pytest.approx(0.015)


def test_a_change_to_an_unstable_rate_raises_at_the_change(lamina):
    """Followed with the gain check: kp 250, kv 70 (the paper's) is stable at 90 Hz, not 45."""
    tracker = srp.Tracker(lamina.robot, lamina.task, feedback="paper", kp=250, kv=70)
    times = list(lamina.task.t_start + np.arange(10) / 90)
    times += [times[-1] + k / 45 for k in range(1, CHANGE_STEPS + 1)]
    with pytest.raises(srp.GainsError, match="45 Hz"):
        _loop(tracker, lamina, times)
    assert tracker.period == pytest.approx(1 / 90)  # the change's third step was refused
    assert tracker.compiled_steps + tracker.general_steps == len(times) - 1


@pytest.mark.filterwarnings("ignore::speedratio_pin.PerformanceWarning")
@pytest.mark.parametrize("servo", ["velocity", "position"])
def test_the_first_step_without_a_period_holds(lamina, servo):
    """The h → 0 limit: q_next = q, dq_hold = the commanded q̇ (0 from rest)."""
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, servo=servo)
    t0 = lamina.task.t_start
    first = tracker.step(t0, lamina.q0, np.zeros(6))
    np.testing.assert_array_equal(first.q_next, lamina.q0)
    np.testing.assert_array_equal(first.dq_hold, first.dq)
    second = tracker.step(t0 + 0.01, lamina.q0, first.dq_hold)
    assert tracker.period == pytest.approx(0.01)
    assert np.all(np.isfinite(second.q_next)) and np.all(np.isfinite(second.dq_hold))


@pytest.mark.filterwarnings("ignore::speedratio_pin.PerformanceWarning")
def test_steps_at_one_time_only_give_no_period(lamina):
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, servo="velocity")
    t0 = lamina.task.t_start
    tracker.step(t0, lamina.q0, np.zeros(6))
    with pytest.raises(srp.TaskError, match="no feedback period after the first step"):
        tracker.step(t0, lamina.q0, np.zeros(6))


def test_a_given_period_stops_learning_and_none_starts_it_again(lamina):
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead, period=0.01)
    assert tracker.period_source == "given"
    _loop(tracker, lamina, lamina.task.t_start + 0.02 * np.arange(3))
    assert tracker.period == 0.01  # steps at 50 Hz do not change a given period
    tracker.period = None
    tracker.reset()
    _loop(tracker, lamina, lamina.task.t_start + 0.02 * np.arange(3))
    assert tracker.period == pytest.approx(0.02) and tracker.period_source == "learned"


def test_reset_keeps_the_learned_period(lamina):
    tracker = srp.Tracker(lamina.robot, lamina.task, lead=lamina.lead)
    times = lamina.task.t_start + 0.01 * np.arange(5)
    _loop(tracker, lamina, times)
    tracker.reset()  # a restart from t_start: no negative interval is learned
    _loop(tracker, lamina, times[:2])
    assert tracker.period == pytest.approx(0.01)


def test_a_singular_start_that_needs_the_period_holds_at_the_first_step():
    """The Panda start (Eq. 32's cubic case needs h): step 1 holds, step 2 leaves."""
    import warnings

    from speedratio_pin.sim.scenarios import singular_start

    start = singular_start("panda")
    tracker = start.tracker(period=None)
    robot, q, dq, h = start.robot, start.q0.copy(), np.zeros(start.robot.nv), 0.01
    statuses, errors = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(int(round(start.duration / h))):
            command = tracker.step(k * h, q, dq)
            statuses.append(str(command.info.status))
            errors.append(np.linalg.norm(command.info.errors, axis=1).max())
            q = robot.integrate(q, command.dq * h + command.ddq * h * h / 2)
            dq = command.dq + command.ddq * h
    assert statuses[0] == "stopped" and tracker.period_source == "learned"
    assert max(errors) <= 1e-3 and errors[-1] <= 1e-5  # the tolerance; back on the end pose


class _SlowLearner(PeriodLearner):
    """The learner without its fast path: every step takes the window's median."""

    def commit(self, period):
        super().commit(period)
        self._steady = -1  # never >= len(intervals): the fast path is never taken


@pytest.mark.parametrize("seed", range(6))
def test_the_fast_path_proposes_what_the_median_rule_does(seed):
    """Jitter within and beyond the dead band, late steps, repeated times and rate changes."""
    rng = np.random.default_rng(seed)
    fast, slow, t = PeriodLearner(), _SlowLearner(), 0.0
    base, steady = 0.01, 0
    for k in range(600):
        if k % 150 == 149:
            base *= rng.choice([0.5, 0.75, 1.5, 2.0])  # the loop's rate changes
        kind = rng.uniform()
        dt = base * (1 + rng.uniform(-1, 1) * (0.3 * DEADBAND if kind < 0.7 else 2 * DEADBAND))
        if kind > 0.97:
            dt = 3 * base  # a late step
        if kind > 0.99:
            dt = 0.0  # a repeated time
        t += dt
        steady += fast.period is not None and fast._steady >= len(fast.intervals)
        a, b = fast.propose(t), slow.propose(t)
        assert a == b, (k, a, b)
        fast.commit(a or fast.period)
        slow.commit(b or slow.period)
        assert fast.period == slow.period
    assert steady > 100  # the fast path was open on many of the steps


@pytest.mark.filterwarnings("ignore::speedratio_pin.PerformanceWarning")
@pytest.mark.parametrize("servo", ["acceleration", "velocity"])
def test_without_a_period_the_first_step_does_not_jump(servo):
    """The UR5 singular start with Δq̇/h counted, in a loop of one's own without period=: the
    exact first step jumps the joints to 0.86 rad/s, which no period bounds (h unknown). It
    holds the measured velocity instead, and from the second step on, with the period
    learned, every jump is within a_max h (the start then ramps as with period=)."""
    from dataclasses import replace

    start = scenarios.singular_start("ur5")
    limits = replace(start.limits, count_jumps=True)
    tracker = start.tracker(period=None, servo=servo, limits=limits)
    h = 0.01
    commands = _loop(tracker, start, start.task.t_start + h * np.arange(40), servo)
    np.testing.assert_array_equal(commands[0].dq, np.zeros(start.robot.nv))
    a = tracker.limiter.acceleration
    for before, after in zip(commands, commands[1:]):
        reached = before.dq_hold if servo == "velocity" else before.dq + before.ddq * h
        assert np.all(np.abs(after.dq - reached) <= a * h * (1 + 1e-9)), (before.info, after.info)
    assert tracker.period == pytest.approx(h)
    assert max(np.linalg.norm(c.info.errors, axis=1).max() for c in commands) <= 1e-3
