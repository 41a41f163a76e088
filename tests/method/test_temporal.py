import numpy as np
import pytest
from helpers import convert_lead

from speedratio_pin import SingularityError
from speedratio_pin.maths import series
from speedratio_pin.method.temporal import (
    cubic_lead_rates,
    joint_derivatives,
    lead_rates,
    singular_lead_rates,
)

RNG = np.random.default_rng(2011)


@pytest.mark.parametrize("case", range(4))
def test_lead_rates_recover_the_lead_motion(case):
    """Eqs. 20-22 invert d^p r/dt^p = Σ r_λ^(j) B_{p,j}(λ̇, ...) for consistent data."""
    curve = RNG.normal(size=(3, 3))
    rates = RNG.normal(size=3)
    desired = series.compose(curve, rates)
    np.testing.assert_allclose(lead_rates(curve, desired), rates, rtol=1e-12, atol=1e-12)


def test_joint_derivatives_match_finite_differences_of_the_composition():
    """θ(λ(t)) with polynomial θ(λ) and λ(t): Eqs. 23-25 against finite differences."""
    n = RNG.normal(size=(3, 4))
    rates = RNG.normal(size=3)

    def theta(t):
        lam = rates[0] * t + rates[1] * t**2 / 2 + rates[2] * t**3 / 6
        return n[0] * lam + n[1] * lam**2 / 2 + n[2] * lam**3 / 6

    h = 1e-3
    fd = [
        (theta(h) - theta(-h)) / (2 * h),
        (theta(h) - 2 * theta(0) + theta(-h)) / h**2,
        (theta(2 * h) - 2 * theta(h) + 2 * theta(-h) - theta(-2 * h)) / (2 * h**3),
    ]
    np.testing.assert_allclose(joint_derivatives(n, rates), fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("branch", [1, -1])
def test_singular_rates_match_acceleration_and_jerk(branch):
    """Eqs. 32-33: with r_λ = 0, R̈ = λ̇² r_λλ and R⃛ = 3λ̇λ̈ r_λλ + λ̇³ r_λλλ are matched."""
    r2, r3 = RNG.normal(size=(2, 3))
    lam_dot, lam_ddot = 0.7 * branch, -0.3 * branch
    curve = np.array([np.zeros(3), r2, r3])
    desired = np.array(
        [np.zeros(3), lam_dot**2 * r2, 3 * lam_dot * lam_ddot * r2 + lam_dot**3 * r3]
    )
    out = singular_lead_rates(curve, desired, branch)
    np.testing.assert_allclose(out[:2], [lam_dot, lam_ddot], rtol=1e-12)


def test_singular_rates_both_branches_give_the_same_tangential_motion():
    r2, r3 = RNG.normal(size=(2, 3))
    desired = np.array([np.zeros(3), 2.0 * r2, 0.5 * r2 + 0.1 * r3])
    curve = np.array([np.zeros(3), r2, r3])
    for branch in (1, -1):
        lam = singular_lead_rates(curve, desired, branch)
        accel = lam[0] ** 2 * r2
        jerk = 3 * lam[0] * lam[1] * r2 + lam[0] ** 3 * r3
        np.testing.assert_allclose(accel @ r2, desired[1] @ r2)
        np.testing.assert_allclose(jerk @ r2, desired[2] @ r2)


def test_singular_rates_refuse_an_unreachable_direction():
    r2 = np.array([1.0, 0.0, 0.0])
    curve = np.array([np.zeros(3), r2, np.zeros(3)])
    desired = np.array([np.zeros(3), -r2, np.zeros(3)])
    with pytest.raises(SingularityError, match="against"):
        singular_lead_rates(curve, desired, 1)


@pytest.mark.parametrize("case", range(4))
def test_a_vanishing_r_ll_takes_the_cubic_step_whatever_its_rounding_sign(case):
    """|r_λλ| at rounding level: no sign of noise decides; the step's generated displacement
    r_λλλ λ(h)³/6 has the tangential component of the desired ΔR (cubic_lead_rates)."""
    r3 = RNG.normal(size=3)
    desired = RNG.normal(size=(3, 3))
    desired[1] += 2.0 * abs(desired[1] @ r3) * r3 / (r3 @ r3) * (1 if case % 2 else -1)
    h = 0.01
    noise = 1e-15 * RNG.normal(size=3)
    outs = [
        singular_lead_rates(np.array([np.zeros(3), sign * noise, r3]), desired, 1, h, 1e-4)
        for sign in (1, -1)
    ]
    np.testing.assert_array_equal(outs[0], outs[1])
    step = outs[0][0] * h
    displacement = desired[0] * h + desired[1] * h**2 / 2 + desired[2] * h**3 / 6
    np.testing.assert_allclose(r3 * step**3 / 6 @ r3, displacement @ r3, rtol=1e-12)
    assert outs[0][1] == outs[0][2] == 0.0


def test_a_vanishing_r_ll_needs_the_period_and_a_nonzero_r_lll():
    curve = np.array([np.zeros(3), np.zeros(3), [0.0, 0.0, 1.0]])
    desired = np.array([np.zeros(3), [0.0, 0.0, 1.0], np.zeros(3)])
    with pytest.raises(SingularityError, match="period"):
        singular_lead_rates(curve, desired, 1, None, 1e-4)
    with pytest.raises(SingularityError, match="not ordinary"):
        cubic_lead_rates(np.zeros((3, 3)), desired, 0.01)
    # r_λλ above the vanishing size keeps Eq. 32
    curve[1] = [0.0, 0.0, 1e-3]
    np.testing.assert_allclose(singular_lead_rates(curve, desired, 1, 0.01, 1e-4)[0], 1e3**0.5)


def test_lead_conversion_matches_the_papers_formulas():
    """Sec. 2.6: dλ/dμ = 1/n, dν/dμ = k/n, d²λ/dμ² = -n2/n³, d²ν/dμ² = (n k2 - k n2)/n³."""
    n, k, n2, k2 = RNG.normal(size=4)
    ratios = np.array([[1.0, n, k], [0.0, n2, k2], [0.0, *RNG.normal(size=2)]])
    converted = convert_lead(ratios, 1)
    np.testing.assert_allclose(converted[0], [1 / n, 1.0, k / n], atol=1e-14)
    np.testing.assert_allclose(
        converted[1], [-n2 / n**3, 0.0, (n * k2 - k * n2) / n**3], atol=1e-12
    )
    np.testing.assert_allclose(convert_lead(converted, 0), ratios, rtol=1e-10, atol=1e-12)
