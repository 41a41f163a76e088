"""Robot model with control points (paper Sec. 2.3).

A :class:`Robot` wraps a Pinocchio model reduced to the chain from the base to the tip link, with
one OP frame per control point. :meth:`Robot.state` returns a :class:`KinematicState`
(:mod:`.kinematics`), which computes forward kinematics and Jacobians once for one
configuration and gives the derivatives d^k r_i / dλ^k of every control point along a joint
curve θ(λ). :meth:`Robot.from_urdf` loads a URDF reduced to the chain (:mod:`.urdf_chain`); the
joint kinds and velocity coordinates are in :mod:`.coordinates`, the named robots in
:mod:`.named_robots`.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import FrameType

import numpy as np
import pinocchio as pin

from ..checks import real_array, vector
from ..exceptions import ModelWarning, StateError, StateTypeError
from ..maths.redundancy import default_speed_scale, linear_coordinates
from ..tolerances import RANK_TOLERANCE, TINY
from . import named_robots
from .control_points import add_point_frames, check_points
from .coordinates import VELOCITY_SUFFIXES as VELOCITY_SUFFIXES
from .coordinates import chain_mimics, joint_layout
from .frames import tip_frame_id
from .kinematics import MAX_CURVE_ORDER as MAX_CURVE_ORDER
from .kinematics import KinematicState
from .named_robots import ROBOTS_DIR as ROBOTS_DIR
from .urdf_chain import load_chain

__all__ = ["Robot", "KinematicState", "ROBOTS_DIR"]


def _state_vector(x, size: int, what: str, hint: str = "") -> np.ndarray:
    return vector(x, size, what, StateError, StateTypeError, hint)


def _warn_empty_ranges(names, lower: np.ndarray, upper: np.ndarray) -> None:
    """One :class:`ModelWarning` naming the joints whose range is a single value.

    A URDF ``<limit>`` of a revolute or prismatic joint without ``lower`` and ``upper`` gives
    [0, 0] (the URDF default, which Pinocchio keeps): such a joint cannot move, and the first
    motion that needs it raises a :class:`~speedratio_pin.exceptions.JointRangeError`.
    """
    empty = [f"{n} [{lo:g}, {hi:g}]" for n, lo, hi in zip(names, lower, upper)
             if np.isfinite(lo) and lo >= hi]  # fmt: skip
    if empty:
        warnings.warn(
            f"joint range empty, the joint cannot move: {', '.join(empty)} (a URDF <limit> "
            "without lower and upper defaults to 0); give the range in the URDF, lock the "
            "joint (locked=...), or make it continuous",
            ModelWarning,
            stacklevel=_callers_level(),
        )


def _callers_level() -> int:
    """The ``stacklevel`` of the first frame outside this package (the user's call)."""
    package = __name__.partition(".")[0]
    frame: FrameType | None = sys._getframe(2)  # the frame that called the warning's function
    level = 2
    while frame is not None and frame.f_globals.get("__name__", "").startswith(package):
        frame, level = frame.f_back, level + 1
    return level


class Robot:
    """A serial chain from the base to ``tip`` with K control points fixed to the tip link.

    **Joints and coordinates.** A continuous joint has two configuration entries (cos, sin)
    and one velocity coordinate; a planar joint (a URDF ``planar`` joint, or the mobile base of
    ``root_joint="planar"``) has four and three, a free-flyer seven and six. Everything the
    tracker indexes (speed ratios, the lead, velocities, limits) is per *velocity
    coordinate*; :attr:`velocity_names` names them: a 1-DOF joint's coordinate has the joint's
    name, the coordinate ``c`` of a multi-DOF joint ``j`` is ``j_c``, with ``c`` in ``x, y, theta``
    (planar) or ``x, y, z, wx, wy, wz`` (free-flyer). As in Pinocchio, the velocity of a planar
    or free-flyer joint is its twist in the joint's own (moving) frame.
    :meth:`configuration` and :meth:`angles` convert between q and one angle [rad] or position
    [m] per velocity coordinate (for a free-flyer: position, then rotation vector).

    **Mimic joints** (``<mimic>``) are loaded as Pinocchio mimics: they follow their master and
    have no coordinate of their own. One whose master is off the chain is held with its master
    (see :meth:`from_urdf`).

    Attributes:
        model: Pinocchio model of the chain (other joints locked), with one OP frame per point.
        tip: name of the tip frame; tip_frame_id its id in ``model``.
        points: (K, 3) control points in the tip frame [m]; K is 1 or 3 (non-collinear).
        tip_joint: id of the joint the tip link, and so the control points, ride on.
        points_in_joint: (K, 3) the control points in the frame of ``tip_joint`` [m].
        point_frame_placements: the placements (``pin.SE3``) of the control points' OP frames
            in the frame of ``tip_joint``; ``frame_ids`` their ids in ``model``.
        urdf_path: the URDF the model was built from.
        nq, nv: configuration and velocity dimensions.
        joint_names: the movable joints, one name per joint, in velocity order (mimic joints
            excluded). For arms of 1-DOF joints (revolute, prismatic, continuous) it equals
            ``velocity_names``.
        velocity_names: one name per velocity coordinate (index it with a lead or a column
            of ``dq``).
        velocity_joint: (nv,) index into ``joint_names`` of each velocity coordinate.
        mimic: mimic joints kept in the model, by name: (master, multiplier, offset).
        lower, upper: (nv,) position limits per velocity coordinate, in the units of
            :meth:`angles` [rad or m]; ±inf where the joint has none (continuous, planar,
            free-flyer).
        velocity_limit: (nv,) URDF velocity limits [rad/s or m/s]; inf where the URDF gives
            none or 0 (which URDFs write for "unspecified").
        linear: (nv,) True where a velocity coordinate translates [m] (prismatic, base x/y).
        speed_scale: (nv,) the speed of each coordinate [rad/s or m/s] that the speed ratios of
            a redundant arm are measured against (:mod:`.redundancy`): the URDF velocity limit,
            else the median limit of its kind (translations, rotations), else 1. Settable.
        locked: values of the locked joints by name [rad or m]: one number for a 1-DOF joint
            (an angle for a continuous one), a list of angles for a multi-DOF joint; a mimic
            joint held with its master appears with its derived value.
        root_joint: None, "planar" or "freeflyer" (the mobile base of :meth:`from_urdf`).
        parser_output: what the URDF parser printed while loading (warnings), else "".

    Raises:
        ModelTypeError: ``model`` is not a ``pinocchio.Model``.
        FrameTypeError, UnknownFrameError: a ``tip`` that is not a name, or no frame of the model.
        ModelError: joints off the chain to ``tip``, no movable joint, or a Robot's model again.
        ControlPointError, ControlPointTypeError: bad ``points`` (:func:`.check_points`).
    """

    def __init__(
        self,
        model: pin.Model,
        tip: str,
        points: np.ndarray | Sequence[Sequence[float]] | None = None,
        urdf_path: Path | None = None,
        locked: Mapping[str, float] | None = None,
        *,
        root_joint: str | None = None,
        parser_output: str = "",
    ):
        tip_id = tip_frame_id(model, tip)
        self.tip = tip
        self.urdf_path = urdf_path
        self.locked = dict(locked or {})
        self.root_joint = root_joint
        self.parser_output = parser_output
        tip_frame = model.frames[tip_id]
        self.mimic = chain_mimics(model, tip, tip_frame)
        self._chain_model = pin.Model(model)
        model = pin.Model(model)  # our control-point frames go into a copy, not the caller's
        self.model = model
        self.tip_frame_id = tip_id
        self.points = check_points(points, model, tip_frame)
        self.frame_ids = add_point_frames(model, self.points, tip_id, tip_frame)
        self.tip_joint = tip_frame.parentJoint
        self.point_frame_placements = [model.frames[f].placement for f in self.frame_ids]
        self.points_in_joint = np.array([p.translation for p in self.point_frame_placements])
        self.nq, self.nv = model.nq, model.nv
        self._bookkeeping(model)
        self.data = model.createData()
        self._generic_terms: tuple[int, np.ndarray | None] | None = None

    def _bookkeeping(self, model: pin.Model) -> None:
        """Names, index maps and limits per joint and per velocity coordinate."""
        layout = self._layout = joint_layout(model)
        self.joint_names, self.velocity_names = layout.joint_names, layout.velocity_names
        self._blocks = layout.blocks  # (kind, q slice, v slice) per joint with coordinates
        self._unit_pairs, self._quaternions = layout.unit_pairs, layout.quaternions
        self.velocity_joint = layout.velocity_joint
        self.lower, self.upper = layout.lower, layout.upper
        _warn_empty_ranges(self.velocity_names, self.lower, self.upper)
        self._speeds(model)
        self._multi_dof = any(model.joints[j].nv > 1 for j in range(1, model.njoints))
        self._has_mimic = bool(self.mimic)

    def _speeds(self, model: pin.Model) -> None:
        """Velocity limits, translation flags and speed scales per velocity coordinate."""
        limit = np.array(model.velocityLimit, dtype=float)
        given = np.isfinite(limit) & (limit > 0) & (limit < 1e300)  # Pinocchio: max float
        self.velocity_limit = np.where(given, limit, np.inf)
        self.linear = linear_coordinates(model)  # (nv,) True for translations [m]
        self._speed_scale = default_speed_scale(self.velocity_limit, self.linear)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        tip: str | None = None,
        points=None,
        locked: Mapping[str, float] | None = None,
        root_joint: str | None = None,
    ) -> Robot:
        """Load a URDF, keep the chain from the base to ``tip`` and lock every other joint.

        Args:
            path: URDF file.
            tip: tip link (or frame) name; a link wins over a joint of the same name. Default:
                the one end of the arm, if the URDF has one: its leaf links that move, and the
                links a fixed joint attaches above a further movable joint (a tool flange
                carrying a gripper), all riding on one joint; with several (a hand's fingers,
                a gripper jaw) a :class:`ModelError` lists them.
            points: (K, 3) control points in the tip frame [m]; default: see :class:`Robot`.
            locked: joints to hold fixed, by name, with their values [rad or m] inside the
                URDF limits (an angle for a continuous joint; a list of angles, as
                :meth:`angles` gives them, for a multi-DOF one). Joints off the chain to
                ``tip`` are always locked (at these values, else at neutral); a chain joint
                named here is locked too (e.g. to remove the redundancy of a 7-DOF arm). A
                mimic joint is held with its master: lock the master, not the mimic; a mimic
                on the chain whose master is off it (the Panda's right finger) is held too.
            root_joint: None or "fixed" (the URDF's root link is fixed to the world),
                "planar" (a mobile base in the world's xy plane: velocity coordinates
                ``base_x``, ``base_y``, ``base_theta``) or "freeflyer" (``base_x`` ...
                ``base_wz``).

        Raises:
            ModelTypeError: ``path`` is not a string or a Path, or ``locked`` not a mapping.
            ModelError: no such file, a URDF Pinocchio cannot parse, an unknown ``root_joint``, a
                default tip that is ambiguous (the candidates are listed), or a locked value outside
                its joint's range.
            UnknownFrameError: an unknown ``tip`` or locked joint (the valid ones are listed).
            ControlPointError, ControlPointTypeError: bad ``points``.
        """
        chain = load_chain(path, tip, locked, root_joint)
        return cls(
            chain.model,
            chain.tip,
            points,
            urdf_path=chain.path,
            locked=chain.locked,
            root_joint=chain.root_joint,
            parser_output=chain.parser_output,
        )

    @classmethod
    def from_example(cls, name: str, tip: str | None = None, points=None, **kwargs) -> Robot:
        """A named robot (:mod:`.named_robots`): ``sixr``, ``spatial3r``, an example-robot-data arm.

        Args:
            name: a name of :func:`.named_robots.names`.
            tip: as for :meth:`from_urdf`; default the named robot's own tip.
            points: as for :meth:`from_urdf`.
            **kwargs: ``locked`` and ``root_joint`` of :meth:`from_urdf`.

        Raises:
            ModelError: an unknown name (listing the known ones), or as :meth:`from_urdf`.
        """
        robot = named_robots.get(name)
        return cls.from_urdf(robot.urdf_path(), robot.tip if tip is None else tip, points, **kwargs)

    @property
    def task_rank(self) -> int:
        """Rank of the stacked (3K × nv) control-point Jacobian at a generic configuration.

        3 for one point and 6 for three on a spatial arm with enough joints; 2 and 3 on a
        planar arm (every joint axis normal to one plane); at most nv. A rank below these that
        the task implies is not a singularity. Computed once, from 4 seeded random
        configurations inside the limits.
        """
        return self._generic()[0]

    @property
    def motion_normal(self) -> np.ndarray | None:
        """The unit normal of the plane every point moves in on a planar arm, else None.

        On a planar arm (revolute axes along one normal n, prismatic ones normal to it) every
        point's velocity is normal to n at every configuration: the 3 x (4 K nv) matrix of the
        points' Jacobian columns at the 4 configurations of :attr:`task_rank` has rank 2, and
        n is its left null vector.
        """
        return self._generic()[1]

    def _generic(self) -> tuple[int, np.ndarray | None]:
        """(:attr:`task_rank`, :attr:`motion_normal`), computed once.

        From the points' Jacobians at 4 seeded random configurations inside the limits.
        """
        if self._generic_terms is None:
            rng = np.random.default_rng(0)
            low, high = np.maximum(self.lower, -np.pi), np.minimum(self.upper, np.pi)
            draws = [self.configuration(rng.uniform(low, high)) for _ in range(4)]
            jacobians = [self.state(q).jacobians for q in draws]
            rank = 0
            for jac in jacobians:
                values = np.linalg.svd(jac.reshape(-1, self.nv), compute_uv=False)
                rank = max(rank, int(np.sum(values > RANK_TOLERANCE * max(values[0], TINY))))
            columns = np.concatenate([j.transpose(1, 0, 2).reshape(3, -1) for j in jacobians], 1)
            left, values, _ = np.linalg.svd(columns)
            planar = values[2] <= RANK_TOLERANCE * max(values[0], TINY)
            self._generic_terms = (rank, left[:, 2].copy() if planar else None)
        return self._generic_terms

    @property
    def speed_scale(self) -> np.ndarray:
        """(nv,) speed scales s_j of the redundancy metric Σ (θ'_j / s_j)² [rad/s or m/s].

        Raises:
            StateTypeError, StateError: (setter) not nv positive finite numbers.
        """
        return self._speed_scale

    @speed_scale.setter
    def speed_scale(self, value) -> None:
        scale = real_array(value, "speed_scale", StateError, StateTypeError, shape=(self.nv,))
        if not np.all(scale > 0):
            raise StateError(f"speed_scale must be positive, got {scale.tolist()}", value)
        self._speed_scale = scale.copy()

    @property
    def num_points(self) -> int:
        """Number K of control points."""
        return len(self.points)

    def check_configuration(self, q) -> np.ndarray:
        """``q`` as a float array of size nq, or a :class:`StateError`.

        The (cos, sin) pair of a continuous or planar joint and the quaternion of a free-flyer
        must have unit norm (within :data:`NORM_TOLERANCE`).

        Raises:
            StateTypeError: ``q`` is not numbers.
            StateError: not nq finite numbers, or a (cos, sin) pair or a quaternion that is not
                of unit norm.
        """
        hint = ""
        if self.nq != self.nv:
            hint = (
                f" (continuous and planar joints take (cos, sin) in q; "
                f"robot.configuration(angles) converts {self.nv} angles)"
            )
        arr = _state_vector(q, self.nq, "q", hint)
        if self._unit_pairs or self._quaternions:
            self._layout.check_unit_norms(arr, hint)
        return arr

    def check_velocity(self, v, name: str = "dq") -> np.ndarray:
        """A tangent vector as a float array of size nv, or a :class:`StateError`.

        Raises:
            StateTypeError: ``v`` is not numbers.
            StateError: not nv finite numbers.
        """
        return _state_vector(v, self.nv, name)

    def configuration(self, angles) -> np.ndarray:
        """Configuration q from one angle [rad] or position [m] per velocity coordinate.

        Continuous joints get (cos θ, sin θ), a planar joint (x, y, cos θ, sin θ), a free-flyer
        (position, quaternion of the rotation vector). Inverse of :meth:`angles`.

        Raises:
            StateTypeError, StateError: ``angles`` is not nv finite numbers.
        """
        values = _state_vector(angles, self.nv, "angles")
        return self._layout.configuration(values, np.array(pin.neutral(self.model), dtype=float))

    def angles(self, q) -> np.ndarray:
        """(nv,) one angle [rad] or position [m] per velocity coordinate at ``q``.

        Continuous joints give atan2(sin, cos) in (-π, π]; see :meth:`configuration`.

        Raises:
            StateTypeError, StateError: as :meth:`check_configuration`.
        """
        return self._layout.angles(self.check_configuration(q))

    def velocity_index(self, joint: str | int) -> int:
        """Index of a velocity coordinate given by name or index.

        Names are :attr:`velocity_names`: a 1-DOF joint's name, or ``base_x`` ... for the
        coordinates of a multi-DOF joint. An :class:`UnknownFrameError` names the valid ones.

        Raises:
            FrameTypeError: ``joint`` is neither a name nor an index.
            UnknownFrameError: an unknown name, a multi-DOF, mimic or locked joint, or an index
                out of range (``choices`` lists the valid ones).
        """
        return self._layout.coordinate_index(joint, self.mimic, self.locked)

    def state(self, q) -> KinematicState:
        """Kinematics at configuration ``q`` (computed once, then cached).

        Raises:
            StateTypeError, StateError: as :meth:`check_configuration`.
        """
        return KinematicState(self, self.check_configuration(q))

    def integrate(self, q, v) -> np.ndarray:
        """``q ⊕ v`` on the configuration manifold (continuous joints have nq = 2, nv = 1).

        Float arrays of the right sizes go straight to Pinocchio (a hot path: not checked for
        NaN); anything else Pinocchio refuses is checked, then converted (lists work too).

        Raises:
            StateTypeError: ``q`` or ``v`` is not numbers.
            StateError: ``q`` not nq or ``v`` not nv finite numbers (naming the sizes).
        """
        try:
            return pin.integrate(self.model, q, v)
        except (ValueError, TypeError):  # Pinocchio's size or argument-type error
            q, v = _state_vector(q, self.nq, "q"), _state_vector(v, self.nv, "v")
            return pin.integrate(self.model, q, v)

    def with_points(self, points) -> Robot:
        """The same arm with other control points (tip frame) [m] and the same speed scales.

        Raises:
            ControlPointError, ControlPointTypeError: bad ``points``.
        """
        robot = Robot(
            self._chain_model,
            self.tip,
            points,
            self.urdf_path,
            self.locked,
            root_joint=self.root_joint,
            parser_output=self.parser_output,
        )
        robot.speed_scale = self.speed_scale
        return robot

    def tip_pose(self, q) -> pin.SE3:
        """World pose of the tip frame at ``q``.

        Raises:
            StateTypeError, StateError: as :meth:`check_configuration`.
        """
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.check_configuration(q))
        return pin.SE3(data.oMf[self.tip_frame_id])

    def positions(self, q) -> np.ndarray:
        """World positions (K, 3) [m] of the control points at ``q`` (forward kinematics only).

        Raises:
            StateTypeError, StateError: as :meth:`check_configuration`.
        """
        pin.forwardKinematics(self.model, self.data, self.check_configuration(q))
        joint = self.data.oMi[self.tip_joint]
        return self.points_in_joint @ joint.rotation.T + joint.translation

    def __repr__(self) -> str:
        return f"Robot({self.urdf_path and self.urdf_path.name!r}, tip={self.tip!r}, nv={self.nv})"
