"""Shared oracles: an independent forward kinematics (yourdfpy), rotations, joint curves."""

from __future__ import annotations

from functools import cache
from math import factorial

import numpy as np
import yourdfpy

from speedratio_pin import Robot

#: The paper's singular start (docs/design.md §4), in radians.
THETA0 = np.deg2rad([0.0, 20.0, 0.0, 40.0, 20.0, -60.0])


@cache
def load_urdf(path: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(path, load_meshes=False, build_collision_scene_graph=False)


def fk_tip(robot: Robot, q) -> np.ndarray:
    """4x4 world pose of the tip link by yourdfpy; joints outside the robot stay at 0."""
    urdf = load_urdf(str(robot.urdf_path))
    cfg = {name: 0.0 for name in urdf.actuated_joint_names}
    cfg.update(zip(robot.joint_names, np.asarray(q, dtype=float)))
    urdf.update_cfg(cfg)
    return urdf.get_transform(frame_to=robot.tip, frame_from=urdf.base_link)


def fk_points(robot: Robot, q) -> np.ndarray:
    """(K, 3) world positions of the robot's control points by yourdfpy."""
    pose = fk_tip(robot, q)
    return robot.points @ pose[:3, :3].T + pose[:3, 3]


def random_configuration(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """A configuration inside the joint limits (and inside [-pi, pi]), away from the bounds."""
    lower = np.maximum(robot.lower, -np.pi)  # per velocity coordinate, in angles
    upper = np.minimum(robot.upper, np.pi)
    margin = 0.1 * (upper - lower)
    return robot.configuration(rng.uniform(lower + margin, upper - margin))


def skew(w) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation(axis, angle: float) -> np.ndarray:
    """Rodrigues' formula for a unit ``axis``."""
    k = skew(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def taylor(coefficients, lam: float) -> np.ndarray:
    """Σ_k c_k λ^k / k!, k = 1..len(coefficients) (no constant term)."""
    coefficients = np.asarray(coefficients, dtype=float)
    return sum(c * lam**k / factorial(k) for k, c in enumerate(coefficients, start=1))


def joint_curve(q, jet, lam: float) -> np.ndarray:
    """θ(λ) = q + Σ_k jet[k-1] λ^k / k!."""
    return np.asarray(q, dtype=float) + taylor(jet, lam)


def contact_ratios(error, steps=(0.04, 0.02, 0.01, 0.005)) -> np.ndarray:
    """e(h) / e(h/2) for the successive halvings in ``steps``."""
    errors = np.array([error(h) for h in steps])
    return errors[:-1] / errors[1:]
