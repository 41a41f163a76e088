"""Control points of a :class:`Robot`: their checks, the default triangle, their OP frames."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..checks import real_array
from ..exceptions import ControlPointError, ControlPointTypeError
from ..tolerances import COLLINEAR_AREA

__all__ = ["check_points", "add_point_frames"]


def check_points(points, model: pin.Model, tip_frame: pin.Frame) -> np.ndarray:
    """Validate control points; default to the tip origin and two points on its x, y axes.

    Raises:
        ControlPointTypeError: ``points`` is not numbers.
        ControlPointError: not (1, 3) or (3, 3), not finite, or three collinear points.
    """
    if points is None:
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        joints = [data.oMi[j].translation for j in model.supports[tip_frame.parentJoint]]
        reach = sum(np.linalg.norm(b - a) for a, b in zip(joints[:-1], joints[1:]))
        size = 0.1 * max(reach, 0.1)
        return np.array([[0.0, 0, 0], [size, 0, 0], [0, size, 0]])
    arr = real_array(
        points, "control points", ControlPointError, ControlPointTypeError, finite=False
    )
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] not in (1, 3):
        raise ControlPointError(
            f"control points must have shape (1, 3) or (3, 3), got {arr.shape}",
            arr.shape,
            ["(1, 3)", "(3, 3)"],
        )
    if not np.all(np.isfinite(arr)):
        raise ControlPointError(f"control points must be finite, got {arr.tolist()}", arr)
    if arr.shape[0] == 3:
        span = max(np.linalg.norm(arr[1] - arr[0]), np.linalg.norm(arr[2] - arr[0]))
        area = np.linalg.norm(np.cross(arr[1] - arr[0], arr[2] - arr[0]))
        if span == 0.0 or area <= COLLINEAR_AREA * span**2:
            raise ControlPointError(
                f"the three control points {arr.tolist()} are collinear; choose points "
                "spanning a triangle",
                arr,
            )
    return arr


def add_point_frames(
    model: pin.Model, points: np.ndarray, tip_id: int, tip_frame: pin.Frame
) -> list[int]:
    """Add one OP frame per control point, on the tip frame's joint, to ``model``; their ids."""
    frame_ids = []
    for i, point in enumerate(points):
        placement = tip_frame.placement * pin.SE3(np.eye(3), point)
        frame = pin.Frame(
            f"speedratio_point{i}",
            tip_frame.parentJoint,
            tip_id,
            placement,
            pin.FrameType.OP_FRAME,
        )
        frame_ids.append(model.addFrame(frame, False))
    return frame_ids
