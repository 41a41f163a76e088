import numpy as np
import pytest

from speedratio_pin import Circle, Helix, PolynomialTiming, Task, TaskError, TimeDomainError
from speedratio_pin.sim.paper import paper_example


def _fd(f, t, h=1e-4, h3=1e-3):
    """Central differences of orders 1..3 of f at t (a larger step for order 3: round-off)."""
    return (
        (f(t + h) - f(t - h)) / (2 * h),
        (f(t + h) - 2 * f(t) + f(t - h)) / h**2,
        (f(t + 2 * h3) - 2 * f(t + h3) + 2 * f(t - h3) - f(t - 2 * h3)) / (2 * h3**3),
    )


@pytest.mark.parametrize("t", [0.4, 1.3, 2.9])
def test_time_derivatives_match_finite_differences(t):
    task = paper_example().task
    derivs = task.time_derivatives(t, 3)
    np.testing.assert_allclose(derivs[:, 0], task.positions(t), atol=1e-15)
    for k, fd in enumerate(_fd(task.positions, t), start=1):
        np.testing.assert_allclose(derivs[:, k], fd, atol=2e-5 * max(1, np.abs(fd).max()))


def test_path_derivatives_of_a_helix_task():
    rng = np.random.default_rng(7)
    helix = Helix(rng.normal(size=3), 0.7, axis=rng.normal(size=3), pitch=0.2)
    offsets = rng.normal(size=(3, 3))
    task = Task(helix, PolynomialTiming((0.0, 1.0), 0.0, 2.0), offsets)
    sigma = 0.8
    derivs = task.path_derivatives(sigma, 3)

    def point(s):
        return task.path_derivatives(s, 0)[:, 0]

    for k, fd in enumerate(_fd(point, sigma), start=1):
        np.testing.assert_allclose(derivs[:, k], fd, atol=1e-5)
    np.testing.assert_allclose(derivs[:, 0], helix.derivatives(sigma, 0)[0] + offsets)


def test_paper_task_is_rest_to_rest_and_decreasing():
    task = paper_example().task
    assert task.timing.direction == -1
    for t in (task.t_start, task.t_end):
        np.testing.assert_allclose(task.time_derivatives(t, 1)[:, 1], 0.0, atol=1e-12)


def test_point_task_has_one_point():
    task = Task.point(Circle([0, 0, 0], 1.0), PolynomialTiming((0.0, 1.0), 0.0, 1.0))
    assert task.num_points == 1
    assert task.positions(0.5).shape == (1, 3)


def test_time_outside_domain_is_a_typed_error():
    task = paper_example().task
    with pytest.raises(TimeDomainError, match="3.6"):
        task.positions(3.6)
    with pytest.raises(TimeDomainError, match="-0.1"):
        task.time_derivatives(-0.1, 2)
    with pytest.raises(TimeDomainError):
        task.positions(float("nan"))


def test_empty_timing_domain_is_rejected():
    with pytest.raises(TaskError):
        PolynomialTiming((0.0, 1.0), 1.0, 1.0)
