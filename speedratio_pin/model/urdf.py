"""Reading a URDF: Pinocchio's parser with its C++ output captured, and the checks it skips.

Pinocchio (urdfdom) prints its parse errors to the process's stderr, accepts a joint axis of
zero length and limits with lower > upper, and silently drops a joint whose child link already
has a parent (a closed loop). :func:`load_urdf` runs the parser with file descriptors 1 and 2
redirected to a temporary file, puts what it printed into the :class:`ModelError`, and reads
the XML itself for the link tree, the joint table and these checks. :func:`tip_candidates`
gives the links a default tip could mean.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..checks import short, short_path
from ..exceptions import ModelError

__all__ = ["UrdfJoint", "UrdfTree", "load_urdf", "captured_output", "ROOT_JOINTS"]

#: Optional root joints of :func:`load_urdf`: a mobile base moving in the world's xy plane, or
#: floating freely. The root joint is named :data:`ROOT_JOINT_NAME`.
ROOT_JOINTS = ("fixed", "planar", "freeflyer")
ROOT_JOINT_NAME = "base"
MOVABLE = ("revolute", "continuous", "prismatic", "planar", "floating")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of the file, as written."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, float, float] | None
    mimic: tuple[str, float, float] | None  # (master joint, multiplier, offset)


@dataclass
class UrdfTree:
    """The link tree of a URDF: joints by name and by child link, children by parent link."""

    joints: dict[str, UrdfJoint] = field(default_factory=dict)
    by_child: dict[str, UrdfJoint] = field(default_factory=dict)
    children: dict[str, list[UrdfJoint]] = field(default_factory=dict)
    links: list[str] = field(default_factory=list)
    #: What the C++ parser printed (warnings on a file that loads), else "".
    parser_output: str = ""

    def moving(self, link: str) -> bool:
        """True when a movable URDF joint lies between the root and ``link``."""
        while link in self.by_child:
            joint = self.by_child[link]
            if joint.type in MOVABLE:
                return True
            link = joint.parent
        return False

    def carrier(self, link: str) -> str | None:
        """The nearest movable joint above ``link`` (None: rigidly fixed to the root)."""
        while link in self.by_child:
            joint = self.by_child[link]
            if joint.type in MOVABLE:
                return joint.name
            link = joint.parent
        return None

    def has_movable_below(self, link: str) -> bool:
        """True when a movable joint lies in the subtree of ``link``."""
        stack = [link]
        while stack:
            for joint in self.children.get(stack.pop(), []):
                if joint.type in MOVABLE:
                    return True
                stack.append(joint.child)
        return False


@contextlib.contextmanager
def captured_output() -> Iterator[list[str]]:
    """Redirect file descriptors 1 and 2 (C++ std::cout/cerr) to a temporary file.

    Yields a list that holds the captured text once the block ends. Where the descriptors
    cannot be duplicated (closed), the block runs uncaptured.
    """
    captured: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:
        yield captured
        return
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            captured.append(sink.read().decode("utf-8", errors="replace").strip())


def _floats(text: str | None, default: tuple[float, ...], what: str) -> tuple[float, ...]:
    """The numbers of an attribute (``default`` when it is absent), else a ModelError."""
    if text is None:
        return default
    try:
        values = tuple(float(x) for x in text.split())
    except ValueError:
        values = ()
    if not values or not all(np.isfinite(values)):
        raise ModelError(f"{what}: {short(text)} is not a list of finite numbers", text)
    return values


def read_tree(path: Path, text: bytes) -> UrdfTree:
    """The link tree and joint table of the URDF ``text`` (read from ``path``).

    Raises:
        ModelError: XML that is not a URDF robot, or a joint axis or origin that is not numbers.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(
            f"cannot parse URDF {short_path(path)}: not well-formed XML ({exc})", str(path)
        ) from exc
    tree = UrdfTree()
    tree.links = [link.get("name", "") for link in root.findall("link")]
    for element in root.findall("joint"):
        name, kind = element.get("name", ""), element.get("type", "")
        parent, child = element.find("parent"), element.find("child")
        if parent is None or child is None:
            continue  # the parser has reported it
        axis_element = element.find("axis")
        axis: tuple[float, float, float] | None = None
        if kind in ("revolute", "continuous", "prismatic", "planar"):
            text_axis = axis_element.get("xyz") if axis_element is not None else None
            values = _floats(text_axis, (1.0, 0.0, 0.0), f"joint {short(name)} axis")
            if len(values) != 3:
                raise ModelError(
                    f"joint {short(name)}: axis {short(text_axis)} must have 3 numbers", name
                )
            axis = (values[0], values[1], values[2])
        mimic = None
        mimic_element = element.find("mimic")
        if mimic_element is not None and kind in MOVABLE:
            multiplier = _floats(mimic_element.get("multiplier"), (1.0,), f"mimic of {short(name)}")
            offset = _floats(mimic_element.get("offset"), (0.0,), f"mimic of {short(name)}")
            mimic = (mimic_element.get("joint", ""), multiplier[0], offset[0])
        joint = UrdfJoint(name, kind, parent.get("link", ""), child.get("link", ""), axis, mimic)
        if joint.child in tree.by_child:
            first = tree.by_child[joint.child]
            raise ModelError(
                f"URDF {path.name}: link {short(joint.child)} has two parents, through joints "
                f"{short(first.name)} and {short(name)} (a closed loop); URDF describes trees "
                "only: remove one of the joints",
                joint.child,
                [first.name, name],
            )
        tree.joints[name] = joint
        tree.by_child[joint.child] = joint
        tree.children.setdefault(joint.parent, []).append(joint)
    return tree


def load_urdf(path: Path, root_joint: str | None = None) -> tuple[pin.Model, UrdfTree]:
    """Pinocchio model (mimic joints as mimics) and link tree of the URDF at ``path``.

    Args:
        path: an existing file.
        root_joint: None or "fixed" (the root link is the world), "planar" or "freeflyer".

    Raises:
        ModelError: the file cannot be read, or Pinocchio cannot parse it (its message is kept).
    """
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"cannot read URDF {short_path(path)}: {exc}", str(path)) from exc
    tree = read_tree(path, text)
    args: list = [str(path)]
    if root_joint == "planar":
        args += [pin.JointModelPlanar(), ROOT_JOINT_NAME]
    elif root_joint == "freeflyer":
        args += [pin.JointModelFreeFlyer(), ROOT_JOINT_NAME]
    with captured_output() as printed:
        try:
            model, error = pin.buildModelFromUrdf(*args, mimic=True), None
        except (RuntimeError, ValueError, TypeError) as exc:
            model, error = None, exc
    output = printed[0] if printed else ""
    if error is not None:
        detail = f"{error}" + (f"; the parser said: {output}" if output else "")
        raise ModelError(f"cannot parse URDF {short_path(path)}: {detail}", str(path)) from error
    tree.parser_output = output
    return model, tree


def tip_candidates(tree: UrdfTree, frame_order: list[str]) -> dict[str | None, list[str]]:
    """Links a default tip could mean, grouped by the movable joint that carries them.

    Candidates are the leaf links that move, and every link that a fixed joint attaches and
    below which a movable joint follows (a tool flange carrying a gripper's joints). Links
    riding on the same joint are one rigid body; each group lists its links in the model's
    frame order.
    """
    has_children = {joint.parent for joint in tree.joints.values()}
    candidates = [
        link
        for link in tree.links
        if tree.moving(link)
        and (
            link not in has_children
            or (
                link in tree.by_child
                and tree.by_child[link].type == "fixed"
                and tree.has_movable_below(link)
            )
        )
    ]
    position = {name: i for i, name in enumerate(frame_order)}
    groups: dict[str | None, list[str]] = {}
    for link in sorted(candidates, key=lambda n: position.get(n, -1)):
        groups.setdefault(tree.carrier(link), []).append(link)
    return groups
