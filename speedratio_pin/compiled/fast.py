"""The compiled hot path as a hook: :class:`FastStep` and :class:`CompiledTracker` (issue 14).

``FastStep(tracker).step(t, q, dq)`` returns the same :class:`~speedratio_pin.commands.Command`
as ``tracker.step`` on the common path, with the same side effects (the task clock's commit,
``_last_rate``, ``_point``), or None when the step needs the general path: the first step (start
check), a singular or near-singular configuration, a lead switch, a dwell, a limit within a
factor 2 of binding, the final hold, an ill-conditioned 𝕁, a value near any threshold the
general path decides by, or input the general path would refuse (it then raises its typed
error). One Pinocchio call, ``computeJointJacobians`` on a private ``Data``, feeds the kernel
of :mod:`.kernels`; the task is evaluated in the kernel for a helix, circle or line at a fixed
orientation with polynomial timing, and by ``Task.time_derivatives`` otherwise.

:meth:`Tracker.step` takes it first (``Tracker(compiled=True)``, the default) and falls back
on :meth:`Tracker.general_step`. Settings changed in place on the tracker are noticed and read
again at the next step. :class:`CompiledTracker` only adds the choice of plain ``info`` tuples.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..commands import Command, StepInfo
from ..feedback import Feedback
from ..paths import Circle, Helix, Line
from ..task import ConstantOrientation, PolynomialTiming
from ..tracker import Tracker
from . import kernels
from .kernels import IP, SC, ST, STATUS
from .lazy import LazyStepInfo as _LAZY_INFO

__all__ = ["FastStep", "CompiledTracker", "make_command", "unsupported"]

_ONE_DOF = {
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
}  # fmt: skip
_NONSINGULAR = "nonsingular"
_NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)
_new = tuple.__new__  # a named tuple without its Python-level __new__
_empty = np.empty


def make_command(tracker: Tracker, joint: np.ndarray, nv: int, info: StepInfo) -> Command:
    """The :class:`Command` of a step from the kernel's output (one place).

    ``joint`` holds q̇, q̈ (, q⃛) one after the other from index 0 (order × nv values) and
    ends with q_next and dq_hold, the acceleration servo's :meth:`.servo.Servo.targets`.
    """
    third = joint[2 * nv : 3 * nv] if tracker.order == 3 else None
    q_next, dq_hold = joint[-2 * nv : -nv], joint[-nv:]
    return _new(Command, (joint[:nv], joint[nv : 2 * nv], third, info, q_next, dq_hold))


def _task_arrays(task, mode: int, rows: int, cols: int, k: int) -> dict[str, np.ndarray]:
    """The task's arrays for the kernel (zeros where it evaluates the task in Python)."""
    out = {
        "o_offsets": np.zeros((k, 3)), "o_cos": np.zeros((4, 3)), "o_sin": np.zeros((4, 3)),
        "o_center": np.zeros(3), "o_axis": np.zeros(3), "o_line_point": np.zeros(3),
        "o_line_dir": np.zeros(3), "o_timing": np.zeros((1, 1)),
    }  # fmt: skip
    if not mode:
        return out
    out["o_offsets"] = task.offsets @ task.orientation.rotation.T
    table = out["o_timing"] = np.zeros((rows, cols))
    for r, row in enumerate(task.timing._derivative_coefficients):
        table[r, cols - len(row) :] = row
    curve = task.curve
    if mode == 1:
        out["o_cos"], out["o_sin"] = curve._cos_rows[:4], curve._sin_rows[:4]
        out["o_center"], out["o_axis"] = curve.center, curve.w
    else:
        out["o_line_point"], out["o_line_dir"] = curve.point, curve.direction
    return out


def _integer_parameters(tracker: Tracker, offsets: dict, mode, rows, cols, pitch) -> np.ndarray:
    """The kernel's integer parameters: the float blocks' offsets and the step's settings."""
    robot, nv, k = tracker.robot, tracker.robot.nv, tracker.robot.num_points
    ip = np.zeros(IP["n_ip"], dtype=np.int64)
    for name, offset in offsets.items():
        ip[IP[name]] = offset
    point = tracker.temporal_point
    ip[IP["nv"]], ip[IP["K"]], ip[IP["order"]] = nv, k, tracker.order
    ip[IP["temporal_point"]] = -1 if point == "auto" else int(point)
    ip[IP["auto_lead"]] = int(tracker.auto_lead)
    ip[IP["count_jumps"]] = int(tracker.scaler.count_jumps)
    ip[IP["redundant"]] = int(nv > robot.task_rank)
    ip[IP["task_rank"]] = robot.task_rank
    ip[IP["task_mode"]], ip[IP["timing_rows"]], ip[IP["timing_cols"]] = mode, rows, cols
    ip[IP["has_pitch"]] = int(bool(pitch))
    ip[IP["has_period"]] = 1
    return ip


def _settings(tracker: Tracker) -> tuple:
    """What the kernel's parameters are built from, beyond the gains and the period."""
    scaler = tracker.scaler
    return (
        tracker.order, tracker.temporal_point, tracker.auto_lead, tracker.singular_tolerance,
        tracker.max_joint_rate, tracker.selector.switch_ratio, scaler.count_jumps,
        id(scaler.velocity), id(scaler.acceleration), tracker.task, tracker.clock.catch_up,
    )  # fmt: skip


def unsupported(tracker: Tracker) -> str | None:
    """Why ``tracker`` never takes the compiled path (None: it can)."""
    robot = tracker.robot
    model = robot.model
    if robot._multi_dof or robot._has_mimic:
        return "multi-DOF or mimic joints"
    if robot.nq != robot.nv:
        return "continuous joints (nq != nv)"
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.shortname() not in _ONE_DOF or joint.idx_q != joint.idx_v:
            return f"joint kind {joint.shortname()}"
    if list(model.supports[robot.tip_joint])[1:] != list(range(1, model.njoints)):
        return "the points' joint is not the end of one chain"
    if tracker.order not in (2, 3):
        return f"order {tracker.order}"
    if robot.nv - robot.task_rank > 1 or 3 * robot.num_points < robot.nv - 1 + robot.num_points:
        return "more than one self-motion (the kernel's SVD branch is not validated)"
    return None


class FastStep:
    """The compiled common-path step of one :class:`Tracker` (see the module docstring).

    Attributes:
        reason: why this tracker never takes the compiled path, or None.
        counts: (len(STATUS),) how many steps ended with each status (0: compiled).
    """

    _fp: np.ndarray
    _ip: np.ndarray
    _order: int
    _feedback: Feedback | None
    _decay: float | None
    _period: float | None

    def __init__(self, tracker: Tracker, lazy: bool = True):
        self.tracker = tracker
        self.lazy = bool(lazy)
        self.reason = unsupported(tracker)
        self._settings = _settings(tracker)
        self.counts = np.zeros(len(STATUS), dtype=np.int64)
        if self.reason is not None:
            return
        robot, task = tracker.robot, tracker.task
        self._model, self._data = robot.model, robot.model.createData()
        self._point_joint = robot.tip_joint
        self._nq, self._nv, self._k = robot.nq, robot.nv, robot.num_points
        self._q_shape, self._v_shape = (robot.nq,), (robot.nv,)
        self._names = list(tracker.joints.names)
        self._compute = pin.computeJointJacobians
        self._jacobian = self._data.J  # a view: computeJointJacobians fills it in place
        self._pose = self._data.oMi[robot.tip_joint]  # likewise a reference
        self._task = task
        self._build_parameters()
        # one float array: parameters | clock and lead state | task values | work space
        n_fp, n_st, n_base = self._fp.size, ST["n_st"], 12 * self._k
        n_wk = kernels.work_size(self._nv, self._k, self._order)
        mem = np.zeros(n_fp + n_st + n_base + n_wk)
        mem[:n_fp] = self._fp
        ip = self._ip
        ip[IP["m_st"]], ip[IP["m_base"]] = n_fp, n_fp + n_st
        ip[IP["m_wk"]], ip[IP["m_end"]] = n_fp + n_st + n_base, mem.size
        self._mem, self._fp = mem, mem[:n_fp]
        self._sc = self._fp[: SC["n_sc"]]
        self._st = mem[n_fp : n_fp + n_st]
        self._base = mem[n_fp + n_st : n_fp + n_st + n_base].reshape(self._k, 4, 3)
        self._wk = mem[n_fp + n_st + n_base :]
        self._last_obj: object = object()
        self._rate_obj: object = object()
        self._scalars = self._st[ST["tau"] : ST["tau"] + 7]  # τ ν α delay point ν_c λ̇
        self._kernel = kernels.step_entry
        self._compiled = 0
        self._layout()
        self._warm_up()

    def _warm_up(self) -> None:
        """Load the kernels now (compile them, with a cold cache), at construction.

        Then no step in the control loop waits for them. It runs on copies: no state changes.
        """
        q = np.array(pin.neutral(self._model), dtype=float)  # typed as the steps' q will be
        self._compute(self._model, self._data, q)
        out = _empty(self._out_size)
        st = self._st.copy()
        kernels.clock_at(self._fp.copy(), self._ip.copy(), st, 0.0)
        self._kernel(self._ip.copy(), self._mem.copy(), self._jacobian, self._pose.homogeneous,
                     q, np.zeros(self._nv), 0.0, out)  # fmt: skip

    # -- parameters -------------------------------------------------------------------------
    def _build_parameters(self) -> None:
        tracker, task = self.tracker, self.task_of()
        robot, scaler, clock = tracker.robot, tracker.scaler, tracker.clock
        k = self._k
        blocks: list[np.ndarray] = []
        offsets: dict[str, int] = {}
        size = 0

        def add(name: str, values) -> None:
            nonlocal size
            flat = np.ascontiguousarray(values, dtype=float).ravel()
            offsets[name] = size
            blocks.append(flat)
            size += flat.size

        sc = np.zeros(SC["n_sc"])
        self._sc_offset = 0
        add("o_sc", sc)
        add("o_w", 1.0 / robot.speed_scale**2)
        add("o_vel", scaler.velocity)
        add("o_acc", scaler.acceleration)
        add("o_lower", np.where(scaler._ranged, scaler.lower, 0.0))
        add("o_upper", np.where(scaler._ranged, scaler.upper, 0.0))
        add("o_ranged", scaler._ranged.astype(float))
        add("o_points", robot.points_in_joint)
        mode, rows, cols, pitch = self._task_mode(task)
        self.task_mode = mode
        for name, values in _task_arrays(task, mode, rows, cols, k).items():
            add(name, values)
        add("o_speed_finite", np.isfinite(scaler.velocity).astype(float))
        self._fp = np.concatenate(blocks)
        ip = _integer_parameters(tracker, offsets, mode, rows, cols, pitch)
        self._ip = ip
        sc = self._fp[: SC["n_sc"]]
        sc[SC["switch_ratio"]] = tracker.selector.switch_ratio
        sc[SC["singular_tolerance"]] = tracker.singular_tolerance
        sc[SC["max_joint_rate"]] = tracker.max_joint_rate
        sc[SC["t_start"]], sc[SC["t_end"]] = clock.t_start, clock.t_end
        sc[SC["catch_up"]], sc[SC["max_rate"]] = clock.catch_up, clock.max_rate
        if mode:
            timing = task.timing
            sc[SC["timing_slack"]] = 1e-9 * max(1.0, abs(timing.t_end))
            sc[SC["t_start"]] = clock.t_start
            self._timing_domain = (timing.t_start, timing.t_end)
        sc[SC["pitch"]] = pitch
        self._sc = sc
        self._feedback, self._decay, self._period = None, None, None
        self._order = tracker.order

    def task_of(self):
        """The tracker's task."""
        return self.tracker.task

    @staticmethod
    def _task_mode(task) -> tuple[int, int, int, float]:
        """(mode, timing rows, timing columns, pitch): 1 helix, 2 line, 0 Python."""
        timing, curve = task.timing, task.curve
        if type(timing) is not PolynomialTiming or type(task.orientation) is not (
            ConstantOrientation
        ):
            return 0, 1, 1, 0.0
        table = timing._derivative_coefficients
        rows, cols = len(table), max(len(r) for r in table)
        if type(curve) in (Helix, Circle):
            return 1, rows, cols, float(curve.pitch)
        if type(curve) is Line:
            return 2, rows, cols, 0.0
        return 0, 1, 1, 0.0

    def _layout(self) -> None:
        """Slices of the per-step output array: joint, errors, ..., 𝕁, lead rates."""
        order, nv, k = self._order, self._nv, self._k
        cols = nv - 1 + k
        shapes = [
            ("joint", (order, nv)), ("errors", (k, 3)), ("error_rates", (k, 3)),
            ("n", (order, nv)), ("u", (order, k)), ("s", (order, k)),
            ("curve", (order, k, 3)), ("residual", (order,)), ("stacked", (3 * k, cols)),
            ("rates", (order,)), ("q_next", (nv,)), ("dq_hold", (nv,)),
        ]  # fmt: skip
        views, start = [], 0
        for _, shape in shapes:
            size = int(np.prod(shape))
            views.append((start, start + size, shape))
            start += size
        self._views, self._out_size = views, start
        self._info_layout = (views[1], views[2], views[9])
        self._coordination_layout = tuple(views[3:9])

    def _sync_feedback(self, tracker: Tracker) -> None:
        """Copy the feedback law, its gains and the period into the kernel's parameters."""
        feedback = tracker.feedback
        sc = self._sc
        self._ip[IP["law"]] = 0 if feedback.law == "reference" else 1
        sc[SC["kp"]], sc[SC["kv"]] = feedback.kp, feedback.kv
        sc[SC["decay"]], sc[SC["h"]] = feedback.decay_rate, tracker._period
        sc[SC["catch_up"]] = tracker.clock.catch_up  # set with the period (Tracker.set_period)
        self._feedback, self._decay, self._period = feedback, feedback.decay_rate, tracker._period

    # -- the step ---------------------------------------------------------------------------
    def step(self, t, q, dq) -> Command | None:
        """The step's :class:`Command` on the common path, else None (nothing changed)."""
        tracker = self.tracker
        if self._settings != _settings(tracker):  # changed in place since: read them again
            self.refresh()
        t = self._eligible(tracker, t, q, dq)
        lead = tracker.lead
        if t is None or lead is None:
            return None
        self._sync_state(tracker, lead)
        st = self._st
        self._compute(self._model, self._data, q)
        pose = self._pose.homogeneous
        if not self.task_mode:
            status = kernels.clock_at(self._fp, self._ip, st, t)
            if status:
                self._counts[status] += 1
                return None
            self._base[:] = self._task.time_derivatives(float(st[8]), 3)
        out = _empty(self._out_size)
        status = self._kernel(self._ip, self._mem, self._jacobian, pose, q, dq, t, out)
        if status:
            self._counts[status] += 1
            return None
        self._compiled += 1
        tau, nu, alpha, delay, point, committed_rate, rate0 = self._scalars.tolist()
        point = int(point)
        tracker.clock._last = self._last_obj = (t, tau, committed_rate, alpha)
        tracker._last_rate = self._rate_obj = rate0
        tracker._point = point
        info = _new(_LAZY_INFO, (
            lead, self._names[lead], point, tau, delay, nu, out, self._info_layout,
            self._coordination_layout, [None, None],
        ))  # fmt: skip
        if self.lazy:
            return make_command(tracker, out, self._nv, info)
        plain = info.materialize()
        plain = plain._replace(coordination=info.coordination.materialize())
        return make_command(tracker, out, self._nv, plain)

    def _eligible(self, tracker: Tracker, t, q, dq) -> float | None:
        """The time as a float when this step may take the compiled path, else None."""
        if (
            self.reason is not None
            or not tracker._started
            or tracker._period is None
            or tracker.servo.holds_velocity  # the aim and the held velocity: general path
            or tracker.measurement_delay  # the prediction from unseen commands: general path
            or type(q) is not _NDARRAY
            or type(dq) is not _NDARRAY
            or q.dtype is not _F64
            or dq.dtype is not _F64
            or q.shape != self._q_shape
            or dq.shape != self._v_shape
        ):
            return None
        if type(t) is not float:
            if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer, np.floating)):
                return None
            t = float(t)
        return t

    def _sync_state(self, tracker: Tracker, lead: int) -> None:
        """Copy the tracker's clock, last lead rate, lead and gains into the kernel's state."""
        if tracker.feedback is not self._feedback or tracker._period != self._period:
            self._sync_feedback(tracker)  # new gains or period (k_e depends on both only)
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
        st[7] = lead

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
