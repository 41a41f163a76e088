"""Stages of the compiled step up to 𝕁: desired and corrected motion, arc terms, 𝕁 (Eq. 39).

Each stage reads and writes blocks of the work matrix W (:mod:`.layout`); the first rows of a
point's block follow the general path's arrays: desired P, Ṗ, P̈, P⃛ (task.py timed by the
clock), the errors and the corrected derivatives (feedback.py, §7), the arc-length derivatives
of the corrected motion (geometry.regular_arc_derivatives, Eqs. 3-6) and 𝕁 = [J_i* | -T_i].
"""

from __future__ import annotations

import math

from .kinematics_terms import point_kinematics
from .layout import (
    I_K,
    I_LAW,
    I_NV,
    I_ORDER,
    I_TASK,
    P_O_SC,
    S_DECAY,
    S_KP,
    S_KV,
    S_SLACK,
    S_T0,
    S_T1,
    T_OALPHA,
    T_ONU,
    T_OTAU,
    V_TASK,
    W_AIM,
    W_ARC,
    W_COR,
    W_DES,
    W_JAC,
    W_MAT,
    W_PTS,
    W_VEC,
    Y_ERATE,
    Y_ERR,
    block,
    jit,
    near,
    pipeline,
)  # fmt: skip
from .task_terms import clock_at, task_base

__all__ = ["motion_terms"]


@jit
def _start(ip, fp, st, q, dq, t, base, W):
    """Finite input, the task clock at t (§8), and for a compiled task P_i and its τ-derivatives."""
    for j in range(q.shape[0]):
        if not math.isfinite(q[j]):
            return 1
    for j in range(ip[I_NV]):
        if not math.isfinite(dq[j]):
            return 1
    status = clock_at(fp, ip, st, t)
    if status:
        return status
    if ip[I_TASK] != 0:
        sc, tau = ip[P_O_SC], st[T_OTAU]
        slack = fp[sc + S_SLACK]
        if tau < fp[sc + S_T0] - slack or tau > fp[sc + S_T1] + slack:
            return 3
        task_base(fp, ip, tau, base, W[ip[W_VEC] + V_TASK, :16])
    return 0


@jit
def _desired(st, base, D, order):
    """The desired motion timed by the clock: chain_matrix(ν, α, 0) @ base (Eqs. 23-25 form)."""
    nu, alpha = st[T_ONU], st[T_OALPHA]
    n2 = nu * nu
    n3 = nu**3
    a3 = 3 * nu * alpha
    for i in range(base.shape[0]):
        for c in range(3):
            b1, b2, b3 = base[i, 1, c], base[i, 2, c], base[i, 3, c]
            D[4 * i, c] = base[i, 0, c]
            D[4 * i + 1, c] = nu * b1
            D[4 * i + 2, c] = alpha * b1 + n2 * b2
            if order >= 3:
                D[4 * i + 3, c] = 0.0 * b1 + a3 * b2 + n3 * b3


@jit
def _errors(ip, fp, D, P, jac, dq, C, out, order, B):
    """Errors e, ė (into ``out``) and the corrected derivatives P*^(k) (§7, feedback.py).

    The feedback corrects the aimed error e - b (b: the servo's aim offset, servo.Servo.aim;
    0 but for a balanced velocity or position servo), as Tracker.observe does.
    """
    sc, law, nv = ip[P_O_SC], ip[I_LAW], dq.shape[0]
    k_e, kp, kv = fp[sc + S_DECAY], fp[sc + S_KP], fp[sc + S_KV]
    y_err, y_rate = ip[Y_ERR], ip[Y_ERATE]
    for i in range(P.shape[0]):
        for a in range(3):
            acc = 0.0
            for j in range(nv):
                acc += jac[3 * i + a, j] * dq[j]
            e = P[i, a] - D[4 * i, a]
            rate = acc - D[4 * i + 1, a]
            out[y_err + 3 * i + a], out[y_rate + 3 * i + a] = e, rate
            e = e - B[i, a]
            C[4 * i, a] = D[4 * i, a]
            if law == 0:  # reference law: exponential decay of the error at k_e
                C[4 * i + 1, a] = D[4 * i + 1, a] - k_e * e
                C[4 * i + 2, a] = D[4 * i + 2, a] + k_e * k_e * e
                if order >= 3:
                    C[4 * i + 3, a] = D[4 * i + 3, a] - k_e**3 * e
            else:  # the paper's law: P̈* = P̈ - k_v ė - k_p e
                C[4 * i + 1, a] = D[4 * i + 1, a]
                C[4 * i + 2, a] = D[4 * i + 2, a] - (kv * rate + kp * e)
                if order >= 3:
                    C[4 * i + 3, a] = D[4 * i + 3, a]


@jit
def _dot(a, i, b, j):
    """a[i] · b[j] for rows of three."""
    return a[i, 0] * b[j, 0] + a[i, 1] * b[j, 1] + a[i, 2] * b[j, 2]


@jit
def _arcs(D, C, A, order):
    """Arc-length derivatives T, dT/ds (, d²T/ds²) of the corrected motion (Eqs. 3-6).

    geometry.regular_arc_derivatives, every point moving: else 4 (the general path decides).
    """
    for i in range(A.shape[0] // 3):
        r1, r2, r3 = 4 * i + 1, 4 * i + 2, 4 * i + 3
        speed_sq = _dot(D, r1, D, r1)
        bound = 1e-18 * (1.0 + _dot(D, r2, D, r2))
        if not speed_sq > bound or near(speed_sq, bound):
            return 4
        aa = _dot(C, r1, C, r1)
        if not aa > 1e-3 * speed_sq or near(aa, 1e-3 * speed_sq):
            return 4
        speed = math.sqrt(aa)
        d1 = _dot(C, r1, C, r2) / speed
        d2 = 0.0
        if order >= 3:
            d2 = ((_dot(C, r2, C, r2) + _dot(C, r1, C, r3)) - d1 * d1) / speed
        for c in range(3):
            av, bv = C[r1, c], C[r2, c]
            A[3 * i, c] = av / speed
            A[3 * i + 1, c] = (bv - av * (d1 / speed)) / aa
            if order >= 3:
                cv = C[r3, c]
                A[3 * i + 2, c] = (
                    cv - (3 * bv * d1 + av * d2 - 3 * av * (d1 * d1 / speed)) / speed
                ) / (aa * speed)
    return 0


@jit
def _stack(jac, A, lead, M):
    """𝕁 = [J_i* | -T_i] (Eq. 39): J' without the lead's column, then -T_i in column nv-1+i."""
    nv = jac.shape[1]
    for row in range(M.shape[0]):
        for c in range(M.shape[1]):
            M[row, c] = 0.0
    for row in range(M.shape[0]):
        c = 0
        for j in range(nv):
            if j != lead:
                M[row, c] = jac[row, j]
                c += 1
        M[row, nv - 1 + row // 3] = -A[3 * (row // 3), row % 3]  # -T_i, axis row % 3


@pipeline
def motion_terms(ip, fp, st, S, H, q, dq, t, base, out, W, lead):
    """From the inputs to 𝕁: clock, desired motion, points, errors, arc terms, 𝕁 (Eq. 39)."""
    status = _start(ip, fp, st, q, dq, t, base, W)
    if status:
        return status
    nv, k, order = ip[I_NV], ip[I_K], ip[I_ORDER]
    D, C = block(W, ip, W_DES, 4 * k, 3), block(W, ip, W_COR, 4 * k, 3)
    P, jac = block(W, ip, W_PTS, k, 3), block(W, ip, W_JAC, 3 * k, nv)
    A = block(W, ip, W_ARC, 3 * k, 3)
    _desired(st, base, D, order)
    point_kinematics(ip, fp, S, H, P, jac)
    _errors(ip, fp, D, P, jac, dq, C, out, order, block(W, ip, W_AIM, k, 3))
    status = _arcs(D, C, A, order)
    if status:
        return status
    _stack(jac, A, lead, block(W, ip, W_MAT, 3 * k, nv - 1 + k))
    return 0
