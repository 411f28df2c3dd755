"""The polynomial basis (Corollary 2's speed, exact position) and the controller comparison."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad, solve_ivp

import besselnav as bn
from besselnav import SMALL_ANGLE, Basis, BesselController, get_basis, paper_scenario, simulate
from besselnav.core.polynomial import POLYNOMIAL
from besselnav.studies.comparison import ComparisonResult, compare_controllers, comparison_table


def phi(i: int, s: float) -> float:
    """Corollary 2's velocity shape, written from its definition: (2i+1) s^i (s/2)^i / i!."""
    return (2 * i + 1) * s**i * (s / 2) ** i / math.factorial(i)


def quadrature_K(i: int, theta: float) -> np.ndarray:
    """``K_i(theta) = int_0^theta phi_i(s) [cos s, sin s] ds`` by scipy's adaptive quadrature."""
    # An absolute tolerance scaled by int |phi_i|: a component passing through zero cannot be
    # had to a relative 1e-12, but the vector can.  (Tighter requests make quad warn of
    # roundoff at some headings.)
    magnitude = abs(phi(i, theta) * theta) / (2 * i + 1)
    parts = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a quadrature that reports trouble is no reference
        for trig in (math.cos, math.sin):
            value, error = quad(
                lambda s, trig=trig: phi(i, s) * trig(s),
                0.0,
                theta,
                epsabs=1e-14 * magnitude,
                epsrel=1e-12,
                limit=400,
            )
            parts.append((value, error))
    value = np.array([p[0] for p in parts])
    # The reference must itself be well below the 1e-10 it is used to check.
    assert max(p[1] for p in parts) <= 1e-11 * np.abs(value).max()
    return value


THETAS = np.concatenate(
    [
        np.linspace(-20.0, 20.0, 81),
        [-1e-6, -1e-3, 1e-8, 1e-6, 1e-4, 1e-3, 0.02, 0.3],
        # The implementation switches between its two forms at |theta| = 2i + 1.
        [2.999999, 3.000001, 9.0, -9.0, 13.0000001, 16.9999999, 17.0],
        # Beyond the required range, where a series about 0 would lose digits like e^|theta|.
        [-40.0, -31.4, 25.0, 33.0, 40.0],
    ]
)


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5, 6, 8, 10])
def test_position_basis_matches_adaptive_quadrature(i: int) -> None:
    """K_i against scipy's quad: relative error (of the 2-vector) below 1e-10 on [-40, 40]."""
    thetas = THETAS[THETAS != 0.0]
    computed = POLYNOMIAL.position_matrix(thetas, i)[:, :, i - 1]
    errors = []
    for theta, value in zip(thetas, computed, strict=True):
        reference = quadrature_K(i, float(theta))
        # Relative to the vector's size (max norm, which does not underflow at 1e-178): one
        # component alone passes through zero wherever K_i turns across an axis.
        errors.append(np.abs(value - reference).max() / np.abs(reference).max())
    assert np.all(np.isfinite(errors)) and max(errors) < 1e-10
    assert np.all(POLYNOMIAL.position_matrix(0.0, i) == 0.0)  # the goal


def test_closed_form_of_the_moments_is_their_integral() -> None:
    """The docstring's integration-by-parts sums differentiate to s^m [cos, sin] and vanish at 0."""
    theta = sp.symbols("theta", real=True)
    for m in range(0, 17, 2):
        a = sum(
            sp.factorial(m) / sp.factorial(m - k) * theta ** (m - k) * sp.sin(theta + k * sp.pi / 2)
            for k in range(m + 1)
        ) - sp.factorial(m) * sp.sin(m * sp.pi / 2)
        b = -sum(
            sp.factorial(m) / sp.factorial(m - k) * theta ** (m - k) * sp.cos(theta + k * sp.pi / 2)
            for k in range(m + 1)
        ) + sp.factorial(m) * sp.cos(m * sp.pi / 2)
        assert sp.simplify(sp.diff(a, theta) - theta**m * sp.cos(theta)) == 0
        assert sp.simplify(sp.diff(b, theta) - theta**m * sp.sin(theta)) == 0
        assert a.subs(theta, 0) == 0 and b.subs(theta, 0) == 0


@pytest.mark.parametrize("terms", [3, 6])
def test_derivative_of_K_is_phi_along_the_heading(terms: int) -> None:
    """dK_i/dtheta = phi_i(theta) [cos, sin], by a 5-point difference of the implementation.

    The grid straddles the points |theta| = 2i + 1 where the implementation changes form, so a
    jump or a kink there would show.
    """
    grid = np.linspace(-20.0, 20.0, 160)  # even count: 0, where phi_i = 0, is left out
    thetas = np.concatenate([grid, [3.0, 5.0, 7.0, 9.0, 11.0, 13.0, 1e-3, -0.02]])
    for theta in thetas:
        # A step small against both 1 and |theta|: K_i varies on the scale min(1, |theta|/(2i)).
        h = 1e-3 * min(1.0, abs(theta))
        stencil = POLYNOMIAL.position_matrix(theta + h * np.array([-2.0, -1.0, 1.0, 2.0]), terms)
        derivative = (stencil[0] - 8 * stencil[1] + 8 * stencil[2] - stencil[3]) / (12 * h)
        for i in range(1, terms + 1):
            expected = phi(i, theta) * np.array([math.cos(theta), math.sin(theta)])
            scale = max(np.linalg.norm(expected), 1e-300)
            # Truncation ~ h^4 |K^(5)| and rounding ~ eps |K| / h, both far below 1e-7 here.
            assert np.linalg.norm(derivative[:, i - 1] - expected) <= 1e-7 * scale + 1e-12 * (
                np.abs(stencil[:, :, i - 1]).max() / h
            ), (theta, i)


def test_K_is_continuous_where_the_implementation_changes_form() -> None:
    for i in range(1, 9):
        edge = 2 * i + 1.0
        below = POLYNOMIAL.position_matrix(np.nextafter(edge, 0.0), i)[:, i - 1]
        above = POLYNOMIAL.position_matrix(edge, i)[:, i - 1]
        assert np.linalg.norm(below - above) <= 1e-14 * np.linalg.norm(above)


def test_K_at_tiny_headings_is_its_leading_term() -> None:
    # K_i ~ c_i [theta^(2i+1) / (2i+1), theta^(2i+2) / (2i+2)] as theta -> 0, where the
    # integration-by-parts form would have cancelled to nothing.
    for theta in (1e-12, -1e-9, 1e-6):
        for i in range(1, 7):
            c = (2 * i + 1) / (2**i * math.factorial(i))
            expected = c * np.array(
                [theta ** (2 * i + 1) / (2 * i + 1), theta ** (2 * i + 2) / (2 * i + 2)]
            )
            got = POLYNOMIAL.position_matrix(theta, i)[:, i - 1]
            np.testing.assert_allclose(got, expected, rtol=1e-10)


def test_velocity_row_is_corollary_2_with_the_factorial() -> None:
    thetas = np.linspace(-3.0, 3.0, 13)
    row = POLYNOMIAL.velocity_row(thetas, 5)
    expected = np.array([[t * phi(i, t) for i in range(1, 6)] for t in thetas])
    np.testing.assert_allclose(row, expected, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(row, SMALL_ANGLE.velocity_row(thetas, 5), rtol=1e-14, atol=1e-300)
    assert POLYNOMIAL.position_matrix(thetas.reshape(13, 1), 5).shape == (13, 1, 2, 5)
    assert row.shape == (13, 5)


def phi_row(theta: np.ndarray, terms: int) -> np.ndarray:
    """``phi_i(theta)``, ``i = 1..terms``, on the last axis, from the definition."""
    i = np.arange(1, terms + 1)
    factorials = np.array([math.factorial(k) for k in i], dtype=float)
    th = np.asarray(theta, dtype=float)[..., None]
    return (2 * i + 1) * th**i * (th / 2) ** i / factorials


def test_slope_bound_bounds_the_true_slope() -> None:
    rng = np.random.default_rng(11)
    for _ in range(300):
        terms = int(rng.integers(1, 9))
        coefficients = rng.normal(size=terms) * 10.0 ** rng.uniform(-4, 4, size=terms)
        theta_max = float(rng.uniform(1e-4, 20.0))
        theta = np.linspace(-theta_max, theta_max, 4001)
        slope = np.abs(phi_row(theta, terms) @ coefficients)  # |dX/dtheta| = |sum C_i phi_i|
        bound = POLYNOMIAL.slope_bound(coefficients, theta_max)
        assert np.all(slope <= bound * (1 + 1e-12))
    # Vectorised over theta_max, and attained when every term has the same sign.
    coefficients = np.array([1.0, 2.0, 0.5])
    tops = np.array([0.5, 1.0, 4.0])
    np.testing.assert_allclose(
        POLYNOMIAL.slope_bound(coefficients, tops), phi_row(tops, 3) @ coefficients, rtol=1e-14
    )
    # Coefficients (..., N) broadcast against theta_max, as the Basis protocol allows.
    stacked = np.array([[1.0, 2.0, 0.5], [-3.0, 0.1, 4.0]])[:, None, :]
    tops_2d = np.array([[0.5, 1.0, 4.0], [0.2, 2.0, 3.0]])
    each = [[POLYNOMIAL.slope_bound(stacked[r, 0], t) for t in tops_2d[r]] for r in range(2)]
    np.testing.assert_allclose(POLYNOMIAL.slope_bound(stacked, tops_2d), each, rtol=1e-15)


@pytest.mark.parametrize(("x0", "theta0"), [((1.5, -5.0), 2.0), ((-3.0, 2.0), -1.2), ((4, 1), 2.9)])
def test_position_model_is_the_motion_of_eq_2(x0, theta0) -> None:
    """models_motion: X = K(theta) C is what eq. (2) does under u1 = a theta sum C_i phi_i."""
    controller = BesselController(a=-0.5, terms=4, basis="polynomial")
    c = controller.fit(*x0, theta0)
    a = controller.a

    def rhs(_t: float, state: np.ndarray) -> list[float]:
        th = state[2]
        u1 = a * th * sum(c[i - 1] * phi(i, th) for i in range(1, 5))
        return [u1 * math.cos(th), u1 * math.sin(th), a * th]

    t_end = math.log(1e-3 / abs(theta0)) / a
    solution = solve_ivp(
        rhs, (0.0, t_end), [*x0, theta0], method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True
    )
    times = np.linspace(0.0, t_end, 300)
    states = solution.sol(times)
    model = controller.position(theta0 * np.exp(a * times), c)
    scale = 1e-10 + 1e-8 * np.abs(states[:2].T)
    assert np.max(np.abs(model - states[:2].T) / scale) < 1.0


def test_registered_and_usable_by_name() -> None:
    assert get_basis("polynomial") is POLYNOMIAL
    assert isinstance(POLYNOMIAL, Basis)
    assert POLYNOMIAL.models_motion and POLYNOMIAL.name == "polynomial"
    controller = BesselController(basis="polynomial")
    c = controller.fit(1.5, -5.0, 2.0)
    np.testing.assert_allclose(controller.position(2.0, c), [1.5, -5.0], rtol=1e-12)
    after = controller.switch(1.7, c)
    np.testing.assert_allclose(
        controller.position(1.7, after), controller.position(1.7, c), rtol=1e-12
    )
    assert controller.command(1.7, after)[0] == pytest.approx(
        -5.0 * controller.command(1.7, c)[0], rel=1e-12
    )


def test_switch_matrix_has_rank_3_for_three_terms() -> None:
    """Unlike the Bessel basis (rank lost at theta = 6.69, 9.97), [K; H] has rank 3 on (0, 10]."""
    for theta in np.concatenate([np.geomspace(1e-3, 0.5, 60), np.linspace(0.5, 10.0, 600)]):
        matrix = np.vstack(
            [POLYNOMIAL.position_matrix(theta, 3), POLYNOMIAL.velocity_row(theta, 3)]
        )
        matrix = matrix / np.linalg.norm(matrix, axis=1, keepdims=True)
        matrix = matrix / np.linalg.norm(matrix, axis=0, keepdims=True)
        singular = np.linalg.svd(matrix, compute_uv=False)
        assert singular[2] / singular[0] > 1e-3, theta


@pytest.fixture(scope="module")
def paper_polynomial():
    return {
        engine: simulate(paper_scenario("polynomial", engine)) for engine in ("analytic", "ode")
    }


def test_paper_example_reaches_the_goal_under_the_ode_engine(paper_polynomial) -> None:
    """The independent check of the model: integrating eq. (2) ends within 1e-9 m of the goal."""
    result = paper_polynomial["ode"]
    assert result.status == "converged"
    assert result.switches == 1
    assert result.final_distance < 1e-9
    assert result.min_clearance > -1e-9
    event = result.events[0]
    assert event.u1_after / event.u1_before == pytest.approx(-5.0, rel=1e-10)


def test_paper_example_engines_agree(paper_polynomial) -> None:
    exact, integrated = paper_polynomial["analytic"], paper_polynomial["ode"]
    assert exact.switches == integrated.switches == 1
    assert abs(exact.events[0].theta - integrated.events[0].theta) < 1e-8
    assert math.hypot(exact.final_x - integrated.final_x, exact.final_y - integrated.final_y) < 1e-9
    assert exact.path_length == pytest.approx(integrated.path_length, rel=1e-8)
    assert exact.final_distance < 1e-9


@pytest.fixture(scope="module")
def small_comparison() -> ComparisonResult:
    return compare_controllers(headings=(0.3, 2.8), distances=(2.0, 5.22))


def test_comparison_shapes_and_summary(small_comparison: ComparisonResult) -> None:
    result = small_comparison
    assert result.cases == ("free", "region")
    assert [run.key for run in result.controllers] == ["bessel", "small-angle", "polynomial"]
    for run in result.controllers:
        assert result.final_distance[run.key].shape == (2, 2, 2)
        assert result.switches[run.key].shape == (2, 2, 2)
        assert result.status[run.key].shape == (2, 2, 2)
        assert np.all(result.switches[run.key][0] == 0)  # free space: nothing to switch at
    assert result.failures == ()
    assert result.region_centres.shape == (2, 2, 2)
    summary = json.loads(json.dumps(result.to_dict()))
    assert summary["controllers"]["polynomial"]["engine"] == "analytic"
    assert summary["controllers"]["small-angle"]["engine"] == "ode"
    assert np.array(summary["controllers"]["bessel"]["final_distance"]).shape == (2, 2, 2)


def test_comparison_region_is_on_the_exact_path_and_in_the_way(small_comparison) -> None:
    result = small_comparison
    exact = BesselController()
    for d_index, distance in enumerate(result.distances):
        for h_index, heading in enumerate(result.headings):
            centre = result.region_centres[d_index, h_index]
            assert np.hypot(*centre) == pytest.approx(1.24, abs=1e-9)
            start = distance * np.array([math.cos(result.bearing), math.sin(result.bearing)])
            c0 = exact.fit(*start, heading)
            path = exact.position(heading * np.geomspace(1.0, 1e-4, 20001), c0)
            assert np.min(np.hypot(*(path - centre).T)) < 1e-3
    # The exact controller meets the region every time and still reaches the goal.
    assert np.all(result.switches["bessel"][1] >= 1)


def test_comparison_exact_controllers_converge_where_small_angle_does_not(small_comparison) -> None:
    """At a large start heading (2.8 rad, not << sqrt 2) only the approximation stops short."""
    result = small_comparison
    large = int(np.argmax(result.headings))
    for key in ("bessel", "polynomial"):
        assert np.all(result.status[key][:, :, large] == "converged")
        assert np.all(result.final_distance[key][:, :, large] < 1e-9)
    assert np.all(result.final_distance["small-angle"][:, :, large] > 0.1)
    # and the gap shrinks with the start heading: the approximation does better at 0.3 rad
    small = int(np.argmin(result.headings))
    free_sa = result.final_distance["small-angle"][0]
    assert np.all(free_sa[:, small] < free_sa[:, large])


def test_comparison_table(small_comparison) -> None:
    table = comparison_table(small_comparison)
    lines = [line for line in table.strip().splitlines() if line.startswith("|")]
    assert lines[0].startswith("| case | distance [m] | controller | 0.3 rad | 2.8 rad |")
    assert len(lines) == 2 + 2 * 2 * 3
    assert table.strip().splitlines()[-1].startswith("Table: final distance to the goal")
    assert "| region | 5.22 | polynomial |" in table
    text = comparison_table(small_comparison, markdown=False)
    assert "|" not in text and len(text.strip().splitlines()) == 1 + 2 * 2 * 3


def test_comparison_rejects_a_start_inside_the_region() -> None:
    with pytest.raises(ValueError, match="distances: must be > region_reach"):
        compare_controllers(headings=(1.0,), distances=(1.3,))
    with pytest.raises(ValueError, match="region_reach: must be > region_radius"):
        compare_controllers(headings=(1.0,), distances=(3.0,), region_reach=0.2)


def test_comparison_figure(small_comparison) -> None:
    from matplotlib.figure import Figure

    from besselnav.plots.comparison import comparison_figure

    fig = comparison_figure(small_comparison)
    assert isinstance(fig, Figure)
    free, region, _switches = fig.axes[:3]
    assert free.get_yscale() == "log" and region.get_yscale() == "log"
    marks = [line.get_xdata()[0] for line in free.get_lines() if line.get_linestyle() == "--"]
    assert any(x == pytest.approx(math.sqrt(2.0)) for x in marks if np.isscalar(x))
    assert len(free.get_lines()) >= 3 * 2  # three controllers, two start distances


def test_comparison_core_leaves_matplotlib_out() -> None:
    code = (
        "import sys, besselnav.studies.comparison, besselnav.core.polynomial; "
        "sys.exit(3 if 'matplotlib' in sys.modules else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_package_exports() -> None:
    assert bn.POLYNOMIAL is POLYNOMIAL
    assert bn.compare_controllers is compare_controllers
