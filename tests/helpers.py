"""Oracles shared by the tests, built without the package's own derivative code.

An independent forward kinematics (yourdfpy), rotations, joint curves, hand-written URDFs,
analytic curves, finite differences, distances to curves and contact-order ratios. The tests
import it as ``helpers`` (``pythonpath = ["tests"]`` in pyproject.toml).
"""

from __future__ import annotations

from functools import cache
from math import cos, factorial, sin

import numpy as np
import pinocchio as pin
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


#: Steps h of :func:`halving_ratios` by default.
HALVING_STEPS = (0.04, 0.02, 0.01, 0.005)

#: A 6-DOF arm with a continuous base joint (nq = 2, nv = 1) and two side branches off the
#: chain to ``hand``: a prismatic gripper finger on the hand and a camera tilt on link 1.
TOY_URDF = """<?xml version="1.0"?>
<robot name="toy6">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="l5"/><link name="hand"/><link name="finger"/><link name="cam"/>
  <joint name="shoulder_pan" type="continuous"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 {s_z}"/><axis xyz="0 0 1"/></joint>
  <joint name="shoulder_lift" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 {l_y} {l_z}"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.1" effort="1" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0 {e_y} {e_z}"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.4" effort="1" velocity="3"/></joint>
  <joint name="wrist1" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 {w1_z}"/><axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="3.0" effort="1" velocity="3"/></joint>
  <joint name="wrist2" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 {w2_y} 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="1" velocity="3"/></joint>
  <joint name="wrist3" type="revolute"><parent link="l5"/><child link="hand"/>
    <origin xyz="0 0 {w3_z}"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="3"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="hand"/><child link="finger"/>
    <origin xyz="0.02 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="cam_tilt" type="revolute"><parent link="l1"/><child link="cam"/>
    <origin xyz="0.1 0 0.05"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""
TOY_OFFSETS = {
    "s_z": 0.3,
    "l_y": 0.12,
    "l_z": 0.1,
    "e_y": -0.1,
    "e_z": 0.45,
    "w1_z": 0.4,
    "w2_y": 0.09,
    "w3_z": 0.09,
}
#: Revolute limits written above, by joint name [rad].
TOY_LIMITS = {
    "shoulder_lift": (-2.0, 2.1),
    "elbow": (-2.5, 2.4),
    "wrist1": (-3.0, 3.0),
    "wrist2": (-2.9, 2.9),
    "wrist3": (-3.1, 3.1),
}
TOY_CHAIN = ["shoulder_pan", "shoulder_lift", "elbow", "wrist1", "wrist2", "wrist3"]


def toy_urdf_text(scale: float = 1.0) -> str:
    """The toy URDF with every link offset multiplied by ``scale``."""
    return TOY_URDF.format(**{k: v * scale for k, v in TOY_OFFSETS.items()})


def toy_reach(scale: float = 1.0) -> float:
    """Sum of the distances between consecutive joint origins of the chain at q = 0 [m]."""
    o = {k: v * scale for k, v in TOY_OFFSETS.items()}
    steps = [
        (0, 0, o["s_z"]),
        (0, o["l_y"], o["l_z"]),
        (0, o["e_y"], o["e_z"]),
        (0, 0, o["w1_z"]),
        (0, o["w2_y"], 0),
        (0, 0, o["w3_z"]),
    ]
    return float(sum(np.linalg.norm(s) for s in steps))


def angles_to_q(robot, angles) -> np.ndarray:
    """A configuration of ``robot`` from one angle per joint (continuous joints: cos, sin)."""
    return pin.integrate(robot.model, pin.neutral(robot.model), np.asarray(angles, float))


def tip_pose(robot, q) -> pin.SE3:
    """World pose of the robot's tip frame at q (Pinocchio, on a fresh Data)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return pin.SE3(data.oMf[robot.model.getFrameId(robot.tip)])


def twist_about(omega, through, pitch: float = 0.0, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    """World twist (v at the world origin, ω) of a screw about an axis through ``through``."""
    omega = np.asarray(omega, float)
    v = -np.cross(omega, np.asarray(through, float)) + pitch * omega + np.asarray(translation)
    return np.concatenate([v, omega])


def central_derivatives(f, x: float, h: float = 1e-3, h3: float = 5e-3) -> list[np.ndarray]:
    """O(h^4) central stencils for the first three derivatives of f at x.

    The third derivative uses the larger step ``h3``: round-off grows like eps / h^3.
    """
    d1 = (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)
    d2 = (-f(x + 2 * h) + 16 * f(x + h) - 30 * f(x) + 16 * f(x - h) - f(x - 2 * h)) / (12 * h**2)
    d3 = (
        -f(x + 3 * h3)
        + 8 * f(x + 2 * h3)
        - 13 * f(x + h3)
        + 13 * f(x - h3)
        - 8 * f(x - 2 * h3)
        + f(x - 3 * h3)
    ) / (8 * h3**3)
    return [d1, d2, d3]


class Arc:
    """Unit-speed circle through ``start`` with tangent T and principal normal N there.

    R(σ) = start + ρ N + ρ (-cos(σ/ρ) N + sin(σ/ρ) T): radius ρ, centre start + ρ N,
    plane normal B = T × N. Implements the package's Curve protocol analytically.
    """

    def __init__(self, start, tangent, normal, radius: float):
        self.start = np.asarray(start, float)
        self.tangent = np.asarray(tangent, float)
        self.normal = np.asarray(normal, float)
        self.radius = float(radius)
        self.center = self.start + self.radius * self.normal
        self.binormal = np.cross(self.tangent, self.normal)

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        rho, x = self.radius, sigma / self.radius
        out = [self.center + rho * (-cos(x) * self.normal + sin(x) * self.tangent)]
        for k in range(1, m + 1):
            d_cos = (cos(x), -sin(x), -cos(x), sin(x))[k % 4]
            d_sin = (sin(x), cos(x), -sin(x), -cos(x))[k % 4]
            out.append(rho ** (1 - k) * (-d_cos * self.normal + d_sin * self.tangent))
        return np.array(out)

    def distance(self, point) -> float:
        """Euclidean distance from ``point`` to the circle."""
        d = np.asarray(point, float) - self.center
        height = d @ self.binormal
        in_plane = np.linalg.norm(d - height * self.binormal)
        return float(np.hypot(height, in_plane - self.radius))


def halving_ratios(error, steps=HALVING_STEPS) -> np.ndarray:
    """e(h) / e(h/2) over successive ``steps``: about 2^(p+1) for contact of order p."""
    errors = np.array([error(h) for h in steps])
    return errors[:-1] / errors[1:]


def well_conditioned(robot, rng, draw, tolerance: float = 0.05):
    """A configuration from ``draw(rng)`` whose stacked point Jacobian is well conditioned."""
    rank = robot.task_rank
    for _ in range(1000):
        q = draw(rng)
        jac = robot.state(q).jacobians.reshape(-1, robot.nv)
        values = np.linalg.svd(jac, compute_uv=False)
        if values[rank - 1] > tolerance * values[0]:
            return q
    raise RuntimeError("no well-conditioned configuration found")  # pragma: no cover


def fastest_joint(robot, q, velocities) -> int:
    """The joint that moves most for the point velocities (K, 3): a non-dwelling lead."""
    jac = robot.state(q).jacobians.reshape(-1, robot.nv)
    rates = np.linalg.lstsq(jac, np.asarray(velocities).reshape(-1), rcond=None)[0]
    return int(np.argmax(np.abs(rates)))


RUN_ARRAYS = (
    "times",
    "q",
    "dq",
    "commands",
    "sample_times",
    "positions",
    "desired",
    "errors",
    "sample_dq",
    "sample_ddq",
    "step_time",
)


def run_is_finite(run) -> bool:
    """True when every numeric array of a Run is finite."""
    return all(np.all(np.isfinite(np.asarray(getattr(run, k), float))) for k in RUN_ARRAYS)


def curve_derivatives(state, jet) -> np.ndarray:
    """All d^k r_i/dλ^k, k = 1..len(jet), of a KinematicState: (len(jet), K, 3) [m]."""
    return np.array([state.curve_derivative(list(jet[:k])) for k in range(1, len(jet) + 1)])


def convert_lead(n, new_lead: int) -> np.ndarray:
    """Speed ratios with respect to another leading joint, orders 1..P (Sec. 2.6).

    Inverts the series λ ↦ θ_new(λ) and composes: d/dθ_new = (dλ/dθ_new) d/dλ. For order 2
    this gives 1/n, k/n, -n^(2)/n³ and (n k^(2) - k n^(2))/n³, the paper's formulas. The
    tracker re-solves with the new lead instead; this oracle checks that both agree.
    """
    from speedratio_pin.maths import series

    order = len(n)
    g = n[:, new_lead]  # derivatives of θ_new w.r.t. λ
    inverse = np.zeros(order)  # derivatives of λ w.r.t. θ_new, by series reversion
    inverse[0] = 1.0 / g[0]
    for p in range(2, order + 1):
        b = series.bell(g, p)
        inverse[p - 1] = -sum(inverse[j - 1] * b[p, j] for j in range(1, p)) / g[0] ** p
    return series.compose(n, inverse)


def line_scenario(robot: Robot, q0, lead: str, name: str):
    """A 20 cm line of the tool along (0.3, 0.5, -0.4) in 2 s from q0, orientation held, 90 Hz,
    the paper's gains, limits 15/15: the compiled step's test scenario on a 6- or 7-DOF arm."""
    from speedratio_pin import (
        ConstantOrientation,
        Limits,
        Line,
        PolynomialTiming,
        Task,
        paper_example,
    )

    pose = robot.tip_pose(q0)
    direction = np.array([0.3, 0.5, -0.4]) / np.linalg.norm([0.3, 0.5, -0.4])
    task = Task(
        Line(pose.translation, direction), PolynomialTiming.rest_to_rest(2.0, 0.0, 0.2),
        robot.points, ConstantOrientation(pose.rotation),
    )  # fmt: skip
    return type(paper_example())(
        robot=robot, task=task, q0=q0, lead=lead, kp=250.0, kv=70.0, rate=90.0,
        duration=2.0, limits=Limits(velocity=15.0, acceleration=15.0), name=name,
    )  # fmt: skip


def panda_line():
    """The Panda from its ready pose (:func:`line_scenario`)."""
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    return line_scenario(Robot.from_example("panda"), q0, "panda_joint1", "panda_line")


def kinova_line():
    """Kinova Jaco2 (example-robot-data), 3 continuous joints (nq 9, nv 6): :func:`line_scenario`.

    Joint 1 starts 0.01 rad from π, so its angle atan2(sin, cos) wraps during the run.
    """
    robot = Robot.from_example("kinova")
    q0 = robot.configuration([np.pi - 0.01, 2.9, 1.3, -2.07, 1.4, 0.0])
    return line_scenario(robot, q0, "j2s6s200_joint_1", "kinova_line")


def compare_clocks(plain, fast, saturated: bool, tight: float) -> None:
    """The task clocks of a general and a compiled tracker after one step of each.

    A nominal step commits the clock's own rate: the same. A time-scaled step commits the rate
    of the progress its command makes (``TaskClock.commit_progress``), computed by each path:
    the same τ and α, and ν to ``tight`` as the commands agree; the compiled tracker then takes
    the general one's clock, so both start every step from the same state, as they are fed the
    same measurements.
    """
    a, b = plain.clock._last, fast.clock._last
    if not saturated:
        assert a == b
        return
    assert (a[0], a[1], a[3]) == (b[0], b[1], b[3])
    assert abs(a[2] - b[2]) <= tight * max(abs(a[2]), 1e-300), (a, b)
    fast.clock._last = a
