"""Solving for the coefficient vector ``C``: the start-pose fit (eq. 1) and the switching law (eq. 6).

Both are underdetermined linear systems in ``C`` (2 equations for the fit, 3 for a switch, ``N``
unknowns), solved as the paper does with the Moore-Penrose pseudo-inverse (Corollary 1), i.e. the
minimum-norm solution.

Why rows are equilibrated first: near the goal the rows of ``[G; H]`` differ in scale by powers of
``theta`` (``G_x ~ theta^3``, ``G_y ~ theta^4``) and two of them become nearly parallel, so the raw
matrix has a condition number of order ``theta^-4`` or worse.  Scaling each *row* changes neither
the solution set nor which solution has minimum norm, but it keeps the SVD cut-off from discarding
a direction the constraints need.  (Scaling columns would change the minimum-norm solution and is
therefore not done.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .basis import Basis, FloatArray


@dataclass(frozen=True, slots=True)
class Solution:
    """A coefficient vector and the condition number of the (row-equilibrated) system behind it."""

    coefficients: FloatArray
    condition: float


def minimum_norm_solution(matrix: FloatArray, rhs: FloatArray) -> Solution:
    """Minimum-norm ``C`` with ``matrix @ C = rhs`` (Moore-Penrose), rows equilibrated first."""
    scale = np.linalg.norm(matrix, axis=1)
    scale[scale == 0.0] = 1.0
    scaled = matrix / scale[:, None]
    coefficients, _, _, singular = np.linalg.lstsq(scaled, rhs / scale, rcond=None)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float("inf")
    return Solution(np.asarray(coefficients, dtype=np.float64), condition)


def fit_start(basis: Basis, terms: int, theta0: float, position: FloatArray) -> Solution:
    """``C(0)`` with ``G(theta0) C = X0`` (the definition of ``C`` under eq. 1), minimum norm."""
    return minimum_norm_solution(basis.position_matrix(theta0, terms), np.asarray(position, float))


def switch_law(
    basis: Basis, terms: int, beta: float, theta: float, coefficients: FloatArray
) -> Solution:
    """``C(k+1)`` from ``C(k)`` at a boundary hit with heading ``theta`` (eq. 6, Corollary 1).

    Continuity: ``G(theta) C(k+1) = G(theta) C(k)``; direction: ``H(theta) C(k+1) = beta H(theta) C(k)``.
    The gain ``a`` cancels from the direction equation, so ``H / a`` is used.
    """
    position = basis.position_matrix(theta, terms)
    velocity = basis.velocity_row(theta, terms)
    matrix = np.vstack([position, velocity[None, :]])
    rhs = np.concatenate([position @ coefficients, [beta * float(velocity @ coefficients)]])
    return minimum_norm_solution(matrix, rhs)
