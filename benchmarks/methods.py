"""Tracking methods behind one interface: ``step(t, q, dq) -> Command``.

Each method sees only the measured state and the task, and applies the scene's joint limits the
way it naturally would. Every command carries every servo's field (as the package's own
``speedratio_pin.Command``): the polynomial (dq, ddq[, dddq]) for an acceleration servo or the
dynamic plant, ``dq_hold`` for a velocity servo, ``q_next`` for a position servo. ``hold`` is the
polynomial's order: 1 = constant velocity (resolved-rate, pink, KDL pinv), 2 = constant
acceleration (ours at order 2, resolved acceleration), 3 = constant jerk (ours at order 3).

Built for a :class:`plant.Servo`, a method knows the servo it commands, as an engineer would:
the baselines land their velocity command's step, q ⊕ q̇ h (+ q̈ h²/2), and on a lagging
position servo send the set-point that makes the lag land there (``servo.lag_setpoint``), the
same compensation ours makes.

Baselines work on the stacked 3K × nv point Jacobian of the same K control points as ours.

Every method gets the same allowance for velocity jumps on a scene (``plant.jumps_counted``):
where the scene's limits count Δq̇/h against a_max, ours counts it and the baselines limit it;
where they do not (the paper's singular starts, whose servo may jump), ours jumps and the
baselines skip their rate-of-change limit too. The scene's limits are the robot's, not a
method's, so one rule for all keeps the comparison like for like, and ours runs as the paper
states it; the ``-ramped`` scenes give the comparison with the jumps counted.
"""

from __future__ import annotations

import collections
from dataclasses import replace
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from plant import ACCELERATION, Servo, jumps_counted
from scenes import Scene

from speedratio_pin.control.servo import UnseenCommands, end_velocity, lag_setpoint

__all__ = [
    "Command",
    "SpeedRatio",
    "ResolvedRateDLS",
    "KdlPinv",
    "ResolvedAccelerationDLS",
    "PinkIK",
    "pink_available",
    "DelayCompensated",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Command(NamedTuple):
    """Joint command for every servo (as ``speedratio_pin.Command``).

    dq (nv,) [rad/s], ddq (nv,) [rad/s²], dddq (nv,) [rad/s³] or None; q_next (nq,) the position
    set-point; dq_hold (nv,) the velocity to hold [rad/s].
    """

    dq: np.ndarray
    ddq: np.ndarray
    dddq: np.ndarray | None = None
    q_next: np.ndarray | None = None
    dq_hold: np.ndarray | None = None


class SpeedRatio:
    """Ours: :class:`speedratio_pin.Tracker` (order 2 with hold 2, or order 3 with hold 3).

    The tracker knows the feedback period, as ``speedratio_pin.sim.simulate`` tells it, so its
    limits also bound the velocity reached at the end of each interval (``learn_period``: built
    without it, the tracker learns it from the step times). ``statuses`` counts
    the run's steps per ``command.info.status`` (empty where the tracker has no such field).
    """

    def __init__(self, scene: Scene, order: int = 2, servo: Servo = ACCELERATION,
                 learn_period: bool = False):  # fmt: skip
        self.tracker = scene.tracker(
            order=order, period=None if learn_period else 1.0 / scene.rate, servo=servo.command,
            servo_time_constant=servo.lag(scene.rate), measurement_delay=servo.delay,
            limits=replace(scene.limits, count_jumps=True) if servo.count_jumps else scene.limits,
        )  # fmt: skip
        self.hold = order
        self.name = f"ours order {order}"
        self.params: dict = {}
        self.statuses: collections.Counter[str] = collections.Counter()

    def reset(self) -> None:
        """Forget the run (the tracker checks the start pose again)."""
        self.tracker.reset()
        self.statuses.clear()

    def step(self, t: float, q, dq) -> Command:
        """One feedback step of the tracker."""
        c = self.tracker.step(t, q, dq)
        status = getattr(getattr(c, "info", None), "status", None)
        if status is not None:
            self.statuses[str(status)] += 1
        return Command(c.dq, c.ddq, c.dddq, c.q_next, c.dq_hold)


class _PointKinematics:
    """Stacked positions, 3K × nv point Jacobian and drift J̇q̇ of the scene's control points."""

    def __init__(self, scene: Scene, servo: Servo = ACCELERATION):
        self.scene, self.model, self.robot = scene, scene.robot.model, scene.robot
        self.lag = servo.lag(scene.rate) or 0.0
        self.holds_velocity = servo.command != "acceleration"
        self.last: np.ndarray | None = None  # the last velocity held (velocity servos)
        self.data = self.model.createData()
        self.frames = scene.robot.frame_ids
        self.h = 1.0 / scene.rate
        self.counts_jumps = jumps_counted(scene, servo)
        self.vmax = np.broadcast_to(np.asarray(scene.limits.velocity, float), scene.robot.nv)
        self.amax = np.broadcast_to(np.asarray(scene.limits.acceleration, float), scene.robot.nv)

    def jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(3K,) positions [m] and (3K, nv) Jacobian [m/rad], LOCAL_WORLD_ALIGNED."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        positions = np.concatenate([data.oMf[f].translation for f in self.frames])
        jac = np.vstack([pin.getFrameJacobian(model, data, f, _LWA)[:3] for f in self.frames])
        return positions, jac

    def drift(self, q, dq) -> np.ndarray:
        """(3K,) J̇q̇: classical point accelerations at (q, q̇, q̈ = 0) [m/s²]."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, dq, np.zeros(model.nv))
        return np.concatenate(
            [pin.getFrameClassicalAcceleration(model, data, f, _LWA).linear for f in self.frames]
        )

    def desired(self, t: float, m: int) -> np.ndarray:
        """(m+1, 3K): stacked P, Ṗ, ... at t (clamped to the task's end)."""
        derivs = self.scene.task.time_derivatives(min(t, self.scene.task.t_end), m)
        return np.moveaxis(derivs, 1, 0).reshape(m + 1, -1)

    def command(self, q, dq_cmd: np.ndarray, ddq: np.ndarray | None = None) -> Command:
        """Every servo's field from the polynomial (dq_cmd, ddq) over one period."""
        h, ddq = self.h, np.zeros_like(dq_cmd) if ddq is None else ddq
        step = dq_cmd * h + ddq * (h * h / 2)
        target = self.robot.integrate(q, step)
        q_next = lag_setpoint(self.robot, q, target, h, self.lag)
        self.last = step / h
        return Command(dq_cmd, ddq, None, q_next, step / h)

    def previous(self, dq: np.ndarray) -> np.ndarray:
        """The velocity the servo holds now, for the rate-of-change limit.

        The measured one; on a servo that holds a velocity per period, the last one commanded
        (a lag's measured velocity is not the one it was sent).
        """
        if self.holds_velocity and self.last is not None:
            return self.last
        return np.asarray(dq, float)

    def rate_limited(self, dq_cmd: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Scale q̇ to |q̇| ≤ v_max, then the change q̇ - q̇_meas to |Δq̇|/h ≤ a_max (uniform).

        The change is left free where the scene lets the servo jump (``counts_jumps`` False).
        """
        dq_cmd = dq_cmd * min(1.0, float(np.min(self.vmax / np.maximum(np.abs(dq_cmd), 1e-300))))
        if not self.counts_jumps:
            return dq_cmd
        change = dq_cmd - dq
        ratio = np.abs(change) / (self.amax * self.h)
        return dq + change / max(1.0, float(np.max(ratio)))


def _dls(jac: np.ndarray, rhs: np.ndarray, damping: float) -> np.ndarray:
    """Jᵀ(JJᵀ + λ²I)⁻¹ rhs, computed as (JᵀJ + λ²I)⁻¹Jᵀ rhs (the same, nv × nv)."""
    gram = jac.T @ jac
    gram[np.diag_indices_from(gram)] += damping**2
    return np.linalg.solve(gram, jac.T @ rhs)


class ResolvedRateDLS:
    """Resolved-rate damped least squares (Wampler 1988): q̇ = J⁺_λ (Ṗ - k e), q̈ = 0."""

    hold = 1

    def __init__(self, scene: Scene, damping: float, gain: float, servo: Servo = ACCELERATION):
        self.kin = _PointKinematics(scene, servo)
        self.damping, self.gain = float(damping), float(gain)
        self.name = "DLS rate"
        self.params = {"lambda": self.damping, "k": self.gain}

    def reset(self) -> None:
        """Forget the last velocity held."""
        self.kin.last = None

    def solve(self, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Joint velocity from the stacked task velocity."""
        return _dls(jac, rhs, self.damping)

    def step(self, t: float, q, dq) -> Command:
        """One resolved-rate step with uniform velocity and rate-of-change limiting."""
        positions, jac = self.kin.jacobian(q)
        desired = self.kin.desired(t, 1)
        target = desired[1] - self.gain * (positions - desired[0])
        dq_cmd = self.kin.rate_limited(self.solve(jac, target), self.kin.previous(dq))
        return self.kin.command(q, dq_cmd)


class KdlPinv(ResolvedRateDLS):
    """Resolved rate with KDL's ChainIkSolverVel_pinv: SVD, singular values < eps set to zero."""

    def __init__(self, scene: Scene, gain: float, eps: float = 1e-5, servo: Servo = ACCELERATION):
        super().__init__(scene, 0.0, gain, servo)
        self.eps = eps
        self.name = "KDL pinv"
        self.params = {"k": self.gain, "eps": eps}

    def solve(self, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Truncated-SVD pseudoinverse solution."""
        left, values, right_t = np.linalg.svd(jac, full_matrices=False)
        inverse = np.where(values > self.eps, 1.0 / np.maximum(values, 1e-300), 0.0)
        return right_t.T @ (inverse * (left.T @ rhs))


class ResolvedAccelerationDLS:
    """Resolved acceleration: q̈ = J⁺_λ (P̈ - k_v ė - k_p e - J̇q̇), q̇ = measured, hold 2."""

    hold = 2

    def __init__(self, scene: Scene, damping: float, servo: Servo = ACCELERATION):
        self.kin = _PointKinematics(scene, servo)
        self.damping, self.kp, self.kv = float(damping), scene.kp, scene.kv
        self.name = "DLS accel"
        self.params = {"lambda": self.damping, "kp": self.kp, "kv": self.kv}

    def reset(self) -> None:
        """Forget the last velocity held."""
        self.kin.last = None

    def step(self, t: float, q, dq) -> Command:
        """One step; q̈ scaled to |q̈| ≤ a_max, then clipped so |q̇ + q̈h| ≤ v_max."""
        kin = self.kin
        positions, jac = kin.jacobian(q)
        desired = kin.desired(t, 2)
        errors, error_rates = positions - desired[0], jac @ dq - desired[1]
        target = desired[2] - self.kv * error_rates - self.kp * errors - kin.drift(q, dq)
        ddq = _dls(jac, target, self.damping)
        ddq = ddq * min(1.0, float(np.min(kin.amax / np.maximum(np.abs(ddq), 1e-300))))
        ddq = np.clip(ddq, (-kin.vmax - dq) / kin.h, (kin.vmax - dq) / kin.h)
        return kin.command(q, np.array(dq, float), ddq)


class DelayCompensated:
    """A baseline that knows its measurement is ``delay`` periods old, as ours does.

    It predicts the present configuration from the measured one and the steps it commanded
    since, q ⊕ Σ dq_hold h, and the present velocity as the last one commanded: the same
    prediction ``Tracker(measurement_delay=n)`` makes.
    """

    def __init__(self, method, robot, delay: int, period: float):
        self.method, self.robot, self.h, self.delay = method, robot, period, delay
        self.hold, self.name, self.params = method.hold, method.name, method.params
        self.unseen = UnseenCommands(robot, delay)

    def reset(self) -> None:
        """Forget the commands (and the method's own state)."""
        self.unseen = UnseenCommands(self.robot, self.delay)
        self.method.reset()

    def step(self, t: float, q, dq) -> Command:
        """The method's step from the predicted present state."""
        command = self.method.step(t, *self.unseen.predict(q, dq))
        joint = (command.dq, command.ddq)
        end = end_velocity(joint, self.h, 2) if self.hold > 1 else command.dq_hold
        self.unseen.remember(command.dq_hold * self.h, end)
        return command


def pink_available() -> str | None:
    """None when pink and a QP solver import, else the reason they do not."""
    try:
        import pink  # noqa: F401
        import qpsolvers
    except ImportError as exc:
        return f"pink not installed ({exc}); pip install -e '.[bench]'"
    if not qpsolvers.available_solvers:
        return "no QP solver for pink; pip install daqp"
    return None


class PinkIK:
    """pink differential IK: one position FrameTask per control point, target P_i(t + h).

    The QP is min ½|JΔq + e|² + ½ damping |Δq|² under pink's velocity and acceleration limits,
    with v = Δq/h; aiming at the next sample makes it resolved rate with feedback gain 1/h.
    The acceleration limit (on Δv/h) is left out where the scene lets the servo jump.
    """

    hold = 1

    def __init__(
        self, scene: Scene, damping: float, lm_damping: float = 0.0, servo: Servo = ACCELERATION
    ):
        import pink
        import qpsolvers
        from pink.limits import AccelerationLimit, VelocityLimit

        robot = scene.robot
        self.kin = _PointKinematics(scene, servo)
        self.scene, self.h = scene, 1.0 / scene.rate
        self.damping = float(damping)
        self.solver = "daqp" if "daqp" in qpsolvers.available_solvers else None
        self.solver = self.solver or qpsolvers.available_solvers[0]
        self.tasks = [
            pink.FrameTask(
                robot.model.frames[f].name,
                position_cost=1.0,
                orientation_cost=0.0,
                lm_damping=lm_damping,
            )
            for f in robot.frame_ids
        ]
        nv = robot.nv
        vmax = np.broadcast_to(np.asarray(scene.limits.velocity, float), nv).copy()
        amax = np.broadcast_to(np.asarray(scene.limits.acceleration, float), nv).copy()
        self.acceleration_limit = AccelerationLimit(robot.model, amax)
        self.limits = [VelocityLimit(robot.model, vmax)]
        self.limits += [self.acceleration_limit] if self.kin.counts_jumps else []
        self.configuration = pink.Configuration(robot.model, robot.model.createData(), scene.q0)
        self._solve_ik = pink.solve_ik
        self.name = "pink"
        self.params = {"damping": self.damping, "lm_damping": lm_damping, "solver": self.solver}

    def reset(self) -> None:
        """Forget the last velocity held."""
        self.kin.last = None

    def step(self, t: float, q, dq) -> Command:
        """One QP step toward the next desired sample."""
        self.configuration.update(np.asarray(q, float))
        task = self.scene.task
        targets = task.positions(min(t + self.h, task.t_end))
        for frame_task, target in zip(self.tasks, targets):
            frame_task.set_target(pin.SE3(np.eye(3), target))
        self.acceleration_limit.set_last_integration(self.kin.previous(dq), self.h)
        velocity = self._solve_ik(
            self.configuration,
            self.tasks,
            self.h,
            solver=self.solver,
            damping=self.damping,
            limits=self.limits,
            safety_break=False,
        )
        return self.kin.command(q, velocity)
