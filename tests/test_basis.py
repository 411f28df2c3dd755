"""The bases of eqs. (1) and (3) and Corollary 2 against independent computations."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import jn

from besselnav import BESSEL, POLYNOMIAL, SMALL_ANGLE, BesselController


def reference_G(theta: float, terms: int) -> np.ndarray:
    """Eq. (1) written out column by column, straight from the paper's notation."""
    rotation_t = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    columns = [
        rotation_t @ [theta ** (i + 1) * jn(i, theta), -(theta ** (i + 1)) * jn(i + 1, theta)]
        for i in range(1, terms + 1)
    ]
    return np.array(columns).T


@pytest.mark.parametrize("terms", [2, 3, 5, 8])
@pytest.mark.parametrize("theta", [-2.5, -0.3, 1e-3, 0.7, 2.0, 6.0])
def test_position_matrix_matches_eq_1_written_out(terms: int, theta: float) -> None:
    np.testing.assert_allclose(
        BESSEL.position_matrix(theta, terms), reference_G(theta, terms), rtol=1e-13, atol=1e-300
    )


def test_position_matrix_on_many_headings_matches_eq_1_written_out() -> None:
    # From 16 headings on, J_n come from the two highest orders by the downward recurrence.
    theta = np.concatenate([-np.geomspace(1e-4, 12, 40), np.geomspace(1e-4, 12, 40)])
    for terms in (2, 3, 6, 12):
        stacked = BESSEL.position_matrix(theta, terms)
        for k, th in enumerate(theta):
            np.testing.assert_allclose(
                stacked[k], reference_G(float(th), terms), rtol=1e-13, atol=1e-300
            )


@pytest.mark.parametrize("basis", [BESSEL, SMALL_ANGLE])
def test_closed_form_at_one_heading_matches_the_array_expressions(basis) -> None:
    rng = np.random.default_rng(9)
    for _ in range(200):
        terms = int(rng.integers(2, 10))
        c = rng.normal(size=terms)
        theta = float(rng.uniform(-8.0, 8.0))
        x, y, w = basis.closed_form_at(theta, c)
        g, h = basis.position_matrix(theta, terms), basis.velocity_row(np.array([theta]), terms)[0]
        # Rounding relative to the size of the terms that are summed.
        assert abs(x - g[0] @ c) <= 1e-14 * (np.abs(g[0]) @ np.abs(c))
        assert abs(y - g[1] @ c) <= 1e-14 * (np.abs(g[1]) @ np.abs(c))
        assert abs(w - h @ c) <= 1e-14 * (np.abs(h) @ np.abs(c))
        assert basis.closed_form_at(theta, c, position=False) == (0.0, 0.0, w)


def test_bases_are_vectorised_over_theta() -> None:
    theta = np.linspace(0.1, 2.0, 12).reshape(3, 4)
    for basis in (BESSEL, SMALL_ANGLE):
        stacked = basis.position_matrix(theta, 4)
        assert stacked.shape == (3, 4, 2, 4)
        assert basis.velocity_row(theta, 4).shape == (3, 4, 4)
        np.testing.assert_allclose(stacked[1, 2], basis.position_matrix(theta[1, 2], 4))


def integrate_eq_2(controller: BesselController, coefficients, theta0, x0, t_end):
    """Eq. (2) under the inputs of eq. (3), with the forward speed written from scipy's jn."""
    a = controller.a
    orders = np.arange(1, controller.terms + 1)

    def rhs(_t, state):
        _x, _y, th = state
        u1 = np.sum((2 * orders + 1) * a * coefficients * jn(orders, th) * th ** (orders + 1))
        return [u1 * math.cos(th), u1 * math.sin(th), a * th]

    return solve_ivp(
        rhs,
        (0.0, t_end),
        [*x0, theta0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        dense_output=True,
    )


@pytest.mark.parametrize("terms", [2, 3, 4, 7])
@pytest.mark.parametrize(
    ("x0", "theta0"), [((1.5, -5.0), 2.0), ((-3.0, 2.0), -1.2), ((0.5, 0.5), 0.4), ((4, 1), -2.9)]
)
def test_closed_form_is_the_motion_of_eq_2(terms, x0, theta0) -> None:
    controller = BesselController(a=-0.5, beta=-5.0, terms=terms)
    coefficients = controller.fit(*x0, theta0)
    t_end = math.log(1e-3 / abs(theta0)) / controller.a
    solution = integrate_eq_2(controller, coefficients, theta0, x0, t_end)
    times = np.linspace(0.0, t_end, 400)
    states = solution.sol(times)
    closed_form = controller.position(theta0 * np.exp(controller.a * times), coefficients)
    rtol, atol = 1e-8, 1e-10
    error = (closed_form - states[:2].T) / (atol + rtol * np.abs(states[:2].T))
    assert np.max(np.abs(error)) < 1.0


@pytest.mark.parametrize("basis", [BESSEL, SMALL_ANGLE])
def test_slope_bound_bounds_the_true_slope(basis) -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        terms = int(rng.integers(2, 9))
        coefficients = rng.normal(size=terms) * 10.0 ** rng.uniform(-3, 3, size=terms)
        theta_max = float(rng.uniform(1e-3, 12.0))
        theta = np.linspace(-theta_max, theta_max, 2001)
        # |dX/dtheta| = |u1 / (a theta)|: the velocity row divided by theta.
        slope = np.abs(basis.velocity_row(theta, terms) @ coefficients) / np.maximum(
            np.abs(theta), 1e-300
        )
        assert np.all(slope <= basis.slope_bound(coefficients, theta_max) * (1 + 1e-12))


@pytest.mark.parametrize("basis", [BESSEL, POLYNOMIAL])
def test_speed_slope_bound_bounds_the_true_slope_of_w(basis) -> None:
    # w = (H/a)(theta) C along s = log|theta|; its slope by central differences of w itself.
    rng = np.random.default_rng(8)
    step = 1e-6
    for _ in range(40):
        terms = int(rng.integers(2, 9))
        coefficients = rng.normal(size=terms) * 10.0 ** rng.uniform(-3, 3, size=terms)
        theta_max = float(rng.uniform(1e-3, 8.0))
        s = np.linspace(math.log(theta_max) - 8.0, math.log(theta_max) - step, 4001)
        sign = float(rng.choice([-1.0, 1.0]))

        ahead, behind = (
            basis.velocity_row(sign * np.exp(s + d), terms) @ coefficients for d in (step, -step)
        )
        slope = np.abs(ahead - behind) / (2 * step)
        bound = basis.speed_slope_bound(coefficients, theta_max)
        assert np.all(slope <= bound * (1 + 1e-6) + 1e-300)


def test_small_angle_basis_has_no_speed_slope_bound() -> None:
    # Its G is not the integral of its H, so the bound's identity does not hold for it.
    assert SMALL_ANGLE.speed_slope_bound(np.ones(3), 1.0) is None


def test_small_angle_basis_tends_to_bessel_basis() -> None:
    # J_n(x) = (x/2)^n/n! (1 - x^2/(4(n+1)) + ...): the relative gap must shrink like theta^2.
    gaps = []
    thetas = [0.2, 0.1, 0.05, 0.025]
    for theta in thetas:
        exact = np.concatenate(
            [BESSEL.position_matrix(theta, 4).ravel(), BESSEL.velocity_row(theta, 4)]
        )
        approx = np.concatenate(
            [SMALL_ANGLE.position_matrix(theta, 4).ravel(), SMALL_ANGLE.velocity_row(theta, 4)]
        )
        gaps.append(np.max(np.abs(approx - exact) / np.abs(exact)))
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=0.05)
    assert gaps[-1] < 1e-3


def equilibrated_switch_matrix(theta: float, terms: int) -> np.ndarray:
    matrix = np.vstack([BESSEL.position_matrix(theta, terms), BESSEL.velocity_row(theta, terms)])
    matrix = matrix / np.linalg.norm(matrix, axis=1, keepdims=True)
    return matrix / np.linalg.norm(matrix, axis=0, keepdims=True)


@pytest.mark.parametrize("terms", [4, 5, 6, 7, 8])
def test_switch_matrix_has_rank_3(terms: int) -> None:
    """Corollary 1: ``[G; H]`` has rank 3, checked over theta in (0, 10] for N = 4..8."""
    for theta in np.concatenate([np.geomspace(1e-3, 0.5, 60), np.linspace(0.5, 10.0, 400)]):
        singular = np.linalg.svd(equilibrated_switch_matrix(theta, terms), compute_uv=False)
        assert singular[2] / singular[0] > 1e-3, theta


def reduced_determinant(theta: mpmath.mpf) -> mpmath.mpf:
    """det [G; H] for N = 3 divided by a theta^9, in 50-digit arithmetic (rotation drops out)."""
    j = [mpmath.besselj(n, theta) for n in range(5)]
    return mpmath.det(
        mpmath.matrix([[j[1], j[2], j[3]], [-j[2], -j[3], -j[4]], [3 * j[1], 5 * j[2], 7 * j[3]]])
    )


def test_switch_matrix_rank_for_three_terms_drops_at_two_headings() -> None:
    """For N = 3, Corollary 1's rank claim fails at two isolated headings in (0, 10].

    Outside small neighbourhoods of them the rank is 3.  The headings are located here in
    high-precision arithmetic, independently of the package, and the package's matrix is checked
    to become singular there.
    """
    mpmath.mp.dps = 50
    roots = [float(mpmath.findroot(reduced_determinant, guess)) for guess in (6.69, 9.965)]
    assert roots == pytest.approx([6.690, 9.965], abs=1e-3)  # two distinct roots, as bracketed
    grid = np.linspace(1e-3, 10.0, 4000)
    for theta in grid:
        singular = np.linalg.svd(equilibrated_switch_matrix(theta, 3), compute_uv=False)
        near_root = min(abs(theta - r) for r in roots) < 0.05
        if not near_root:
            assert singular[2] / singular[0] > 1e-4, theta
    for root in roots:
        singular = np.linalg.svd(equilibrated_switch_matrix(root, 3), compute_uv=False)
        assert singular[2] / singular[0] < 1e-12
