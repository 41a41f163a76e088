"""The compiled hot path as a hook: :class:`FastStep` and :class:`CompiledTracker` (issue 14).

``FastStep(tracker).step(t, q, dq)`` returns the same
:class:`~speedratio_pin.control.commands.Command` as ``tracker.step`` on the common path, with
the same side effects (the task clock's commit, ``_last_rate``, ``_point``), or None when the
step needs the general path: the first step (start check), a singular or near-singular
configuration, a lead switch, a dwell, a limit that stops the clock (or a time-scaled step the
tracker would degrade from), the final hold, an ill-conditioned 𝕁, a value near any threshold
the general path decides by, or input the general path would refuse (it then raises its typed
error). One Pinocchio call, ``computeJointJacobians`` on a private ``Data``, feeds the kernel of
:mod:`.kernels`; the task is evaluated in the kernel for a helix, circle or line at a fixed
orientation with polynomial timing, and by ``Task.time_derivatives`` otherwise.

:meth:`Tracker.step` takes it first (``Tracker(compiled=True)``, the default) and falls back
on :meth:`Tracker.general_step`. Settings changed in place on the tracker are noticed and read
again at the next step: every step compares one tuple of what the kernel's parameters and the
path's eligibility are built from (:func:`.parameters.settings`: also the start, the period,
the servo, the measurement delay, the feedback law) with the last one that was admitted.
:class:`CompiledTracker` only adds the choice of plain ``info`` tuples.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..control.commands import Command, Status, StepInfo
from ..control.feedback import Feedback
from ..control.limits import binding_name
from ..control.tracker import Tracker
from . import kernels
from .angles import AngleMap
from .kernels import IP, SC, ST, STATUS
from .lazy import LazyStepInfo as _LAZY_INFO
from .parameters import PARAMETERS, float_parameters, integer_parameters, settings, unsupported
from .servo_terms import ServoMemory

__all__ = ["FastStep", "CompiledTracker", "GENERAL_PATH", "PERSISTENT",
           "unsupported"]  # fmt: skip

_KERNEL_WHY = (
    "the kernel leaves this step to the general path (a value near a threshold the general "
    "path decides by, or a case it does not compute); the next step may be compiled again"
)

#: What stays on the general path, and why, in one place: reason → (persists, why). The
#: tracker's ``fallback_reasons`` counts each step the general path took by its reason (a key
#: here, or "key: detail"); ``persists``: the reason holds for every step of the tracker (a
#: setting, the robot), and a :class:`~speedratio_pin.exceptions.PerformanceWarning` names it
#: once per tracker. Kernel status names (:data:`.layout.STATUS`) are per-step reasons.
GENERAL_PATH: dict[str, tuple[bool, str]] = {
    **{name: (False, _KERNEL_WHY) for name in STATUS[1:]},
    "first step": (False, "the start checks (the pose on the path, leavable), the first lead, "
                   "a look-ahead plan: once per run, after reset() too"),
    "no period": (False, "no period known yet (period= not given, not learned from the steps: "
                  "Tracker.step learns it at the second step)"),
    "unsupported": (True, "what the kernel cannot express (parameters.unsupported): multi-DOF "
                    "or mimic joints, joints off the points' chain, an "
                    "order other than 2 or 3"),
    "a stage of the user's own": (True, "a LeadPolicy, Limiter or SingularityStrategy chain "
                                  "other than the package's: Python code the kernel cannot run"),
    "compiled=False": (False, "the user asked for the general path (no warning)"),
    "no compiled step registered": (False, "register_fast_step(None): the user turned it off"),
    "degraded episode": (False, "a degraded step (Tracker.degraded_step, BVLS in scipy) and the "
                         "first exact step after it; the recovering exact steps that follow "
                         "are compiled"),
    "singular departure": (False, "a singular departure's timed holds (control/timed.py: "
                           "scipy's bounded least squares on the forward kinematics), on a "
                           "servo that holds a velocity, while a rest start ramps"),
    "input types": (False, "t not a float, q or dq not float64 arrays of the model's sizes: the "
                    "general path converts them or raises its typed error"),
    "no lead": (False, "no leading joint chosen yet"),
}  # fmt: skip

#: The reasons of :data:`GENERAL_PATH` that persist (a PerformanceWarning names them).
PERSISTENT = frozenset(name for name, (persists, _) in GENERAL_PATH.items() if persists)

_NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)
_SAT, _TAU, _NU = ST["saturated"], ST["tau"], ST["nu"]
_UNSEEN = object()  # no tracker state is this: the next step copies the tracker's
_LIMITS_NEAR = STATUS.index("limits near")  # also counts the steps a look-ahead plan slows
_new = tuple.__new__  # a named tuple without its Python-level __new__
_empty = np.empty
_OUT = ("joint", "errors", "error_rates", "n", "u", "s", "curve", "residual", "stacked",
        "rates", "q_next", "dq_hold")  # fmt: skip


def _pose_view(pose) -> np.ndarray | None:
    """[R | p] (3, 4) as one view of the pose's memory in ``Data``, or None if not laid out so.

    Pinocchio's SE3 holds the rotation (column-major) and then the translation; the view saves
    building ``pose.homogeneous`` at every step.
    """
    rotation, translation = pose.rotation, pose.translation
    start = rotation.__array_interface__["data"][0]
    if (
        rotation.strides != (8, 24) or translation.strides != (8,)
        or translation.__array_interface__["data"][0] != start + 72
    ):  # fmt: skip
        return None
    view = np.lib.stride_tricks.as_strided(rotation, shape=(3, 4), strides=(8, 24))
    return view if np.array_equal(view, pose.homogeneous[:3]) else None


def _jacobian_view(data, nv: int) -> np.ndarray:
    """``data.J`` as a (6, nv) view: Pinocchio gives a 1-DOF model's (6, 1) Jacobian as (6,).

    A reshape of the array Pinocchio exposes, sharing its memory: ``computeJointJacobians``
    still fills it in place. (The kernels take S.shape[1] as nv.)
    """
    return data.J.reshape(6, nv)


class FastStep:
    """The compiled common-path step of one :class:`Tracker` (see the module docstring).

    Attributes:
        reason: why this tracker never takes the compiled path, or None.
        counts: (len(STATUS),) how many steps ended with each status (0: compiled).
        declined: why the last step that returned None did (a :data:`GENERAL_PATH` reason);
            ``declined_persists``: whether that reason persists.
    """

    _fp: np.ndarray
    _ip: np.ndarray
    _order: int
    _feedback: Feedback | None
    _period: float | None

    def __init__(self, tracker: Tracker, lazy: bool = True):
        self.tracker = tracker
        self.lazy = bool(lazy)
        self._key: tuple | None = None
        self.reason = unsupported(tracker)
        self._settings = settings(tracker)[:PARAMETERS]
        self.counts = np.zeros(len(STATUS), dtype=np.int64)
        self.declined, self.declined_persists = "first step", False
        if self.reason is not None:
            return
        robot = tracker.robot
        self._model, self._data = robot.model, robot.model.createData()
        self._nq, self._nv, self._k = robot.nq, robot.nv, robot.num_points
        self._q_shape, self._v_shape = (robot.nq,), (robot.nv,)
        self._angles = AngleMap(robot) if robot.nq != robot.nv else None  # continuous joints
        self._names = list(tracker.joints.names)
        self._compute = pin.computeJointJacobians
        self._jacobian = _jacobian_view(self._data, robot.nv)  # filled in place by Pinocchio
        self._pose = self._data.oMi[robot.tip_joint]  # likewise a reference
        self._compute(self._model, self._data, pin.neutral(self._model))
        self._H = _pose_view(self._pose)
        self._task = tracker.task
        self._build_parameters()
        self._layout()
        self._last_obj: object = object()
        self._rate_obj: object = object()
        self._lead = -1
        self._kernel = kernels.step_entry
        self._compiled = 0
        self._warm_up()

    # -- copies (copy.deepcopy, pickle) -----------------------------------------------------
    def __getstate__(self) -> dict:
        """What a copy keeps: the tracker, the laziness and the counts.

        The rest (Pinocchio's ``Data`` and the views into it, the bound Pinocchio function, the
        kernels' memory) is built again from the copied tracker at the copy's first use (it is
        not complete while the copy is made); its state comes from the tracker, so the copy is
        independent and steps to the same commands.
        """
        return {"tracker": self.tracker, "lazy": self.lazy, "_restore": self.counts}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)

    def __getattr__(self, name: str):
        """The first attribute a copy is asked for builds it (see :meth:`__getstate__`)."""
        restore = None if name.startswith("__") else self.__dict__.pop("_restore", None)
        if restore is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        FastStep.__init__(self, self.tracker, self.lazy)
        self.counts = restore
        return getattr(self, name)

    @property
    def reason(self) -> str | None:
        """Why this tracker never takes the compiled path, or None (setting it is noticed)."""
        return self._reason

    @reason.setter
    def reason(self, value: str | None) -> None:
        self._reason, self._key = value, None

    def _warm_up(self) -> None:
        """Load the kernels now (compile them, with a cold cache), at construction.

        Then no step in the control loop waits for them. It runs on copies: no state changes.
        """
        q = np.array(pin.neutral(self._model), dtype=float)  # typed as the steps' q will be
        self._compute(self._model, self._data, q)
        out = _empty(self._out_size)
        kernels.clock_at(self._fp.copy(), self._ip.copy(), self._st.copy(), 0.0)
        pose = self._H if self._H is not None else self._pose.homogeneous
        angles = q if self._angles is None else self._angles.angles(q)
        self._kernel(self._ip.copy(), self._mem.copy(), self._jacobian, pose, angles,
                     np.zeros(self._nv), 0.0, out)  # fmt: skip
        if self._python_aim:
            kernels.aim_entry(self._ip.copy(), self._mem.copy(), self._jacobian, out)

    # -- parameters -------------------------------------------------------------------------
    def _build_parameters(self) -> None:
        """The parameters, state and work space: fp | st | base | W in ``mem``; ``ip``."""
        tracker = self.tracker
        fp, offsets, (mode, rows, cols, pitch) = float_parameters(tracker, self._task)
        self.task_mode, self._order = mode, tracker.order
        ip = integer_parameters(tracker, offsets, mode, rows, cols, pitch)
        motions = self._nv - tracker.robot.task_rank  # self-motions (blocks of one row if none)
        blocks, n_rows, width = kernels.work_layout(self._nv, self._k, self._order, motions)
        for name, row in blocks.items():
            ip[IP[name]] = row
        ip[IP["w_rows"]], ip[IP["w_width"]] = n_rows, width
        n_fp, n_st, n_base = fp.size, ST["n_st"], 12 * self._k
        mem = np.zeros(n_fp + n_st + n_base + n_rows * width)
        mem[:n_fp] = fp
        ip[IP["m_st"]], ip[IP["m_base"]] = n_fp, n_fp + n_st
        ip[IP["m_wk"]], ip[IP["m_end"]] = n_fp + n_st + n_base, mem.size
        self._ip, self._mem, self._fp = ip, mem, mem[:n_fp]
        self._servo = ServoMemory(ip, mem, tracker.servo.holds_velocity)  # aim, held velocity
        self._python_aim = mode == 0 and bool(ip[IP["balance"]])  # P(τ*) given from Python
        self._sc = self._fp[: SC["n_sc"]]
        self._st = mem[n_fp : n_fp + n_st]
        self._base = mem[n_fp + n_st : n_fp + n_st + n_base].reshape(self._k, 4, 3)
        self._scalars = self._st[ST["tau"] : ST["tau"] + 7]  # τ ν α delay point ν_c λ̇
        self._feedback, self._period = None, None

    def _layout(self) -> None:
        """Slices of the per-step output array: joint, errors, ..., 𝕁, lead rates, targets."""
        order, nv, k = self._order, self._nv, self._k
        shapes = [
            (order, nv), (k, 3), (k, 3), (order, nv), (order, k), (order, k), (order, k, 3),
            (order,), (3 * k, nv - 1 + k), (order,), (nv,), (nv,),
        ]  # fmt: skip
        views, start = [], 0
        for name, shape in zip(_OUT, shapes):
            size = int(np.prod(shape))
            views.append((start, start + size, shape))
            if name != "joint":
                self._ip[IP["y_stacked" if name == "stacked" else f"y_{name}"]] = start
            start += size
        self._views, self._out_size = views, start
        self._info_layout = (views[1], views[2], views[9])
        self._coordination_layout = tuple(views[3:9])
        third = slice(2 * nv, 3 * nv) if order == 3 else None
        self._slices = (slice(0, nv), slice(nv, 2 * nv), third, slice(*views[10][:2]),
                        slice(*views[11][:2]))  # fmt: skip

    def _sync_feedback(self, tracker: Tracker) -> None:
        """Copy the feedback law, its gains and the period into the kernel's parameters."""
        feedback = tracker.feedback
        sc = self._sc
        self._ip[IP["law"]] = 0 if feedback.law == "reference" else 1
        sc[SC["kp"]], sc[SC["kv"]] = feedback.kp, feedback.kv
        sc[SC["decay"]], sc[SC["h"]] = feedback.decay_rate, tracker._period
        sc[SC["catch_up"]] = tracker.clock.catch_up  # set with the period (Tracker.set_period)
        self._feedback, self._period = feedback, tracker._period

    def _admit(self, tracker: Tracker, key: tuple) -> bool:
        """Read changed settings again; True (the key kept) when the compiled path may run."""
        if self.reason is not None:
            self._decline(f"unsupported: {self.reason}")
            return False
        if key[:PARAMETERS] != self._settings:  # changed in place since: read them again
            self.refresh()
        if tracker.feedback is not self._feedback or tracker._period != self._period:
            self._sync_feedback(tracker)  # new gains or period (k_e depends on both only)
        eligible = tracker._started and tracker._period is not None
        self._key = key if eligible else None

        if not eligible:
            self._decline(_ineligible(tracker))
        return bool(eligible)

    def _decline(self, reason: str) -> None:
        """Record why this step takes the general path (a :data:`GENERAL_PATH` reason)."""
        self.declined = reason
        self.declined_persists = reason.split(":", 1)[0] in PERSISTENT

    # -- the step ---------------------------------------------------------------------------
    def step(self, t, q, dq) -> Command | None:
        """The step's :class:`Command` on the common path, else None (nothing changed)."""
        tracker = self.tracker
        key = settings(tracker)
        if key != self._key and not self._admit(tracker, key):
            return None
        if (
            type(q) is not _NDARRAY or type(dq) is not _NDARRAY or q.dtype is not _F64
            or dq.dtype is not _F64 or q.shape != self._q_shape or dq.shape != self._v_shape
        ):  # fmt: skip
            self._decline("input types")
            return None
        if type(t) is not float:
            t = _as_time(t)
        if tracker.measurement_delay:  # the present state, as the general path predicts it
            q, dq = tracker._unseen.predict(q, dq)
        lead = tracker.lead
        if t is None or lead is None:
            self._decline("input types" if t is None else "no lead")
            return None
        angles = q if self._angles is None else self._angles.angles(q)
        if angles is None:  # a (cos, sin) pair off unit norm: the general path's StateError
            self._decline("input types")
            return None
        if self._planned_slow(tracker, t):
            self._decline("limits near")
            return None
        self._sync_state(tracker, lead)
        self._compute(self._model, self._data, q)
        pose = self._H if self._H is not None else self._pose.homogeneous
        if not self.task_mode:
            status = kernels.clock_at(self._fp, self._ip, self._st, t)
            if status:
                self._counts[status] += 1
                self._decline(STATUS[status])
                return None
            self._base[:] = self._task.time_derivatives(float(self._st[8]), 3)
            self._servo.task_positions(self._task, self._st)  # P(τ*) for a balanced aim
        out = _empty(self._out_size)
        status = self._kernel(self._ip, self._mem, self._jacobian, pose, angles, dq, t, out)
        if status:
            self._counts[status] += 1
            self._decline(STATUS[status])
            return None
        return self._command(tracker, t, lead, out)

    def _planned_slow(self, tracker: Tracker, t: float) -> bool:
        """True (counted as "limits near") where a look-ahead plan may cap the task clock.

        The kernel runs the nominal clock, so the general path takes every step whose τ may
        lie, within one period, where the plan's cap is below the clock's fastest rate
        (:meth:`~speedratio_pin.control.lookahead.TimingPlan.free`). τ is at most the last
        step's τ plus ``max_rate`` times the time since it.
        """
        clock = tracker.clock
        plan, last = clock.plan, clock._last
        if plan is None or last is None:
            return False
        h = tracker._period or 0.0
        ahead = last[1] + clock.max_rate * max(t - last[0], 0.0)
        if plan.free(last[1] - h, ahead + h):
            return False
        self._counts[_LIMITS_NEAR] += 1
        return True

    def _command(self, tracker: Tracker, t: float, lead: int, out: np.ndarray) -> Command | None:
        """The tracker's state after a compiled step and its :class:`Command`.

        None for a time-scaled step the general path would take on from (a degraded step that
        keeps the timing, ``Tracker.general_step``): nothing is committed, and the kernel's
        memory is read again from the tracker at the next step.
        """
        scaled = self._st[_SAT] != 0.0
        if scaled and tracker._can_degrade() and (
            tracker._keeping_time or tracker.lags(t, float(self._st[_TAU]), float(self._st[_NU]))
        ):  # fmt: skip
            self._forget()
            self._counts[_LIMITS_NEAR] += 1
            self._decline(STATUS[_LIMITS_NEAR])
            return None
        self._compiled += 1
        if scaled and self._python_aim:  # the aim at the slowed clock: P(τ*) at its ν
            self._servo.restore_aim(tracker)
            self._servo.task_positions(self._task, self._st)
            kernels.aim_entry(self._ip, self._mem, self._jacobian, out)
        self._servo.push(tracker, out)  # the held velocity and the aim, as the general path
        tau, nu, alpha, delay, point, committed_rate, rate0 = self._scalars.tolist()
        point = int(point)
        tracker.clock._last = self._last_obj = (t, tau, committed_rate, alpha)
        tracker._last_rate = self._rate_obj = rate0
        tracker._point = point
        lazy = _new(_LAZY_INFO, (
            lead, point, tau, delay, nu, out, self._info_layout,
            self._coordination_layout, [None, None],
        ))  # fmt: skip
        info: StepInfo = lazy
        if scaled:  # a time-scaled step's info: plain, as Tracker.command makes it
            info = lazy.materialize()._replace(
                saturated=True, binding=self._binding(), status=Status.TIME_SCALED
            )
        first, second, top, q_next, dq_hold = self._slices
        third = out[top] if top is not None else None
        if tracker.measurement_delay:
            joint = (out[first], out[second], third)
            tracker.remember_unseen(joint, out[dq_hold])
        target = out[q_next] if self._angles is None else self._angles.configuration(out[q_next])
        if not self.lazy:  # plain named tuples, the coordination too
            plain = info if scaled else lazy.materialize()
            plain = plain._replace(coordination=lazy.coordination.materialize())
            return _new(Command, (out[first], out[second], third, plain, target, out[dq_hold]))
        return _new(Command, (out[first], out[second], third, info, target, out[dq_hold]))

    def _binding(self) -> str:
        """The binding limit of a time-scaled step, as the time scaler names it."""
        kind, joint = int(self._st[ST["binding_kind"]]), int(self._st[ST["binding_joint"]])
        return "" if kind < 0 else binding_name(kind, self._names[joint])

    def _forget(self) -> None:
        """Read the clock, the last lead rate and the servo's memory again at the next step."""
        self._last_obj = self._rate_obj = _UNSEEN
        self._servo.forget()

    def _sync_state(self, tracker: Tracker, lead: int) -> None:
        """Copy the tracker's clock, last lead rate and lead into the kernel's state."""
        st = self._st
        last = tracker.clock._last
        if last is not self._last_obj:
            if last is None:
                st[0] = 0.0
            else:
                st[0], st[1], st[2], st[3], st[4] = 1.0, last[0], last[1], last[2], last[3]
            self._last_obj = last
        rate = tracker._last_rate
        if rate is not self._rate_obj:
            st[5], st[6] = (0.0, 0.0) if rate is None else (1.0, rate)
            self._rate_obj = rate
        if lead != self._lead:
            st[7] = self._lead = lead
        self._servo.pull(tracker)  # the aim and held velocity the general path left

    def refresh(self) -> None:
        """Read the tracker's settings again (after changing them in place on the tracker).

        Gains and period are followed by themselves (``set_period``, a new ``feedback``); the
        order, limits, temporal point, lead mode, tolerances and switch ratio are read here.
        """
        counts = self.counts
        FastStep.__init__(self, self.tracker, self.lazy)
        self.counts = counts

    @property
    def counts(self) -> np.ndarray:
        """(len(STATUS),) steps per status: [0] answered here, [k] left to the general path."""
        counts = self._counts.copy()
        counts[0] = self._compiled
        return counts

    @counts.setter
    def counts(self, value) -> None:
        self._counts = np.asarray(value, dtype=np.int64)
        self._compiled = int(self._counts[0])

    @property
    def summary(self) -> dict:
        """Steps per status name (how often the compiled path answered, and why not)."""
        return {STATUS[i]: int(c) for i, c in enumerate(self.counts) if c}


def _ineligible(tracker: Tracker) -> str:
    """Why :meth:`FastStep._admit` does not admit the tracker's step (a GENERAL_PATH reason)."""
    return "first step" if not tracker._started else "no period"


def _as_time(t) -> float | None:
    """The time t as a float when the general path takes it (a real number, not a bool)."""
    if isinstance(t, float):
        return float(t)
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer, np.floating)):
        return None
    return float(t)


class CompiledTracker(Tracker):
    """A :class:`Tracker` with the compiled path's ``info`` laziness as a setting.

    Every :class:`Tracker` takes the compiled path first (``compiled=True``); this subclass
    only adds the choice of plain named tuples for ``info``.

    Args:
        lazy_info: a compiled step's ``info`` and ``info.coordination`` make their arrays on
            first access (:mod:`.lazy`); False builds plain named tuples at every step.
        *args, **kwargs: those of :class:`Tracker`.
    """

    def __init__(self, *args, lazy_info: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self._fast = FastStep(self, lazy=lazy_info)
