"""Rank-deficient coordination: singularity classes and App. C, stationary points (Sec. 3),
and the 9×9 system of a redundant arm (minimum-norm speed ratios).
"""

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    THETA0,
    Arc,
    fastest_joint,
    fk_points,
    halving_ratios,
    joint_curve,
    random_configuration,
    random_unit,
    run_is_finite,
    skew,
    taylor,
    tip_pose,
    twist_about,
    well_conditioned,
)

from speedratio_pin import (
    LeadJointError,
    PathGeometry,
    PolynomialTiming,
    Robot,
    Task,
    Tracker,
    coordinate,
    paper_example,
    simulate,
)
from speedratio_pin.method.singular import (
    Singularity,
    body_motion,
    classify,
    coordinate_nonordinary,
)
from speedratio_pin.paths import ScrewMotion

#: spatial3r with the elbow straight (θ3 = 0): rank J = 2.
Q_ELBOW = np.array([0.2, 0.3, 0.0])
#: spatial3r's shoulder: θ1 and θ2 axes both pass through it (DH d1 = 1).
SHOULDER = np.array([0.0, 0.0, 1.0])
CONTACT_STEPS = (0.02, 0.01, 0.005, 0.0025)


@pytest.fixture(scope="module")
def arm3():
    return Robot.from_example("spatial3r", points=[[0.0, 0.0, 0.0]])


def _arc_geometry(arc):
    return PathGeometry.from_derivatives(arc.derivatives(0.0, 3))


def _non_ordinary_arc(arm3, radius=0.5):
    """A circle through the wrist with its tangent in col J (App. C)."""
    state = arm3.state(Q_ELBOW)
    jac, wrist = state.jacobians[0], state.positions[0]
    tangent = jac[:, 1] / np.linalg.norm(jac[:, 1])
    normal = np.cross(tangent, [0.3, 0.5, 0.8])
    return Arc(wrist, tangent, normal / np.linalg.norm(normal), radius), jac


# -- singularity classes (Eq. 37, App. C) ---------------------------------------------------


def test_straight_elbow_is_rank_deficient(arm3):
    values = np.linalg.svd(arm3.state(Q_ELBOW).jacobians[0], compute_uv=False)
    assert values[1] > 0.5 and values[2] < 1e-12 * values[0]


def test_radial_tangent_at_the_straight_elbow_is_ordinary(arm3):
    wrist = arm3.positions(Q_ELBOW)[0]
    radial = wrist - SHOULDER  # |wrist - shoulder| is at its maximum: radial ⊥ col J
    np.testing.assert_allclose(arm3.state(Q_ELBOW).jacobians[0].T @ radial, 0.0, atol=1e-12)
    assert classify(arm3, Q_ELBOW, [radial]) is Singularity.ORDINARY
    # any tangent with a component outside col J is ordinary as well
    tilted = radial / np.linalg.norm(radial) + 0.7 * random_unit(np.random.default_rng(1))
    assert classify(arm3, Q_ELBOW, [tilted]) is Singularity.ORDINARY


def test_tangent_in_the_column_space_is_non_ordinary(arm3):
    state = arm3.state(Q_ELBOW)
    jac = state.jacobians[0]
    assert classify(arm3, Q_ELBOW, [jac[:, 1]]) is Singularity.NON_ORDINARY
    mixed = 0.4 * jac[:, 0] - 1.3 * jac[:, 2]
    assert classify(arm3, Q_ELBOW, [mixed]) is Singularity.NON_ORDINARY


def test_generic_configuration_is_nonsingular(arm3):
    rng = np.random.default_rng(4)
    q = np.array([0.2, 0.3, 0.8])
    for _ in range(3):
        assert classify(arm3, q, [random_unit(rng)]) is Singularity.NONSINGULAR


def test_the_papers_start_is_ordinary():
    example = paper_example()
    motion = body_motion(example.task.time_derivatives(0.0, 3))  # from rest: P''
    assert classify(example.robot, THETA0, motion) is Singularity.ORDINARY
    theta = THETA0 + np.deg2rad([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])
    assert classify(example.robot, theta, motion) is Singularity.NONSINGULAR


# -- App. C: first and second order at a non-ordinary singularity ---------------------------


@pytest.mark.parametrize("lead", ["theta2", "theta3"])
@pytest.mark.parametrize("radius", [0.5, 1.0])
def test_app_c_ratios_satisfy_c1_and_give_second_order_contact(arm3, lead, radius):
    arc, jac = _non_ordinary_arc(arm3, radius)
    geometry = _arc_geometry(arc)
    assert classify(arm3, Q_ELBOW, [arc.tangent]) is Singularity.NON_ORDINARY
    result = coordinate_nonordinary(arm3, Q_ELBOW, geometry, lead)
    assert np.all(np.isfinite(result.n)) and np.all(np.isfinite(result.u))
    n1, n2 = result.n
    assert n1[arm3.joint_names.index(lead)] == 1.0
    velocity = jac @ n1
    # Eq. C1: the first-order motion is along T, forward (u_1 > 0)
    assert np.linalg.norm(np.cross(arc.tangent, velocity)) <= 1e-10 * np.linalg.norm(velocity)
    u1 = float(arc.tangent @ velocity)
    assert u1 > 0 and result.u[0, 0] == pytest.approx(u1, rel=1e-10)

    def distance(h):  # geometric error of θ(h) = q + n1 h + n2 h²/2 from the circle
        return arc.distance(arm3.positions(Q_ELBOW + n1 * h + n2 * h**2 / 2)[0])

    ratios = halving_ratios(distance, CONTACT_STEPS)
    assert ratios[-1] == pytest.approx(8.0, rel=0.1), ratios
    # without the second-order ratios the contact is of first order only
    first_only = halving_ratios(
        lambda h: arc.distance(arm3.positions(Q_ELBOW + n1 * h)[0]), CONTACT_STEPS
    )
    assert first_only[-1] == pytest.approx(4.0, rel=0.1), first_only


def test_app_c_with_a_dwelling_lead(arm3):
    arc, _ = _non_ordinary_arc(arm3)
    # T ∥ J[:, 1] ∥ J[:, 2] and J[:, 0] is independent, so θ1 cannot move: it dwells
    with pytest.raises(LeadJointError, match="theta1") as info:
        coordinate_nonordinary(arm3, Q_ELBOW, _arc_geometry(arc), "theta1")
    assert info.value.value == "theta1"


def test_tracker_starts_at_a_non_ordinary_point(arm3):
    arc, jac = _non_ordinary_arc(arm3)
    timing = PolynomialTiming.rest_to_rest(1.0, 0.0, 0.1, degree=3)
    task = Task.point(arc, timing)
    np.testing.assert_allclose(task.positions(0.0), arm3.positions(Q_ELBOW), atol=1e-12)
    tracker = Tracker(arm3, task, lead="theta2", kp=250, kv=70)
    command = tracker.step(0.0, Q_ELBOW, np.zeros(3))
    assert command.info.singularity == "non-ordinary"
    assert np.all(np.isfinite(command.dq)) and np.all(np.isfinite(command.ddq))
    # from rest r̈ = J q̈ must be the desired start acceleration σ̈(0) T = 6 Δσ / T² · T
    np.testing.assert_allclose(jac @ command.ddq, 0.6 * arc.tangent, atol=1e-9)
    run = simulate(tracker, Q_ELBOW, rate=100)
    assert run_is_finite(run)
    assert run.singular[0]
    assert run.max_position_error <= 1e-4
    with pytest.raises(LeadJointError, match="theta1"):
        Tracker(arm3, task, lead="theta1", period=0.01).step(0.0, Q_ELBOW, np.zeros(3))


# -- stationary control point: a pure rotation about an axis through it (Sec. 3) ------------


def _rotation_about_point(robot, q, rng):
    """Geometries of the robot's points for a rotation about a random axis through point 0."""
    points = robot.positions(q)
    omega = random_unit(rng)
    screw = ScrewMotion(twist_about(omega, points[0]), pin.SE3.Identity())
    task = Task(screw.position, PolynomialTiming.rest_to_rest(1.0), points, screw.orientation)
    derivs = task.path_derivatives(0.0, 3)
    np.testing.assert_allclose(derivs[:, 0], points, atol=1e-12)

    def desired(i, s):  # point i at arc length s (uniform speed on its circle)
        speed = np.linalg.norm(derivs[i, 1])
        return task.path_derivatives(s / speed, 0)[i, 0]

    return PathGeometry.batch(derivs, 1, allow_stationary=True), derivs[:, 1], desired


@pytest.mark.parametrize(("name", "seed"), [("ur5", 31), ("sixr", 32)])
@pytest.mark.parametrize("p", [1, 2, 3])
def test_stationary_point_of_a_pure_rotation(name, seed, p):
    robot = Robot.from_example(name)
    rng = np.random.default_rng(seed)
    for _ in range(2):
        q = well_conditioned(robot, rng, lambda r: random_configuration(robot, r))
        geometries, velocities, desired = _rotation_about_point(robot, q, rng)
        assert geometries[0].stationary and not geometries[1].stationary
        np.testing.assert_array_equal(geometries[0].T, 0.0)
        lead = fastest_joint(robot, q, velocities)
        result = coordinate(robot, q, geometries, lead, p)
        assert np.all(np.isfinite(result.n)) and np.all(np.isfinite(result.u))
        np.testing.assert_allclose(result.u[:, 0], 0.0, atol=1e-12)
        assert np.all(np.abs(result.u[0, 1:]) > 1e-3)
        np.testing.assert_allclose(result.residual, 0.0, atol=1e-10)
        start = robot.positions(q)

        def gap(h, i, result=result, desired=desired, q=q, start=start):
            generated = fk_points(robot, joint_curve(q, result.n, h))[i]
            target = start[0] if i == 0 else desired(i, taylor(result.s[:, i], h))
            return np.linalg.norm(generated - target)

        for i in (1, 2):
            ratios = halving_ratios(lambda h, i=i: gap(h, i))
            assert ratios[-1] == pytest.approx(2.0 ** (p + 1), rel=0.1), (i, ratios)
        # the point on the axis stays put to order p as well (exactly, when only the wrist
        # joints move, as on sixr whose point 0 is the wrist centre)
        if max(gap(h, 0) for h in (0.04, 0.02)) > 1e-12:
            ratios = halving_ratios(lambda h: gap(h, 0))
            assert ratios[-1] == pytest.approx(2.0 ** (p + 1), rel=0.1), ratios
        elif name == "ur5":
            pytest.fail("the UR5 tool origin cannot stay put exactly")


def test_tracking_a_pure_rotation_about_the_tip():
    robot = Robot.from_example("ur5")
    rng = np.random.default_rng(33)
    q0 = well_conditioned(robot, rng, lambda r: random_configuration(robot, r), 0.1)
    pose = tip_pose(robot, q0)
    screw = ScrewMotion(twist_about(random_unit(rng), pose.translation), pose)
    task = Task(
        screw.position,
        PolynomialTiming.rest_to_rest(1.0, 0.0, 0.3),
        robot.points,
        screw.orientation,
    )
    tracker = Tracker(robot, task, lead="auto", kp=250, kv=70)
    points_used = set()
    q, dq, h = q0, np.zeros(robot.nv), 0.01
    for k in range(100):
        command = tracker.step(k * h, q, dq)
        assert np.all(np.isfinite(command.dq)) and np.all(np.isfinite(command.ddq))
        points_used.add(command.info.temporal_point)
        q = robot.integrate(q, command.dq * h + command.ddq * h**2 / 2)
        dq = command.dq + command.ddq * h
    assert 0 not in points_used  # the stationary point never times the lead
    run = simulate(tracker, q0, rate=100)
    assert run_is_finite(run)
    assert run.max_position_error <= 1e-4


# -- redundant arm: the 9×9 system of a 7-DOF Panda -----------------------------------------


def _rigid_screw(points, rng, perturbation=0.0):
    """Geometries of a random rigid screw through ``points`` (optionally displaced a little)."""
    omega, pitch = random_unit(rng), rng.uniform(-0.3, 0.3)
    center = points.mean(axis=0) + rng.normal(scale=0.3, size=3)
    k = skew(omega)
    moved = points + perturbation * rng.normal(size=points.shape)
    rows = np.array([[d, k @ d + pitch * omega, k @ k @ d, k @ k @ k @ d] for d in moved - center])
    rows[:, 0] += center

    def desired(i, s):
        speed = np.linalg.norm(rows[i, 1])
        sigma = s / speed
        rot = pin.exp3(sigma * omega)
        return center + rot @ (moved[i] - center) + pitch * sigma * omega

    return [PathGeometry.from_derivatives(r) for r in rows], rows[:, 1], desired


def _unknowns(result, p, lead):
    """x_p = (n_p without the lead, u_p): the unknowns of Eq. 39 at order p."""
    others = [j for j in range(result.n.shape[1]) if j != lead]
    return np.concatenate([result.n[p - 1, others], result.u[p - 1]])


@pytest.fixture(scope="module")
def panda():
    return Robot.from_example("panda")


def _panda_cases(panda, seed, count=3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = well_conditioned(panda, rng, lambda r: random_configuration(panda, r))
        geometries, velocities, desired = _rigid_screw(panda.positions(q), rng)
        yield q, geometries, fastest_joint(panda, q, velocities), desired


def test_redundant_system_is_square_with_a_one_dimensional_null_space(panda):
    for q, geometries, lead, _ in _panda_cases(panda, 61):
        result = coordinate(panda, q, geometries, lead, 1)
        assert result.stacked.shape == (9, 9)
        values = np.linalg.svd(result.stacked, compute_uv=False)
        assert values[7] > 1e-4 * values[0] and values[8] < 1e-12 * values[0]


def test_redundant_first_order_is_the_minimum_norm_joint_motion(panda):
    """n̄_1 solves Eq. 14 with n_lead = 1 and has no self-motion in the metric of the joints'
    speed scales S (redundancy.py): S⁻¹ n̄_1 lies in the row space of J' S."""
    for q, geometries, lead, _ in _panda_cases(panda, 62):
        result = coordinate(panda, q, geometries, lead, 1)
        n1 = result.n[0]
        jac = panda.state(q).jacobians.reshape(9, panda.nv)
        tangents = np.concatenate([result.u[0, i] * g.T for i, g in enumerate(geometries)])
        np.testing.assert_allclose(jac @ n1, tangents, atol=1e-10)  # J' n̄_1 = [u_i T_i]
        assert n1[lead] == 1.0
        scale = np.diag(panda.speed_scale)  # the URDF velocity limits
        np.testing.assert_allclose(scale @ np.linalg.pinv(jac @ scale) @ (jac @ n1), n1, atol=1e-10)


def test_redundant_second_order_solves_eq_39(panda):
    """Ψ_1 of Eq. 13 built here: Φ_1 by finite differences, known term κ N s_1²; x_2 solves
    𝕁 x_2 = Ψ_1 (its component along null 𝕁 is the self-motion rule's, checked by
    tests/maths/test_redundancy.py against derivatives of the first-order ratios)."""
    for q, geometries, lead, _ in _panda_cases(panda, 63):
        result = coordinate(panda, q, geometries, lead, 2)
        n1, h = result.n[0], 1e-3

        def points(lam, n1=n1, q=q):
            return panda.positions(q + n1 * lam)

        phi1 = -points(2 * h) + 16 * points(h) - 30 * points(0) + 16 * points(-h) - points(-2 * h)
        phi1 /= 12 * h**2  # d²r/dλ² along θ = q + n1 λ
        psi = []
        for i, g in enumerate(geometries):
            known = g.arc_derivatives[1] * result.s[0, i] ** 2  # R_ss s_1²
            psi.append(known - (known @ g.T) * g.T - phi1[i])
        x2 = _unknowns(result, 2, lead)
        np.testing.assert_allclose(result.stacked @ x2, np.concatenate(psi), atol=1e-7)


@pytest.mark.parametrize("p", [1, 2, 3])
def test_redundant_solution_has_contact_of_order_p(panda, p):
    for q, geometries, lead, desired in _panda_cases(panda, 64):
        result = coordinate(panda, q, geometries, lead, p)
        np.testing.assert_allclose(result.residual, 0.0, atol=1e-10)

        def gap(h, result=result, q=q, desired=desired):
            generated = fk_points(panda, joint_curve(q, result.n, h))
            return max(
                np.linalg.norm(generated[i] - desired(i, taylor(result.s[:, i], h)))
                for i in range(3)
            )

        ratios = halving_ratios(gap)
        assert ratios[-1] == pytest.approx(2.0 ** (p + 1), rel=0.1), ratios


def test_redundant_solution_is_continuous_in_the_tangents(panda):
    """Tangents of points 1 µm off the robot's (as under feedback) barely change the ratios."""
    q = next(_panda_cases(panda, 65, count=1))[0]
    points = panda.positions(q)
    exact, velocities, _ = _rigid_screw(points, np.random.default_rng(67))
    nearby, _, _ = _rigid_screw(points, np.random.default_rng(67), perturbation=1e-6)
    assert max(np.linalg.norm(a.T - b.T) for a, b in zip(exact, nearby)) < 1e-5
    lead = fastest_joint(panda, q, velocities)
    reference = coordinate(panda, q, exact, lead, 1)
    perturbed = coordinate(panda, q, nearby, lead, 1)
    np.testing.assert_allclose(perturbed.u[0], reference.u[0], atol=1e-3)
    np.testing.assert_allclose(perturbed.n[0], reference.n[0], atol=1e-3)
