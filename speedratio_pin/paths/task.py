"""Tasks that keep geometry and timing apart (paper Sec. 2.4 and 3).

A :class:`Task` is a rigid-body path of the end effector, its pose as a function of a geometric
parameter σ, plus a timing law σ(t). The control points ride on the body at fixed offsets, so
their desired paths P_i(σ) = p(σ) + R(σ) b_i are consistent with a rigid body; time derivatives
Ṗ, P̈, P⃛ follow by the chain rule (Faà di Bruno, App. B).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..checks import real_array
from ..exceptions import TaskError, TaskTypeError, TimeDomainError
from ..maths import series
from ..maths.geometry import PathGeometry
from ..tolerances import TIME_SLACK
from . import ConstantOrientation, Curve, Line, Orientation, ScrewMotion, WaypointPath

__all__ = ["PolynomialTiming", "Task"]


@dataclass(frozen=True)
class PolynomialTiming:
    """σ(t) = Σ c_k t^k on [t_start, t_end] (e.g. the paper's cubic q(t)).

    Attributes:
        coefficients: c_0, c_1, ... in increasing powers of t.
        t_start, t_end: time domain [s].

    Raises:
        TaskTypeError: a time or coefficient that is not a number.
        TaskError: an empty domain, or no coefficients.
    """

    coefficients: tuple[float, ...]
    t_start: float
    t_end: float
    #: Horner tables of σ, σ̇, σ̈, ... (highest power first), made once.
    _derivative_coefficients: tuple[tuple[float, ...], ...] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self):
        ends = real_array([self.t_start, self.t_end], "timing domain", TaskError, TaskTypeError)
        if ends[1] <= ends[0]:
            raise TaskError(f"timing domain [{self.t_start}, {self.t_end}] is empty")
        object.__setattr__(self, "t_start", float(ends[0]))
        object.__setattr__(self, "t_end", float(ends[1]))
        values = real_array(self.coefficients, "timing coefficients", TaskError, TaskTypeError)
        if values.ndim != 1 or values.size == 0:
            raise TaskError(f"timing coefficients must be a list of numbers, got {values}")
        coefficients, table = values.tolist(), []
        while coefficients:  # highest power first, for Horner
            table.append(tuple(reversed(coefficients)))
            coefficients = [i * c for i, c in enumerate(coefficients)][1:]
        table.append((0.0,))
        object.__setattr__(self, "_derivative_coefficients", tuple(table))

    @classmethod
    def rest_to_rest(
        cls, duration: float, start: float = 0.0, end: float = 1.0, degree: int = 5
    ) -> PolynomialTiming:
        """σ(t) from ``start`` to ``end`` in ``duration`` [s], at rest at both ends.

        ``degree=5``: start + Δ(10τ³ - 15τ⁴ + 6τ⁵), τ = t/duration, with zero velocity and
        acceleration at both ends. ``degree=3``: start + Δ(3τ² - 2τ³), zero velocity but a
        non-zero acceleration at the ends, like the paper's cubic; a motion that starts at a
        singularity needs it, since Eq. 32 takes the lead's velocity from that acceleration.

        Raises:
            TaskError: a duration that is not positive and finite, or a degree other than 3 or 5.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise TaskError(f"duration must be positive and finite, got {duration!r}", duration)
        if degree not in (3, 5):
            raise TaskError(f"degree must be 3 or 5, got {degree!r}", degree, [3, 5])
        d, T = end - start, float(duration)
        coefficients: tuple[float, ...]
        if degree == 3:
            coefficients = (start, 0.0, 3 * d / T**2, -2 * d / T**3)
        else:
            coefficients = (start, 0.0, 0.0, 10 * d / T**3, -15 * d / T**4, 6 * d / T**5)
        return cls(coefficients, 0.0, T)

    @property
    def duration(self) -> float:
        """t_end - t_start [s]."""
        return self.t_end - self.t_start

    def derivatives(self, t: float, m: int) -> np.ndarray:
        """(m+1,) σ, σ̇, σ̈, ... at time t; a :class:`TimeDomainError` outside the domain.

        Raises:
            TimeDomainError: ``t`` outside [t_start, t_end] (beyond the rounding of
                :data:`~.tolerances.TIME_SLACK`), or not finite.
        """
        slack = TIME_SLACK * max(1.0, abs(self.t_end))
        if not np.isfinite(t) or t < self.t_start - slack or t > self.t_end + slack:
            raise TimeDomainError(
                f"time t = {t!r} is outside the timing domain [{self.t_start}, {self.t_end}] s", t
            )
        out = np.empty(m + 1)
        for k in range(m + 1):
            value = 0.0
            for c in self._derivative_coefficients[min(k, len(self._derivative_coefficients) - 1)]:
                value = value * t + c  # Horner
            out[k] = value
        return out

    @property
    def direction(self) -> int:
        """+1 when σ increases over the motion, -1 when it decreases."""
        s = np.polynomial.Polynomial(self.coefficients)
        return 1 if s(self.t_end) >= s(self.t_start) else -1


class Task:
    """Control points riding on a rigid-body path, with a timing law.

    Any :class:`~.paths.Curve` and :class:`~.paths.Orientation` will do (:mod:`.paths`): the
    task asks them for their σ-derivatives and nothing else.

    Args:
        curve: position p(σ) of the body origin [m].
        timing: σ(t); must move σ monotonically.
        offsets: (K, 3) control points in the body frame [m]; K = 1 for a point task.
        orientation: R(σ) of the body; default constant identity.

    Raises:
        TaskTypeError: ``offsets`` is not an array of numbers.
        TaskError: ``offsets`` is not (K, 3) and finite.
    """

    def __init__(
        self,
        curve: Curve,
        timing: PolynomialTiming,
        offsets,
        orientation: Orientation | None = None,
    ):
        self.curve = curve
        self.timing = timing
        self.offsets = np.atleast_2d(real_array(offsets, "offsets", TaskError, TaskTypeError))
        if self.offsets.ndim != 2 or self.offsets.shape[1] != 3:
            raise TaskError(f"offsets must have shape (K, 3), got {self.offsets.shape}")
        self.orientation = ConstantOrientation() if orientation is None else orientation

    @classmethod
    def point(cls, curve: Curve, timing: PolynomialTiming) -> Task:
        """A single-point task for 3-DOF arms: the point follows ``curve`` itself."""
        return cls(curve, timing, np.zeros((1, 3)))

    @classmethod
    def from_waypoints(cls, poses, duration: float, offsets) -> Task:
        """A rest-to-rest task through waypoint poses (:class:`~.poses.WaypointPath`).

        Args:
            poses: ``pin.SE3`` body poses, the first being the start pose.
            duration: motion time [s] (quintic rest-to-rest timing).
            offsets: (K, 3) control points in the body frame [m].

        Raises:
            TaskTypeError, TaskError: as :class:`~.paths.WaypointPath` and :class:`Task`.
        """
        path = WaypointPath(poses)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, path.sigma_end)
        return cls(path.position, timing, offsets, path.orientation)

    @classmethod
    def line(cls, start, displacement, duration: float, offsets, degree: int = 5) -> Task:
        """The body translates by ``displacement`` from the pose ``start``, rest to rest.

        Args:
            start: start pose of the body (``pin.SE3`` or 4×4), e.g. ``robot.tip_pose(q0)``.
            displacement: (3,) translation of the whole motion, world axes [m].
            duration: motion time [s].
            offsets: (K, 3) control points in the body frame [m], e.g. ``robot.points``.
            degree: 5 (quintic, at rest with zero acceleration at both ends) or 3 (the cubic
                a start at a singularity needs, see :meth:`PolynomialTiming.rest_to_rest`).

        Raises:
            TaskError: a start that is not a pose, a zero or non-finite displacement, a bad
                duration or degree, or bad offsets.
        """
        pose = _pose(start)
        displacement = _vector3(displacement, "displacement")
        length = float(np.linalg.norm(displacement))
        curve = Line(pose.translation, displacement / length)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, length, degree)
        return cls(curve, timing, offsets, ConstantOrientation(pose.rotation))

    @classmethod
    def circle(
        cls,
        start,
        center,
        angle: float,
        duration: float,
        offsets,
        normal=(0.0, 0.0, 1.0),
        degree: int = 5,
    ) -> Task:
        """The body origin turns by ``angle`` about an axis, at the orientation of ``start``.

        Args:
            start: start pose of the body (``pin.SE3`` or 4×4).
            center: (3,) a point of the axis, from the start position, world axes [m].
            angle: swept angle [rad], right-handed about ``normal``.
            duration: motion time [s].
            offsets: (K, 3) control points in the body frame [m].
            normal: (3,) axis direction, world axes.
            degree: timing degree, 5 or 3 (as for :meth:`line`).

        Raises:
            TaskError: a start that is not a pose, a zero normal, a zero or non-finite angle, a bad
                duration or degree, or bad offsets.
        """
        pose = _pose(start)
        normal = _vector3(normal, "normal")
        normal = normal / np.linalg.norm(normal)
        axis_point = pose.translation + _vector3(center, "center", nonzero=False)
        if not (isinstance(angle, (int, float, np.floating)) and np.isfinite(angle) and angle):
            raise TaskError(f"angle must be a non-zero finite number [rad], got {angle!r}", angle)
        screw = ScrewMotion(np.concatenate([-np.cross(normal, axis_point), normal]), pose)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, float(angle), degree)
        return cls(screw.position, timing, offsets, ConstantOrientation(pose.rotation))

    @classmethod
    def screw(cls, start, twist, duration: float, offsets, degree: int = 5) -> Task:
        """The body moves along the screw exp(σ ξ) from ``start``, σ from 0 to 1, rest to rest.

        Args:
            start: start pose of the body (``pin.SE3`` or 4×4).
            twist: (6,) the whole motion as [v, ω]: v the velocity of the body origin at the
                start [m], ω the rotation vector [rad], both in world axes (ω = 0: a line).
            duration: motion time [s].
            offsets: (K, 3) control points in the body frame [m].
            degree: timing degree, 5 or 3 (as for :meth:`line`).

        Raises:
            TaskError: a start that is not a pose, a twist that is not 6 finite numbers (not all
                zero), a bad duration or degree, or bad offsets.
        """
        pose = _pose(start)
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)) or not twist.any():
            raise TaskError(f"twist must be 6 finite numbers, not all zero, got {twist!r}")
        v_origin = twist[:3] - np.cross(twist[3:], pose.translation)  # world-origin velocity
        motion = ScrewMotion(np.concatenate([v_origin, twist[3:]]), pose)
        timing = PolynomialTiming.rest_to_rest(duration, 0.0, 1.0, degree)
        rotating = bool(np.any(twist[3:]))
        orientation = motion.orientation if rotating else ConstantOrientation(pose.rotation)
        return cls(motion.position, timing, offsets, orientation)

    @property
    def num_points(self) -> int:
        """Number K of control points."""
        return len(self.offsets)

    @property
    def t_start(self) -> float:
        """Start time [s]."""
        return self.timing.t_start

    @property
    def t_end(self) -> float:
        """End time [s]."""
        return self.timing.t_end

    def path_derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(K, m+1, 3) σ-derivatives d^kP_i/dσ^k of each point path [m]: p^(k) + R^(k) b_i."""
        position = self.curve.derivatives(sigma, m)  # (m+1, 3)
        rotation = self.orientation.derivatives(sigma, m)  # (m+1, 3, 3)
        return position + (rotation @ self.offsets.T).transpose(2, 0, 1)

    def time_derivatives(self, t: float, m: int) -> np.ndarray:
        """(K, m+1, 3): P_i, Ṗ_i, P̈_i, ... at time t (chain rule through σ(t)).

        Raises:
            TimeDomainError: ``t`` outside the timing's domain.
        """
        sigma = self.timing.derivatives(t, m)
        chain = series.chain_matrix(sigma[1:])  # Faà di Bruno through σ(t)
        return chain @ self.path_derivatives(sigma[0], m)

    def positions(self, t: float) -> np.ndarray:
        """(K, 3) desired control-point positions at time t [m].

        Raises:
            TimeDomainError: ``t`` outside the timing's domain.
        """
        sigma = self.timing.derivatives(t, 0)[0]
        return self.path_derivatives(sigma, 0)[:, 0]

    def plane_excursion(self, normal, samples: int = 64) -> float:
        """The largest distance a point's path gets from its start along ``normal`` [m].

        Over ``samples`` + 1 instants of the timing's domain: how far the task leaves the plane
        through each start point normal to ``normal`` (a planar arm's, ``Robot.motion_normal``).
        """
        normal = np.asarray(normal, dtype=float)
        times = np.linspace(self.t_start, self.t_end, samples + 1)
        heights = np.array([self.positions(t) @ normal for t in times])  # (samples + 1, K)
        return float(np.abs(heights - heights[0]).max())

    def path_geometries(self, t: float, m: int = 3) -> list[PathGeometry]:
        """Geometry of each point path at the desired point at time t, in the motion's direction.

        Raises:
            TimeDomainError: ``t`` outside the timing's domain.
            GeometryError: a point path whose tangent vanishes at ``t`` in a way no rigid motion
                explains (a stationary point is given T = 0).
        """
        sigma = self.timing.derivatives(t, 0)[0]
        derivs = self.path_derivatives(sigma, m)
        return PathGeometry.batch(derivs, self.timing.direction, allow_stationary=True)


def _pose(start) -> pin.SE3:
    """A start pose as ``pin.SE3`` (from an SE3 or a 4×4 homogeneous matrix)."""
    if isinstance(start, pin.SE3):
        return pin.SE3(start)
    matrix = np.asarray(start, dtype=float)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise TaskError(f"start pose must be a pin.SE3 or a 4x4 matrix, got shape {matrix.shape}")
    return pin.SE3(matrix)


def _vector3(value, name: str, nonzero: bool = True) -> np.ndarray:
    """``value`` as 3 finite numbers (not all zero with ``nonzero``), else a TaskError."""
    try:
        vector = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        vector = np.full(1, np.nan)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)) or (nonzero and not vector.any()):
        need = " not all zero" if nonzero else ""
        raise TaskError(f"{name} must be 3 finite numbers{need}, got {value!r}", value)
    return vector
