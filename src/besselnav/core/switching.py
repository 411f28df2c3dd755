"""Solving for the coefficients ``C``: the start-pose fit (eq. 1) and the switching law (eq. 6).

Both are underdetermined linear systems in ``C`` (2 equations for the fit, 3 for a switch, ``N``
unknowns), solved as the paper does with the Moore-Penrose pseudo-inverse (Corollary 1), i.e. the
minimum-norm solution.

Why this needs care: near the goal the columns of ``[G; H]`` scale like ``theta^3, theta^5,
theta^7, ...`` and its rows like ``theta^3`` and ``theta^4``, so the raw matrix has a condition
number of order ``theta^-(2N-2)``; a plain ``pinv`` silently truncates it.  See
:func:`minimum_norm_solution`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from .basis import Basis, FloatArray
from .rules import SINGULAR_CONDITION


class SingularSystemError(RuntimeError):
    """The system for ``C`` has lost rank: no minimum-norm solution can be trusted."""


class SingularSwitchError(SingularSystemError):
    """A switch (eq. 6) at a heading where ``[G; H]`` has lost rank.

    Corollary 1 claims full rank; for ``N = 3`` it fails at ``theta = 6.69009`` and ``9.96508``
    (``docs/paper-verification.md``), so only starts beyond 6.69 rad can meet it.  The batch
    engine reports such a case as ``"singular"``.
    """


@dataclass(frozen=True, slots=True)
class Solution:
    """A coefficient vector and the condition number of the system behind it.

    The condition number is that of the matrix with rows and columns equilibrated, which measures
    closeness to rank loss rather than the scale of the powers of ``theta``.
    """

    coefficients: FloatArray
    condition: float


def minimum_norm_solution(matrix: FloatArray, rhs: FloatArray) -> Solution:
    """Minimum-norm ``C`` with ``matrix @ C = rhs`` (the Moore-Penrose solution), computed stably.

    ``matrix`` (2 or 3 rows, ``N >= rows`` columns) must have full row rank.  The solution is
    ``C = Q R^-T rhs`` from a Householder QR factorisation ``matrix' = Q R``, after equilibrating
    the rows (which only rescales the unknowns of ``R^T w = rhs``).  It lies in the row space of
    ``matrix``, hence has minimum norm.  Householder QR is accurate row by row when the rows of
    ``matrix'`` (the columns of ``[G; H]``) come in decreasing size, as they do near the goal.  A
    plain SVD-based ``pinv`` is not: it truncates the small singular values and, once ``|theta|``
    falls below about 1e-3, returns coefficients that miss eq. (6) by tens of percent.

    Raises
    ------
    SingularSystemError
        When a row or column of ``matrix`` vanishes, or its equilibrated condition number reaches
        :data:`besselnav.core.rules.SINGULAR_CONDITION`.
    """
    rows = np.linalg.norm(matrix, axis=1)
    columns = np.linalg.norm(matrix, axis=0)
    if not (rows.min() > 0.0 and columns.min() > 0.0):
        raise SingularSystemError(
            "the system for C is singular: a row or column of [G; H] vanishes"
        )
    # Rank is judged on the matrix with rows and columns equilibrated: the raw and row-scaled
    # matrices are ill-conditioned near the goal merely because of the powers of theta.
    singular = np.linalg.svd(matrix / rows[:, None] / columns[None, :], compute_uv=False)
    condition = float(singular[0] / singular[-1])
    if not condition < SINGULAR_CONDITION:
        raise SingularSystemError(
            f"the system for C is singular: [G; H] has lost rank at this heading "
            f"(condition number {condition:.3g})"
        )
    q, r = np.linalg.qr((matrix / rows[:, None]).T)
    weights = solve_triangular(r, rhs / rows, trans="T")
    return Solution(np.asarray(q @ weights, dtype=np.float64), condition)


def fit_start(basis: Basis, terms: int, theta0: float, position: FloatArray) -> Solution:
    """``C(0)`` with ``G(theta0) C = X0`` (the definition of ``C`` under eq. 1), minimum norm."""
    return minimum_norm_solution(basis.position_matrix(theta0, terms), np.asarray(position, float))


def switch_law(
    basis: Basis, terms: int, beta: float, theta: float, coefficients: FloatArray
) -> Solution:
    """``C(k+1)`` from ``C(k)`` at a boundary hit with heading ``theta`` (eq. 6, Corollary 1).

    Continuity: ``G(theta) C(k+1) = G(theta) C(k)``;
    direction: ``H(theta) C(k+1) = beta H(theta) C(k)``.
    The gain ``a`` cancels from the direction equation, so ``H / a`` is used.

    Raises
    ------
    SingularSwitchError
        Where ``[G; H]`` has lost rank at ``theta``.
    """
    position, velocity = basis.position_matrix(theta, terms), basis.velocity_row(theta, terms)
    try:
        return _through(
            position, velocity, position @ coefficients, beta * float(velocity @ coefficients)
        )
    except SingularSystemError as error:
        raise SingularSwitchError(f"switch at theta = {theta:.9g}: {error}") from error


def fit_through(
    basis: Basis, terms: int, theta: float, position: FloatArray, speed: float
) -> Solution:
    """Minimum-norm ``C`` with ``G(theta) C = position`` and ``(H / a)(theta) C = speed``: the
    path through ``position`` at heading ``theta`` with that forward speed (over ``a``).  Eq. (6)
    is this system with the switch's own position and ``beta`` times the speed before it.

    Raises
    ------
    SingularSystemError
        Where ``[G; H]`` has lost rank at ``theta``.
    """
    return _through(
        basis.position_matrix(theta, terms), basis.velocity_row(theta, terms), position, speed
    )


def _through(
    position_matrix: FloatArray, velocity_row: FloatArray, position: FloatArray, speed: float
) -> Solution:
    """The minimum-norm solve of ``[G; H/a] C = [position; speed]``, for matrices evaluated once."""
    matrix = np.vstack([position_matrix, velocity_row[None, :]])
    rhs = np.concatenate([np.asarray(position, dtype=np.float64), [speed]])
    return minimum_norm_solution(matrix, rhs)
