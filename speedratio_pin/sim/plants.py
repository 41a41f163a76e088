"""Plants: what the robot does between two feedback instants (docs/design.md §5).

Each plant takes the command field its kind of servo takes (:class:`~.commands.Command`):

- ``"acceleration"`` (:class:`AccelerationHold`): the ideal servo of the paper; the joints follow
  the command's polynomial q ⊕ (q̇ s + q̈ s²/2 [+ q⃛ s³/6]) (hold 2 or 3);
- ``"velocity"`` (:class:`VelocityHold`): ``dq_hold`` held over the interval (UR ``speedj``,
  Franka's joint velocity interface); the joints move on a straight line in joint space;
- ``"position"`` (:class:`PositionLag`): ``q_next`` as a set-point, followed by a first-order lag
  q̇ = (q_set ⊖ q)/T (UR ``servoj``, KUKA FRI, Franka's joint position interface);
- ``"dynamic"`` (:class:`RigidBody`): rigid-body dynamics (``pin.aba``) under a computed-torque
  joint loop (``pin.rnea``, PD gains) that tracks the command's polynomial, torques clipped to
  the URDF's effort limits, the loop run and integrated (RK4) on every sub-sample.

:class:`Sensor` turns the plant's true state into the measurement: optional delay of n samples,
Gaussian encoder noise and encoder quantization.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from ..checks import short
from ..control.settings import positive
from ..exceptions import ModelError, TaskError, TaskTypeError

__all__ = [
    "PLANTS",
    "AccelerationHold",
    "VelocityHold",
    "PositionLag",
    "RigidBody",
    "Sensor",
    "make_plant",
]

PLANTS = ("acceleration", "velocity", "position", "dynamic")
#: Default time constant of the position servo, in feedback periods.
POSITION_LAG_PERIODS = 2.0


class Plant:
    """One plant: ``advance`` moves the true state over one interval.

    Attributes:
        name: the plant's kind (one of :data:`PLANTS`).
        counts_own_acceleration: False where the plant's own acceleration is the servo's (a
            lag's -q̇/T), not the command's: the acceleration limit is then checked on the
            sequence of landing positions instead.
        takes_setpoint: True where the servo is sent ``q_next`` as a set-point: a position the
            robot is commanded to, checked against the joint range like its motion.
    """

    name = ""
    counts_own_acceleration = True
    takes_setpoint = False

    def __init__(self, robot):
        self.robot = robot

    def advance(self, q, dq, command, anchor, taus) -> list[tuple]:
        """True (q, q̇, q̈) at t + s for s in ``taus`` (the last one is the next instant).

        ``q``, ``dq``: the true state at t; ``anchor``: the measured q the command was
        computed from.
        """
        raise NotImplementedError

    def start_velocity(self, command) -> np.ndarray:
        """The joint velocity the servo is asked for at the start of the interval."""
        return command.dq

    def meta(self) -> dict:
        """The plant's settings and figures for a run's meta (plain values)."""
        return {}


class AccelerationHold(Plant):
    """The ideal servo: the joints follow the command's polynomial (hold 2 or 3)."""

    name = "acceleration"

    def __init__(self, robot, hold: int = 2):
        super().__init__(robot)
        if isinstance(hold, bool) or hold not in (2, 3):
            raise TaskError(f"hold {hold!r} is not supported", hold, [2, 3])
        self.hold = hold

    def advance(self, q, dq, command, anchor, taus) -> list[tuple]:  # noqa: D102
        jerk = command.dddq if self.hold == 3 and command.dddq is not None else 0 * command.dq
        out = []
        for s in taus:
            step = command.dq * s + command.ddq * (s * s / 2) + jerk * (s**3 / 6)
            velocity = command.dq + command.ddq * s + jerk * (s * s / 2)
            out.append((self.robot.integrate(q, step), velocity, command.ddq + jerk * s))
        return out


class VelocityHold(Plant):
    """A velocity servo: ``command.dq_hold`` held over the interval, jumps at the instants."""

    name = "velocity"

    def advance(self, q, dq, command, anchor, taus) -> list[tuple]:  # noqa: D102
        v, zero = command.dq_hold, np.zeros_like(command.dq_hold)
        return [(self.robot.integrate(q, v * s), v, zero) for s in taus]

    def start_velocity(self, command) -> np.ndarray:  # noqa: D102
        return command.dq_hold


class PositionLag(Plant):
    """A position servo: ``command.q_next`` followed by a first-order lag of time constant T.

    Over an interval q(s) = q ⊕ (1 - exp(-s/T)) (q_set ⊖ q): a straight line in joint space,
    covered at a decaying speed.
    """

    name = "position"
    counts_own_acceleration = False
    takes_setpoint = True

    def __init__(self, robot, time_constant: float):
        super().__init__(robot)
        self.time_constant = positive("time_constant", time_constant, TaskError)

    def advance(self, q, dq, command, anchor, taus) -> list[tuple]:  # noqa: D102
        T = self.time_constant
        delta = pin.difference(self.robot.model, q, command.q_next)
        out = []
        for s in taus:
            decay = math.exp(-s / T)
            velocity = delta * (decay / T)
            out.append((self.robot.integrate(q, delta * (1.0 - decay)), velocity, -velocity / T))
        return out

    def start_velocity(self, command) -> np.ndarray:  # noqa: D102
        return command.dq_hold

    def meta(self) -> dict:  # noqa: D102
        return {"time_constant": self.time_constant}


class RigidBody(Plant):
    """Rigid-body dynamics under a computed-torque joint loop that tracks the command.

    On every sub-sample the loop sets τ = rnea(q, q̇, q̈_r + k_d (q̇_r - q̇) + k_p (q_r ⊖ q)),
    clipped to ±effort, for the reference q_r(s) = q_0 ⊕ (q̇ s + q̈ s²/2 + q⃛ s³/6) of the
    command (q⃛ only with hold 3), and the dynamics q̈ = aba(q, q̇, τ) are integrated by RK4
    with τ held. The reference is continuous, as a robot's joint interpolator keeps it: q_0 is
    where the last command's reference ended (the robot's position at the start), not the
    measurement, which may be delayed.

    Args:
        robot: the robot; its model's inertias and effort limits are used.
        kp, kd: joint-loop gains [1/s²], [1/s] (default critically damped at 100 rad/s).
        hold: the command polynomial's order (2 or 3).
        effort: (nv,) torque limits [N m or N]; default the URDF's (none where it gives 0).

    Attributes:
        peak_effort: (nv,) the largest |τ| commanded before clipping, over the run so far.
        clipped: number of loop updates with a torque clipped.
    """

    name = "dynamic"

    def __init__(self, robot, kp: float = 1e4, kd: float = 200.0, hold: int = 2, effort=None):
        super().__init__(robot)
        mass = pin.crba(robot.model, robot.model.createData(), pin.neutral(robot.model))
        if not np.all(np.isfinite(mass)) or np.linalg.eigvalsh((mass + mass.T) / 2).min() <= 0:
            raise ModelError(
                "the rigid-body plant needs the URDF's inertias: this model's mass matrix is "
                "singular (links without <inertial>?); use plant='acceleration', 'velocity' or "
                "'position'",
                robot.urdf_path and robot.urdf_path.name,
                ["acceleration", "velocity", "position"],
            )
        self.kp = positive("kp", kp, TaskError, zero=True)
        self.kd = positive("kd", kd, TaskError, zero=True)
        self.hold = AccelerationHold(robot, hold).hold
        model = robot.model
        limit = np.array(model.effortLimit if effort is None else effort, dtype=float)
        self.effort = np.where(limit > 0, limit, np.inf) * np.ones(model.nv)
        self.data = model.createData()
        self.peak_effort = np.zeros(model.nv)
        self.clipped = 0
        self._reference: np.ndarray | None = None  # where the last reference ended

    def advance(self, q, dq, command, anchor, taus) -> list[tuple]:  # noqa: D102
        model, data = self.robot.model, self.data
        jerk = command.dddq if self.hold == 3 and command.dddq is not None else 0 * command.dq
        out, s0 = [], 0.0
        start = q if self._reference is None else self._reference
        for s in taus:
            q_r = self.robot.integrate(start, command.dq * s0 + command.ddq * s0**2 / 2
                                       + jerk * s0**3 / 6)  # fmt: skip
            v_r = command.dq + command.ddq * s0 + jerk * s0**2 / 2
            a_r = command.ddq + jerk * s0
            wanted = a_r + self.kd * (v_r - dq) + self.kp * pin.difference(model, q, q_r)
            tau = pin.rnea(model, data, q, dq, wanted)
            self.peak_effort = np.maximum(self.peak_effort, np.abs(tau))
            self.clipped += bool(np.any(np.abs(tau) > self.effort))
            tau = np.clip(tau, -self.effort, self.effort)
            q, dq = self._rk4(q, dq, tau, s - s0)
            out.append((q, dq, pin.aba(model, data, q, dq, tau).copy()))
            s0 = s
        h = taus[-1]
        self._reference = self.robot.integrate(
            start, command.dq * h + command.ddq * h**2 / 2 + jerk * h**3 / 6
        )
        return out

    def meta(self) -> dict:
        """The largest |τ| over its limit (before clipping) and the clipped loop updates."""
        finite = np.isfinite(self.effort)
        fraction = np.max(self.peak_effort[finite] / self.effort[finite]) if finite.any() else 0
        return {"effort_fraction": float(fraction), "clipped_updates": int(self.clipped)}

    def _rk4(self, q, v, tau, dt):
        model, data, integrate = self.robot.model, self.data, self.robot.integrate

        def accel(qi, vi):
            return pin.aba(model, data, qi, vi, tau).copy()

        a1 = accel(q, v)
        v2 = v + a1 * dt / 2
        a2 = accel(integrate(q, v * dt / 2), v2)
        v3 = v + a2 * dt / 2
        a3 = accel(integrate(q, v2 * dt / 2), v3)
        v4 = v + a3 * dt
        a4 = accel(integrate(q, v3 * dt), v4)
        step = (v + 2 * v2 + 2 * v3 + v4) * dt / 6
        return integrate(q, step), v + (a1 + 2 * a2 + 2 * a3 + a4) * dt / 6


def make_plant(kind, robot, period: float, hold: int = 2, time_constant=None) -> Plant:
    """The plant named ``kind`` (one of :data:`PLANTS`), or ``kind`` itself if a Plant.

    Raises:
        TaskError: an unknown name, or a bad hold or time constant.
        ModelError: "dynamic" for a model without inertias.
    """
    if isinstance(kind, Plant):
        return kind
    if kind == "acceleration":
        return AccelerationHold(robot, hold)
    if kind == "velocity":
        return VelocityHold(robot)
    if kind == "position":
        lag = POSITION_LAG_PERIODS * period if time_constant is None else time_constant
        return PositionLag(robot, lag)
    if kind == "dynamic":
        return RigidBody(robot, hold=hold)
    raise TaskError(f"plant {kind!r} is not known", kind, list(PLANTS))


class Sensor:
    """The measurement: the true state ``delay`` samples ago, with noise and quantization.

    Args:
        robot: the robot.
        noise: standard deviation of Gaussian noise on every joint position [rad or m].
        seed: the noise's seed.
        delay: measurement delay in feedback samples (>= 0).
        quantization: encoder resolution [rad or m] (0: none), e.g. 2π/2¹⁹. Positions are
            rounded to it (after the noise); velocities come delayed but not quantized.
    """

    def __init__(self, robot, noise: float = 0.0, seed: int = 0, delay: int = 0,
                 quantization: float = 0.0):  # fmt: skip
        self.robot = robot
        self.noise = positive("noise", noise, TaskError, zero=True)
        self.quantization = positive("quantization", quantization, TaskError, zero=True)
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
            raise TaskError(f"delay must be a whole number of samples >= 0, got {delay!r}", delay)
        self.delay = int(delay)
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
            raise TaskTypeError(f"seed must be an integer >= 0, got {short(seed)}", seed)
        if seed < 0:
            raise TaskError(f"seed must be an integer >= 0, got {seed}", seed)
        self._rng = np.random.default_rng(seed)
        self._past: deque = deque(maxlen=self.delay + 1)
        self._neutral = pin.neutral(robot.model)

    def observe(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """Record the true state at this instant; the measured (q, q̇)."""
        self._past.append((q, dq))
        q, dq = self._past[0]  # the oldest kept: ``delay`` samples ago (the first, at start)
        if self.noise:
            q = self.robot.integrate(q, self._rng.normal(0.0, self.noise, self.robot.nv))
        if self.quantization:
            model, step = self.robot.model, self.quantization
            counts = np.round(pin.difference(model, self._neutral, q) / step)
            q = pin.integrate(model, self._neutral, counts * step)
        return q, dq
