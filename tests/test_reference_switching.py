"""The solver behind the fit and eq. (6), and the controller's remaining entry points, against
references computed independently: 50-digit SVDs (mpmath), the paper's stated values, and the
formulas of eq. (3) and of the polynomial basis written out term by term."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from scipy.special import jn

from besselnav import BesselController
from besselnav.core.switching import minimum_norm_solution


def equilibrated_condition(matrix: np.ndarray) -> float:
    """The condition number of ``matrix`` with each entry divided by the 2-norms of its row and
    of its column, from a 50-digit SVD: the equilibration of
    :class:`besselnav.core.switching.Solution`.
    """
    with mpmath.workdps(50):
        a = mpmath.matrix(matrix.tolist())
        rows = [mpmath.sqrt(sum(a[i, j] ** 2 for j in range(a.cols))) for i in range(a.rows)]
        columns = [mpmath.sqrt(sum(a[i, j] ** 2 for i in range(a.rows))) for j in range(a.cols)]
        for i in range(a.rows):
            for j in range(a.cols):
                a[i, j] /= rows[i] * columns[j]
        singular = mpmath.svd_r(a, compute_uv=False)
        values = [float(s) for s in singular]
        return max(values) / min(values)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("shape", [(2, 2), (2, 5), (3, 3), (3, 7)])
def test_condition_is_that_of_the_equilibrated_matrix(seed, shape) -> None:
    rng = np.random.default_rng(seed)
    # Rows and columns of very different sizes, as [G; H] has near the goal: the equilibrated
    # condition number does not see them; a raw one would be of order 1e12.
    matrix = rng.normal(size=shape) * np.geomspace(1, 1e-4, shape[0])[:, None]
    matrix *= np.geomspace(1, 1e-2, shape[1])[None, :]
    solution = minimum_norm_solution(matrix, rng.normal(size=shape[0]))
    # The SVD's singular values are accurate to rounding of the largest: a few eps relatively.
    assert solution.condition == pytest.approx(equilibrated_condition(matrix), rel=1e-12)


def test_a_vanishing_row_or_column_is_refused() -> None:
    # A zero row has no solution for a non-zero right-hand side; a zero column cannot be
    # equilibrated. Each is refused wherever it stands, whatever the other rows and columns.
    good = np.array([[1.0, 2.0, 0.5, -1.0], [3.0, -1.0, 2.0, 0.25], [0.5, 0.5, -2.0, 1.0]])
    for k in range(3):
        bad = good.copy()
        bad[k] = 0.0
        with pytest.raises(RuntimeError, match="a row or column"):
            minimum_norm_solution(bad, np.ones(3))
    for k in range(4):
        bad = good.copy()
        bad[:, k] = 0.0
        with pytest.raises(RuntimeError, match="a row or column"):
            minimum_norm_solution(bad, np.ones(3))


@pytest.mark.parametrize(("gap", "refused"), [(1e-9, False), (1e-15, True)])
def test_rank_loss_is_refused_beyond_the_stated_condition(gap, refused) -> None:
    """Two rows equal up to ``gap``: equilibrated condition about ``1 / gap`` (1e9 is solved,
    1e15 is past the 1e13 limit and refused)."""
    base = np.array([[1.0, 0.5, -0.25, 2.0], [0.3, -1.0, 0.7, 0.1]])
    matrix = np.vstack([base, base[0] + gap * np.array([0.2, 0.9, 1.0, -0.4])])
    condition = equilibrated_condition(matrix)
    assert (condition > 1e13) == refused  # the premise, from the 50-digit SVD
    if refused:
        with pytest.raises(RuntimeError, match="lost rank"):
            minimum_norm_solution(matrix, np.array([1.0, 2.0, 1.0]))
    else:
        rhs = np.array([1.0, 2.0, 1.0 + gap * 2.0])  # consistent: C solves all three rows
        solution = minimum_norm_solution(matrix, rhs)
        np.testing.assert_allclose(matrix @ solution.coefficients, rhs, atol=1e-12 * condition)


def test_defaults_are_the_papers_example() -> None:
    # Section 4 of the paper: a = -0.0001, beta = -5; three terms (the fewest that can switch).
    controller = BesselController()
    assert (controller.a, controller.beta, controller.terms) == (-0.0001, -5.0, 3)
    assert controller.basis.name == "bessel"


def polynomial_u1(a: float, theta: float, coefficients: np.ndarray) -> float:
    """``u1 = a theta sum_i C_i phi_i(theta)``, ``phi_i = (2i+1) theta^i (theta/2)^i / i!``."""
    return (
        a
        * theta
        * sum(
            c * (2 * i + 1) * theta**i * (theta / 2) ** i / math.factorial(i)
            for i, c in enumerate(coefficients, 1)
        )
    )


@pytest.mark.parametrize("theta", [1.7, -0.4, 2.9])
def test_polynomial_command_is_its_written_out_speed(theta) -> None:
    controller = BesselController(a=-0.02, terms=4, basis="polynomial")
    coefficients = np.array([0.8, -1.3, 0.45, 2.2])
    u1, u2 = controller.command(theta, coefficients)
    assert u1 == pytest.approx(polynomial_u1(-0.02, theta, coefficients), rel=1e-13)
    assert u2 == pytest.approx(-0.02 * theta, rel=1e-15)


def test_forward_speed_over_an_array_is_eq_3() -> None:
    controller = BesselController(a=-0.3, terms=3)
    coefficients = np.array([0.7, -1.1, 2.5])
    theta = np.array([1.3, -0.2, 2.6])
    expected = [
        sum(-0.3 * (2 * i + 1) * coefficients[i - 1] * jn(i, t) * t ** (i + 1) for i in (1, 2, 3))
        for t in theta
    ]
    np.testing.assert_allclose(controller.forward_speed(theta, coefficients), expected, rtol=1e-13)


@pytest.mark.parametrize("basis", ["bessel", "polynomial"])
def test_switch_of_three_terms_is_allowed(basis) -> None:
    # Three terms are the fewest eq. (6) can be solved with: three equations (Theorem 1).
    controller = BesselController(terms=3, beta=-2.0, basis=basis)
    before = controller.fit(1.0, -0.5, 1.2)
    after = controller.switch(0.9, before)
    u1_before, _ = controller.command(0.9, before)
    u1_after, _ = controller.command(0.9, after)
    assert u1_after == pytest.approx(-2.0 * u1_before, rel=1e-11)


def test_a_basis_object_is_accepted_and_anything_else_refused() -> None:
    from besselnav import POLYNOMIAL

    assert BesselController(basis=POLYNOMIAL).basis is POLYNOMIAL
    with pytest.raises(ValueError, match="basis: must be a basis name or a Basis"):
        BesselController(basis=3)  # type: ignore[arg-type]
