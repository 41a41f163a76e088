"""Pose tasks: axis rotations, screw motions, C² waypoint paths and rest-to-rest timings."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import central_derivatives, random_unit, rotation

from speedratio_pin import PolynomialTiming, Task, TaskError
from speedratio_pin.paths import AxisRotation, ScrewMotion, WaypointPath

SEED = 2011


def _random_rotation(rng):
    return rotation(random_unit(rng), rng.uniform(-np.pi, np.pi))


#: Finite-difference tolerance per order, relative to max(1, |derivative|): truncation and
#: round-off of the O(h^4) stencils; a wrong term in an analytic derivative is O(1) off.
FD_TOLERANCE = {1: 1e-8, 2: 1e-7, 3: 1e-6}


def _assert_matches_fd(derivs, f, sigma):
    """Rows 1..3 of ``derivs`` against O(h^4) central differences of f at sigma."""
    for k, fd in enumerate(central_derivatives(f, sigma), start=1):
        scale = max(1.0, float(np.abs(fd).max()))
        np.testing.assert_allclose(
            derivs[k], fd, rtol=0, atol=FD_TOLERANCE[k] * scale, err_msg=f"order {k}"
        )


def _waypoints(rng, count=4):
    poses, position = [], rng.normal(size=3)
    for _ in range(count):
        poses.append(pin.SE3(_random_rotation(rng), position.copy()))
        position = position + rng.uniform(0.1, 0.4) * random_unit(rng)
    return poses


# -- analytic derivatives against finite differences ----------------------------------------


def test_axis_rotation_derivatives_match_finite_differences():
    rng = np.random.default_rng(SEED)
    for _ in range(3):
        axis, coefficients = rng.normal(size=3), rng.normal(scale=0.7, size=4)
        rotation0 = _random_rotation(rng)
        rot = AxisRotation(axis, coefficients, rotation0)
        for sigma in rng.uniform(-1.5, 1.5, size=3):
            derivs = rot.derivatives(sigma, 3)
            np.testing.assert_allclose(derivs[0].T @ derivs[0], np.eye(3), atol=1e-12)
            angle = sum(c * sigma**k for k, c in enumerate(coefficients))
            unit = axis / np.linalg.norm(axis)
            np.testing.assert_allclose(derivs[0], rotation(unit, angle) @ rotation0, atol=1e-12)
            _assert_matches_fd(derivs, lambda s, rot=rot: rot.derivatives(s, 0)[0], sigma)


def test_screw_motion_derivatives_match_finite_differences_and_rigid_velocity():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(3):
        twist = np.concatenate([rng.normal(size=3), rng.normal(size=3)])
        screw = ScrewMotion(twist, pin.SE3(_random_rotation(rng), rng.normal(size=3)))
        body_point = rng.normal(size=3)
        for sigma in rng.uniform(-1.0, 1.0, size=3):
            p, rot = screw.position.derivatives(sigma, 3), screw.orientation.derivatives(sigma, 3)
            _assert_matches_fd(p, lambda s, screw=screw: screw.position.derivatives(s, 0)[0], sigma)
            _assert_matches_fd(
                rot, lambda s, screw=screw: screw.orientation.derivatives(s, 0)[0], sigma
            )
            # every body point moves with the world twist: dP/dσ = v + ω × P
            point = p[0] + rot[0] @ body_point
            np.testing.assert_allclose(
                p[1] + rot[1] @ body_point, twist[:3] + np.cross(twist[3:], point), atol=1e-12
            )
            # the pose is exp(σ ξ) H0 (Pinocchio's SE(3) exponential)
            pose = pin.exp6(sigma * twist) * screw.pose0
            np.testing.assert_allclose(p[0], pose.translation, atol=1e-12)
            np.testing.assert_allclose(rot[0], pose.rotation, atol=1e-12)


def test_waypoint_path_derivatives_match_finite_differences_inside_segments():
    rng = np.random.default_rng(SEED + 2)
    path = WaypointPath(_waypoints(rng, 5))
    for segment in range(4):
        for u in (0.2, 0.5, 0.8):
            sigma = segment + u
            _assert_matches_fd(
                path.position.derivatives(sigma, 3),
                lambda s: path.position.derivatives(s, 0)[0],
                sigma,
            )
            _assert_matches_fd(
                path.orientation.derivatives(sigma, 3),
                lambda s: path.orientation.derivatives(s, 0)[0],
                sigma,
            )


# -- waypoint paths: interpolation and smoothness -------------------------------------------


def test_waypoint_path_passes_through_the_waypoints():
    rng = np.random.default_rng(SEED + 3)
    poses = _waypoints(rng, 4)
    path = WaypointPath(poses)
    assert path.sigma_end == 3.0
    for i, pose in enumerate(poses):
        np.testing.assert_allclose(path.position.derivatives(i, 0)[0], pose.translation, atol=1e-12)
        np.testing.assert_allclose(path.orientation.derivatives(i, 0)[0], pose.rotation, atol=1e-12)


def test_waypoint_path_is_c2_at_interior_waypoints():
    rng = np.random.default_rng(SEED + 4)
    poses = _waypoints(rng, 4)
    path = WaypointPath(poses)
    offset = rng.normal(scale=0.3, size=3)  # a body point away from the origin
    eps = 1e-9

    def point_derivs(sigma):
        p, rot = path.position.derivatives(sigma, 3), path.orientation.derivatives(sigma, 3)
        return p + rot @ offset

    jumps = []
    for i in (1, 2):
        left, right = point_derivs(i - eps), point_derivs(i + eps)
        np.testing.assert_allclose(left[0], right[0], atol=1e-8)
        np.testing.assert_allclose(left[1], right[1], atol=1e-7)  # C¹
        np.testing.assert_allclose(left[2], right[2], atol=1e-6)  # C²
        jumps.append(np.abs(left[3] - right[3]).max())
    # the third derivative is free to jump: the check above is not vacuous
    assert max(jumps) > 1e-3


def test_waypoint_orientation_rests_at_the_waypoints():
    rng = np.random.default_rng(SEED + 5)
    path = WaypointPath(_waypoints(rng, 3))
    for sigma in (0.0, 1.0 - 1e-12, 1.0, 2.0):
        rot = path.orientation.derivatives(sigma, 2)
        np.testing.assert_allclose(rot[1:], 0.0, atol=1e-9)


def test_task_from_waypoints_points_ride_on_the_body():
    rng = np.random.default_rng(SEED + 6)
    poses = _waypoints(rng, 4)
    offsets = rng.normal(scale=0.2, size=(3, 3))
    duration = 2.0
    task = Task.from_waypoints(poses, duration, offsets)
    path = WaypointPath(poses)
    for sigma in (0.3, 1.6, 2.9):
        derivs = task.path_derivatives(sigma, 3)

        def body_points(s):
            p = path.position.derivatives(s, 0)[0]
            rot = path.orientation.derivatives(s, 0)[0]
            return p + offsets @ rot.T

        np.testing.assert_allclose(derivs[:, 0], body_points(sigma), atol=1e-12)
        _assert_matches_fd(np.moveaxis(derivs, 1, 0), body_points, sigma)
    for t, pose in ((0.0, poses[0]), (duration, poses[-1])):
        np.testing.assert_allclose(
            task.positions(t), pose.translation + offsets @ pose.rotation.T, atol=1e-12
        )
        np.testing.assert_allclose(task.time_derivatives(t, 2)[:, 1:], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "pattern",
    [[0, 0, 1], [0, 1, 0], [0, 1, 2, 2]],
    ids=["first-two", "back-and-forth", "last-two"],
)
def test_coincident_neighbours_are_rejected(pattern):
    rng = np.random.default_rng(SEED + 7)
    distinct = _waypoints(rng, 3)
    with pytest.raises(TaskError, match="coincide"):
        WaypointPath([distinct[i] for i in pattern])


def test_repeated_interior_waypoint_is_rejected():
    """[A, B, B, C]: the Catmull-Rom tangents at B are not zero, so B -> B would loop."""
    rng = np.random.default_rng(SEED + 8)
    a, b, c = _waypoints(rng, 3)
    with pytest.raises(TaskError, match="coincide"):
        WaypointPath([a, b, b, c])


def test_waypoint_path_needs_two_poses():
    with pytest.raises(TaskError):
        WaypointPath([pin.SE3.Identity()])


# -- rest-to-rest timing --------------------------------------------------------------------


@pytest.mark.parametrize("degree", [3, 5])
@pytest.mark.parametrize(("start", "end"), [(0.0, 1.0), (0.5, -1.5)])
def test_rest_to_rest_timing(degree, start, end):
    duration = 1.7
    timing = PolynomialTiming.rest_to_rest(duration, start, end, degree=degree)
    assert (timing.t_start, timing.t_end) == (0.0, duration)
    first, last = timing.derivatives(0.0, 3), timing.derivatives(duration, 3)
    assert first[0] == pytest.approx(start, abs=1e-12)
    assert last[0] == pytest.approx(end, abs=1e-12)
    assert first[1] == pytest.approx(0.0, abs=1e-12) and last[1] == pytest.approx(0.0, abs=1e-12)
    if degree == 5:
        assert first[2] == pytest.approx(0.0, abs=1e-12)
        assert last[2] == pytest.approx(0.0, abs=1e-12)
    else:  # the cubic starts with σ̈ = 6Δ/T² (what Eq. 32 needs at a singular start)
        assert first[2] == pytest.approx(6 * (end - start) / duration**2, rel=1e-12)
    sigma = [timing.derivatives(t, 0)[0] for t in np.linspace(0, duration, 50)]
    assert np.all(np.sign(np.diff(sigma)) == np.sign(end - start))  # monotone
    assert timing.direction == (1 if end > start else -1)
    # derivatives match finite differences inside the domain
    t = 0.6
    _assert_matches_fd(timing.derivatives(t, 3), lambda x: timing.derivatives(x, 0)[0], t)


@pytest.mark.parametrize(
    "kwargs", [{"degree": 4}, {"duration": 0.0}, {"duration": -1.0}, {"duration": np.inf}]
)
def test_rest_to_rest_rejects_bad_arguments(kwargs):
    args = {"duration": 1.0, **kwargs}
    with pytest.raises(TaskError):
        PolynomialTiming.rest_to_rest(**args)


def test_axis_rotation_and_screw_reject_zero_generators():
    with pytest.raises(TaskError):
        AxisRotation([0.0, 0.0, 0.0], [0.0, 1.0])
    with pytest.raises(TaskError):
        ScrewMotion(np.zeros(6), pin.SE3.Identity())
