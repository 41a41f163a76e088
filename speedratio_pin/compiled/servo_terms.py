"""The servo's stage of the compiled step: targets, held velocity, balanced aim (servo.py, §11).

:func:`servo_commit` is :meth:`Tracker._servo_command` on the common path: the targets of
:meth:`.servo.Servo.targets` (q_next = q ⊕ step, dq_hold = step / h, a lag's set-point
:func:`.servo.lag_setpoint`), the held velocity a velocity or position servo remembers (the
limits' jump test starts from it) and the next aim offset of :meth:`.servo.Servo.aim`, whose
forward kinematics at the peak instant s* is the product of exponentials of the world twists
Pinocchio's ``data.J`` holds at q. :class:`ServoMemory` keeps the kernel's copy of the aim and
the held velocity the same as the tracker's (``_aim``, ``_last_hold``) in both directions.
"""

from __future__ import annotations

import math

import numpy as np

from .layout import (
    I_BALANCE,
    I_K,
    I_LAG,
    I_NV,
    I_SERVO,
    I_TASK,
    IP,
    P_M_BASE,
    P_M_END,
    P_M_ST,
    P_M_WK,
    P_O_SC,
    P_W_ROWS,
    P_W_WIDTH,
    S_H,
    S_PEAK_C,
    S_PEAK_S,
    S_REACH,
    S_T1,
    SC,
    ST,
    T_HASHOLD,
    T_ONU,
    T_OTAU,
    V_TASK,
    W_AIM,
    W_AIMTASK,
    W_HOLD,
    W_PTS,
    W_TOOL,
    W_VEC,
    Y_DQHOLD,
    Y_ERR,
    Y_QNEXT,
    block,
    entry,
    jit,
)  # fmt: skip
from .task_terms import task_positions

__all__ = ["aim_entry", "servo_commit", "screw_points", "ServoMemory"]


@jit
def _targets(ip, fp, out, q, h, nv, order):
    """q_next, dq_hold (Servo.targets): step = q̇ h + q̈ h²/2 [+ q⃛ h³/6], q ⊕ step, step / h.

    With a lag T (position servo): q ⊕ (q_next ⊖ q) / (1 - e^(-h/T)) (lag_setpoint); 1-DOF
    joints only, so q ⊕ v = q + v and q' ⊖ q = q' - q, in the general path's order.
    """
    y_next, y_hold = ip[Y_QNEXT], ip[Y_DQHOLD]
    lag, reach = ip[I_LAG], fp[ip[P_O_SC] + S_REACH]
    for j in range(nv):
        step = out[j] * h
        if order >= 2:
            step += out[nv + j] * (h * h / 2)
        if order >= 3:
            step += out[2 * nv + j] * (h * h * h / 6)
        target = q[j] + step
        if lag:
            target = q[j] + (target - q[j]) / reach
        out[y_next + j] = target
        out[y_hold + j] = step / h


@entry
def screw_points(S, hold, scale, pts):
    """The points ``pts`` moved from q to q + δ, δ = hold * scale: Π_j exp([S_j] δ_j) p.

    The world twists S_j = (v_j, ω_j) at q give the forward kinematics at q + δ exactly
    (product of exponentials, last joint first). For ω = w u (|u| = 1), exp([S] θ) p =
    c + R(u, wθ)(p - c) + u (u·v/w) wθ with c = u × v/w on the axis (Rodrigues); ω = 0:
    p + v θ.
    """
    for j in range(S.shape[1] - 1, -1, -1):
        theta = hold[j] * scale
        v0, v1, v2, w0, w1, w2 = S[0, j], S[1, j], S[2, j], S[3, j], S[4, j], S[5, j]
        w = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if w == 0.0:
            for i in range(pts.shape[0]):
                pts[i, 0] += v0 * theta
                pts[i, 1] += v1 * theta
                pts[i, 2] += v2 * theta
            continue
        u0, u1, u2, b0, b1, b2 = w0 / w, w1 / w, w2 / w, v0 / w, v1 / w, v2 / w
        c0, c1, c2 = u1 * b2 - u2 * b1, u2 * b0 - u0 * b2, u0 * b1 - u1 * b0
        phi = w * theta
        cs, sn = math.cos(phi), math.sin(phi)
        shift = (u0 * b0 + u1 * b1 + u2 * b2) * phi
        for i in range(pts.shape[0]):
            x0, x1, x2 = pts[i, 0] - c0, pts[i, 1] - c1, pts[i, 2] - c2
            along = (u0 * x0 + u1 * x1 + u2 * x2) * (1.0 - cs) + shift
            pts[i, 0] = c0 + x0 * cs + (u1 * x2 - u2 * x1) * sn + u0 * along
            pts[i, 1] = c1 + x1 * cs + (u2 * x0 - u0 * x2) * sn + u1 * along
            pts[i, 2] = c2 + x2 * cs + (u0 * x1 - u1 * x0) * sn + u2 * along


@jit
def _balanced_aim(ip, fp, st, S, W, out, h, nv, k):
    """The next aim b ← -1/2 (E - (1 - s*/h) e - (s*/h) b) (Servo.aim, module docstring).

    E = r(q ⊕ c* h dq_hold) - P(τ*), the predicted peak error (forward kinematics by
    :func:`screw_points`).

    τ* = min(τ + ν s*, t_end); P(τ*) in the kernel for a compiled task, else from Python
    (:meth:`ServoMemory.task_positions`). e: the step's errors; b: the aim of this period.
    """
    sc = ip[P_O_SC]
    s, covered = fp[sc + S_PEAK_S], fp[sc + S_PEAK_C]
    tool, target = block(W, ip, W_TOOL, k, 3), block(W, ip, W_AIMTASK, k, 3)
    pts, aim = block(W, ip, W_PTS, k, 3), block(W, ip, W_AIM, k, 3)
    for i in range(k):
        for a in range(3):
            tool[i, a] = pts[i, a]
    screw_points(S, out[ip[Y_DQHOLD] : ip[Y_DQHOLD] + nv], h * covered, tool)
    if ip[I_TASK] != 0:
        tau = min(st[T_OTAU] + st[T_ONU] * s, fp[sc + S_T1])
        task_positions(fp, ip, tau, target, W[ip[W_VEC] + V_TASK, :16])
    share = s / h
    y_err = ip[Y_ERR]
    for i in range(k):
        for a in range(3):
            error = tool[i, a] - target[i, a]
            aim[i, a] = -0.5 * (error - (1 - share) * out[y_err + 3 * i + a] - share * aim[i, a])


@entry
def aim_entry(ip, mem, S, out):
    """The balanced aim again, from ``mem``: a time-scaled step on a task evaluated in Python.

    Its P(τ*) is taken before the kernel at the nominal ν (:meth:`ServoMemory.task_positions`);
    after a step that slowed the clock, :class:`.fast.FastStep` puts the aim back, takes P(τ*)
    at the slowed ν and calls this, as ``Tracker._servo_command`` gives ``Servo.aim`` the
    scaling's clock rate.
    """
    fp, st = mem[: ip[P_M_ST]], mem[ip[P_M_ST] : ip[P_M_BASE]]
    W = mem[ip[P_M_WK] : ip[P_M_END]].reshape((ip[P_W_ROWS], ip[P_W_WIDTH]))
    _balanced_aim(ip, fp, st, S, W, out, fp[ip[P_O_SC] + S_H], ip[I_NV], ip[I_K])


@jit
def servo_commit(ip, fp, st, S, W, q, out, h, nv, order):
    """The servo's fields and memory after a compiled step (Tracker._servo_command, §11).

    q_next and dq_hold; a velocity or position servo keeps dq_hold (the next step's jump
    starts from it) and, balanced, the next aim offset.
    """
    _targets(ip, fp, out, q, h, nv, order)
    if ip[I_SERVO] == 0:
        return
    held, y_hold = W[ip[W_HOLD]], ip[Y_DQHOLD]
    for j in range(nv):
        held[j] = out[y_hold + j]
    st[T_HASHOLD] = 1.0
    if ip[I_BALANCE]:
        _balanced_aim(ip, fp, st, S, W, out, h, nv, ip[I_K])


class ServoMemory:
    """The kernel's copy of the tracker's aim and held velocity, kept the same both ways.

    :meth:`pull` before a step copies ``tracker._aim`` and ``tracker._last_hold`` in when they
    are not the objects the last compiled step left (the general path, ``reset``, a copy) and
    the peak (s*, c*) and lag reach for the period (:meth:`.servo.Servo.peak`,
    :func:`.servo.lag_setpoint`'s 1 - e^(-h/T), the same values as the general path's);
    :meth:`push` after a compiled step gives the tracker the kernel's new ones, as
    :meth:`Tracker._servo_command` leaves them.
    """

    def __init__(self, ip: np.ndarray, mem: np.ndarray, holds_velocity: bool):
        rows, width = int(ip[IP["w_rows"]]), int(ip[IP["w_width"]])
        work = mem[ip[IP["m_wk"]] : ip[IP["m_end"]]].reshape(rows, width)
        k, nv = int(ip[IP["K"]]), int(ip[IP["nv"]])
        self._aim = work[ip[W_AIM] : ip[W_AIM] + k, :3]
        self._hold = work[ip[W_HOLD], :nv]
        self._task = work[ip[W_AIMTASK] : ip[W_AIMTASK] + k, :3]
        self._sc = mem[ip[IP["o_sc"]] : ip[IP["o_sc"]] + SC["n_sc"]]
        self._st = mem[ip[IP["m_st"]] : ip[IP["m_base"]]]
        self._ip, self._nv = ip, nv  # ip's y_dq_hold: set after this (FastStep._layout)
        self._balanced = bool(ip[I_BALANCE])
        self._holds = bool(holds_velocity)
        self._aim_obj: object = object()
        self._hold_obj: object = object()
        self._period: float | None = None

    def forget(self) -> None:
        """Copy the tracker's aim and held velocity again at the next :meth:`pull`."""
        self._aim_obj, self._hold_obj = object(), object()

    def pull(self, tracker) -> None:
        """Copy what the general path (or a reset) left into the kernel's memory."""
        aim, hold = tracker._aim, tracker._last_hold
        if aim is not self._aim_obj:
            self._aim[:] = aim
            self._aim_obj = aim
        if hold is not self._hold_obj:
            if hold is None:
                self._st[ST["has_hold"]] = 0.0
            else:
                self._hold[:] = hold
                self._st[ST["has_hold"]] = 1.0
            self._hold_obj = hold
        if tracker._period != self._period:
            self._for_period(tracker.servo, tracker._period)

    def _for_period(self, servo, period: float | None) -> None:
        """s*, c* and the lag's reach 1 - e^(-h/T) at ``period``, by the general path's code."""
        self._period = period
        if period is None:
            return
        sc, lag = self._sc, servo.kind == "position" and bool(servo.time_constant)
        sc[SC["reach"]] = -math.expm1(-period / servo.time_constant) if lag else 1.0
        peak = servo.peak(period)
        sc[SC["peak_s"]], sc[SC["peak_c"]] = peak if peak is not None else (0.0, 0.0)

    def restore_aim(self, tracker) -> None:
        """Put the aim the tracker keeps (this period's) back in the kernel's memory."""
        self._aim[:] = tracker._aim

    def task_positions(self, task, st: np.ndarray) -> None:
        """P_i(τ*) of a task the kernel does not evaluate, τ* = min(τ + ν s*, t_end)."""
        if self._balanced:
            s = float(self._sc[SC["peak_s"]])
            self._task[:] = task.positions(min(float(st[8]) + float(st[9]) * s, task.t_end))

    def push(self, tracker, out: np.ndarray) -> None:
        """Give the tracker the held velocity and aim of the compiled step just taken."""
        if not self._holds:
            return
        start = self._ip[Y_DQHOLD]
        hold = out[start : start + self._nv]
        tracker._last_hold = self._hold_obj = hold
        if self._balanced:
            tracker._aim = self._aim_obj = self._aim.copy()
