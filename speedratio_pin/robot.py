"""Robot model with control points, and its kinematics along a joint curve (paper Sec. 2.3).

A :class:`Robot` wraps a Pinocchio model reduced to the chain from the base to the tip link, with
one OP frame per control point. :meth:`Robot.state` returns a :class:`KinematicState`, which
computes forward kinematics and Jacobians once for one configuration (like pink's
``Configuration``) and gives the derivatives d^k r_i / dλ^k of every control point along a joint
curve θ(λ) with known derivatives θ', θ'', θ''' (Eq. 9 and App. A).
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import (
    ControlPointError,
    ModelError,
    OrderError,
    StateError,
    UnknownFrameError,
)
from .jets import point_jets

__all__ = ["Robot", "KinematicState", "example_robot_path", "EXAMPLE_ROBOTS", "ROBOTS_DIR"]


def _robots_dir() -> Path:
    """The shipped URDFs: package data ``speedratio_pin.robots`` (the repository's robots/)."""
    try:
        return Path(str(importlib.resources.files("speedratio_pin.robots")))
    except ModuleNotFoundError:  # a source checkout whose editable install predates the mapping
        return Path(__file__).resolve().parent.parent / "robots"


#: Directory of the URDFs shipped with speedratio-pin (the paper's 6R and 3R).
ROBOTS_DIR = _robots_dir()

#: Named robots: (path relative to example-robot-data's ``robots/`` or ours, default tip link).
EXAMPLE_ROBOTS: dict[str, tuple[str, str]] = {
    "sixr": ("speedratio-pin:sixr.urdf", "wrist"),
    "spatial3r": ("speedratio-pin:spatial3r.urdf", "wrist"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
}

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Highest order of :meth:`KinematicState.curve_derivative`: Pinocchio up to 3, jets above.
MAX_CURVE_ORDER = 6


def _example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data, found from its file list."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover
        raise ModelError(
            "example-robot-data is not installed (pip install example-robot-data)"
        ) from exc
    for file in dist.files or ():
        parts = Path(file).parts
        if "example-robot-data" in parts and "robots" in parts:
            root = Path(*parts[: parts.index("robots") + 1])
            return Path(dist.locate_file(root))
    raise ModelError("cannot locate the robots/ folder of example-robot-data")  # pragma: no cover


def example_robot_path(name: str) -> Path:
    """Path of the URDF of a named robot (:data:`EXAMPLE_ROBOTS`)."""
    if name not in EXAMPLE_ROBOTS:
        raise ModelError(f"unknown example robot {name!r}", name, sorted(EXAMPLE_ROBOTS))
    relative, _ = EXAMPLE_ROBOTS[name]
    if relative.startswith("speedratio-pin:"):
        return ROBOTS_DIR / relative.split(":", 1)[1]
    return _example_robot_data_dir() / relative


class Robot:
    """A serial chain from the base to ``tip`` with K control points fixed to the tip link.

    Attributes:
        model: Pinocchio model of the chain (other joints locked), with one OP frame per point.
        tip: name of the tip frame.
        points: (K, 3) control points in the tip frame [m]; K is 1 or 3 (non-collinear).
        urdf_path: the URDF the model was built from.
        nv: number of joints (velocity dimension).
        joint_names: joint names in velocity order.
        lower, upper: (nq,) joint position limits from the URDF [rad or m].
        locked: values of the locked joints by name [rad or m].
    """

    def __init__(
        self,
        model: pin.Model,
        tip: str,
        points: np.ndarray | Sequence[Sequence[float]] | None = None,
        urdf_path: Path | None = None,
        locked: Mapping[str, float] | None = None,
    ):
        if not model.existFrame(tip):
            names = [f.name for f in model.frames if f.name != "universe"]
            raise UnknownFrameError(f"unknown tip frame {tip!r}", tip, names)
        self.tip = tip
        self.urdf_path = urdf_path
        self.locked = dict(locked or {})
        tip_frame = model.frames[model.getFrameId(tip)]
        chain = set(model.supports[tip_frame.parentJoint])
        if any(j not in chain for j in range(1, model.njoints)):
            raise ModelError(f"model has joints outside the chain to {tip!r}; use from_urdf")
        if model.nv == 0:
            raise ModelError(f"no movable joint between the base and {tip!r}", tip)
        if any(f.name.startswith("speedratio_point") for f in model.frames):
            raise ModelError(
                "model already has speedratio_point frames (a Robot's model); use "
                "robot.with_points(...) for other control points"
            )
        self._chain_model = pin.Model(model)
        model = pin.Model(model)  # our control-point frames go into a copy, not the caller's
        self.model = model
        self.points = self._check_points(points, model, tip_frame)
        self.frame_ids = []
        for i, point in enumerate(self.points):
            placement = tip_frame.placement * pin.SE3(np.eye(3), point)
            frame = pin.Frame(
                f"speedratio_point{i}",
                tip_frame.parentJoint,
                model.getFrameId(tip),
                placement,
                pin.FrameType.OP_FRAME,
            )
            self.frame_ids.append(model.addFrame(frame, False))
        self.point_joint = tip_frame.parentJoint
        self.point_placements = [model.frames[f].placement for f in self.frame_ids]
        self.points_joint = np.array([p.translation for p in self.point_placements])
        self.nq, self.nv = model.nq, model.nv
        self.joint_names = [
            model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0
        ]
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.data = model.createData()

    @staticmethod
    def _check_points(points, model: pin.Model, tip_frame: pin.Frame) -> np.ndarray:
        """Validate control points; default to the tip origin and two points on its x, y axes."""
        if points is None:
            data = model.createData()
            pin.framesForwardKinematics(model, data, pin.neutral(model))
            joints = [data.oMi[j].translation for j in model.supports[tip_frame.parentJoint]]
            reach = sum(np.linalg.norm(b - a) for a, b in zip(joints[:-1], joints[1:]))
            size = 0.1 * max(reach, 0.1)
            return np.array([[0.0, 0, 0], [size, 0, 0], [0, size, 0]])
        arr = np.asarray(points, dtype=float)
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
            if span == 0.0 or area <= 1e-6 * span**2:
                raise ControlPointError(
                    f"the three control points {arr.tolist()} are collinear; choose points "
                    "spanning a triangle",
                    arr,
                )
        return arr

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tip: str | None = None,
        points=None,
        locked: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a URDF, keep the chain from the base to ``tip`` and lock every other joint.

        Args:
            path: URDF file.
            tip: tip link (or frame) name; default: the last frame of the model.
            points: (K, 3) control points in the tip frame [m]; default: see :class:`Robot`.
            locked: joints to hold fixed, by name, with their values [rad or m]. Joints off the
                chain to ``tip`` are always locked (at these values, else at neutral); a chain
                joint named here is locked too (e.g. to remove the redundancy of a 7-DOF arm).
        """
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {str(path)!r}", str(path))
        try:
            full = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"cannot parse URDF {str(path)!r}: {exc}", str(path)) from exc
        if full.nv == 0:
            raise ModelError(f"URDF {str(path)!r} has no movable joint", str(path))
        tip = tip or full.frames[len(full.frames) - 1].name
        if not full.existFrame(tip):
            names = [f.name for f in full.frames if f.name != "universe"]
            raise UnknownFrameError(f"unknown tip frame {tip!r} in {path.name}", tip, names)
        chain = set(full.supports[full.frames[full.getFrameId(tip)].parentJoint])
        locked = dict(locked or {})
        unknown = [name for name in locked if not full.existJointName(name)]
        if unknown:
            raise UnknownFrameError(
                f"unknown locked joint(s) {unknown}", unknown, list(full.names)[1:]
            )
        reference = pin.neutral(full)
        for name, value in locked.items():
            joint = full.joints[full.getJointId(name)]
            if joint.nq == 2 and joint.nv == 1 and np.ndim(value) == 0:  # continuous: angle
                value = [np.cos(value), np.sin(value)]
            reference[joint.idx_q : joint.idx_q + joint.nq] = value
        to_lock = [j for j in range(1, full.njoints) if j not in chain or full.names[j] in locked]
        model = pin.buildReducedModel(full, to_lock, reference) if to_lock else full
        values = {}
        for j in to_lock:
            joint, name = full.joints[j], full.names[j]
            held = reference[joint.idx_q : joint.idx_q + joint.nq]
            if joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
                values[name] = float(np.arctan2(held[1], held[0]))
            elif joint.nq == 1:
                values[name] = float(held[0])
        return cls(model, tip, points, urdf_path=path, locked=values)

    @classmethod
    def from_example(cls, name: str, tip: str | None = None, points=None, **kwargs) -> Robot:
        """A named robot: ``sixr``, ``spatial3r`` (ours) or an example-robot-data arm."""
        path = example_robot_path(name)
        return cls.from_urdf(path, tip or EXAMPLE_ROBOTS[name][1], points, **kwargs)

    @property
    def num_points(self) -> int:
        """Number K of control points."""
        return len(self.points)

    def check_configuration(self, q) -> np.ndarray:
        """``q`` as a float array of size nq, or a :class:`StateError`."""
        return _check_vector(q, self.nq, "q")

    def check_velocity(self, v, name: str = "dq") -> np.ndarray:
        """A tangent vector as a float array of size nv, or a :class:`StateError`."""
        return _check_vector(v, self.nv, name)

    def state(self, q) -> KinematicState:
        """Kinematics at configuration ``q`` (computed once, then cached)."""
        return KinematicState(self, self.check_configuration(q))

    def integrate(self, q, v) -> np.ndarray:
        """``q ⊕ v`` on the configuration manifold (continuous joints have nq = 2, nv = 1)."""
        return pin.integrate(self.model, q, v)

    def with_points(self, points) -> Robot:
        """The same arm with other control points (tip frame) [m]."""
        return Robot(self._chain_model, self.tip, points, self.urdf_path, self.locked)

    def tip_pose(self, q) -> pin.SE3:
        """World pose of the tip frame at ``q``."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.check_configuration(q))
        return pin.SE3(data.oMf[self.model.getFrameId(self.tip)])

    def positions(self, q) -> np.ndarray:
        """World positions (K, 3) [m] of the control points at ``q`` (forward kinematics only)."""
        pin.forwardKinematics(self.model, self.data, self.check_configuration(q))
        joint = self.data.oMi[self.point_joint]
        return self.points_joint @ joint.rotation.T + joint.translation

    def __repr__(self) -> str:
        return f"Robot({self.urdf_path and self.urdf_path.name!r}, tip={self.tip!r}, nv={self.nv})"


def _check_vector(x, size: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise StateError(f"{name} must have shape ({size},), got {np.shape(x)}", np.shape(x))
    if not math.isfinite(arr @ arr) and not np.all(np.isfinite(arr)):
        raise StateError(f"{name} has non-finite entries: {arr.tolist()}", arr)
    return arr


class KinematicState:
    """Kinematics of a :class:`Robot` at one configuration, computed once.

    Positions and Jacobians are computed on construction. The robot's Pinocchio ``Data`` is
    reused (creating one costs more than a whole kinematics pass), and every call that needs it
    recomputes from ``q``; so states stay valid, but a robot must not be used from two threads.

    Attributes:
        q: (nq,) configuration (read-only).
    """

    def __init__(self, robot: Robot, q: np.ndarray):
        self.robot = robot
        self.q = q.copy()
        self.q.setflags(write=False)
        model, data = robot.model, robot.data
        pin.computeJointJacobians(model, data, self.q)
        joint = data.oMi[robot.point_joint]
        #: (K, 3) world positions r_i of the control points [m].
        self.positions = robot.points_joint @ joint.rotation.T + joint.translation
        #: (K, 3, nv) point Jacobians dr_i/dθ, LOCAL_WORLD_ALIGNED [m/rad] (Eq. 8).
        self.jacobians = np.array(
            [pin.getFrameJacobian(model, data, f, _LWA)[:3] for f in robot.frame_ids]
        )

    def curve_derivative(self, jet: Sequence[np.ndarray]) -> np.ndarray:
        """d^p r_i/dλ^p, p = len(jet), along a joint curve with θ^(k) = ``jet[k-1]``: (K, 3) [m].

        p = 1 is J θ'; p = 2 the classical acceleration at (θ', θ''); p = 3 uses
        ``getPointClassicAccelerationDerivatives``: a_dq θ' + a_dv θ'' + a_da θ^(3); above, a
        Taylor-mode propagation through the chain (:mod:`.jets`). With the top entry of ``jet``
        zero, this is the paper's Φ_{p-1} (Eq. 9).
        """
        order = len(jet)
        robot, data = self.robot, self.robot.data
        model = robot.model
        if order == 1:
            return self.jacobians @ jet[0]
        if order == 2:
            pin.forwardKinematics(model, data, self.q, jet[0], jet[1])
            return np.array(
                [
                    pin.getFrameClassicalAcceleration(model, data, f, _LWA).linear
                    for f in robot.frame_ids
                ]
            )
        if order == 3:
            pin.computeForwardKinematicsDerivatives(model, data, self.q, jet[0], jet[1])
            jerk = bool(jet[2].any())
            out = np.empty((robot.num_points, 3))
            for i, placement in enumerate(robot.point_placements):
                _, a_dq, a_dv, a_da = pin.getPointClassicAccelerationDerivatives(
                    model, data, robot.point_joint, placement, _LWA
                )
                out[i] = a_dq @ jet[0] + a_dv @ jet[1]
                if jerk:
                    out[i] += a_da @ jet[2]
            return out
        if 3 < order <= MAX_CURVE_ORDER:
            return point_jets(model, data, self.q, robot.points_joint, jet)[-1]
        raise OrderError(
            f"curve derivatives of order {order} are not available",
            order,
            list(range(1, MAX_CURVE_ORDER + 1)),
        )

    def curve_derivatives(self, jet: Sequence[np.ndarray]) -> np.ndarray:
        """All d^k r_i/dλ^k, k = 1..len(jet): a (len(jet), K, 3) array [m]."""
        return np.array([self.curve_derivative(jet[:k]) for k in range(1, len(jet) + 1)])
