"""The compiled step's slot tables and memory layout (issue 14, docs/design.md §12).

``ip`` (int64) holds the step's integer settings and the offsets of every block: of the float
parameters in ``fp`` (``o_*``), of the per-step output array ``out`` (``y_*``), of the parts of
the one float array ``mem`` (``m_*``: fp | st | base | work) and the first rows of the blocks of
the work matrix W (``w_*``), a 2-D array of :func:`work_layout`'s shape: each block is a slice
``W[row : row + rows, :width]``, so no stage reshapes anything at run time. ``sc`` (the first
floats of ``fp``) holds the float settings, ``st`` the clock, lead and per-step scalars.
"""

from __future__ import annotations

import math

from .cache import cached_jit

__all__ = ["IP", "SC", "ST", "STATUS", "MARGIN", "WORK_BLOCKS", "work_layout", "work_size"]

#: Relative margin kept from every threshold of the general path.
MARGIN = 1e-6

#: Rows of the time scaler's block (``timing_terms``: per joint, rates, the point's P*).
SCALE_ROWS = 18
#: Blocks of the work matrix W, in order: (name, rows) as a function of (nv, K, order, cols, d),
#: d the number of self-motions (at least 1: the blocks of the rule are then unused).
WORK_BLOCKS = (
    ("w_des", lambda nv, k, p, c, d: 4 * k),  # desired P, Ṗ, P̈, P⃛ of point i: rows 4i..4i+3
    ("w_cor", lambda nv, k, p, c, d: 4 * k),  # corrected ones (feedback), the same rows
    ("w_pts", lambda nv, k, p, c, d: k),  # the points r_i
    ("w_jac", lambda nv, k, p, c, d: 3 * k),  # J' (3K × nv), the stacked point Jacobians
    ("w_arc", lambda nv, k, p, c, d: 3 * k),  # T, dT/ds, d²T/ds² of point i: rows 3i..3i+2
    ("w_mat", lambda nv, k, p, c, d: 3 * k),  # 𝕁 (3K × cols)
    ("w_gram", lambda nv, k, p, c, d: c),  # 𝕁ᵀ𝕁 and its factor
    ("w_shift", lambda nv, k, p, c, d: c),
    ("w_low", lambda nv, k, p, c, d: c),
    ("w_jgram", lambda nv, k, p, c, d: nv),  # J'ᵀJ' and its factor (the self-motion rule)
    ("w_jshift", lambda nv, k, p, c, d: nv),
    ("w_jlow", lambda nv, k, p, c, d: nv),
    ("w_null", lambda nv, k, p, c, d: d),  # null 𝕁: an orthonormal basis, one row per self-motion
    ("w_jnull", lambda nv, k, p, c, d: d),  # its rows as joint motions (the lead's entry 0)
    ("w_z", lambda nv, k, p, c, d: 3 * d),  # Z^(0), Z^(1), Z^(2): rows i·d + self-motion
    ("w_prev", lambda nv, k, p, c, d: d),  # scratch of the null bases' iteration
    ("w_rule", lambda nv, k, p, c, d: 2 * d),  # the rule's d × d conditions Zᵀ W N, its inverse
    ("w_metric", lambda nv, k, p, c, d: 3),  # the metric W^(0) and its terms F1, F2 at q
    ("w_scale", lambda nv, k, p, c, d: SCALE_ROWS),  # the time scaler's rows (timing_terms.py)
    ("w_n", lambda nv, k, p, c, d: p),  # n̄_p, the joint-curve derivatives
    ("w_x", lambda nv, k, p, c, d: p),  # the solutions of 𝕁 x = Ψ_p
    ("w_rhs", lambda nv, k, p, c, d: p),  # Ψ_p
    ("w_phi", lambda nv, k, p, c, d: p * k),  # Φ_{p-1} of point i: row (p-1)K + i
    ("w_curve", lambda nv, k, p, c, d: p * k),  # r_λ^(p) of point i: row (p-1)K + i
    ("w_terms", lambda nv, k, p, c, d: 3 * k),  # curve_terms' rows
    ("w_jt", lambda nv, k, p, c, d: 6 * k),  # J'^(1), J'^(2): rows d·3K + row
    ("w_u", lambda nv, k, p, c, d: p),  # u_p (the points' arc rates) and s_p
    ("w_s", lambda nv, k, p, c, d: p),
    ("w_known", lambda nv, k, p, c, d: k),  # the known part of d^p R/dλ^p (Eq. 13)
    ("w_vec", lambda nv, k, p, c, d: 11),  # vectors: rows V_*
    ("w_aim", lambda nv, k, p, c, d: k),  # the servo's memory: the aim offset b of point i
    ("w_hold", lambda nv, k, p, c, d: 1),  # and the last dq_hold (st "has_hold" says if any)
    ("w_tool", lambda nv, k, p, c, d: k),  # the points at the servo's peak instant s*
    ("w_aimtask", lambda nv, k, p, c, d: k),  # P_i at τ + ν s* (filled here or by Python)
)
# rows of the w_vec block
V_WANT, V_STEP, V_E, V_ZERO, V_CUR, V_KT, V_X, V_TOT = range(8)
V_TASK = 8  # 16 floats: the task's scratch
V_INV, V_JINV = 9, 10  # 1 / diag of the factors of 𝕁 and J'

_IP_NAMES = (
    "nv", "K", "order", "law", "temporal_point", "auto_lead", "count_jumps",
    "redundant", "task_mode", "task_rank", "timing_rows", "timing_cols", "has_pitch",
    "has_period", "servo", "lag", "balance", "o_sc", "o_w", "o_vel", "o_acc", "o_lower",
    "o_upper", "o_ranged",
    "o_points", "o_offsets", "o_cos", "o_sin", "o_center", "o_axis", "o_line_point",
    "o_line_dir", "o_timing", "o_speed_finite", "m_st", "m_base", "m_wk", "m_end",
    "w_rows", "w_width", "y_errors", "y_error_rates", "y_n", "y_u", "y_s", "y_curve",
    "y_residual", "y_stacked", "y_rates", "y_q_next", "y_dq_hold",
) + tuple(name for name, _ in WORK_BLOCKS) + ("n_ip",)  # fmt: skip
#: Integer parameters: slots of ``ip``.
IP = {name: i for i, name in enumerate(_IP_NAMES)}
#: Float scalars: slots of the "sc" block of ``fp``.
SC = {
    name: i
    for i, name in enumerate((
        "kp", "kv", "decay", "h", "switch_ratio", "singular_tolerance", "max_joint_rate",
        "t_start", "t_end", "catch_up", "max_rate", "timing_slack", "pitch", "jump_share",
        "reach", "peak_s", "peak_c", "scale_max", "n_sc",
    ))
}  # fmt: skip
#: Persistent and per-step scalars: slots of ``st``.
ST = {
    name: i
    for i, name in enumerate((
        "has_last", "t_last", "tau_last", "nu_last", "alpha_last", "has_last_rate",
        "last_rate", "lead", "tau", "nu", "alpha", "delay", "point", "nu_committed",
        "rate0", "has_hold", "saturated", "binding_joint", "binding_kind", "n_st",
    ))
}  # fmt: skip
#: Why the kernel left a step to the general path (status codes > 0).
STATUS = (
    "ok", "non-finite state", "time", "task time", "at rest or final hold", "tangent",
    "ill-conditioned or singular 𝕁", "singular (u_1 ≈ 0)", "near singular", "lead switch",
    "temporal point tie", "dwell", "limits near", "joint rate", "redundancy rule",
    "task type",
)  # fmt: skip

# the slots as module constants (numba reads them as compile-time constants)
I_NV, I_K, I_ORDER, I_LAW, I_TP, I_AUTO, I_JUMPS, I_RED, I_TASK, I_RANK = range(10)
I_TROWS, I_TCOLS, I_PITCH, I_PERIOD = 10, 11, 12, 13
I_SERVO, I_LAG, I_BALANCE = 14, 15, 16  # servo kind (SERVOS index), a lag T > 0, the aim
P_O_SC, P_O_W, P_O_VEL, P_O_ACC = IP["o_sc"], IP["o_w"], IP["o_vel"], IP["o_acc"]
P_O_LOWER, P_O_UPPER, P_O_RANGED = IP["o_lower"], IP["o_upper"], IP["o_ranged"]
P_O_POINTS, P_O_OFFSETS = IP["o_points"], IP["o_offsets"]
P_O_COS, P_O_SIN = IP["o_cos"], IP["o_sin"]
P_O_CENTER, P_O_AXIS, P_O_TIMING = IP["o_center"], IP["o_axis"], IP["o_timing"]
P_O_LINE_POINT, P_O_LINE_DIR = IP["o_line_point"], IP["o_line_dir"]
P_M_ST, P_M_BASE, P_M_WK, P_M_END = IP["m_st"], IP["m_base"], IP["m_wk"], IP["m_end"]
P_W_ROWS, P_W_WIDTH = IP["w_rows"], IP["w_width"]
Y_ERR, Y_ERATE = IP["y_errors"], IP["y_error_rates"]
Y_N, Y_U, Y_S = IP["y_n"], IP["y_u"], IP["y_s"]
Y_CURVE, Y_RES, Y_MAT, Y_RATES = IP["y_curve"], IP["y_residual"], IP["y_stacked"], IP["y_rates"]
Y_QNEXT, Y_DQHOLD = IP["y_q_next"], IP["y_dq_hold"]
W_DES, W_COR, W_PTS = IP["w_des"], IP["w_cor"], IP["w_pts"]
W_JAC, W_ARC, W_MAT = IP["w_jac"], IP["w_arc"], IP["w_mat"]
W_GRAM, W_SHIFT, W_LOW = IP["w_gram"], IP["w_shift"], IP["w_low"]
W_JGRAM, W_JSHIFT, W_JLOW = IP["w_jgram"], IP["w_jshift"], IP["w_jlow"]
W_NULL, W_JNULL, W_Z, W_PREV, W_RULE, W_METRIC = (
    IP["w_null"], IP["w_jnull"], IP["w_z"], IP["w_prev"], IP["w_rule"], IP["w_metric"]
)
W_SCALE = IP["w_scale"]
W_N, W_X, W_RHS, W_PHI, W_CURVE = IP["w_n"], IP["w_x"], IP["w_rhs"], IP["w_phi"], IP["w_curve"]
W_TERMS, W_JT, W_U, W_S = IP["w_terms"], IP["w_jt"], IP["w_u"], IP["w_s"]
W_KNOWN, W_VEC = IP["w_known"], IP["w_vec"]
W_AIM, W_HOLD, W_TOOL, W_AIMTASK = IP["w_aim"], IP["w_hold"], IP["w_tool"], IP["w_aimtask"]
S_KP, S_KV, S_DECAY, S_H, S_SWITCH, S_SING, S_MAXRATE = range(7)
S_T0, S_T1, S_CATCH, S_MAXCLOCK, S_SLACK, S_PITCH = 7, 8, 9, 10, 11, 12
S_JUMP, S_REACH, S_PEAK_S, S_PEAK_C = 13, 14, 15, 16  # the servo's (servo.py, limits.py)
S_SCALEMAX = 17  # the time scaler's max_rate
T_HAS, T_T, T_TAU, T_NU, T_ALPHA, T_HASRATE, T_RATE, T_LEAD = range(8)
T_OTAU, T_ONU, T_OALPHA, T_ODELAY, T_OPOINT = 8, 9, 10, 11, 12
T_HASHOLD, T_SAT, T_BJOINT, T_BKIND = 15, 16, 17, 18  # the time scaler's outcome

#: The stages, cached on disk (a corrupt cache entry is rebuilt: :mod:`.cache`), compiled without
#: numba's Python and cfunc wrappers (:class:`.cache.StageDispatcher`: only compiled code calls
#: them; a call from Python raises TypeError): each wrapper was lowered, optimized and machine-
#: compiled for every stage at a cold start, for nothing. With the specializations made once
#: (no literal or layout duplicates, no slice copies: docs/design.md §15, "Start-up") a cold
#: ``speedratio-pin compile`` took 35.5-36.0 s against 42.3-43.3 s before, on one machine.
jit = cached_jit(python=False, boundscheck=False, nogil=True, error_model="numpy")
#: The kernels called from Python (:mod:`.fast`: step_entry, aim_entry, clock_at; the tests: a
#: few stages of linalg, kinematics_terms, metric_terms and servo_terms): with the wrappers.
entry = cached_jit(boundscheck=False, nogil=True, error_model="numpy")
#: The pipeline functions (a few calls of stages each): inlined into their caller at numba's
#: IR level, which saves the calls' argument passing (measured: 8 % of the kernel); the stages
#: themselves stay separate functions (inlining them too made the kernel slower).
pipeline = cached_jit(boundscheck=False, nogil=True, error_model="numpy", inline="always")
#: The block accessors (one slice each), inlined too: called with a constant slot (a literal
#: int to numba), a separate function would be compiled once per slot (25 and 14 of them,
#: measured), each a compile of its own at start-up.
accessor = pipeline


def work_layout(
    nv: int, k_points: int, order: int, motions: int = 1
) -> tuple[dict[str, int], int, int]:
    """(first row of each block of W, rows of W, width of W) for a robot, order, self-motions."""
    cols, d = nv - 1 + k_points, max(1, motions)
    rows: dict[str, int] = {}
    row = 0
    for name, size in WORK_BLOCKS:
        rows[name] = row
        row += size(nv, k_points, order, cols, d)
    return rows, row, max(cols, 3 * k_points, nv, 16)


def work_size(nv: int, k_points: int, order: int, motions: int = 1) -> int:
    """Floats of the work matrix W the step needs (the work part of ``mem``)."""
    _, rows, width = work_layout(nv, k_points, order, motions)
    return rows * width


@jit
def near(value, threshold):
    """True when ``value`` is within the margin of ``threshold``, or is not finite."""
    if not math.isfinite(value):
        return True
    if not math.isfinite(threshold):
        return False
    return abs(value - threshold) <= MARGIN * (abs(value) + abs(threshold)) + 1e-300


@accessor
def block(W, ip, slot, rows, width):
    """The block of W whose first row is ``ip[slot]``: W[row : row + rows, :width] (a view)."""
    row = ip[slot]
    return W[row : row + rows, :width]
