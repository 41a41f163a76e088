"""Speed ratios of redundant chains: the weighted metric and its continuity (redundancy.py).

Oracles: numpy's pseudoinverse of J S for the weighted minimum norm, finite differences of
the first-order ratios along the generated curve for the higher orders, finite differences of
Jacobians for their λ-derivatives, and Pinocchio forward kinematics for contact.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    central_derivatives,
    halving_ratios,
    random_configuration,
    random_unit,
    skew,
    taylor,
)

from speedratio_pin import Robot
from speedratio_pin.exceptions import ModelWarning, StateError, StateTypeError
from speedratio_pin.maths.geometry import PathGeometry
from speedratio_pin.maths.redundancy import SelfMotion, metric_weight, range_metric
from speedratio_pin.method.coordination import coordinate
from speedratio_pin.method.lead import initial_lead
from speedratio_pin.model.named_robots import example_robot_data_dir

DATA = Path(__file__).resolve().parents[1] / "data"
ERD = example_robot_data_dir()
CHAINS = {  # redundant chains: (URDF, tip, points)
    "pr2": (ERD / "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame", None),
    "talos": (ERD / "talos_data/robots/talos_reduced.urdf", "arm_right_7_link", None),
    "icub": (ERD / "icub_description/robots/icub_reduced.urdf", "r_hand", None),
    "panda": (ERD / "panda_description/urdf/panda.urdf", "panda_hand_tcp", None),
    "planar5r": (DATA / "planar5r.urdf", None, [[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]]),
    "planar5r_point": (DATA / "planar5r.urdf", None, [[0.0, 0.0, 0.0]]),
}
_LOADED: dict[str, Robot] = {}


def joint_curve(robot: Robot, q, jet, lam: float) -> np.ndarray:
    """θ(λ) = q ⊕ Σ_k jet[k-1] λ^k / k! (continuous joints: the angle moves)."""
    return robot.integrate(q, taylor(jet, lam))


def chain(name: str) -> Robot:
    if name not in _LOADED:
        path, tip, points = CHAINS[name]
        _LOADED[name] = Robot.from_urdf(path, tip=tip, points=points)
    return _LOADED[name]


def screw(robot: Robot, q, rng):
    """A random rigid screw through the control points (planar for a planar arm).

    Returns geometries(σ) (one PathGeometry per point at screw angle σ) and the points'
    speeds |dP_i/dσ|, constant along a screw: s_i = speed_i σ.
    """
    points = robot.positions(q)
    planar = "planar" in str(robot.urdf_path)
    omega = np.array([0.0, 0.0, rng.choice([-1.0, 1.0])]) if planar else random_unit(rng)
    pitch = 0.0 if planar else rng.uniform(-0.3, 0.3)
    center = points.mean(axis=0) + rng.normal(scale=0.3, size=3) * ([1, 1, 0] if planar else 1)
    k = skew(omega)

    def geometries(sigma: float) -> list[PathGeometry]:
        rotation = pin.exp3(sigma * omega)
        out = []
        for p in points:
            d = rotation @ (p - center)
            rows = [center + d + pitch * sigma * omega, k @ d + pitch * omega, k @ k @ d]
            out.append(
                PathGeometry.from_derivatives(np.array([*rows, k @ k @ k @ d, k @ k @ k @ k @ d]))
            )
        return out

    speeds = np.array([np.linalg.norm(k @ (p - center) + pitch * omega) for p in points])
    return geometries, speeds


def cases(name: str, seed: int, count: int = 3):
    """(robot, q, geometries(σ), speeds, lead) at well-conditioned random configurations."""
    robot = chain(name)
    rng = np.random.default_rng(seed)
    found = 0
    while found < count:
        q = random_configuration(robot, rng)
        geometries, speeds = screw(robot, q, rng)
        values = np.linalg.svd(robot.state(q).jacobians.reshape(-1, robot.nv), compute_uv=False)
        if values[robot.task_rank - 1] < 0.05 * values[0]:
            continue  # near a singular configuration
        first = coordinate(robot, q, geometries(0.0), 0, 1).n[0]
        lead = int(np.argmax(np.abs(first)))  # every ratio within 1 (Sec. 2.6)
        found += 1
        yield robot, q, geometries, speeds, lead


# --- the metric ----------------------------------------------------------------------------


def _urdf(tmp_path, body: str) -> Path:
    path = tmp_path / "kinds.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="kinds">\n{body}\n</robot>\n')
    return path


def _joint(name, kind, parent, child, axis, velocity):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0.2 0 0.1"/><axis xyz="{axis}"/>'
        f'<limit lower="-1" upper="1" effort="1" velocity="{velocity}"/></joint>'
    )


def test_speed_scale_is_the_velocity_limit_else_the_median_of_its_kind(tmp_path):
    links = "".join(f'<link name="l{i}"/>' for i in range(6))
    joints = [
        _joint("r1", "revolute", "l0", "l1", "0 0 1", 2.0),
        _joint("p1", "prismatic", "l1", "l2", "0 0 1", 0.5),
        _joint("r2", "revolute", "l2", "l3", "0 1 0", 4.0),
        _joint("r3", "revolute", "l3", "l4", "1 0 0", 0.0),  # 0: unspecified
        _joint("p2", "prismatic", "l4", "l5", "1 0 0", 0.0),
    ]
    path = _urdf(tmp_path, links + "".join(joints))
    robot = Robot.from_urdf(path, tip="l5")
    assert robot.velocity_names == ["r1", "p1", "r2", "r3", "p2"]
    assert robot.linear.tolist() == [False, True, False, False, True]
    np.testing.assert_array_equal(robot.speed_scale, [2.0, 0.5, 4.0, 3.0, 0.5])
    based = Robot.from_urdf(path, tip="l5", root_joint="planar")  # base x, y [m], θ [rad]
    assert based.velocity_names[:3] == ["base_x", "base_y", "base_theta"]
    np.testing.assert_array_equal(based.speed_scale, [0.5, 0.5, 3.0, 2.0, 0.5, 4.0, 3.0, 0.5])
    with pytest.warns(ModelWarning):  # its ranges are [0, 0] (test_empty_ranges.py)
        pendulum = Robot.from_urdf(ERD / "double_pendulum_description/urdf/double_pendulum.urdf")
    np.testing.assert_array_equal(pendulum.speed_scale, [1.0, 1.0])  # no limit anywhere


def test_pr2_speed_scale_is_its_urdf_limits_and_can_be_set():
    robot = chain("pr2")
    assert robot.velocity_names[0] == "torso_lift_joint" and robot.linear[0]
    assert not robot.linear[1:].any()
    np.testing.assert_array_equal(robot.speed_scale, robot.velocity_limit)
    assert robot.speed_scale[0] == pytest.approx(0.013)  # the torso [m/s]
    other = Robot.from_urdf(*CHAINS["pr2"][:2])
    other.speed_scale = np.ones(other.nv)
    np.testing.assert_array_equal(other.speed_scale, 1.0)
    np.testing.assert_array_equal(other.with_points([[0.0, 0.0, 0.0]]).speed_scale, 1.0)
    with pytest.raises(StateError, match="positive"):
        other.speed_scale = -np.ones(other.nv)
    with pytest.raises(StateError):
        other.speed_scale = np.ones(3)
    with pytest.raises(StateTypeError):
        other.speed_scale = "fast"


# --- first order: the weighted minimum norm ------------------------------------------------


@pytest.mark.parametrize(
    ("name", "seed"),
    [("pr2", 1), ("talos", 2), ("icub", 3), ("panda", 4), ("planar5r", 5), ("planar5r_point", 6)],
)
def test_first_order_is_the_weighted_minimum_norm_motion(name, seed):
    """J n̄_1 = [u_i T_i] and n̄_1 = S (J S)⁺ J n̄_1: no self-motion in the metric S⁻²."""
    for robot, q, geometries, _, lead in cases(name, seed):
        result = coordinate(robot, q, geometries(0.0), lead, 1)
        n1 = result.n[0]
        jac = robot.state(q).jacobians.reshape(-1, robot.nv)
        tangents = np.concatenate([result.u[0, i] * g.T for i, g in enumerate(geometries(0.0))])
        np.testing.assert_allclose(jac @ n1, tangents, atol=1e-10)
        assert n1[lead] == 1.0
        scale = np.diag(1.0 / np.sqrt(metric_weight(robot, q)))  # S = W^(-1/2): s without zones
        weighted = scale @ np.linalg.pinv(jac @ scale, rcond=1e-10) @ (jac @ n1)
        np.testing.assert_allclose(weighted, n1, atol=1e-9 * max(1.0, np.abs(n1).max()))
        # the stacked system keeps one free direction per self-motion (9+ joint chains too)
        values = np.linalg.svd(result.stacked, compute_uv=True)[1]
        free = result.stacked.shape[1] - int(np.sum(values > 1e-10 * values[0]))
        assert free == robot.nv - robot.task_rank


def test_the_pr2_torso_takes_its_share_of_the_motion_by_speed():
    """Weighted, the slow torso (0.013 m/s) moves about 100x less than unweighted."""
    robot = chain("pr2")
    shares = []
    for _, q, geometries, _, lead in cases("pr2", 7):
        jac = robot.state(q).jacobians.reshape(-1, robot.nv)
        n1 = coordinate(robot, q, geometries(0.0), lead, 1).n[0]
        plain = np.linalg.pinv(jac, rcond=1e-10) @ (jac @ n1)  # unweighted minimum norm
        torso = robot.velocity_names.index("torso_lift_joint")
        shares.append((abs(n1[torso]) / np.abs(n1).max(), abs(plain[torso]) / np.abs(plain).max()))
    for weighted, plain in shares:
        assert weighted < 0.05 * plain, shares


# --- higher orders: derivatives of the first-order rule ------------------------------------


def _first_order_field(robot, q, geometries, speeds, result, lead):
    """λ ↦ the first-order ratios at θ(λ), with the tangents of the path at s_0(λ)."""

    def field(lam: float) -> np.ndarray:
        theta = joint_curve(robot, q, result.n, lam)
        sigma = taylor(result.s[:, 0], lam) / speeds[0]
        return coordinate(robot, theta, geometries(sigma), lead, 1).n[0]

    return field


def _within_one_zone(robot, q, n1, step: float) -> float:
    """A difference step whose samples (|λ| <= 2 step) stay on one side of every zone boundary.

    The range term of the metric (RangeMetric) is C³ where a joint enters its zone: a
    difference across that boundary measures neither side's derivatives.
    """
    metric = range_metric(robot)
    theta = q[metric.q_index]
    gap = np.abs(np.minimum(theta - metric.lower, metric.upper - theta) - metric.zone)
    speed = np.abs(n1[metric.ranged]) + 1e-12
    return float(min(step, 0.2 * np.min(gap / speed, initial=np.inf)))


@pytest.mark.parametrize(
    ("name", "seed"),
    [("panda", 11), ("talos", 12), ("pr2", 13), ("icub", 14), ("planar5r", 15)],
)
def test_higher_orders_are_derivatives_of_the_first_order_rule(name, seed):
    """n_2, n_3, n_4 = d/dλ, d²/dλ², d³/dλ³ of the first-order ratios along the curve."""
    for robot, q, geometries, speeds, lead in cases(name, seed, count=2):
        result = coordinate(robot, q, geometries(0.0), lead, 4)
        field = _first_order_field(robot, q, geometries, speeds, result, lead)
        h3 = _within_one_zone(robot, q, result.n[0], 2e-2)
        d1, d2, d3 = central_derivatives(field, 0.0, h=min(1e-3, h3), h3=h3)
        size = max(1.0, np.abs(result.n).max())
        np.testing.assert_allclose(d1, result.n[1], atol=1e-7 * size)
        np.testing.assert_allclose(d2, result.n[2], atol=1e-5 * size)
        np.testing.assert_allclose(d3, result.n[3], atol=2e-3 * size)


@pytest.mark.parametrize(("name", "seed"), [("talos", 21), ("pr2", 22), ("planar5r", 23)])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_redundant_ratios_have_contact_of_order_p(name, seed, p):
    for robot, q, geometries, speeds, lead in cases(name, seed, count=2):
        result = coordinate(robot, q, geometries(0.0), lead, p)
        np.testing.assert_allclose(result.residual, 0.0, atol=1e-9)

        def gap(h, robot=robot, q=q, result=result):
            generated = robot.positions(joint_curve(robot, q, result.n, h))
            sigma = taylor(result.s[:, 0], h) / speeds[0]
            desired = [g.position for g in geometries(sigma)]
            return float(np.max(np.linalg.norm(generated - desired, axis=1)))

        ratios = halving_ratios(gap)
        assert ratios[-1] == pytest.approx(2.0 ** (p + 1), rel=0.1), ratios


# --- Jacobian derivatives ------------------------------------------------------------------


def _mimic_arm(tmp_path) -> Robot:
    links = '<link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>'
    joints = (
        _joint("j1", "revolute", "base", "l1", "0 0 1", 2.0)
        + _joint("j2", "revolute", "l1", "l2", "0 1 0", 2.0)
        + _joint("j3", "revolute", "l2", "tool", "0 1 0", 2.0).replace(
            "</joint>", '<mimic joint="j2" multiplier="0.5" offset="0.1"/></joint>'
        )
    )
    return Robot.from_urdf(_urdf(tmp_path, links + joints), points=[[0.05, 0.02, 0.01]])


def test_jacobian_rate_matches_finite_differences(tmp_path):
    robots = [
        chain("panda"),
        chain("talos"),
        _mimic_arm(tmp_path),  # Pinocchio's rate skips mimics: polarization instead
        Robot.from_example("spatial3r", root_joint="planar", points=[[0.0, 0.0, 0.0]]),
    ]
    assert robots[2].mimic and robots[3].nv == 6
    rng = np.random.default_rng(31)
    for robot in robots:
        for _ in range(3):
            q = random_configuration(robot, rng)
            v = rng.normal(size=robot.nv)
            h = 1e-6
            ahead = robot.state(pin.integrate(robot.model, q, h * v)).jacobians
            behind = robot.state(pin.integrate(robot.model, q, -h * v)).jacobians
            expected = (ahead - behind) / (2 * h)
            rate = robot.state(q).jacobian_rate(v)
            np.testing.assert_allclose(rate, expected, atol=1e-6 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("j", [2, 3])
def test_jacobian_derivatives_along_a_curve_match_finite_differences(j):
    """J'^(j) w along θ(λ) = q + Σ n_k λ^k/k! (exact odd-part fits of curve derivatives)."""
    robot = chain("talos")
    rng = np.random.default_rng(40 + j)
    for _ in range(3):
        q = random_configuration(robot, rng)
        state = robot.state(q)
        jet = rng.normal(size=(j, robot.nv))
        vectors = rng.normal(size=(robot.nv, 2))
        motion = SelfMotion(state, np.eye(robot.nv + 2)[:1], 0, np.arange(1, robot.nv), 6)
        got = motion.jacobian_derivative(j, vectors, jet)

        def along(lam, jet=jet, q=q, vectors=vectors):
            theta = joint_curve(robot, q, jet, lam)
            return robot.state(theta).jacobians.reshape(-1, robot.nv) @ vectors

        expected = central_derivatives(along, 0.0, h=1e-3, h3=1e-2)[j - 1]
        np.testing.assert_allclose(got, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize(("name", "seed"), [("pr2", 51), ("talos", 52), ("planar5r_point", 53)])
def test_the_initial_lead_is_the_fastest_joint_of_the_weighted_motion(name, seed):
    """initial_lead uses the same metric as solve: with it leading, every ratio is within 1."""
    for robot, q, geometries, _, _ in cases(name, seed, count=4):
        lead = initial_lead(robot.state(q), geometries(0.0))
        ratios = coordinate(robot, q, geometries(0.0), lead, 1).n[0]
        assert np.abs(ratios).max() == pytest.approx(1.0, abs=1e-9), ratios


# --- the joint-range term of the metric -----------------------------------------------------


def _near_ends(robot, rng, fraction=0.6):
    """A configuration with about ``fraction`` of the ranged joints inside their end zones."""
    metric = range_metric(robot)
    q = random_configuration(robot, rng)
    inside = rng.random(len(metric.ranged)) < fraction
    depth = rng.uniform(0.05, 0.9, len(metric.ranged)) * metric.zone
    at_low = rng.random(len(metric.ranged)) < 0.5
    theta = np.where(at_low, metric.lower + depth, metric.upper - depth)
    q[metric.q_index] = np.where(inside, theta, q[metric.q_index])
    return q


@pytest.mark.parametrize("name", ["panda", "talos", "planar5r_point"])
def test_range_weight_derivatives_match_finite_differences(name):
    """W^(b) along θ(λ) = q + Σ jet λ^k/k!, b = 1..3, against central differences of W(θ(λ))."""
    robot = chain(name)
    metric, base = range_metric(robot), 1.0 / robot.speed_scale**2
    rng = np.random.default_rng(61)
    for _ in range(5):
        q = _near_ends(robot, rng)
        jet = rng.normal(size=(3, robot.nv)) * 0.3
        got = metric.series(base, q, jet)

        def weight(lam, q=q, jet=jet):
            return metric_weight(robot, joint_curve(robot, q, jet, lam))

        first = central_derivatives(weight, 0.0, h=1e-6, h3=2e-4)[0]
        _, second, third = central_derivatives(weight, 0.0, h=1e-4, h3=2e-4)
        for b, expected in enumerate([first, second, third]):
            size = max(1.0, float(np.abs(got[: b + 2]).max()))  # differences round on |W| too
            np.testing.assert_allclose(got[b + 1], expected, atol=[1e-6, 1e-4, 1e-2][b] * size)


def test_range_weight_is_one_off_the_zones_and_grows_to_the_ends():
    robot = chain("panda")
    metric, base = range_metric(robot), 1.0 / robot.speed_scale**2
    middle = 0.5 * (robot.lower + robot.upper)
    np.testing.assert_array_equal(metric_weight(robot, middle), base)
    growth = []
    for depth in (0.99, 0.5, 0.1, 0.01):  # d / δ
        q = middle.copy()
        q[0] = robot.lower[0] + depth * metric.zone[0]
        growth.append(metric_weight(robot, q)[0] / base[0])
    assert growth[0] == pytest.approx(1.0, abs=1e-6) and np.all(np.diff(growth) > 0), growth
    assert growth[-1] == pytest.approx(1.0 + 99.0**4)


@pytest.mark.parametrize(("name", "seed"), [("panda", 71), ("talos", 72), ("planar5r_point", 73)])
def test_near_range_ends_the_ratios_keep_the_weighted_rule_and_their_contact(name, seed):
    """Joints in their zones: first order the W(q)-least motion, n_2, n_3 the rule's derivatives."""
    robot = chain(name)
    rng = np.random.default_rng(seed)
    found = 0
    while found < 2:
        q = _near_ends(robot, rng)
        geometries, speeds = screw(robot, q, rng)
        values = np.linalg.svd(robot.state(q).jacobians.reshape(-1, robot.nv), compute_uv=False)
        if values[robot.task_rank - 1] < 0.05 * values[0]:
            continue
        found += 1
        lead = initial_lead(robot.state(q), geometries(0.0))
        result = coordinate(robot, q, geometries(0.0), lead, 4)
        np.testing.assert_allclose(result.residual, 0.0, atol=1e-9)
        jac = robot.state(q).jacobians.reshape(-1, robot.nv)
        scale = np.diag(1.0 / np.sqrt(metric_weight(robot, q)))
        n1 = result.n[0]
        weighted = scale @ np.linalg.pinv(jac @ scale, rcond=1e-10) @ (jac @ n1)
        np.testing.assert_allclose(weighted, n1, atol=1e-9 * max(1.0, np.abs(n1).max()))
        field = _first_order_field(robot, q, geometries, speeds, result, lead)
        h3 = _within_one_zone(robot, q, n1, 5e-3)
        d1, d2, _ = central_derivatives(field, 0.0, h=min(1e-4, h3), h3=h3)
        size = max(1.0, np.abs(result.n).max())
        np.testing.assert_allclose(d1, result.n[1], atol=1e-6 * size)
        np.testing.assert_allclose(d2, result.n[2], atol=1e-3 * size)
