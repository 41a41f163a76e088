"""The tracker: one feedback step from measured (q, q̇) to a joint command (paper Sec. 4).

:meth:`Tracker.plan` runs the stages, top to bottom, and commits nothing:

1. task clock τ(t) (:mod:`.clock`): the task time followed, behind t while limits slow it;
2. kinematics at q → errors e_i, ė_i against the desired motion timed by the clock;
3. feedback (:mod:`.feedback`): corrected Ṗ*, P̈*, P⃛*, the motion the command aims at;
4. local geometry of each point's corrected motion → speed ratios (Eq. 39) with the lead of
   the :class:`~.stages.LeadPolicy`;
5. the first :class:`~.stages.SingularityStrategy` that claims the step classifies and
   coordinates it (Sec. 2.5, App. C; :mod:`.strategies`);
6. its temporal branch: the leading joint's rates (Eqs. 20-22, or 32-33 at a singularity);
7. the :class:`~.stages.Limiter` (:mod:`.limits`): the clock slows, the path is kept.

:meth:`Tracker.command` then makes the joint command (Eqs. 23-25) and the servo's fields, and
commits the clock, the lead and the servo's memory; :meth:`Tracker.step` is both.

At a singularity Eqs. 32-33 give two branches, λ̇ = ±sqrt(...). Eq. 34 cannot choose between
them when λ̈ comes from Eq. 33 (both give the same arc length to third order), so the branch
is a documented rule instead: ``branch="auto"`` keeps the sign of the measured lead velocity,
+1 from rest; ``branch=+1`` or ``-1`` picks one.
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Sequence
from typing import NamedTuple, cast

import numpy as np

from ..exceptions import (
    JointRangeError,
    LimitsError,
    PerformanceWarning,
    SingularityError,
    StrategyChainError,
    TaskError,
)
from ..maths import series
from ..maths.geometry import PathGeometry, corrected_arcs
from ..method.coordination import Coordination, solve
from ..method.lead import (
    AutoLead,
    FixedLead,
    LeadSelector,
    check_dwell,
    lead_policy,
    misses,
    singular_motion_lead,
)
from ..method.reach import check_in_plane
from ..method.singular import Singularity, check_leavable
from ..method.temporal import checked_joint_derivatives, temporal_point
from ..model.joints import JointMap
from ..model.robot import KinematicState, Robot
from ..paths.task import Task
from ..tolerances import (
    MAX_DEVIATION,
    MAX_LAG,
    MAX_STALL,
    NEAR_SINGULAR_TOLERANCE,
    START_TOLERANCE,
    STOPPED_FRACTION,
)
from .branching import leaving_branch
from .clock import CATCH_UP, ClockState, TaskClock
from .commands import Command, Status, StepInfo, StepPlan
from .degraded import DAMPING, WARM, Recovery, acceleration_box, least_deviation
from .feedback import Feedback, Stability, default_gains
from .limits import Limits, TimeScaler
from .period import PeriodLearner
from .servo import Servo, UnseenCommands, end_velocity, held_velocity
from .settings import check_settings, positive
from .stages import LeadPolicy, Limiter, SingularityStrategy
from .strategies import DEFAULT_STRATEGIES, Ordinary, Situation, select
from .timed import Departure, reached_time, timed_hold, timing_gap, tube_box

__all__ = ["StepInfo", "Command", "StepPlan", "Tracker", "register_fast_step"]


class _Observation(NamedTuple):
    """Stages 1-3 of a step: the clock, the kinematics, the errors and the corrected motion."""

    q: np.ndarray
    dq: np.ndarray
    clock: ClockState
    base: np.ndarray
    desired: np.ndarray
    state: KinematicState
    errors: np.ndarray
    error_rates: np.ndarray
    aimed: np.ndarray
    corrected: np.ndarray

#: After a degraded step, the exact one takes over again when its clock runs at least this
#: fraction of the nominal rate (a stopped or crawling exact step would degrade again).
RESUME_RATE = 0.5
#: ``info.binding`` of a degraded step taken for a stopped or crawling exact step, and for one
#: that keeps the timing (``max_lag``).
_STALLED = "the exact step's clock stopped or crawling"
_KEEPING_TIME = "the exact step's clock lags more than max_lag: the timing kept"
_DEPARTING = "a singular departure: the held velocity nearest the timing (.timed)"
#: A departure goes on past its first lagging step (the second) only where the timed hold ends
#: the period at most this fraction of the exact run's error from the timing: elsewhere the lag
#: lies along the lost direction, where no hold helps, and the exact step is compiled.
DEPARTURE_GAIN = 0.8

#: The common step's compiled implementation, a callable ``factory(tracker)`` whose result has
#: ``.step(t, q, dq) -> Command | None`` (None: take the general path). The tracker does not
#: import it: the layer built on it registers itself (:func:`register_fast_step`), so that this
#: module never imports a higher one. None: every step takes :meth:`Tracker.general_step`.
_FAST_STEP: list = [None]


def register_fast_step(factory) -> None:
    """Make ``factory(tracker)`` the compiled common step of every Tracker built from now on.

    :mod:`speedratio_pin` registers :mod:`speedratio_pin.compiled`'s ``FastStep`` (imported
    when the first Tracker takes it); ``register_fast_step(None)`` turns it off.
    """
    _FAST_STEP[0] = factory


class Tracker:
    """Speed-ratio trajectory tracker with feedback, limits and time scaling (Sec. 4).

    Args:
        robot: the robot; its control points must match the task's.
        task: the timed rigid-body task.
        lead: leading joint, by index or name, "auto" (Sec. 2.6, :mod:`.lead`), or a
            :class:`~.stages.LeadPolicy`. A fixed lead that dwells warns or raises, as
            ``on_dwell`` says.
        order: 2 (second-order command, third-order coordination only at singular
            configurations: the paper's scheme) or 3 (third-order commands with jerk).
        kp, kv: feedback gains [1/s²], [1/s]; None (default) picks them from the period
            (:func:`.feedback.default_gains`: critically damped at rate/4).
        feedback: "reference" (default: the command aims at a reference that converges to
            the task at the gains' rate) or "paper" (Sec. 4's P̈* only); :mod:`.feedback`.
        limits: joint velocity, acceleration and position limits (:class:`Limits`; the URDF
            position range by default). They hold over every period: the task clock slows
            where the task is faster than they allow (``info.delay``).
        limiter: the :class:`~.stages.Limiter` stage; None: a :class:`TimeScaler` of
            ``limits`` (give one or the other).
        singularity_strategies: the :class:`~.stages.SingularityStrategy` chain, asked in
            order (:data:`~.strategies.DEFAULT_STRATEGIES` by default).
        branch: sign of λ̇ at a singularity (Eqs. 32-33): +1, -1, or "auto" (keep the sign of
            the measured lead velocity, +1 from rest).
        start_tolerance: largest position error accepted at the first step [m] (1 mm: encoder
            noise of 1e-5 rad on a 1 m arm gives about 1e-5 m).
        singular_tolerance: a configuration within about this many radians of a singular one
            takes the singular branch (Sec. 2.5), so encoder noise does not flip the class.
        temporal_point: the control point whose trajectory times the lead (Eqs. 20-22), or
            "auto": the fastest one along its path (a point on the screw axis never leads).
        switch_ratio: with ``lead="auto"``, the speed ratio that triggers a switch (Sec. 2.6).
        on_dwell: a dwell of a fixed lead: "warn" (a :class:`LeadDwellWarning`) or "raise".
        period: feedback period [s]; ``simulate`` sets it. None (default): learned from the
            times of the steps (:mod:`.period`; :meth:`step` says what the first step, which
            has no period yet, commands). It sets the default gains, the gain check, the limits
            over the period and the servo's targets.
        max_joint_rate: without velocity limits, a commanded |q̇| above this [rad/s] raises a
            :class:`SingularityError` (the path passes a singularity at speed).
        servo: the servo the command goes to (:mod:`.servo`): "acceleration" (the polynomial
            q̇, q̈ [, q⃛]), "velocity" (``cmd.dq_hold``) or "position" (``cmd.q_next``). It
            sets what the limits bound; every step gives all the fields.
        servo_time_constant: a position servo's first-order lag [s], so that ``q_next`` makes
            it land on the path; None: ``simulate`` takes its plant's, your loop 0 (ideal). At
            most the task's duration and 1000 periods (:func:`.servo.check_lag`).
        measurement_delay: the measurement is this many periods old; the tracker predicts the
            present state from its own last commands (exact on a servo that lands where it is
            sent, the first-order part of the error on a dynamic plant). None: ``simulate``
            takes its sensor's, your loop 0.
        compiled: take the compiled common step (:mod:`.compiled`, the same commands to
            1e-10) where it applies; False: always :meth:`general_step`.
        servo_balance: on a velocity servo or a lagging position servo, aim the samples so that
            the error inside each period is balanced, ±E/2 instead of 0 at the instants and E
            between them (:mod:`.servo`); False lands on the path at the instants.
        degrade: where no exact command fits the limits (a LimitsError, a SingularityError of
            the exact step, a clock stopped longer than ``max_stall``), command the least
            deviation within the limits (:mod:`.degraded`, ``info.status == "degraded"``) and
            return to exact tracking as soon as its command fits. False: raise instead.
        max_deviation: degraded steps that hold the error above this [m] for ``max_stall``
            seconds without bringing it down raise the exact step's error (no command within
            the limits follows the path there: out of reach, too fast). None: never.
        max_stall: the longest the task clock may stay stopped by a limit [s] before the tracker
            degrades instead of waiting (``info.status == "stopped"`` until then).
        max_lag: where keeping the path would leave a point more than this behind its timed
            position [m], keep the timing instead with the least-deviation step, if its steady
            deviation stays within it too (docs/design.md §14). None: always keep the path.
        lookahead: plan the task clock's timing ahead at the first step (:mod:`.lookahead`,
            TOPP-RA on the exact joint path; the ``[lookahead]`` extra): True, "auto" (when a
            velocity or acceleration limit is finite) or False (default: per-step scaling).

    Attributes:
        compiled_steps, general_steps: how many steps (:meth:`step`) the compiled step and the
            general path gave the command of, since construction.
        fallback_reasons: a :class:`collections.Counter` of why the general path took them
            (:data:`speedratio_pin.compiled.fast.GENERAL_PATH` lists the reasons). A reason
            that persists (a setting, the robot) is named once by a
            :class:`~speedratio_pin.exceptions.PerformanceWarning`.

    Raises:
        TaskError, OrderError, LeadJointError, ControlPointError, LimitsError, GainsError:
            bad settings, each naming the value and the valid choices.
    """

    def __init__(
        self,
        robot: Robot,
        task: Task,
        *,
        lead: int | str = "auto",
        order: int = 2,
        kp: float | None = None,
        kv: float | None = None,
        feedback: str = "reference",
        limits: Limits | None = None,
        limiter: Limiter | None = None,
        singularity_strategies: Sequence[SingularityStrategy] | None = None,
        branch: int | str = "auto",
        start_tolerance: float = START_TOLERANCE,
        singular_tolerance: float = NEAR_SINGULAR_TOLERANCE,
        temporal_point: int | str = "auto",
        switch_ratio: float = 2.0,
        on_dwell: str = "warn",
        period: float | None = None,
        max_joint_rate: float = 100.0,
        servo: str = "acceleration",
        servo_time_constant: float | None = None,
        servo_balance: bool = True,
        measurement_delay: int | None = None,
        compiled: bool = True,
        degrade: bool = True,
        max_deviation: float | None = MAX_DEVIATION,
        max_stall: float = MAX_STALL,
        max_lag: float | None = MAX_LAG,
        lookahead: bool | str = False,
    ):
        settings = check_settings(robot, task, locals())
        self._configure(robot, task, locals(), settings)
        self._hold = order
        self._period: float | None = None
        self.stability: Stability | None = None
        self._learner: PeriodLearner | None = PeriodLearner()
        if period is not None:
            self.period = period
        self.reset()
        self.compiled_steps = self.general_steps = 0
        self.fallback_reasons: Counter[str] = Counter()
        self._performance_warned = False
        self._no_fast = self._general_reason(compiled)
        self._fast = _FAST_STEP[0](self) if self._no_fast is None else None

    def _general_reason(self, compiled: bool) -> tuple[str, bool] | None:
        """(reason, persists) why no step of this tracker is compiled; None: they may be."""
        if not compiled:
            return "compiled=False", False
        if _FAST_STEP[0] is None:
            return "no compiled step registered", False
        own = [] if type(self.lead_policy) in (FixedLead, AutoLead) else ["lead policy"]
        if type(self.limiter) is not TimeScaler:
            own.append("limiter")
        if self.singularity_strategies != DEFAULT_STRATEGIES:
            own.append("singularity strategies")
        return (f"a stage of the user's own: {', '.join(own)}", True) if own else None

    def _configure(self, robot: Robot, task: Task, given: dict, settings: dict) -> None:
        """The stages from the checked settings: joints, servo, lead, feedback, limits, clock."""
        self.robot, self.task = robot, task
        robot.task_rank  # noqa: B018 (computed once, before the first step)
        self.joints = joints = JointMap(robot)
        self._names = joints.names
        self.order, self.branch, self.on_dwell = given["order"], given["branch"], given["on_dwell"]
        self.start_tolerance = settings["start_tolerance"]
        check_in_plane(robot, task, self.start_tolerance)
        self.singular_tolerance = settings["singular_tolerance"]
        self.max_joint_rate = settings["max_joint_rate"]
        self.temporal_point = given["temporal_point"]
        self.degrade, self.max_deviation = given["degrade"], settings["max_deviation"]
        self.max_lag = settings["max_lag"]
        self.recovery = Recovery(settings["max_stall"])
        self.lookahead = given["lookahead"]
        self.servo = Servo(given["servo"], given["servo_time_constant"], given["servo_balance"],
                           task.timing.duration)  # fmt: skip
        self.measurement_delay = settings["measurement_delay"]
        self.lead_policy: LeadPolicy = lead_policy(robot, given["lead"], given["switch_ratio"])
        self.auto_lead = isinstance(self.lead_policy, AutoLead)
        self.selector = getattr(self.lead_policy, "selector", LeadSelector(given["switch_ratio"]))
        strategies = given["singularity_strategies"]
        self.singularity_strategies = tuple(strategies or DEFAULT_STRATEGIES)
        self._gains = (settings["kp"], settings["kv"])
        self.feedback = Feedback(given["feedback"], *(g or 0.0 for g in self._gains))
        self.limits = given["limits"] or Limits()
        self.clock = TaskClock(task.t_start, task.t_end)
        self.limiter: Limiter = given["limiter"] or TimeScaler(
            self.limits, joints.names, joints.lower, joints.upper, max_rate=self.clock.max_rate
        )

    @property
    def kp(self) -> float:
        """Position gain [1/s²]."""
        return self.feedback.kp

    @property
    def kv(self) -> float:
        """Velocity gain [1/s]."""
        return self.feedback.kv

    @property
    def period(self) -> float | None:
        """Feedback period [s]; setting it picks default gains and checks the loop."""
        return self._period

    @period.setter
    def period(self, value: float | None) -> None:
        self.set_period(value)

    @property
    def period_source(self) -> str | None:
        """"given" (``period=``, :meth:`set_period`), "learned" (from the steps) or None."""
        if self._period is None:
            return None
        return "given" if self._learner is None else "learned"

    def set_period(self, value: float | None, hold: int | None = None) -> None:
        """Set the feedback period [s] (and the servo's hold order); check the gains.

        None: learn it from the times of the next steps (:mod:`.period`); the one learned so
        far is dropped.

        Raises:
            LimitsError: a period that is not a positive number (TaskError: too short for the
                position servo's lag, :func:`.servo.check_lag`).
            GainsError: gains that make the error loop unstable at this period.
        """
        self._apply_period(value, hold)
        self._learner = PeriodLearner() if value is None else None

    def _apply_period(self, value: float | None, hold: int | None = None) -> None:
        """:meth:`set_period`'s work, for a period given or learned."""
        if value is None:
            self._period = self.limiter.period = None
            return
        period = positive("period", value, LimitsError)
        self.servo.check_period(period)
        self._hold = hold or self._hold
        if self._gains[0] is None or self._gains[1] is None:
            kp, kv = default_gains(period)
            law = self.feedback.law
            kp = kp if self._gains[0] is None else self._gains[0]
            self.feedback = Feedback(law, kp, kv if self._gains[1] is None else self._gains[1])
        self.stability = self._loop_stability(period)
        self.clock.catch_up = min(max(self.feedback.decay_rate, CATCH_UP), 1.0 / period)
        self._period = self.limiter.period = period
        self.limiter.for_servo(self.servo.speed_factor(period), self.servo.holds_velocity,
                               self.servo.setpoint_lead(period))  # fmt: skip

    def _loop_stability(self, period: float) -> Stability:
        """The error loop at ``period`` (docs/design.md §7); a GainsError when unstable."""
        return self.feedback.for_period(period, self._hold)

    def reset(self) -> None:
        """Forget the run: the next step checks the start pose again (and picks the lead)."""
        self._started = False
        self._last_rate: float | None = None
        self.lead = self.lead_policy.fixed
        self._last_hold: np.ndarray | None = None
        self._aim = np.zeros((self.robot.num_points, 3))  # the samples aim at P + this
        self._unseen = UnseenCommands(self.robot, self.measurement_delay or 0)
        self.clock.reset()
        self.recovery.reset()
        self._branch_choice: int | None = None
        self._keeping_time = False  # degraded steps that keep the timing (max_lag)
        self._departure: Departure | None = None  # a singular departure's timed holds (.timed)
        self.clock.plan = None
        if self._learner is not None:
            self._learner.forget_time()

    def step(self, t: float, q, dq) -> Command:
        """Joint command at time t from the measured configuration q and velocity dq.

        The compiled step, else the general path (``compiled_steps``, ... count which ran).

        **Without** ``period=`` the period is learned from the times of the steps (:mod:`.period`:
        the second step's interval, then the median of the last 8, a change of the loop's rate
        by more than 20 % followed within 3 steps). The first step has one time and no period:
        it commands the h → 0 limit of the servo's targets, a hold where nothing moves yet:
        ``q_next = q`` (a position servo stays where it is), ``dq_hold`` = the commanded q̇ at t
        (a velocity servo, 0 from rest); the acceleration servo's q̇, q̈ do not depend on h.
        Its feedback is the gains given, or none with default gains (the start is on the path);
        only the instant's limits are checked, and with jumps counted no joint may jump (Δq̇/h
        is unbounded as h → 0): a start that needs a jump holds the measured velocity. The
        second step sets the period first: the default gains, the gain check (``GainsError``
        before any command), the limits over the period and the compiled step, as ``simulate``.

        Raises:
            StateError: q or dq of the wrong shape or not finite.
            TaskError: the first step is off the path by more than ``start_tolerance``; no
                period after the first step (steps at the same time only).
            GainsError: the gains make the error loop unstable at the period learned.
            TimeDomainError: t before the task's start, or before the last step.
            LimitsError: no command follows the path within the limits, even with the task
                clock stopped (:class:`JointRangeError`: the path leaves a joint's range).
            SingularityError: a singularity the method cannot pass (App. C for three points),
                or a non-finite command.
            LeadJointError: a fixed lead dwells and ``on_dwell="raise"``.
        """
        learner = self._learner
        if learner is not None:  # no period given: learn it from t (GainsError before any step)
            period = learner.propose(t)
            if period is not None:
                self._apply_period(period)
        fast = self._fast
        if fast is not None and not self.recovery.degrading and not self._departing(t):
            command = fast.step(t, q, dq)  # the common step, compiled; None: general path
            if command is not None:
                self.compiled_steps += 1
                command = self._recovering(t, command) if self.recovery.episode else command
            reason = fast.declined, fast.declined_persists
        else:
            command, reason = None, self._no_fast or (self._episode_reason(), False)
        if command is None:
            command = self.general_step(t, q, dq)
            self._count_general(*reason)
        if learner is not None:
            learner.commit(self._period)
        return command

    def _episode_reason(self) -> str:
        """Why a tracker with a compiled step takes the general path for this step."""
        return "degraded episode" if self.recovery.degrading else "singular departure"

    def _recovering(self, t: float, command: Command) -> Command:
        """A compiled exact step inside an episode: the general path's bookkeeping and status.

        As :meth:`command` and :meth:`_exact_status` leave them for an exact step that is not
        stopped (a compiled step never is: the kernel leaves steps near a limit to the general
        path): the stall forgotten, and "recovering" until the error and the delay are back.
        """
        self.recovery.stalled(t, False)
        info = command.info
        error = float(np.linalg.norm(info.errors, axis=1).max())
        if self.recovery.recovered(error, info.delay, self._period):
            return command
        materialize = getattr(info, "materialize", None)  # a compiled step's lazy info
        plain = materialize() if materialize is not None else info
        return command._replace(info=plain._replace(status=Status.RECOVERING))

    def _count_general(self, reason: str, persists: bool) -> None:
        """Count a general step by its reason; name a persistent one once (PerformanceWarning)."""
        self.general_steps += 1
        self.fallback_reasons[reason] += 1
        if persists and not self._performance_warned:
            self._performance_warned = True
            warnings.warn(
                f"this Tracker's steps take the general path, tens of times slower than the "
                f"compiled step, for a reason that persists: {reason} (the reasons and why: "
                "speedratio_pin.compiled.fast.GENERAL_PATH; tracker.fallback_reasons counts them)",
                PerformanceWarning,
                stacklevel=3,
            )

    def general_step(self, t: float, q, dq) -> Command:
        """:meth:`step` by the general path only (the compiled one gives the same commands).

        The exact step (:meth:`plan`, :meth:`command`); where it has no command within the
        limits, or its clock has been stopped longer than ``max_stall``, the least-deviation
        step (:meth:`degraded_step`) when ``degrade`` is on. After a degraded step the exact one
        takes over again once its command fits the limits with the clock at least
        :data:`RESUME_RATE` of its nominal rate: a crawling exact step at a singularity would
        stop the clock again. Where a time-scaled exact step lags ``max_lag`` behind the timing
        (:meth:`_lagging`), the least-deviation step keeps the timing instead if its steady
        deviation stays within ``max_lag``, and goes on until the exact step is no longer
        time-scaled. A :class:`JointRangeError` (the path pushes a joint stopped at its range
        end) is raised: no method follows it there.
        """
        try:
            plan = self.plan(t, q, dq)
            if self._departing(t):
                command = self._timed(t, q, dq, plan)
                if command is not None:
                    return command
            stopped = plan.scaling.saturated and plan.scaling.clock_rate <= STOPPED_FRACTION
            stalled = self.recovery.stalled(t, stopped)
            slow = plan.scaling.clock_rate < RESUME_RATE * plan.clock.rate
            exact = (plan.coordination, plan.nominal_rates)
            if (stalled or self.recovery.degrading and slow) and self._can_degrade():
                # a degraded episode ends with an exact command that fits at RESUME_RATE
                return self.degraded_step(t, q, dq, exact=exact)
            keeping = self._keeping_time and plan.scaling.saturated
            if (keeping or self._lagging(plan)) and self._can_degrade():
                command = self._degraded(t, q, dq, None, exact, self.max_lag)
                if command is not None:
                    self._keeping_time = True
                    return command
            self._keeping_time = False
            return self.command(plan)
        except (JointRangeError, StrategyChainError):
            raise  # the path pushes a joint into its range end; a chain that claims nothing
        except (LimitsError, SingularityError) as cause:
            if isinstance(cause, LimitsError) and self._departing(t):
                command = self._timed(t, q, dq)
                if command is not None:
                    return command
            if self._can_degrade():
                return self.degraded_step(t, q, dq, cause, getattr(cause, "exact", None))
            if self._period is None and not self._started:
                return self._hold_first(t, q, dq, cause)  # the next step knows the period
            raise

    def _lagging(self, plan: StepPlan) -> bool:
        """True when the time-scaled ``plan`` leaves a point ``max_lag`` behind its timing."""
        scaling = plan.scaling
        return scaling.saturated and self.lags(plan.t, plan.clock.time, scaling.clock_rate)

    def _departing(self, t: float) -> bool:
        """True within a singular departure's timed holds (:mod:`.timed`, ``max_lag`` given)."""
        return (self._departure is not None and self._departure.covers(t)
                and self.max_lag is not None and self._can_degrade())  # fmt: skip

    def lags(self, t: float, time: float, rate: float) -> bool:
        """True when a time-scaled step (clock at τ = ``time``, rate ν) leaves a point behind.

        Behind: further than ``max_lag`` at the clock's next time τ + ν h from where the timing
        puts it, P(t + h) (both within the task's end). Only the package's time scaler's
        slowing counts: a :class:`~.stages.Limiter` of one's own decides the timing itself.
        The compiled step asks it too.
        """
        if self.max_lag is None or not self._period:
            return False
        if type(self.limiter) is not TimeScaler:  # a limiter of one's own times the task itself
            return False
        task, h = self.task, self._period
        timed = min(t + h, task.t_end)
        kept = min(time + rate * h, task.t_end)
        return kept < timed and timing_gap(task, timed, kept) > self.max_lag

    def _hold_first(self, t: float, q, dq, cause: Exception) -> Command:
        """Hold the measured velocity at the first step of a tracker that knows no period yet.

        The exact step needs one there (Eq. 32's cubic case, a velocity jump Δq̇/h counted) or
        has no command, and degrading needs one too; the next step, with the period learned,
        leaves (or degrades, or raises). The command is q̇ = the measured velocity, q̈ = 0:
        no jump (still from rest). The clock is committed at rate 0, the start is not (it is
        checked again).
        """
        seen = self.observe(t, q, dq)
        self.clock.commit(t, seen.clock, 0.0, 0.0)
        zero = np.zeros(self.robot.nv)
        held = np.array(seen.dq, dtype=float)
        lead = self.lead if self.lead is not None else 0
        info = StepInfo(
            lead, Singularity.NONSINGULAR, False, seen.errors, seen.error_rates, None,
            np.zeros(0), True, 0, False, seen.clock.time, seen.clock.delay, 0.0,
            str(cause)[:120], Status.STOPPED,
        )  # fmt: skip
        return self._servo_command(seen.q, np.array([held, zero, zero])[: self.order], info,
                                   seen.clock.time, 0.0)  # fmt: skip

    def _can_degrade(self) -> bool:
        return bool(self.degrade and self._period and hasattr(self.limiter, "velocity_bounds"))

    def observe(self, t: float, q, dq) -> _Observation:
        """Stages 1-3 (the clock, kinematics and errors, feedback); commits nothing.

        Raises:
            As :meth:`step`: the state, the time, the start off the path, no period.
        """
        robot = self.robot
        q, dq = self._unseen.predict(robot.check_configuration(q), robot.check_velocity(dq))
        if self._period is None and self._started and (
            None in self._gains or self.servo.holds_velocity
        ):  # the first step goes without (Tracker.step); then the period is learned or given
            raise TaskError(
                "no feedback period after the first step: give period=..., or call step() at "
                "increasing times (it learns the period from them); the default gains and a "
                "velocity or position servo's command need it"
            )
        if not self._started and self.lookahead and self.clock.plan is None:
            self._plan_timing(q, dq)
        clock = self.clock.at(t)  # 1. the task clock
        base = self.task.time_derivatives(clock.time, 3)  # d^k P / dτ^k
        desired = series.timed(base, clock.rate, clock.acceleration)
        state = robot.state(q)  # 2. kinematics and errors
        errors = state.positions - desired[:, 0]
        if not self._started:
            self._check_on_path(t, errors)
        error_rates = state.jacobians @ dq - desired[:, 1]
        aimed = errors - self._aim
        corrected = self.feedback.correct(desired, aimed, error_rates)  # 3. feedback
        return _Observation(q, dq, clock, base, desired, state, errors, error_rates, aimed,
                            corrected)  # fmt: skip

    def _plan_timing(self, q, dq) -> None:
        """The look-ahead's timing plan on the clock (:func:`.lookahead.attach_plan`)."""
        from .lookahead import attach_plan, wants_plan

        if self.lookahead is True or wants_plan(self):
            attach_plan(self, q, dq)

    def plan(self, t: float, q, dq) -> StepPlan:
        """The stage results of the exact step at time t (module docstring); commits nothing.

        Raises:
            As :meth:`step`, but for the joint command's own check (:meth:`command`).
        """
        robot = self.robot
        seen = self.observe(t, q, dq)
        q, dq, clock, base, state = seen.q, seen.dq, seen.clock, seen.base, seen.state
        if not self._started:
            check_leavable(robot, state, self.task.time_derivatives(clock.time, 3), t)
        aimed, corrected, desired = seen.aimed, seen.corrected, seen.desired
        arcs = corrected_arcs(self.task, clock.time, corrected, desired)  # 4. geometry, ratios
        settings = (self.order, self._period, self.singular_tolerance, self.branch)
        situation = Situation(robot, state, arcs, corrected, desired, dq,
                              self._solve(state, arcs, corrected), settings)  # fmt: skip
        strategy = select(self.singularity_strategies, situation)  # 5. class, coordination
        coordination = strategy.coordinate(situation)
        if self.branch == "auto" and isinstance(strategy, Ordinary):
            situation.branch = leaving_branch(self, t, q, dq, situation)
        else:
            self._branch_choice = None
        point = temporal_point(coordination, self.temporal_point)  # 6. the temporal branch
        rates_at = self._rates_function(
            strategy, situation, coordination.curve[:, point], base[point], aimed[point],
            state.jacobians[point] @ dq, clock.rate,
        )  # fmt: skip
        rates = rates_at(clock.rate, clock.acceleration)
        dwell = self._check_dwell(t, coordination, strategy, rates)
        servo_dq = self._last_hold if self._last_hold is not None else dq
        try:
            scaling = self.limiter.apply(  # 7. the limits
                coordination.n, rates_at, clock[1:3], self.joints.positions(q), servo_dq, rates
            )
        except LimitsError as exc:  # the exact motion the limits refused, for degraded_step
            exc.exact = (coordination, rates)  # type: ignore[attr-defined]
            raise
        return StepPlan(t, q, dq, clock, base, seen.errors, seen.error_rates, coordination,
                        strategy, point, rates, scaling, dwell)  # fmt: skip

    def degraded_step(self, t: float, q, dq, cause: Exception | None = None,
                      exact: tuple | None = None) -> Command:  # fmt: skip
        """The least-deviation command within the limits (:mod:`.degraded`); commits it.

        ``exact``: (coordination, lead rates) of the exact step the limits refused, when there
        is one: the command is warm-started from it (its end-of-period velocity).

        Raises:
            LimitsError: as :meth:`_degraded`.
        """
        return cast(Command, self._degraded(t, q, dq, cause, exact, None))

    def _degraded(self, t: float, q, dq, cause: Exception | None, exact: tuple | None,
                  within: float | None) -> Command | None:  # fmt: skip
        """:meth:`degraded_step`, or None (nothing committed) where ``within`` is given.

        None when the step's steady deviation is above ``within``: its residual acceleration a
        over ω², what a persistent a leaves under the critically damped correction.

        Raises:
            LimitsError: degraded steps held the error above ``max_deviation`` for
                ``max_stall`` without bringing it down (chained from ``cause``): no command
                within the limits follows the path there.
        """
        seen = self.observe(t, q, dq)
        h = float(self._period or 0.0)
        start, box, omega, target, error_rates = self._degraded_problem(seen, h)
        holds = self.servo.holds_velocity
        warm = None
        if exact is not None:
            coordination, rates = exact
            joint = checked_joint_derivatives(coordination.n[: len(rates)], rates, t, np.inf)
            warm = (held_velocity(joint, h) if holds else joint[0] + joint[1] * h) - start
            warm = warm / h  # towards its velocity at t + h (its held one)
        step = least_deviation(
            seen.state, start, target, seen.errors, error_rates, seen.desired[:, 2], box,
            2 * omega, h, warm, DAMPING if self._keeping_time or within is not None else WARM,
            holds,
        )  # fmt: skip
        if within is not None and float(step.residual.max()) > within * omega**2:
            return None
        self._check_diverging(t, seen, cause)
        # a held velocity start + q̈ h: the polynomial from start + q̈ h/2 (a jump within the
        # jump share) at q̈, whose mean it is
        first = start + step.ddq * (h / 2) if holds else start
        joint = np.array([first, step.ddq, np.zeros_like(start)])[: self.order]
        if not np.all(np.isfinite(joint)):
            raise SingularityError(f"non-finite degraded command at t = {t}", t) from cause
        self._started, self._last_rate = True, None
        self.recovery.degraded()
        self.clock.commit(t, seen.clock, seen.clock.rate, seen.clock.acceleration)
        lead = self.lead if self.lead is not None else int(np.argmax(np.abs(step.ddq)))
        info = StepInfo(
            lead, Singularity.NONSINGULAR, False, seen.errors, seen.error_rates, None,
            np.zeros(0), True, 0, False, seen.clock.time, seen.clock.delay, seen.clock.rate,
            str(cause or (_KEEPING_TIME if within is not None else _STALLED))[:120],
            Status.DEGRADED, float(step.deviation.max()),
        )  # fmt: skip
        return self._servo_command(seen.q, joint, info, seen.clock.time, seen.clock.rate)

    def _check_diverging(self, t: float, seen, cause: Exception | None) -> None:
        """The :class:`LimitsError` of :meth:`degraded_step` once the error stays up."""
        now = float(np.linalg.norm(seen.errors, axis=1).max())
        if self.recovery.diverging(t, now, self.max_deviation):
            raise LimitsError(
                f"no command within the limits brings the error back at t = {t:.4g} s: it "
                f"stayed above max_deviation ({self.max_deviation:g} m) for "
                f"{self.recovery.max_stall:g} s, {now:.3g} m now (the path is out of reach or "
                f"faster than the limits allow there); the exact step: {cause}",
                now,
            ) from cause

    def _degraded_problem(self, seen, h: float):
        """(start velocity, acceleration box, ω, target P̈*, ė) of a degraded step (§14).

        The servo's held velocity (no jump), the time scaler's box per joint (and |q̇| below
        ``max_joint_rate`` at the period's end), the critically damped rate ω = min(k_e,
        1/(4h)) (k_v h <= 1/2) and P̈* = P̈ - 2ω ė - ω² e, with ė = J q̇_start - Ṗ: the
        points' rate at the velocity the step starts from. On a servo that holds a velocity
        that is the held one, not the measured: a lagging position servo's joints end each
        period at (h/T) e^(-h/T) / (1 - e^(-h/T)) of their mean speed (0.77 at T = 2h), and
        a measured ė that low pushed every degraded step ahead, 8 mm off on lamina-ramped.
        """
        start = self._last_hold if self._last_hold is not None else seen.dq
        box = self._acceleration_box(seen.q, start, h)
        omega = min(self.feedback.decay_rate, 0.25 / h)
        error_rates = seen.state.jacobians @ start - seen.desired[:, 1]
        target = seen.desired[:, 2] - 2 * omega * error_rates - omega**2 * seen.errors
        return start, box, omega, target, error_rates

    def _acceleration_box(self, q, start: np.ndarray, h: float):
        """(lo, hi) of q̈ from the velocity ``start`` (:func:`.degraded.acceleration_box`).

        Also |q̇| below ``max_joint_rate`` at the period's end (without velocity limits too).
        """
        low, high = acceleration_box(self.limiter, self.joints.positions(q), start, h,
                                     self.servo.holds_velocity)  # fmt: skip
        rate = self.max_joint_rate
        return np.maximum(low, (-rate - start) / h), np.minimum(high, (rate - start) / h)

    def _timed(self, t: float, q, dq, plan: StepPlan | None = None) -> Command | None:
        """The timed hold of a singular departure's step (:mod:`.timed`), or None.

        None where it would leave a point further than ``max_lag`` from its timed position, and
        (ending the departure) where its second step gains too little (:data:`DEPARTURE_GAIN`).
        ``plan``: the exact step (None where the limits refused it). It commits the clock at
        the task time the points reach (:func:`.timed.reached_time`), and an episode the
        exact steps recover from once the departure's steps are over.
        """
        h, departure = float(self._period or 0.0), cast(Departure, self._departure)
        seen = plan if plan is not None else self.observe(t, q, dq)
        start = self._last_hold if self._last_hold is not None else seen.dq
        low, high = self._acceleration_box(seen.q, start, h)
        k = departure.step_of(t)
        box = tube_box(self.robot, seen.q, departure.ends[k], (start + low * h, start + high * h),
                       h)  # fmt: skip
        hold = timed_hold(self.robot, self.task, seen.q, t, h, departure.holds[k], box)
        worst = float(hold.errors.max())
        if k == 1 and not worst <= DEPARTURE_GAIN * float(hold.reference_errors.max()):
            self._departure = None  # the lag lies along the lost direction: exact steps from here
            return None
        if not worst <= cast(float, self.max_lag) or not np.all(np.isfinite(hold.velocity)):
            return None  # (NaN fails the first test too): the exact or degraded step instead
        ddq = (hold.velocity - start) / h
        joint = np.array([start + ddq * (h / 2), ddq, np.zeros_like(ddq)])[: self.order]
        self._started, self._last_rate = True, None
        self._point = plan.point if plan is not None else getattr(self, "_point", 0)
        self.recovery.departed()
        reached = reached_time(self.task, hold.positions, seen.clock.time,
                               min(t + h, self.task.t_end))  # fmt: skip
        self.clock.commit(t, seen.clock._replace(time=reached - h), 1.0, 0.0)  # τ(t + h)
        lead = plan.coordination.lead if plan is not None else self.lead
        lead = int(np.argmax(np.abs(ddq))) if lead is None else lead
        info = StepInfo(
            lead, Singularity.NONSINGULAR, False, seen.errors, seen.error_rates, None,
            np.zeros(0), True, 0 if plan is None else plan.point, False, seen.clock.time,
            seen.clock.delay, 1.0, _DEPARTING, Status.DEGRADED, worst,
        )  # fmt: skip
        return self._servo_command(seen.q, joint, info, seen.clock.time, 1.0)

    def command(self, plan: StepPlan) -> Command:
        """The joint command of ``plan`` (Eqs. 23-25); commits the clock, lead and servo state.

        Raises:
            SingularityError: a non-finite command, or |q̇| above ``max_joint_rate`` without
                velocity limits (the path passes a singularity at speed).
        """
        coordination, scaling, t = plan.coordination, plan.scaling, plan.t
        joint = self._joint_command(t, coordination, scaling.rates)  # 8. the joint command
        self._started, self.lead, self._point = True, coordination.lead, plan.point
        self.recovery.degraded(False)
        self._last_rate = float(plan.nominal_rates[0])
        self._advance_clock(t, plan.clock, scaling, coordination, plan.base[plan.point])
        singularity = plan.strategy.singularity
        singular = singularity != Singularity.NONSINGULAR
        info = StepInfo(
            coordination.lead, singularity, singular, plan.errors, plan.error_rates,
            coordination, scaling.rates, scaling.saturated, plan.point, plan.dwell,
            plan.clock.time, plan.clock.delay, scaling.clock_rate, scaling.binding,
            self._exact_status(plan, singular),
        )  # fmt: skip
        return self._servo_command(plan.q, joint, info, plan.clock.time, scaling.clock_rate)

    def _exact_status(self, plan: StepPlan, singular: bool) -> Status:
        """The :class:`Status` of an exact step."""
        scaling = plan.scaling
        if scaling.saturated and scaling.clock_rate <= STOPPED_FRACTION:
            return Status.STOPPED
        error = float(np.linalg.norm(plan.errors, axis=1).max())
        if self.recovery.episode and not self.recovery.recovered(
            error, plan.clock.delay, self._period
        ):
            return Status.RECOVERING
        if singular:
            return Status.SINGULAR
        return Status.TIME_SCALED if scaling.saturated else Status.EXACT

    def _servo_command(self, q, joint, info: StepInfo, time: float, rate: float) -> Command:
        """The command with the servo's fields; remember it for the delay and the aim."""
        jerk = joint[2] if self.order == 3 else None
        h, servo = self._period, self.servo
        if h is None and servo.holds_velocity:  # the first step without a period: h → 0
            self._last_hold = dq_hold = np.array(joint[0], dtype=float)
            return Command(joint[0], joint[1], jerk, info, np.array(q, dtype=float), dq_hold)
        q_next, dq_hold = servo.targets(self.robot, q, (joint[0], joint[1], jerk), h)
        if h is not None and dq_hold is not None:
            self.remember_unseen(joint, dq_hold)
        if servo.holds_velocity:
            self._last_hold = dq_hold
            self._aim = servo.aim(self.robot, self.task, q, dq_hold, info.errors, self._aim, h,
                                  time, rate)  # fmt: skip
        return Command(joint[0], joint[1], jerk, info, q_next, dq_hold)

    def remember_unseen(self, joint, dq_hold: np.ndarray) -> None:
        """Keep a command for a delayed measurement's prediction (``measurement_delay``).

        Its step over the period, dq_hold h, and the velocity it ends at: the held one on a
        velocity or position servo, the polynomial's end on the acceleration servo. The
        general and the compiled step both call this (``compiled/fast.py``).
        """
        h, servo = self._period, self.servo
        if h is None:  # nothing to predict from without a period (the first step)
            return
        self._unseen.remember(dq_hold * h, dq_hold if servo.holds_velocity else
                              end_velocity(joint, h, self.order))  # fmt: skip

    def _rates_function(self, strategy, situation, curve, base, error, velocity, nominal_rate):
        """(ν, α) ↦ λ̇, λ̈ (, λ⃛) of the temporal point for the task timed by the clock.

        ``curve``: (order, 3) d^k r/dλ^k of the point; ``base``: (4, 3) its P and τ-derivatives
        in task time; ``error``, ``velocity``: its e and measured ṙ. The strategy's temporal
        branch gives the rates.
        """
        base, error, dq = base[None], error[None], situation.dq

        def rates_at(rate: float, acceleration: float) -> np.ndarray:
            timed = series.timed(base, rate, acceleration)
            own = self.feedback.correct(timed, error, velocity - timed[:, 1])
            try:
                return strategy.lead_rates(curve, own[0, 1:], dq, situation)
            except SingularityError:
                if rate < nominal_rate:  # a slowed clock at a singular rest pose: hold still
                    return np.zeros(self.order)
                raise

        return rates_at

    def _advance_clock(self, t, clock, scaling, coordination, base) -> None:
        """Commit the clock: nominal, or, when a limit bound, by the progress commanded."""
        if not scaling.saturated or not self._period:
            self.clock.commit(t, clock, scaling.clock_rate, scaling.clock_acceleration)
            return
        curve = coordination.curve[: len(scaling.rates), self._point]  # d^k r / dλ^k
        self.clock.commit_progress(t, clock, scaling.rates, curve, base, self._period)

    def _joint_command(self, t: float, coordination: Coordination, rates) -> np.ndarray:
        """q̇, q̈ (, q⃛) from the ratios and the limited lead rates (Eqs. 23-25)."""
        ratios = coordination.n[: self.order]
        if len(ratios) < self.order:  # App. C gives two orders; the third is left at zero
            ratios = np.vstack([ratios, np.zeros((self.order - len(ratios), self.robot.nv))])
        return checked_joint_derivatives(ratios, rates, t, self.max_joint_rate)

    def _check_dwell(self, t, coordination, strategy, rates) -> bool:
        """A fixed lead's dwell on a regular step (Sec. 2.6): warn or raise (``on_dwell``)."""
        if not self.lead_policy.checks_dwell or strategy.singularity != Singularity.NONSINGULAR:
            return False
        return check_dwell(
            coordination, self._names, t, rates[0], self._last_rate, self.on_dwell
        )

    def _check_on_path(self, t: float, errors: np.ndarray) -> None:
        """The start pose is on the path (the start's class is :meth:`plan`'s to check)."""
        worst = float(np.max(np.linalg.norm(errors, axis=1)))
        if not worst <= self.start_tolerance:  # NaN fails too
            raise TaskError(
                f"start pose is {worst:.3g} m off the desired path at t = {t} (tolerance "
                f"{self.start_tolerance:g} m): move the robot onto the path first",
                worst,
            )

    def _solve(self, state, arcs, corrected) -> Coordination:
        """Speed ratios with the policy's lead, switched when it proposes another (Sec. 2.6).

        An automatic lead that the singular motion does not move (the least-squares solution of
        Eq. 39 then misses: J' rank-deficient and the lead's entry of null J' zero, e.g. the
        elbow at a UR5 wrist singularity) is switched to the joint that moves most in it: with
        it leading, u_1 = 0 solves Eq. 39 exactly (Sec. 2.5).
        """
        lead = self.lead
        if lead is None:
            geometries = [PathGeometry(p[0], a) for p, a in zip(corrected, arcs)]
            lead = self.lead_policy.initial(state, geometries)
        coordination = solve(state, arcs, lead, self.order)
        better = self.lead_policy.switch(coordination)
        if self.auto_lead and misses(coordination, state):
            better = singular_motion_lead(state, self.singular_tolerance, lead)
        if better is not None and better != lead:
            switched = solve(state, arcs, better, self.order)
            if not misses(switched, state) or switched.residual[0] < coordination.residual[0]:
                coordination = switched
        return coordination

