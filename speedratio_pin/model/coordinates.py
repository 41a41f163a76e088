"""Joints of a Pinocchio model by kind, and their velocity coordinates (:class:`Robot`).

A joint's kind fixes how its configuration block converts to one angle [rad] or position [m]
per velocity coordinate and back (:func:`_angles_of_joint`, :func:`_joint_of_angles`), which
entries of q must have unit norm, and which position limits apply per coordinate
(:func:`joint_layout`). A mimic joint has no coordinate of its own (:func:`_mimic_master`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..checks import name as check_name
from ..checks import short
from ..exceptions import FrameTypeError, ModelError, StateError, UnknownFrameError
from ..tolerances import NORM_TOLERANCE

__all__ = ["JointLayout", "joint_layout", "VELOCITY_SUFFIXES", "chain_mimics"]

#: Names of the velocity coordinates of multi-DOF joints, by Pinocchio joint type: the
#: coordinate ``c`` of joint ``j`` is named ``f"{j}_{c}"`` (e.g. ``base_x``, ``base_theta``).
VELOCITY_SUFFIXES = {
    "JointModelPlanar": ("x", "y", "theta"),
    "JointModelFreeFlyer": ("x", "y", "z", "wx", "wy", "wz"),
    "JointModelSpherical": ("wx", "wy", "wz"),
    "JointModelSphericalZYX": ("z", "y", "x"),
    "JointModelTranslation": ("x", "y", "z"),
}


def _joint_kind(joint) -> str:
    """Kind of a joint model.

    '1dof' (nq = nv = 1), 'continuous' (cos, sin), 'planar', 'freeflyer', 'spherical',
    'vector' (nq = nv, no constraint), 'mimic' or 'other'.
    """
    short = joint.shortname()
    if short == "JointModelMimic":
        return "mimic"
    if joint.nq == 1 and joint.nv == 1:
        return "1dof"
    if joint.nq == 2 and joint.nv == 1:
        return "continuous"
    if short == "JointModelPlanar":
        return "planar"
    if short == "JointModelFreeFlyer":
        return "freeflyer"
    if short == "JointModelSpherical":
        return "spherical"
    if joint.nq == joint.nv:
        return "vector"
    return "other"


def _angles_of_joint(kind: str, q: np.ndarray) -> np.ndarray:
    """Angles (one per velocity coordinate) of one joint from its configuration block."""
    if kind == "continuous":
        return np.array([math.atan2(q[1], q[0])])
    if kind == "planar":
        return np.array([q[0], q[1], math.atan2(q[3], q[2])])
    if kind == "freeflyer":
        rotation = pin.Quaternion(np.asarray(q[3:7], float)).normalized().matrix()
        return np.concatenate([q[:3], pin.log3(rotation)])
    if kind == "spherical":
        return np.asarray(pin.log3(pin.Quaternion(np.asarray(q, float)).normalized().matrix()))
    return np.array(q, dtype=float)


def _joint_of_angles(kind: str, a: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_angles_of_joint`."""
    if kind == "continuous":
        return np.array([math.cos(a[0]), math.sin(a[0])])
    if kind == "planar":
        return np.array([a[0], a[1], math.cos(a[2]), math.sin(a[2])])
    if kind == "freeflyer":
        return np.concatenate([a[:3], pin.Quaternion(pin.exp3(a[3:6])).coeffs()])
    if kind == "spherical":
        return np.asarray(pin.Quaternion(pin.exp3(a)).coeffs())
    return np.array(a, dtype=float)


def _mimic_master(model: pin.Model, j: int) -> tuple[str | None, float, float]:
    """(master joint name, multiplier, offset) of the mimic joint ``j``."""
    mimic = model.joints[j].extract()
    masters = [
        k
        for k in range(1, model.njoints)
        if model.joints[k].nv > 0 and model.joints[k].idx_v == mimic.idx_v
    ]
    master = model.names[masters[0]] if masters else None
    return master, float(mimic.scaling), float(mimic.offset)


class JointLayout(NamedTuple):
    """The joints with coordinates of a model, in velocity order (see :class:`Robot`).

    Attributes:
        joint_names: one name per joint with coordinates (mimic joints excluded).
        velocity_names: one name per velocity coordinate.
        velocity_joint: (nv,) index into ``joint_names`` of each velocity coordinate.
        blocks: (kind, q slice, v slice) per joint with coordinates.
        lower, upper: (nv,) position limits per velocity coordinate (±inf where none).
        unit_pairs: index in q of each (cos, sin) pair (continuous, planar joints).
        quaternions: index in q of each quaternion (free-flyer, spherical joints).
    """

    joint_names: list[str]
    velocity_names: list[str]
    velocity_joint: np.ndarray
    blocks: list[tuple[str, slice, slice]]
    lower: np.ndarray
    upper: np.ndarray
    unit_pairs: list[int]
    quaternions: list[int]

    def check_unit_norms(self, q: np.ndarray, hint: str = "") -> None:
        """A :class:`StateError` for a (cos, sin) pair or a quaternion of ``q`` off unit norm.

        Raises:
            StateError: a norm off 1 by more than :data:`~.tolerances.NORM_TOLERANCE`.
        """
        for i in self.unit_pairs:
            if abs(q[i] * q[i] + q[i + 1] * q[i + 1] - 1.0) > NORM_TOLERANCE:
                raise StateError(
                    f"q[{i}:{i + 2}] = {q[i : i + 2].tolist()} must be (cos, sin) of an angle"
                    f"{hint}",
                    q,
                )
        for i in self.quaternions:
            if abs(q[i : i + 4] @ q[i : i + 4] - 1.0) > NORM_TOLERANCE:
                raise StateError(f"q[{i}:{i + 4}] must be a unit quaternion (x, y, z, w)", q)

    def configuration(self, values: np.ndarray, neutral: np.ndarray) -> np.ndarray:
        """Q from one angle or position per velocity coordinate (``neutral`` elsewhere)."""
        q = neutral
        for kind, q_slice, v_slice in self.blocks:
            q[q_slice] = _joint_of_angles(kind, values[v_slice])
        return q

    def angles(self, q: np.ndarray) -> np.ndarray:
        """(nv,) one angle or position per velocity coordinate of a checked ``q``."""
        out = np.empty(len(self.velocity_names))
        for kind, q_slice, v_slice in self.blocks:
            out[v_slice] = _angles_of_joint(kind, q[q_slice])
        return out

    def coordinate_index(self, joint: str | int, mimic: dict, locked: dict) -> int:
        """Index of a velocity coordinate by name or index (see ``Robot.velocity_index``).

        Raises:
            FrameTypeError: ``joint`` is neither a name nor an index.
            UnknownFrameError: an unknown name, a multi-DOF, mimic (``mimic``) or locked
                (``locked``) joint, or an index out of range, with the valid choices.
        """
        choices, nv = self.velocity_names, len(self.velocity_names)
        if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
            if 0 <= joint < nv:
                return int(joint)
            raise UnknownFrameError(
                f"velocity coordinate index {short(joint)} out of range", joint, list(range(nv))
            )
        check_name(joint, "joint", FrameTypeError, choices)
        if joint in choices:
            return choices.index(joint)
        if joint in self.joint_names:
            coordinates = [
                n for n, k in zip(choices, self.velocity_joint) if self.joint_names[k] == joint
            ]
            raise UnknownFrameError(
                f"joint {short(joint)} has {len(coordinates)} velocity coordinates; name one",
                joint,
                coordinates,
            )
        if joint in mimic:
            raise UnknownFrameError(
                f"joint {short(joint)} mimics {short(mimic[joint][0])} and has no coordinate "
                "of its own",
                joint,
                [mimic[joint][0]],
            )
        if joint in locked:
            raise UnknownFrameError(f"joint {short(joint)} is locked", joint, choices)
        raise UnknownFrameError(f"unknown joint {short(joint)}", joint, choices)


def joint_layout(model: pin.Model) -> JointLayout:
    """Names, index maps and limits per joint and per velocity coordinate of ``model``.

    Raises:
        ModelError: a joint kind the tracker cannot index (the message names it).
    """
    joint_names: list[str] = []
    velocity_names: list[str] = []
    velocity_joint: list[int] = []
    blocks: list[tuple[str, slice, slice]] = []  # (kind, q slice, v slice) per joint
    lower, upper = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    unit_pairs: list[int] = []
    quaternions: list[int] = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = _joint_kind(joint)
        if joint.nv == 0:
            continue
        joint_name = model.names[j]
        q_slice = slice(joint.idx_q, joint.idx_q + joint.nq)
        v_slice = slice(joint.idx_v, joint.idx_v + joint.nv)
        if kind == "other":
            raise ModelError(
                f"joint {short(joint_name)} ({joint.shortname()}) has no angle convention here",
                joint_name,
            )
        velocity_joint += [len(joint_names)] * joint.nv
        joint_names.append(joint_name)
        blocks.append((kind, q_slice, v_slice))
        velocity_names += _coordinate_names(joint, joint_name)
        _write_limits(model, joint, kind, lower, upper)
        _add_unit_entry(joint, kind, unit_pairs, quaternions)
    if len(set(velocity_names)) != len(velocity_names):
        raise ModelError(f"velocity coordinate names clash: {velocity_names}")
    lower[lower <= -1e300], upper[upper >= 1e300] = -np.inf, np.inf  # Pinocchio: ±max float
    return JointLayout(
        joint_names,
        velocity_names,
        np.array(velocity_joint, dtype=int),
        blocks,
        lower,
        upper,
        unit_pairs,
        quaternions,
    )


def _coordinate_names(joint, joint_name: str) -> list[str]:
    """Names of a joint's velocity coordinates: its own name, or ``joint_c`` for each ``c``."""
    if joint.nv == 1:
        return [joint_name]
    suffixes = VELOCITY_SUFFIXES.get(joint.shortname(), range(joint.nv))
    return [f"{joint_name}_{c}" for c in suffixes]


def _write_limits(model: pin.Model, joint, kind: str, lower: np.ndarray, upper: np.ndarray):
    """Write a joint's position limits into ``lower``, ``upper`` (per velocity coordinate)."""
    q_slice = slice(joint.idx_q, joint.idx_q + joint.nq)
    v_slice = slice(joint.idx_v, joint.idx_v + joint.nv)
    low = np.asarray(model.lowerPositionLimit[q_slice], float)
    high = np.asarray(model.upperPositionLimit[q_slice], float)
    if kind in ("1dof", "vector"):
        lower[v_slice], upper[v_slice] = low, high
    elif kind in ("planar", "freeflyer"):  # translations keep their limits
        size = 2 if kind == "planar" else 3
        lower[joint.idx_v : joint.idx_v + size] = low[:size]
        upper[joint.idx_v : joint.idx_v + size] = high[:size]


def _add_unit_entry(joint, kind: str, unit_pairs: list[int], quaternions: list[int]) -> None:
    """Record where a joint's (cos, sin) pair or quaternion (unit norm) sits in q."""
    if kind == "continuous":
        unit_pairs.append(joint.idx_q)
    elif kind == "planar":
        unit_pairs.append(joint.idx_q + 2)
    elif kind == "freeflyer":
        quaternions.append(joint.idx_q + 3)
    elif kind == "spherical":
        quaternions.append(joint.idx_q)


def chain_mimics(model: pin.Model, tip: str, tip_frame: pin.Frame) -> dict:
    """The mimic joints (name -> master) of a model that is one chain to ``tip``.

    Raises:
        ModelError: joints off the chain to ``tip``, no movable joint, or control-point frames
            of a Robot already in the model.
    """
    chain = set(model.supports[tip_frame.parentJoint])
    mimic = {}
    for j in range(1, model.njoints):
        if _joint_kind(model.joints[j]) == "mimic":
            master = _mimic_master(model, j)
            mimic[model.names[j]] = master
    if any(j not in chain for j in range(1, model.njoints)):
        raise ModelError(f"model has joints outside the chain to {short(tip)}; use from_urdf")
    if model.nv == 0:
        raise ModelError(f"no movable joint between the base and {short(tip)}", tip)
    if any(f.name.startswith("speedratio_point") for f in model.frames):
        raise ModelError(
            "model already has speedratio_point frames (a Robot's model); use "
            "robot.with_points(...) for other control points"
        )
    return mimic
