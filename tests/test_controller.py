"""The controller: the start fit, the command of eq. (3), the switching law of eq. (6)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav import BesselController
from helpers import examples


@pytest.mark.parametrize("basis", ["bessel", "small-angle"])
@pytest.mark.parametrize("terms", [2, 3, 4, 8])
@pytest.mark.parametrize("pose", [(1.5, -5.0, 2.0), (-2.0, 0.3, -0.7), (0.1, 4.0, 3.0)])
def test_fit_reproduces_the_start_pose_with_minimum_norm(basis, terms, pose) -> None:
    controller = BesselController(terms=terms, basis=basis)
    x, y, theta = pose
    coefficients = controller.fit(x, y, theta)
    np.testing.assert_allclose(controller.position(theta, coefficients), [x, y], rtol=1e-12)
    # Minimum norm: C lies in the row space of G(theta0), i.e. C = G' w for some w.
    g = controller.basis.position_matrix(theta, terms)
    weights, *_ = np.linalg.lstsq(g.T, coefficients, rcond=None)
    np.testing.assert_allclose(g.T @ weights, coefficients, rtol=1e-10, atol=1e-12)


def test_command_is_eq_3() -> None:
    controller = BesselController(a=-0.3, terms=3)
    coefficients = np.array([0.7, -1.1, 2.5])
    theta = 1.3
    from scipy.special import jn

    expected_u1 = sum(
        (2 * i + 1) * -0.3 * coefficients[i - 1] * jn(i, theta) * theta ** (i + 1)
        for i in (1, 2, 3)
    )
    u1, u2 = controller.command(theta, coefficients)
    assert u1 == pytest.approx(expected_u1, rel=1e-13)
    assert u2 == pytest.approx(-0.3 * theta, rel=1e-15)


@settings(max_examples=examples(200), deadline=None)
@given(
    terms=st.integers(3, 8),
    log_theta=st.floats(math.log(1e-4), math.log(3.0)),
    negative=st.booleans(),
    beta=st.floats(-20.0, -0.05),
    seed=st.integers(0, 2**31),
)
def test_switch_keeps_position_and_scales_speed_by_beta(terms, log_theta, negative, beta, seed):
    """Eq. (6): continuity of G C and u1_after = beta u1_before, down to theta_stop = 1e-4."""
    theta = -math.exp(log_theta) if negative else math.exp(log_theta)
    controller = BesselController(a=-0.01, beta=beta, terms=terms)
    rng = np.random.default_rng(seed)
    before = controller.fit(*rng.uniform(-5, 5, size=2), rng.uniform(0.5, 3.0))
    after = controller.switch(theta, before)
    position = controller.position(theta, before)
    # Error relative to the position's size: a small component is not held to its own scale.
    np.testing.assert_allclose(
        controller.position(theta, after), position, rtol=0, atol=1e-11 * np.linalg.norm(position)
    )
    u1_before, _ = controller.command(theta, before)
    u1_after, _ = controller.command(theta, after)
    assert u1_after == pytest.approx(beta * u1_before, rel=1e-11)


def high_precision_minimum_norm(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``A' (A A')^-1 b`` in 80-digit arithmetic: the Moore-Penrose solution, independently."""
    with mpmath.workdps(80):
        a = mpmath.matrix(matrix.tolist())
        solution = a.T * mpmath.inverse(a * a.T) * mpmath.matrix(rhs.tolist())
        return np.array([float(v) for v in solution])


@pytest.mark.parametrize("terms", [3, 4, 6, 8])
@pytest.mark.parametrize("theta", [2.0, 0.3, 1e-2, 1e-3, 1e-4, -0.05])
def test_switch_is_the_moore_penrose_solution_down_to_theta_stop(terms, theta) -> None:
    """Corollary 1 with the pseudo-inverse, even where [G; H] is badly scaled (theta -> 0)."""
    controller = BesselController(terms=terms, beta=-5.0)
    # A segment arriving at theta from farther out, as after earlier switches near the goal.
    before = controller.fit(0.3 * theta**3, 0.1 * theta**3, 1.5 * theta)
    matrix = np.vstack(
        [
            controller.basis.position_matrix(theta, terms),
            controller.basis.velocity_row(theta, terms),
        ]
    )
    rhs = np.concatenate([matrix[:2] @ before, [-5.0 * (matrix[2] @ before)]])
    expected = high_precision_minimum_norm(matrix, rhs)
    after = controller.switch(theta, before)
    np.testing.assert_allclose(after, expected, rtol=1e-12, atol=1e-13 * np.abs(expected).max())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"a": 0.0}, "a: must be < 0"),
        ({"a": 0.1}, "a: must be < 0"),
        ({"beta": 0.0}, "beta: must be < 0"),
        ({"beta": 2.0}, "beta: must be < 0"),
        ({"terms": 1}, "terms: must be an integer >= 2"),
        ({"terms": 2.5}, "terms: must be an integer >= 2"),
        ({"a": float("nan")}, "a: must be a finite number"),
        ({"beta": float("-inf")}, "beta: must be a finite number"),
        ({"basis": "cheby"}, "basis: must be one of"),
    ],
)
def test_bad_controller_parameters_are_named(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        BesselController(**kwargs)


def test_zero_heading_cannot_be_fitted_and_says_why() -> None:
    with pytest.raises(ValueError, match=r"theta: .*cannot turn.*turn in place first"):
        BesselController().fit(1.0, 1.0, 0.0)


def test_switch_needs_three_terms() -> None:
    controller = BesselController(terms=2)
    with pytest.raises(ValueError, match="terms: the switching law"):
        controller.switch(1.0, controller.fit(1.0, 1.0, 1.0))
