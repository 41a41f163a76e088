"""A URDF reduced to the chain from the base to a tip (:meth:`Robot.from_urdf`).

:func:`load_chain` loads the file (:func:`.urdf.load_urdf`), picks the default tip, checks the
locked values, holds every joint off the chain (and the mimic joints whose master is held) and
builds Pinocchio's reduced model, with the values of everything held.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..checks import is_file, real_array, real_number, short, short_path
from ..checks import name as check_name
from ..exceptions import FrameTypeError, ModelError, ModelTypeError, UnknownFrameError
from ..tolerances import RANGE_SLACK
from .coordinates import _angles_of_joint, _joint_kind, _joint_of_angles, _mimic_master
from .frames import _find_frame, _link_names
from .urdf import ROOT_JOINTS, UrdfTree, captured_output, load_urdf, tip_candidates

__all__ = ["Chain", "load_chain"]


class Chain(NamedTuple):
    """The arguments of :class:`Robot` that :func:`load_chain` gives.

    Attributes:
        model: Pinocchio model of the chain to ``tip`` (every other joint held).
        tip: the tip link (or frame) name.
        path: the URDF file.
        locked: values of the held joints by name (:attr:`Robot.locked`).
        root_joint: None, "planar" or "freeflyer".
        parser_output: what the URDF parser printed while loading, else "".
    """

    model: pin.Model
    tip: str
    path: Path
    locked: dict
    root_joint: str | None
    parser_output: str


def load_chain(
    path: str | Path,
    tip: str | None = None,
    locked: Mapping[str, float] | None = None,
    root_joint: str | None = None,
) -> Chain:
    """Load a URDF and reduce it to the chain to ``tip`` (arguments of :meth:`Robot.from_urdf`).

    Raises:
        ModelTypeError, ModelError, UnknownFrameError: as :meth:`.Robot.from_urdf`.
    """
    path, root = _checked_arguments(path, locked, root_joint)
    full, tree = load_urdf(path, root)
    if full.nv == 0:
        raise ModelError(f"URDF {short_path(path)} has no movable joint", str(path))
    tip, tip_id = _checked_tip(full, tree, path, tip)
    chain = set(full.supports[full.frames[tip_id].parentJoint])
    mimics = {
        j: _mimic_master(full, j)
        for j in range(1, full.njoints)
        if _joint_kind(full.joints[j]) == "mimic"
    }
    locked = dict(locked or {})
    reference = pin.neutral(full)
    values = _locked_reference(full, locked, mimics, reference)
    to_lock = _joints_to_lock(full, chain, mimics, locked)
    for j in range(1, full.njoints):
        if j not in to_lock:
            _check_kept_joint(full, tree, j)
    model = _reduced_model(full, to_lock, reference, path, tip)
    _add_held_values(full, to_lock, mimics, reference, values)
    return Chain(model, tip, path, values, root, tree.parser_output)


def _checked_arguments(path, locked, root_joint: str | None) -> tuple[Path, str | None]:
    """The URDF path and the root joint (None for "fixed"), or an error for a bad argument."""
    if not isinstance(path, (str, os.PathLike)):
        raise ModelTypeError(f"URDF path must be a string or a Path, got {short(path)}", path)
    path = Path(path)
    if not is_file(path):
        raise ModelError(f"URDF file not found: {short_path(path)}", str(path))
    if root_joint is not None:
        check_name(root_joint, "root_joint", ModelTypeError, ROOT_JOINTS)
        if root_joint not in ROOT_JOINTS:
            raise ModelError(f"unknown root_joint {short(root_joint)}", root_joint, ROOT_JOINTS)
    root = None if root_joint in (None, "fixed") else root_joint
    if locked is not None and not isinstance(locked, Mapping):
        raise ModelTypeError(
            f"locked must map joint names to values, e.g. {{'elbow': 0.5}}, got {short(locked)}",
            locked,
        )
    return path, root


def _checked_tip(full: pin.Model, tree: UrdfTree, path: Path, tip: str | None) -> tuple[str, int]:
    """The tip (the default one for None) and its frame id in ``full``."""
    links = _link_names(full)
    if tip is None:
        tip = _default_tip(full, tree, path)
    check_name(tip, "tip", FrameTypeError, links)
    tip_id = _find_frame(full, tip)
    if tip_id is None:
        raise UnknownFrameError(f"unknown tip frame {short(tip)} in {path.name}", tip, links)
    return tip, tip_id


def _joints_to_lock(full: pin.Model, chain: set[int], mimics: dict, locked: dict) -> set[int]:
    """The joints held: off the chain, named in ``locked``, or mimics of a held master."""
    to_lock = {j for j in range(1, full.njoints) if j not in chain or full.names[j] in locked}
    for j, (master, _, _) in mimics.items():  # a mimic follows its master, held or not
        if master is None or full.getJointId(master) in to_lock:
            to_lock.add(j)
    return to_lock


def _reduced_model(
    full: pin.Model, to_lock: set[int], reference: np.ndarray, path: Path, tip: str
) -> pin.Model:
    """Pinocchio's reduced model with the ``to_lock`` joints held at ``reference``."""
    renamed = _rename_clashing_joints(full, to_lock)
    with captured_output() as printed:
        try:
            model = pin.buildReducedModel(full, sorted(to_lock), reference) if to_lock else full
            error = None
        except (RuntimeError, ValueError) as exc:
            error = exc
    if error is not None:
        said = f"; {printed[0]}" if printed and printed[0] else ""
        raise ModelError(f"cannot reduce {path.name} to the chain to {short(tip)}: {error}{said}")
    for i, frame in enumerate(model.frames):  # the held joints' frames get their names back
        if frame.name in renamed:
            frame.name = renamed[frame.name]
            model.frames[i] = frame
    for temporary, original in renamed.items():
        full.names[full.getJointId(temporary)] = original
    return model


def _add_held_values(
    full: pin.Model, to_lock: set[int], mimics: dict, reference: np.ndarray, values: dict
) -> None:
    """Add to ``values`` the held joints not locked by name: mimics and joints off the chain."""
    for j in sorted(to_lock):
        joint_name, kind = full.names[j], _joint_kind(full.joints[j])
        if kind == "mimic":
            master, scaling, offset = mimics[j]
            if master is not None:  # a kept master is held here at its reference value
                held = values.get(master, reference[full.joints[full.getJointId(master)].idx_q])
                values[joint_name] = float(scaling * held + offset)
            continue
        if joint_name not in values:  # off the chain, at neutral
            joint = full.joints[j]
            block = reference[joint.idx_q : joint.idx_q + joint.nq]
            held = _angles_of_joint(kind, block)
            values[joint_name] = float(held[0]) if joint.nv == 1 else held.tolist()


_CLASH = "speedratio_joint:"


def _rename_clashing_joints(full: pin.Model, to_lock: set[int]) -> dict[str, str]:
    """Rename the held joints that share a link's name (so100 "gripper").

    Pinocchio's model reduction looks their frames up by name alone and fails on the clash.
    Returns {temporary name: name}.
    """
    links = set(_link_names(full))
    renamed = {}
    for j in to_lock:
        original = full.names[j]
        if original in links:
            temporary = _CLASH + original
            full.names[j] = temporary
            for i, frame in enumerate(full.frames):
                if frame.name == original and frame.type == pin.FrameType.JOINT:
                    frame.name = temporary
                    full.frames[i] = frame
            renamed[temporary] = original
    return renamed


def _default_tip(full: pin.Model, tree: UrdfTree, path: Path) -> str:
    """The one end of the arm (see :meth:`Robot.from_urdf`), or a :class:`ModelError`.

    Candidate links that share their origin on one body (the UR5's ``ee_link`` and ``tool0``)
    are one tip point, and the last in the file is taken, as before.
    """
    groups = tip_candidates(tree, [f.name for f in full.frames])
    if not groups:  # no link moves by a URDF joint (a bare mobile base): the last link
        return _link_names(full)[-1]
    candidates = [link for links in groups.values() for link in links]
    tips = set()  # distinct tip points: (carrying joint, origin in its frame) [nm]
    for link in candidates:
        frame = full.frames[_find_frame(full, link)]
        origin = tuple(np.round(np.asarray(frame.placement.translation) * 1e9).astype(int))
        tips.add((frame.parentJoint, origin))
    if len(tips) == 1:
        return candidates[-1]
    where = ", ".join(f"{joint}: {links}" for joint, links in groups.items())
    raise ModelError(
        f"URDF {path.name} has {len(tips)} possible tips at different places ({where}); "
        "pass tip=...",
        None,
        candidates,
    )


def _locked_reference(full: pin.Model, locked: dict, mimics: dict, reference: np.ndarray) -> dict:
    """Write the locked values into ``reference`` (q of ``full``); their recorded values."""
    joints = [full.names[j] for j in range(1, full.njoints) if full.joints[j].nv > 0]
    mimic_names = {full.names[j]: m for j, m in mimics.items()}
    values = {}
    for key, value in locked.items():
        check_name(key, "locked joint name", FrameTypeError, joints)
        if key in mimic_names:
            master = mimic_names[key][0]
            raise ModelError(
                f"joint {short(key)} mimics {short(master)}: it follows its master; "
                f"lock {short(master)}",
                key,
                [master],
            )
        if not full.existJointName(key) or key == "universe":
            raise UnknownFrameError(f"unknown locked joint {short(key)}", key, joints)
        j = full.getJointId(key)
        joint, kind = full.joints[j], _joint_kind(full.joints[j])
        what = f"locked value of {short(key)}"
        if joint.nv == 1:
            number = real_number(value, what, ModelError, ModelTypeError)
            if kind == "1dof":
                low = float(full.lowerPositionLimit[joint.idx_q])
                high = float(full.upperPositionLimit[joint.idx_q])
                inside = low - RANGE_SLACK <= number <= high + RANGE_SLACK
                if low > high or (low < high and not inside):
                    raise ModelError(
                        f"{what} is {short(number)}, outside the joint's range [{low:g}, {high:g}]",
                        value,
                        [f"[{low:g}, {high:g}]"],
                    )
            block = _joint_of_angles(kind, np.array([number]))
            values[key] = number
        else:
            angles = real_array(value, what, ModelError, ModelTypeError, shape=(joint.nv,))
            block = _joint_of_angles(kind, angles)
            values[key] = angles.tolist()
        reference[joint.idx_q : joint.idx_q + joint.nq] = block
    return values


def _check_kept_joint(full: pin.Model, tree: UrdfTree, j: int) -> None:
    """A joint left movable must have an axis and limits with lower <= upper."""
    joint_name, joint = full.names[j], full.joints[j]
    written = tree.joints.get(joint_name)
    if written is not None and written.axis is not None:
        if not np.linalg.norm(written.axis) > 0:
            raise ModelError(
                f"joint {short(joint_name)} has a zero axis {list(written.axis)}: it cannot move",
                joint_name,
            )
    if _joint_kind(joint) == "1dof":
        low = float(full.lowerPositionLimit[joint.idx_q])
        high = float(full.upperPositionLimit[joint.idx_q])
        if low > high:
            raise ModelError(
                f"joint {short(joint_name)} has lower limit {low:g} > upper limit {high:g}",
                joint_name,
            )
