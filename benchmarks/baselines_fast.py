"""Efficient resolved-rate DLS baselines: the best numpy step and a compiled (numba) one.

Both compute exactly what ``methods.ResolvedRateDLS`` computes (q̇ = (JᵀJ + λ²I)⁻¹Jᵀ(Ṗ - k e),
then uniform velocity and Δq̇ scaling), with the same single Pinocchio call the compiled
tracker makes (``computeJointJacobians``; the point Jacobians J_i = v + ω × r_i from its world
twists) and, for a helix, circle or line at a fixed orientation with polynomial timing, a lean
task evaluation; other tasks go through ``Task.time_derivatives``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pinocchio as pin
from methods import Command
from scenes import Scene

from speedratio_pin.paths import Circle, Helix, Line
from speedratio_pin.paths.task import ConstantOrientation, PolynomialTiming

__all__ = ["NumpyDLS", "CompiledDLS"]


class _LeanTask:
    """P_i and Ṗ_i at t (t clamped to the task's end), without the general machinery."""

    def __init__(self, task):
        self.task = task
        timing, curve = task.timing, task.curve
        self.kind = 0
        if type(timing) is PolynomialTiming and type(task.orientation) is ConstantOrientation:
            self.kind = {Helix: 1, Circle: 1, Line: 2}.get(type(curve), 0)
        self.t_end = task.t_end
        if self.kind:
            table = timing._derivative_coefficients
            self.position_poly, self.rate_poly = table[0], table[1]
            world = task.offsets @ task.orientation.rotation.T
            self.offsets = np.ascontiguousarray(world.reshape(-1))
            if self.kind == 1:
                self.rows = np.concatenate([curve._cos_rows[:2], curve._sin_rows[:2]])
                self.center, self.pitch, self.axis = curve.center, curve.pitch, curve.w
            else:
                self.point, self.direction = curve.point, curve.direction

    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(3K,) stacked P and Ṗ."""
        t = min(t, self.t_end)
        if not self.kind:
            derivs = self.task.time_derivatives(t, 1)
            return derivs[:, 0].reshape(-1), derivs[:, 1].reshape(-1)
        sigma = 0.0
        for c in self.position_poly:
            sigma = sigma * t + c
        rate = 0.0
        for c in self.rate_poly:
            rate = rate * t + c
        if self.kind == 1:
            cq, sq = math.cos(sigma), math.sin(sigma)
            rows = self.rows
            position = cq * rows[0] + sq * rows[2] + self.center
            velocity = cq * rows[1] + sq * rows[3]
            if self.pitch:
                position = position + self.pitch * sigma * self.axis
                velocity = velocity + self.pitch * self.axis
        else:
            position = self.point + sigma * self.direction
            velocity = self.direction
        k = len(self.offsets) // 3
        return np.tile(position, k) + self.offsets, np.tile(rate * velocity, k)


class NumpyDLS:
    """Resolved-rate DLS, careful numpy: one Pinocchio call, one nv × nv solve."""

    hold = 1

    def __init__(self, scene: Scene, damping: float, gain: float):
        robot = scene.robot
        self.model, self.data = robot.model, robot.model.createData()
        self.joint, self.local = robot.tip_joint, robot.points_in_joint
        self.k, self.nv = robot.num_points, robot.nv
        self.task = _LeanTask(scene.task)
        self.damping_sq, self.gain = float(damping) ** 2, float(gain)
        self.h = 1.0 / scene.rate
        self.vmax = np.broadcast_to(np.asarray(scene.limits.velocity, float), robot.nv).copy()
        self.amax_h = np.broadcast_to(np.asarray(scene.limits.acceleration, float), robot.nv) * (
            1.0 / scene.rate
        )
        self.shift = np.zeros((3 * self.k, 6))  # [I | -[r_i]×] per point
        for i in range(self.k):
            self.shift[3 * i : 3 * i + 3, :3] = np.eye(3)
        self.diagonal = np.arange(robot.nv) * (robot.nv + 1)
        self.name, self.params = "DLS rate (numpy)", {"lambda": damping, "k": gain}

    def reset(self) -> None:
        """Stateless."""

    def step(self, t: float, q, dq) -> Command:
        """One resolved-rate step with uniform velocity and rate-of-change limiting."""
        twists = pin.computeJointJacobians(self.model, self.data, q)
        pose = self.data.oMi[self.joint]
        rotation, translation = pose.rotation, pose.translation
        points = self.local @ rotation.T + translation  # (K, 3)
        shift = self.shift
        for i, (x, y, z) in enumerate(points):
            shift[3 * i : 3 * i + 3, 3:] = ((0.0, z, -y), (-z, 0.0, x), (y, -x, 0.0))
        jac = shift @ twists  # (3K, nv): v + ω × r_i
        position, velocity = self.task.desired(t)
        target = velocity - self.gain * (points.reshape(-1) - position)
        gram = jac.T @ jac
        gram.flat[self.diagonal] += self.damping_sq
        dq_cmd = np.linalg.solve(gram, jac.T @ target)
        dq_cmd = dq_cmd * min(1.0, float(np.min(self.vmax / np.maximum(np.abs(dq_cmd), 1e-300))))
        change = dq_cmd - dq
        ratio = float(np.max(np.abs(change) / self.amax_h))
        return Command(dq + change / max(1.0, ratio), np.zeros(self.nv))


_jit = numba.njit(cache=True, boundscheck=False, error_model="numpy")


@_jit
def _dls_kernel(twists, pose, local, desired, dq, gain, damping_sq, vmax, amax_h, out):
    """The DLS step after Pinocchio: points, J_i = v + ω × r_i, (JᵀJ + λ²I)⁻¹Jᵀ rhs, limits."""
    k, nv = local.shape[0], twists.shape[1]
    rows = 3 * k
    jac = np.empty((rows, nv))
    target = np.empty(rows)
    for i in range(k):
        r = np.empty(3)
        for a in range(3):
            r[a] = (
                local[i, 0] * pose[a, 0] + local[i, 1] * pose[a, 1] + local[i, 2] * pose[a, 2]
                + pose[a, 3]
            )  # fmt: skip
        for j in range(nv):
            jac[3 * i, j] = twists[0, j] + (twists[4, j] * r[2] - twists[5, j] * r[1])
            jac[3 * i + 1, j] = twists[1, j] + (twists[5, j] * r[0] - twists[3, j] * r[2])
            jac[3 * i + 2, j] = twists[2, j] + (twists[3, j] * r[1] - twists[4, j] * r[0])
        for a in range(3):
            target[3 * i + a] = desired[1, 3 * i + a] - gain * (r[a] - desired[0, 3 * i + a])
    gram = np.empty((nv, nv))
    rhs = np.empty(nv)
    for a in range(nv):
        acc = 0.0
        for row in range(rows):
            acc += jac[row, a] * target[row]
        rhs[a] = acc
        for b in range(a + 1):
            acc = 0.0
            for row in range(rows):
                acc += jac[row, a] * jac[row, b]
            gram[a, b] = acc
        gram[a, a] += damping_sq
    lower = np.zeros((nv, nv))  # Cholesky (the damped Gram matrix is positive definite)
    for i in range(nv):
        for j in range(i + 1):
            acc = gram[i, j]
            for c in range(j):
                acc -= lower[i, c] * lower[j, c]
            lower[i, j] = math.sqrt(acc) if i == j else acc / lower[j, j]
    x = out
    for i in range(nv):
        acc = rhs[i]
        for c in range(i):
            acc -= lower[i, c] * x[c]
        x[i] = acc / lower[i, i]
    for i in range(nv - 1, -1, -1):
        acc = x[i]
        for c in range(i + 1, nv):
            acc -= lower[c, i] * x[c]
        x[i] = acc / lower[i, i]
    scale = 1.0
    for j in range(nv):
        scale = min(scale, vmax[j] / max(abs(x[j]), 1e-300))
    ratio = 1.0
    for j in range(nv):
        x[j] *= scale
        ratio = max(ratio, abs(x[j] - dq[j]) / amax_h[j])
    for j in range(nv):
        x[j] = dq[j] + (x[j] - dq[j]) / ratio


@_jit
def _desired_kernel(kind, t, position_poly, rate_poly, rows, center, pitch, axis, offsets, out):
    """Stacked P and Ṗ of a helix (kind 1) or line (kind 2) task at t into out (2, 3K)."""
    sigma = 0.0
    for c in position_poly:
        sigma = sigma * t + c
    rate = 0.0
    for c in rate_poly:
        rate = rate * t + c
    position, velocity = np.empty(3), np.empty(3)
    if kind == 1:
        cq, sq = math.cos(sigma), math.sin(sigma)
        for a in range(3):
            position[a] = cq * rows[0, a] + sq * rows[2, a] + center[a] + pitch * sigma * axis[a]
            velocity[a] = cq * rows[1, a] + sq * rows[3, a] + pitch * axis[a]
    else:
        for a in range(3):
            position[a] = rows[0, a] + sigma * rows[1, a]
            velocity[a] = rows[1, a]
    for i in range(len(offsets) // 3):
        for a in range(3):
            out[0, 3 * i + a] = position[a] + offsets[3 * i + a]
            out[1, 3 * i + a] = rate * velocity[a]


class CompiledDLS(NumpyDLS):
    """The same DLS step with everything after ``computeJointJacobians`` in numba."""

    def __init__(self, scene: Scene, damping: float, gain: float):
        super().__init__(scene, damping, gain)
        lean = self.task
        self.name = "DLS rate (compiled)"
        self._desired = np.empty((2, 3 * self.k))
        if lean.kind == 1:
            self._task_args = (
                np.array(lean.position_poly, float), np.array(lean.rate_poly, float),
                np.ascontiguousarray(lean.rows), lean.center, float(lean.pitch), lean.axis,
                lean.offsets,
            )  # fmt: skip
        elif lean.kind == 2:
            rows = np.zeros((4, 3))
            rows[0], rows[1] = lean.point, lean.direction
            self._task_args = (
                np.array(lean.position_poly, float), np.array(lean.rate_poly, float), rows,
                np.zeros(3), 0.0, np.zeros(3), lean.offsets,
            )  # fmt: skip

    def step(self, t: float, q, dq) -> Command:
        """One resolved-rate step (compiled)."""
        twists = pin.computeJointJacobians(self.model, self.data, q)
        pose = self.data.oMi[self.joint].homogeneous
        desired = self._desired
        lean = self.task
        if lean.kind:
            _desired_kernel(lean.kind, min(t, lean.t_end), *self._task_args, desired)
        else:
            desired[0], desired[1] = lean.desired(t)
        out = np.empty(self.nv)
        _dls_kernel(
            twists, pose, self.local, desired, dq, self.gain, self.damping_sq, self.vmax,
            self.amax_h, out,
        )  # fmt: skip
        return Command(out, np.zeros(self.nv))
