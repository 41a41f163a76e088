"""The branch of Eqs. 32-33 that can be followed, by looking ahead along each (Sec. 2.5).

At an ordinary singularity λ̇ = ±sqrt(R̈·r_λλ / r_λλ·r_λλ) (Eq. 32): both signs give the same
arc length to third order (Eq. 34 cannot choose), but they leave into different joint motions,
and one of them may run into a joint's range end or a limit the other avoids (on the Panda,
one branch drives joint 4 into its upper limit, the other leaves the way a damped method does).
Moving through a singularity, the branch is the one the measured lead velocity is on (the
motion is continuous). Leaving one from rest, the tracker looks ahead: it runs a copy of
itself on each branch over the task (at most :data:`HORIZON` seconds) on an ideal servo, from
the measured state, and keeps

1. the branch whose run raises no error (a range end, a limit, a singularity it cannot pass),
2. then the one closer to the task's timing (the smaller delay at the horizon),
3. then the one with the smaller largest error; +1 on a tie.

A ``branch=`` the user gives is always taken as given (no look-ahead).
"""

from __future__ import annotations

import copy

import numpy as np

from ..exceptions import SpeedRatioError
from ..tolerances import RECOVERED_ERROR, REST_FRACTION, TINY
from .timed import Departure, timing_gap

__all__ = ["HORIZON", "leaving_branch", "look_ahead"]

#: The longest look-ahead along a branch [s].
HORIZON = 2.0


def look_ahead(tracker, t: float, q: np.ndarray, dq: np.ndarray) -> int:
    """The branch (+1 or -1) to leave the singular configuration on (module docstring).

    Args:
        tracker: the :class:`~.tracker.Tracker` at its singular step (it is not changed).
        t: the step's time [s].
        q: the configuration it starts from.
        dq: the velocity it starts from.
    """
    if not tracker.period:
        return 1
    runs = {sign: _rollout(_trial(tracker, sign), t, q, dq) for sign in (1, -1)}
    sign = min(runs, key=lambda sign: (*runs[sign][0], -sign))
    holds, ends = runs[sign][1]
    ramps = tracker.servo.holds_velocity and getattr(tracker.limiter, "count_jumps", False)
    if ramps and len(holds):  # the jump limit ramps the start: the timed holds' reference
        tracker._departure = Departure(t, float(tracker.period), np.array(holds), np.array(ends))
    return sign


def _trial(tracker, sign: int):
    """A copy of ``tracker`` on branch ``sign``: general path, no degradation.

    The robot and the task are copied too: the step in progress still reads the kinematic
    state in the robot's data and the task's cached derivatives.
    """
    memo = {id(tracker._fast): None}
    trial = copy.deepcopy(tracker, memo)
    trial.branch, trial.degrade, trial._fast = sign, False, None
    return trial


def _rollout(trial, t: float, q: np.ndarray, dq: np.ndarray):
    """((failed, delay at the end, largest error), (holds, ends)) of ``trial`` on an ideal servo.

    The held velocities (``dq_hold``) of its steps until one is neither slowed nor behind the
    task's timing by more than RECOVERED_ERROR (1e-5 m), and the configurations they end at
    (q ⊕ h dq_hold, where the polynomial ends too: the held velocity is its mean): the
    departure (:class:`~.timed.Departure`).
    """
    h, robot = float(trial.period), trial.robot
    end = min(trial.task.t_end, t + HORIZON)
    steps = max(int(np.ceil((end - t) / h)), 1)
    worst, delay, holds, ends, departing = 0.0, 0.0, [], [], True
    q, dq = np.array(q, dtype=float), np.array(dq, dtype=float)
    for k in range(steps):
        try:
            command = trial.general_step(t + k * h, q, dq)
        except SpeedRatioError:
            return (1.0, float(steps - k), np.inf), ([], [])  # failed: the earlier, the worse
        worst = max(worst, float(np.linalg.norm(command.info.errors, axis=1).max()))
        delay = command.info.delay
        behind = command.info.saturated or _behind(trial, t + k * h, command.info)
        departing = departing and (k == 0 or behind)
        if departing and command.dq_hold is not None:
            holds.append(command.dq_hold)
            ends.append(robot.integrate(q, command.dq_hold * h))
        jerk = command.dddq if command.dddq is not None else 0.0 * dq
        q = robot.integrate(q, command.dq * h + command.ddq * (h * h / 2) + jerk * (h**3 / 6))
        dq = command.dq + command.ddq * h + jerk * (h * h / 2)
    return (0.0, delay, worst), (holds, ends)


def _behind(trial, t: float, info) -> bool:
    """True when a point of ``info``'s step is more than RECOVERED_ERROR behind P(t)."""
    return timing_gap(trial.task, t, info.task_time) > RECOVERED_ERROR


def leaving_branch(tracker, t: float, q: np.ndarray, dq: np.ndarray, situation) -> int | str:
    """The branch at a singular step of ``tracker`` with ``branch="auto"``.

    Moving (faster than :data:`~speedratio_pin.tolerances.REST_FRACTION` of the speed the
    desired acceleration reaches in one period): "auto", the measured lead velocity's sign.
    From rest: :func:`look_ahead`'s, kept (``tracker._branch_choice``) while the arm is still
    at rest.
    """
    moving = float(np.abs(situation.state.jacobians @ dq).max())
    reached = float(np.abs(situation.desired[:, 2]).max()) * float(tracker.period or 0.0)
    if moving > REST_FRACTION * max(reached, TINY):  # moving: keep its branch
        tracker._branch_choice = None
        return "auto"
    if tracker._branch_choice is None:
        tracker._branch_choice = look_ahead(tracker, t, q, dq)
    return tracker._branch_choice
