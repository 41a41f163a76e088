"""Print the contact-order and singular-start figures of the coordination solver.

    python tools/contact_order.py

Contact order: for random screw motions (sixr, ur5: three points) and random helices
(spatial3r: the wrist), the generated path θ(λ) = q + Σ n_k λ^k/k! and the desired path at
s(λ) = Σ s_k λ^k/k! agree to order p+1, so e(h)/e(h/2) → 2^(p+1), p = 1..5 (4 and 5 through
the Taylor-mode jets of speedratio_pin.maths.jets). Forward kinematics of the
generated path is computed with yourdfpy, not Pinocchio.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import yourdfpy

import speedratio_pin as srp
from speedratio_pin.paths import Helix

STEPS = (0.04, 0.02, 0.01, 0.005, 0.0025)
STEPS_HIGH = (0.16, 0.08, 0.04, 0.02)  # orders 4, 5: larger steps keep e(h) above round-off
ORDERS = (1, 2, 3, 4, 5)


def yourdfpy_points(urdf: yourdfpy.URDF, robot: srp.Robot, q: np.ndarray) -> np.ndarray:
    """Control points at q by yourdfpy's forward kinematics (locked joints at neutral)."""
    urdf.update_cfg(dict(zip(robot.joint_names, q)))
    pose = urdf.get_transform(frame_to=robot.tip, frame_from=urdf.base_link)
    return robot.points @ pose[:3, :3].T + pose[:3, 3]


def screw_paths(points: np.ndarray, rng) -> list:
    """Point paths of a random screw motion: (derivatives at σ = 0, position at σ)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    twist = np.concatenate([rng.normal(size=3) * 0.3 - np.cross(axis, points.mean(0)), axis])

    def at(point, sigma):
        return pin.exp6(sigma * twist).act(point)

    hat = np.zeros((4, 4))
    hat[:3, :3] = pin.skew(axis)
    hat[:3, 3] = twist[:3]
    paths = []
    for p in points:
        derivs = np.array(
            [(np.linalg.matrix_power(hat, k) @ np.append(p, 1))[:3] for k in range(6)]
        )
        paths.append((derivs, lambda s, p=p: at(p, s)))
    return paths


def ratios(robot: srp.Robot, urdf, q, paths, lead: int) -> dict[int, np.ndarray]:
    """e(h)/e(h/2) for p = 1..5 (orders 4, 5 use the Taylor-mode jets)."""
    geometries = [srp.PathGeometry.from_derivatives(d) for d, _ in paths]
    speeds = [np.linalg.norm(d[1]) for d, _ in paths]  # screws and helices: ds/dσ constant
    out = {}
    for p in ORDERS:
        c = srp.coordinate(robot, q, geometries, lead, p)
        errors = []
        for h in STEPS if p <= 3 else STEPS_HIGH:
            theta = q + sum(c.n[k] * h ** (k + 1) / math.factorial(k + 1) for k in range(p))
            s = sum(c.s[k] * h ** (k + 1) / math.factorial(k + 1) for k in range(p))
            desired = np.array([f(si / v) for (_, f), si, v in zip(paths, s, speeds)])
            errors.append(np.abs(yourdfpy_points(urdf, robot, theta) - desired).max())
        out[p] = np.array(errors[:-1]) / np.array(errors[1:])
    return out


def generic(robot: srp.Robot, q, paths, lead: int) -> bool:
    """A configuration away from singularities and dwells: Taylor series converge fast."""
    geometries = [srp.PathGeometry.from_derivatives(d) for d, _ in paths]
    c = srp.coordinate(robot, q, geometries, lead, 1)
    return np.abs(c.n[0]).max() < 3 and np.linalg.cond(c.stacked) < 100


def main() -> None:
    """Print the figures."""
    print("e(h)/e(h/2); h = 0.04 → 0.0025 for p <= 3, 0.16 → 0.02 for p = 4, 5")
    rng = np.random.default_rng(2011)
    for name, points in (("sixr", None), ("ur5", None), ("spatial3r", [[0.0, 0.0, 0.0]])):
        robot = srp.Robot.from_example(name, points=points)
        urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False)
        case = 0
        while case < 3:
            q = rng.uniform(-1.5, 1.5, robot.nq)
            here = robot.state(q).positions
            if robot.num_points == 1:
                helix = Helix(np.zeros(3), rng.uniform(0.3, 1.0), rng.normal(size=3), 0.2)
                shift = here[0] - helix.derivatives(0.0, 0)[0]
                paths = [
                    (
                        helix.derivatives(0.0, 5) + np.vstack([shift, np.zeros((5, 3))]),
                        lambda s, h=helix, d=shift: h.derivatives(s, 0)[0] + d,
                    )
                ]
            else:
                paths = screw_paths(here, rng)
            if not generic(robot, q, paths, lead=case):
                continue
            found = ratios(robot, urdf, q, paths, lead=case)
            text = "  ".join(f"p={p}: {' '.join(f'{r:.2f}' for r in found[p])}" for p in found)
            print(f"{name:9s} case {case}: {text}")
            case += 1
    example = srp.paper_example()
    geometries = example.task.path_geometries(0.0)
    c = srp.coordinate(example.robot, example.q0, geometries, example.lead, 3)
    parallel = [
        np.linalg.norm(np.cross(c.curve[1, i], g.T)) / np.linalg.norm(c.curve[1, i])
        for i, g in enumerate(geometries)
    ]
    print(
        f"paper's singular start: singular = {c.singular}, |u_1| = {np.abs(c.u[0]).max():.2e}, "
        f"|r_λλ × T| / |r_λλ| = {max(parallel):.2e}, residual = {c.residual.max():.2e}"
    )


if __name__ == "__main__":
    main()
