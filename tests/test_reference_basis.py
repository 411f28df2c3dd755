"""The bases' corners against independent references: 30-digit Bessel functions (mpmath) where
the fast paths of :mod:`besselnav.core.basis` switch between methods, and the speed bounds of the
hit search both as written in the README and as tight as they claim to be."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.special import jn

from besselnav import BESSEL, SMALL_ANGLE, get_basis
from besselnav._validation import ParameterError


def reference_G(theta: float, terms: int, bessel=mpmath.besselj) -> np.ndarray:
    """Eq. (1) column by column in 30-digit arithmetic, ``R(theta)'`` the counter-clockwise
    rotation; ``bessel(n, x)`` stands for ``J_n``."""
    with mpmath.workdps(30):
        th = mpmath.mpf(theta)
        c, s = mpmath.cos(th), mpmath.sin(th)
        out = np.empty((2, terms))
        for i in range(1, terms + 1):
            along = th ** (i + 1) * bessel(i, th)
            across = -(th ** (i + 1)) * bessel(i + 1, th)
            out[0, i - 1] = float(c * along - s * across)
            out[1, i - 1] = float(s * along + c * across)
        return out


def small_angle_j(n: int, x: mpmath.mpf) -> mpmath.mpf:
    """Corollary 2's stand-in, with the factorial of its proof: ``(x/2)^n / n!``."""
    return (x / 2) ** n / mpmath.factorial(n)


@pytest.mark.parametrize("terms", [3, 6, 12, 40])
def test_many_headings_with_zero_and_underflowing_orders(terms) -> None:
    """16 or more headings take the downward recurrence; at 0 and where the highest orders
    underflow it must hand over to scipy order by order, and every value must stay right."""
    # Down to 1e-60 rad: there scipy's J_(N+1) and J_N underflow to 0 while lower orders do not,
    # and the recurrence must not start from them.
    tiny = np.geomspace(1e-60, 1e-40, 9)
    theta = np.concatenate(
        [[0.0], tiny, -np.geomspace(1e-14, 3.0, 12), np.geomspace(1e-14, 9.0, 12)]
    )
    stacked = BESSEL.position_matrix(theta, terms)
    assert np.all(np.isfinite(stacked))
    for k, th in enumerate(theta):
        expected = reference_G(float(th), terms)
        # Relative to each column's size: entries of one column share the power theta^(i+1).
        scale = np.maximum(np.abs(expected).max(axis=0), 1e-300)
        assert np.all(np.abs(stacked[k] - expected) <= 1e-13 * scale), (th, terms)


@pytest.mark.parametrize("theta", [-2.2, 0.35, 1.0, 5.5])
def test_small_angle_position_matrix_is_eq_1_with_corollary_2(theta) -> None:
    expected = reference_G(theta, 5, bessel=small_angle_j)
    np.testing.assert_allclose(SMALL_ANGLE.position_matrix(theta, 5), expected, rtol=1e-13)


@pytest.mark.parametrize("theta", [2, -1, 0.6])
def test_velocity_row_of_a_plain_number_is_eq_3(theta) -> None:
    # The controller's per-sample call passes a Python int or float: H_i / a = (2i+1) J_i th^(i+1).
    expected = [(2 * i + 1) * jn(i, theta) * theta ** (i + 1) for i in range(1, 5)]
    np.testing.assert_allclose(BESSEL.velocity_row(theta, 4), expected, rtol=1e-14)
    np.testing.assert_allclose(BESSEL.velocity_row(np.array([theta]), 4)[0], expected, rtol=1e-14)


def readme_slope_bound(coefficients: np.ndarray, theta_max: float, exact: bool) -> float:
    """``sum (2i+1) |C_i| t^i m_i``, ``m_i = min(1, (t/2)^i / i!)`` (README, Engines), ``t =
    |theta_max|``; the small-angle ``j_i`` is the monomial itself, without the 1."""
    t = abs(theta_max)
    total = 0.0
    for i, c in enumerate(coefficients, 1):
        monomial = (t / 2) ** i / math.factorial(i)
        total += (2 * i + 1) * abs(c) * t**i * (min(1.0, monomial) if exact else monomial)
    return total


def readme_speed_slope_bound(coefficients: np.ndarray, theta_max: float) -> float:
    """``|dw/ds| <= sum (2i+1) |C_i| (t^(i+1) m_i + t^(i+2) m_(i-1))`` from
    ``dw/ds = sum (2i+1) C_i (theta^(i+1) J_i + theta^(i+2) J_(i-1))``."""
    t = abs(theta_max)

    def m(n: int) -> float:
        return min(1.0, (t / 2) ** n / math.factorial(n))

    return sum(
        (2 * i + 1) * abs(c) * (t ** (i + 1) * m(i) + t ** (i + 2) * m(i - 1))
        for i, c in enumerate(coefficients, 1)
    )


@pytest.mark.parametrize("theta_max", [1e-3, 0.7, 3.0, -4.5, 15.0])
def test_slope_bounds_are_the_readme_formulas(theta_max) -> None:
    coefficients = np.array([0.3, -2.0, 1.5, -0.01, 4.0])
    assert BESSEL.slope_bound(coefficients, theta_max) == pytest.approx(
        readme_slope_bound(coefficients, theta_max, exact=True), rel=1e-14
    )
    assert SMALL_ANGLE.slope_bound(coefficients, theta_max) == pytest.approx(
        readme_slope_bound(coefficients, theta_max, exact=False), rel=1e-14
    )
    assert BESSEL.speed_slope_bound(coefficients, theta_max) == pytest.approx(
        readme_speed_slope_bound(coefficients, theta_max), rel=1e-14
    )


def test_bounds_broadcast_over_cases_and_intervals() -> None:
    coefficients = np.array([[1.0, -0.5, 0.2], [0.1, 0.3, -2.0]])  # two cases
    theta_max = np.array([0.5, 2.5])
    for bound, exact in ((BESSEL.slope_bound, True), (SMALL_ANGLE.slope_bound, False)):
        got = bound(coefficients, theta_max)
        expected = [
            readme_slope_bound(c, t, exact) for c, t in zip(coefficients, theta_max, strict=True)
        ]
        np.testing.assert_allclose(got, expected, rtol=1e-14)
    got = BESSEL.speed_slope_bound(coefficients, theta_max)
    expected = [
        readme_speed_slope_bound(c, t) for c, t in zip(coefficients, theta_max, strict=True)
    ]
    np.testing.assert_allclose(got, expected, rtol=1e-14)


@pytest.mark.parametrize("i", [1, 2, 4])
def test_bounds_are_tight_for_one_term_near_the_goal(i) -> None:
    """With one coefficient, J_i(x) = (x/2)^i / i! (1 + O(x^2)) makes both bounds the true
    maximum of the slope over |theta| <= t to a relative O(t^2): they are not merely bounds."""
    t = 1e-3
    coefficients = np.zeros(i)
    coefficients[-1] = 1.0
    theta = np.linspace(t / 2, t, 201)
    with mpmath.workdps(30):
        # |dX/dtheta| = (2i+1) J_i theta^i ; dw/ds = (2i+1) (theta^(i+1) J_i + theta^(i+2) J_(i-1))
        slope = max(float((2 * i + 1) * mpmath.besselj(i, x) * mpmath.mpf(x) ** i) for x in theta)
        w_slope = max(
            float(
                (2 * i + 1)
                * (
                    mpmath.mpf(x) ** (i + 1) * mpmath.besselj(i, x)
                    + mpmath.mpf(x) ** (i + 2) * mpmath.besselj(i - 1, x)
                )
            )
            for x in theta
        )
    assert BESSEL.slope_bound(coefficients, t) == pytest.approx(slope, rel=1e-5)
    assert SMALL_ANGLE.slope_bound(coefficients, t) == pytest.approx(slope, rel=1e-5)
    assert BESSEL.speed_slope_bound(coefficients, t) == pytest.approx(w_slope, rel=1e-5)


def test_bases_are_found_by_name_and_an_unknown_name_is_refused() -> None:
    assert get_basis("bessel") is BESSEL
    assert get_basis("small-angle") is SMALL_ANGLE
    assert get_basis("polynomial").name == "polynomial"
    assert BESSEL.models_motion and not SMALL_ANGLE.models_motion
    with pytest.raises(ParameterError, match="basis: must be one of 'bessel', 'small-angle'"):
        get_basis("chebyshev")


def reference_H(theta: float, terms: int) -> np.ndarray:
    """``H(theta) / a`` of eq. (3) in 40 digits: ``(2i+1) theta^(i+1) J_i(theta)``."""
    with mpmath.workdps(40):
        th = mpmath.mpf(theta)
        return np.array(
            [
                float((2 * i + 1) * th ** (i + 1) * mpmath.besselj(i, th))
                for i in range(1, terms + 1)
            ]
        )


@pytest.mark.parametrize(
    ("terms", "headings"),
    [
        (3, np.linspace(-3.0, 3.0, 17)),  # 17 headings: the downward recurrence's path
        (20, np.geomspace(1e-20, 1e-16, 16)),  # its two highest orders underflow: jv per order
        (6, np.array([0.2, 1.7])),  # two headings: scipy's jv per order
    ],
)
def test_position_and_velocity_are_eqs_1_and_3(terms, headings) -> None:
    """``position_and_velocity`` (the analytic engine's and the planner's evaluation) against
    eqs. (1) and (3) in 40 digits, heading by heading: the velocity it returns with ``G`` and
    the path through the recurrence and through scipy's jv alike."""
    g, h = BESSEL.position_and_velocity(headings, terms)
    for k, theta in enumerate(headings):
        expected_g, expected_h = reference_G(float(theta), terms), reference_H(float(theta), terms)
        scale = np.abs(expected_h).max()
        np.testing.assert_allclose(h[k], expected_h, rtol=1e-12, atol=1e-14 * scale)
        np.testing.assert_allclose(
            g[k], expected_g, rtol=1e-12, atol=1e-14 * np.abs(expected_g).max()
        )
