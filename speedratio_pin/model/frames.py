"""Frames of a Pinocchio model by name and type: the links, and a frame looked up by name."""

from __future__ import annotations

import pinocchio as pin

from ..checks import name as check_name
from ..checks import short
from ..exceptions import FrameTypeError, ModelTypeError, UnknownFrameError

__all__ = ["tip_frame_id"]


def _find_frame(model: pin.Model, name: str) -> int | None:
    """Id of the frame called ``name``, found by name and type.

    A link (BODY) first, then an OP, fixed-joint or joint frame, so that a link and a joint
    with the same name (so100 "gripper", z1 "gripperStator") resolve to the link.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        return None
    rank = {
        pin.FrameType.BODY: 0,
        pin.FrameType.OP_FRAME: 1,
        pin.FrameType.FIXED_JOINT: 2,
        pin.FrameType.JOINT: 3,
    }
    return min(matches, key=lambda i: (rank.get(model.frames[i].type, 4), i))


def _link_names(model: pin.Model) -> list[str]:
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name != "universe"]


def tip_frame_id(model: pin.Model, tip: str) -> int:
    """Frame id of ``tip`` in ``model``, or an error for a bad model or tip.

    Raises:
        ModelTypeError: ``model`` is not a ``pinocchio.Model``.
        FrameTypeError: ``tip`` is not a name.
        UnknownFrameError: no frame of that name (listing the links).
    """
    if not isinstance(model, pin.Model):
        raise ModelTypeError(f"model must be a pinocchio.Model, got {type(model).__name__}")
    check_name(tip, "tip", FrameTypeError, _link_names(model))
    tip_id = _find_frame(model, tip)
    if tip_id is None:
        raise UnknownFrameError(f"unknown tip frame {short(tip)}", tip, _link_names(model))
    return tip_id
