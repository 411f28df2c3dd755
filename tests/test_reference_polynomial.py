"""The polynomial basis's moments and bounds against independent references: 30-digit
quadrature (mpmath) of ``int_0^theta s^m [cos s, sin s] ds`` on both sides of the switch between
its two methods, and the bounds written out from their docstrings."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from besselnav import POLYNOMIAL
from besselnav.core.polynomial import moments


def quadrature_moments(theta: float, m: int) -> tuple[float, float]:
    """``s = theta u`` keeps the quadrature's interval [0, 1] whatever the size of theta (its
    error estimate is absolute: on [0, 1e-8] it would stop at 7 digits)."""
    with mpmath.workdps(30):
        t = mpmath.mpf(theta)
        a = mpmath.quad(lambda u: u**m * mpmath.cos(t * u), [0, 1])
        b = mpmath.quad(lambda u: u**m * mpmath.sin(t * u), [0, 1])
        return float(t ** (m + 1) * a), float(t ** (m + 1) * b)


@pytest.mark.parametrize("m", [0, 2, 8, 16])
def test_moments_on_both_sides_of_the_method_switch(m) -> None:
    # The series serves |theta| < m + 1, the recurrence the rest: both sides, and far out.
    edge = m + 1.0
    theta = np.array([0.0, 1e-8, 0.3, edge - 1e-9, edge, edge + 1e-9, 2.5 * edge + 3.0])
    theta = np.concatenate([theta, -theta[1:]])
    a, b = moments(theta, m)
    for k, th in enumerate(theta):
        ref_a, ref_b = quadrature_moments(float(th), m)
        size = math.hypot(ref_a, ref_b)
        # The module claims 5e-16 relative to |A + iB| (against 60 digits): held to it.
        assert abs(a[k] - ref_a) <= 5e-16 * size, (m, th)
        assert abs(b[k] - ref_b) <= 5e-16 * size, (m, th)


def test_moments_of_many_headings_at_once_are_those_of_each_alone() -> None:
    # One series length serves a whole array (chosen for its largest heading).
    theta = np.linspace(0.01, 8.9, 40)
    a, b = moments(theta, 8)
    for k, th in enumerate(theta):
        ref_a, ref_b = quadrature_moments(float(th), 8)
        size = math.hypot(ref_a, ref_b)
        assert abs(a[k] - ref_a) <= 5e-16 * size and abs(b[k] - ref_b) <= 5e-16 * size


def test_moments_of_no_heading() -> None:
    a, b = moments(np.array([]), 4)
    assert a.shape == b.shape == (0,)


@pytest.mark.parametrize("m", [-2, 1, 3])
def test_moments_need_an_even_power(m) -> None:
    with pytest.raises(ValueError, match="m: must be an even integer >= 0"):
        moments(1.0, m)


def c(i: int) -> float:
    """``phi_i(theta) = c_i theta^(2i)``, ``c_i = (2i+1) / (2^i i!)`` (module docstring)."""
    return (2 * i + 1) / (2**i * math.factorial(i))


@pytest.mark.parametrize("theta_max", [0.05, 1.0, -2.5, 7.0])
def test_bounds_are_their_formulas(theta_max) -> None:
    coefficients = np.array([0.4, -1.5, 0.03, 2.0])
    t = abs(theta_max)
    slope = sum(abs(ci) * c(i) * t ** (2 * i) for i, ci in enumerate(coefficients, 1))
    w_slope = sum(
        (2 * i + 1) * abs(ci) * c(i) * t ** (2 * i + 1) for i, ci in enumerate(coefficients, 1)
    )
    assert POLYNOMIAL.slope_bound(coefficients, theta_max) == pytest.approx(slope, rel=1e-14)
    assert POLYNOMIAL.speed_slope_bound(coefficients, theta_max) == pytest.approx(
        w_slope, rel=1e-14
    )


@pytest.mark.parametrize("i", [1, 3])
def test_bounds_are_attained_by_one_term(i) -> None:
    """With one coefficient the speed is a monomial, so each bound is the true maximum, found
    here by dense sampling of |dX/dtheta| = |phi_i| and of dw/ds by central differences."""
    coefficients = np.zeros(i)
    coefficients[-1] = -2.0
    t = 1.7
    theta = np.linspace(-t, t, 4000)  # both ends, not 0
    slope = np.max(np.abs(POLYNOMIAL.velocity_row(theta, i) @ coefficients) / np.abs(theta))
    assert POLYNOMIAL.slope_bound(coefficients, t) == pytest.approx(slope, rel=1e-12)
    step = 1e-6
    s = np.linspace(math.log(t) - 3, math.log(t) - step, 2001)
    ahead, behind = (
        POLYNOMIAL.velocity_row(np.exp(s + d), i) @ coefficients for d in (step, -step)
    )
    w_slope = np.max(np.abs(ahead - behind) / (2 * step))
    # The last sample lies one step inside t: the slope there is (2i+1) step = 7e-6 lower.
    assert POLYNOMIAL.speed_slope_bound(coefficients, t) == pytest.approx(w_slope, rel=2e-5)


def test_bounds_broadcast_over_cases() -> None:
    # Two cases at once, as the batch engine asks: one bound per case, each its formula.
    coefficients = np.array([[0.4, -1.5, 0.03], [2.0, 0.1, -0.7]])
    theta_max = np.array([0.8, 2.2])
    for k in range(2):
        t, row = theta_max[k], coefficients[k]
        slope = sum(abs(ci) * c(i) * t ** (2 * i) for i, ci in enumerate(row, 1))
        w_slope = sum(
            (2 * i + 1) * abs(ci) * c(i) * t ** (2 * i + 1) for i, ci in enumerate(row, 1)
        )
        assert POLYNOMIAL.slope_bound(coefficients, theta_max)[k] == pytest.approx(slope, rel=1e-14)
        assert POLYNOMIAL.speed_slope_bound(coefficients, theta_max)[k] == pytest.approx(
            w_slope, rel=1e-14
        )


def test_its_position_model_is_declared_its_motion() -> None:
    # K is the integral of the commanded motion (checked against eq. 2 in test_polynomial.py),
    # so the analytic engine may trace it: the flag says so.
    assert POLYNOMIAL.models_motion
    assert POLYNOMIAL.name == "polynomial"
