"""The compiled step's parameters, read from a :class:`Tracker` (the inputs of :mod:`.fast`).

:func:`unsupported` says why a tracker never takes the compiled path; :func:`float_parameters`
and :func:`integer_parameters` build ``fp`` and ``ip`` (:mod:`.layout`) from its robot, task,
limits and settings; :func:`settings` is what they are built from, for :mod:`.fast` to notice
settings changed in place.
"""

from __future__ import annotations

import numpy as np

from ..control.servo import SERVOS
from ..maths.redundancy import range_metric
from ..paths import Circle, Helix, Line
from ..paths.task import ConstantOrientation, PolynomialTiming
from .angles import CONTINUOUS
from .layout import IP, SC

__all__ = [
    "PARAMETERS", "unsupported", "settings", "task_mode", "float_parameters", "integer_parameters",
]  # fmt: skip

_ONE_DOF = {
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
}  # fmt: skip


def unsupported(tracker) -> str | None:
    """Why ``tracker`` never takes the compiled path (None: it can)."""
    robot = tracker.robot
    model = robot.model
    if robot._multi_dof or robot._has_mimic:
        return "multi-DOF or mimic joints"
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        if kind not in _ONE_DOF and kind not in CONTINUOUS:  # continuous: compiled.angles
            return f"joint kind {kind}"
    if list(model.supports[robot.tip_joint])[1:] != list(range(1, model.njoints)):
        return "the points' joint is not the end of one chain"
    if tracker.order not in (2, 3):
        return f"order {tracker.order}"
    return None


#: How many leading entries of :func:`settings` the kernel's parameters are built from.
PARAMETERS = 17


def settings(tracker) -> tuple:
    """What the compiled step depends on, read at every step to notice changes in place.

    The first :data:`PARAMETERS` entries are what the kernel's parameters are built from,
    beyond the gains and the period (the servo's kind, lag and balance too: ``simulate`` sets
    the lag in place); then the start, the period, the servo kind, the measurement delay and
    the feedback law (the path's eligibility and k_e).
    """
    scaler, servo = tracker.limiter, tracker.servo
    return (
        tracker.order, tracker.temporal_point, tracker.auto_lead, tracker.singular_tolerance,
        tracker.max_joint_rate, tracker.selector.switch_ratio, scaler.count_jumps,
        id(scaler.velocity), id(scaler.acceleration), tracker.task, tracker.clock.catch_up,
        servo.kind, servo.time_constant, servo.balance, scaler.jump_share, scaler.max_rate,
        tracker.clock.max_rate, tracker._started,
        tracker._period, tracker.servo.kind, tracker.measurement_delay,
        tracker.feedback,
    )  # fmt: skip


def task_mode(task) -> tuple[int, int, int, float]:
    """(mode, timing rows, timing columns, pitch): 1 helix, 2 line, 0 Python."""
    timing, curve = task.timing, task.curve
    if type(timing) is not PolynomialTiming or type(task.orientation) is not (ConstantOrientation):
        return 0, 1, 1, 0.0
    table = timing._derivative_coefficients
    rows, cols = len(table), max(len(r) for r in table)
    if type(curve) in (Helix, Circle):
        return 1, rows, cols, float(curve.pitch)
    if type(curve) is Line:
        return 2, rows, cols, 0.0
    return 0, 1, 1, 0.0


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


def _metric_block(robot) -> np.ndarray:
    """The redundancy metric's block: 1/s², then each joint's range ends and zone (nv each).

    The kernel's metric (:mod:`.metric_terms`) is :class:`.redundancy.RangeMetric`'s.
    """
    return np.concatenate([1.0 / robot.speed_scale**2, *range_metric(robot).ends()])


def float_parameters(tracker, task) -> tuple[np.ndarray, dict[str, int], tuple]:
    """(fp, the blocks' offsets in fp, task_mode(task)): scalars, limits, points, task."""
    robot, scaler, clock = tracker.robot, tracker.limiter, tracker.clock
    mode, rows, cols, pitch = task_mode(task)
    blocks = {
        "o_sc": np.zeros(SC["n_sc"]), "o_w": _metric_block(robot),
        "o_vel": scaler.velocity, "o_acc": scaler.acceleration,
        "o_lower": np.where(scaler._ranged, scaler.lower, 0.0),
        "o_upper": np.where(scaler._ranged, scaler.upper, 0.0),
        "o_ranged": scaler._ranged.astype(float), "o_points": robot.points_in_joint,
        **_task_arrays(task, mode, rows, cols, robot.num_points),
        "o_speed_finite": np.isfinite(scaler.velocity).astype(float),
    }  # fmt: skip
    flat = [np.ascontiguousarray(v, dtype=float).ravel() for v in blocks.values()]
    starts = np.cumsum([0] + [f.size for f in flat])
    fp = np.concatenate(flat)
    sc = fp[: SC["n_sc"]]
    sc[SC["switch_ratio"]] = tracker.selector.switch_ratio
    sc[SC["singular_tolerance"]] = tracker.singular_tolerance
    sc[SC["max_joint_rate"]] = tracker.max_joint_rate
    sc[SC["t_start"]], sc[SC["t_end"]] = clock.t_start, clock.t_end
    sc[SC["catch_up"]], sc[SC["max_rate"]] = clock.catch_up, clock.max_rate
    if mode:
        sc[SC["timing_slack"]] = 1e-9 * max(1.0, abs(task.timing.t_end))
    sc[SC["pitch"]] = pitch
    sc[SC["jump_share"]] = scaler.jump_share
    sc[SC["scale_max"]] = scaler.max_rate
    return fp, {name: int(s) for name, s in zip(blocks, starts)}, (mode, rows, cols, pitch)


def integer_parameters(tracker, offsets: dict, mode, rows, cols, pitch) -> np.ndarray:
    """The kernel's integer parameters: the float blocks' offsets and the step's settings."""
    robot, nv, k = tracker.robot, tracker.robot.nv, tracker.robot.num_points
    ip = np.zeros(IP["n_ip"], dtype=np.int64)
    for name, offset in offsets.items():
        ip[IP[name]] = offset
    point = tracker.temporal_point
    ip[IP["nv"]], ip[IP["K"]], ip[IP["order"]] = nv, k, tracker.order
    ip[IP["temporal_point"]] = -1 if point == "auto" else int(point)
    ip[IP["auto_lead"]] = int(tracker.auto_lead)
    ip[IP["count_jumps"]] = int(tracker.limiter.count_jumps)
    ip[IP["redundant"]] = int(nv > robot.task_rank)
    ip[IP["task_rank"]] = robot.task_rank
    ip[IP["task_mode"]], ip[IP["timing_rows"]], ip[IP["timing_cols"]] = mode, rows, cols
    ip[IP["has_pitch"]] = int(bool(pitch))
    ip[IP["has_period"]] = 1
    servo = tracker.servo
    lag = servo.kind == "position" and bool(servo.time_constant)
    ip[IP["servo"]], ip[IP["lag"]] = SERVOS.index(servo.kind), int(lag)
    ip[IP["balance"]] = int(servo.balance and (servo.kind == "velocity" or lag))  # Servo.peak
    return ip
