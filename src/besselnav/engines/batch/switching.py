"""Compiled twin of :mod:`besselnav.core.switching` for the batch kernel: the minimum-norm solve
behind the start fit (eq. 1) and the switching law (eq. 6), by Householder QR.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...core.basis import FloatArray
from ...core.rules import KERNEL_SINGULAR
from .basis import closed_form
from .layout import Solver


@njit(cache=True)
def _triangular_condition(triangular: FloatArray) -> float:
    """2-norm condition number of a 2 x 2 (closed form) or larger triangular matrix."""
    if triangular.shape[0] == 2:
        a, b, d = float(triangular[0, 0]), float(triangular[0, 1]), float(triangular[1, 1])
        product = abs(a * d)  # sigma_max sigma_min
        if not product > 0.0:
            return math.inf
        total = a * a + b * b + d * d  # sigma_max^2 + sigma_min^2
        largest = 0.5 * (total + math.sqrt(max(total * total - 4.0 * product * product, 0.0)))
        return largest / product
    singular = np.linalg.svd(triangular)[1]
    smallest = singular[singular.shape[0] - 1]
    return singular[0] / smallest if smallest > 0.0 else math.inf


@njit(cache=True)
def minimum_norm(
    matrix: FloatArray,
    rhs: FloatArray,
    rows: int,
    out: FloatArray,
    reflectors: FloatArray,
    norms: FloatArray,
    square: FloatArray,
) -> float:
    """:func:`besselnav.core.switching.minimum_norm_solution` of the first ``rows`` rows: ``C`` into
    ``out``; returns the condition number of the doubly equilibrated matrix (inf if a row or
    column vanishes).

    ``C = Q R^-T b`` from a Householder QR of the row-equilibrated transpose, as there.  The
    condition number comes from the singular values of the triangular factor of the doubly
    equilibrated transpose (the same singular values, without an SVD of the wide matrix).
    ``reflectors`` ``(N, 3)``, ``norms`` ``(2, N + 3)`` and ``square`` ``(3, 3)`` are scratch.
    """
    terms = matrix.shape[1]
    row_norm, column_norm = norms[0, :rows], norms[1, :terms]
    row_norm[:] = 0.0
    column_norm[:] = 0.0
    for r in range(rows):
        for i in range(terms):
            row_norm[r] += matrix[r, i] ** 2
            column_norm[i] += matrix[r, i] ** 2
    for r in range(rows):
        row_norm[r] = math.sqrt(row_norm[r])
        if not row_norm[r] > 0.0:
            return math.inf
    for i in range(terms):
        column_norm[i] = math.sqrt(column_norm[i])
        if not column_norm[i] > 0.0:
            return math.inf
    triangular = square[:rows, :rows]
    triangular[:] = 0.0
    condition = 0.0
    for doubly in (True, False):
        # Householder QR of the (equilibrated) transpose, terms x rows, in `reflectors`.
        for r in range(rows):
            for i in range(terms):
                scale = row_norm[r] * (column_norm[i] if doubly else 1.0)
                reflectors[i, r] = matrix[r, i] / scale
        for r in range(rows):
            norm = 0.0
            for i in range(r, terms):
                norm += reflectors[i, r] ** 2
            norm = math.sqrt(norm)
            alpha = -norm if reflectors[r, r] >= 0.0 else norm
            reflectors[r, r] -= alpha  # v = x - alpha e_r, stored in place of x
            vv = 0.0
            for i in range(r, terms):
                vv += reflectors[i, r] ** 2
            for col in range(r + 1, rows):
                dot = 0.0
                for i in range(r, terms):
                    dot += reflectors[i, r] * reflectors[i, col]
                factor = 2.0 * dot / vv if vv > 0.0 else 0.0
                for i in range(r, terms):
                    reflectors[i, col] -= factor * reflectors[i, r]
            for col in range(r + 1, rows):
                triangular[r, col] = reflectors[r, col]
            triangular[r, r] = alpha
            if vv > 0.0:
                for i in range(r, terms):
                    reflectors[i, r] /= math.sqrt(0.5 * vv)  # v so that H = I - v v'
            else:
                for i in range(r, terms):
                    reflectors[i, r] = 0.0
        if doubly:
            condition = _triangular_condition(triangular)
            if not condition < KERNEL_SINGULAR:
                return condition
            continue
        # R' y = b / rows (forward substitution), then C = Q [y; 0].
        for i in range(terms):
            out[i] = 0.0
        for r in range(rows):
            total = rhs[r] / row_norm[r]
            for p in range(r):
                total -= triangular[p, r] * out[p]
            out[r] = total / triangular[r, r]
        for r in range(rows - 1, -1, -1):
            dot = 0.0
            for i in range(r, terms):
                dot += reflectors[i, r] * out[i]
            for i in range(r, terms):
                out[i] -= dot * reflectors[i, r]
    return condition


@njit(cache=True)
def fit_start(
    theta: float, x: float, y: float, j: FloatArray, solver: Solver, out: FloatArray
) -> float:
    """:func:`besselnav.core.switching.fit_start`: ``C(0)`` with ``G(theta) C = (x, y)`` (eq. 1),
    minimum norm, into ``out``; returns the condition number (see :func:`minimum_norm`).

    ``j`` (``N + 2``) and ``solver`` (:data:`.layout.Solver`) are scratch; ``G(theta)`` is left
    in ``solver[0][0:2]``.
    """
    system, reflectors, vectors, norms, square = solver
    rhs = vectors[2, :3]
    rhs[0], rhs[1] = x, y
    closed_form(theta, system.shape[1], j, system)
    # int(...): a plain int64, not numba's literal 2, so that minimum_norm has one compiled
    # specialisation for 2 and 3 rows (and a call from Python finds it cached).
    return minimum_norm(system, rhs, int(2), out, reflectors, norms, square)  # noqa: RUF046, UP018


@njit(cache=True)
def switch_law(
    theta: float, beta: float, c: FloatArray, j: FloatArray, solver: Solver, out: FloatArray
) -> float:
    """:func:`besselnav.core.switching.switch_law`: ``C(k+1)`` from ``C(k) = c`` at a hit at heading
    ``theta`` into ``out`` (eq. 6, Corollary 1); returns the condition number.

    Continuity ``G(theta) C(k+1) = G(theta) C(k)`` and direction ``H(theta) C(k+1) = beta
    H(theta) C(k)`` (``H / a``: the gain cancels).  ``[G; H/a](theta)`` is left in ``solver[0]``.
    """
    system, reflectors, vectors, norms, square = solver
    terms = system.shape[1]
    rhs = vectors[2, :3]
    closed_form(theta, terms, j, system)
    for r in range(3):
        total = 0.0
        for i in range(terms):
            total += system[r, i] * c[i]
        rhs[r] = total
    rhs[2] *= beta
    # int(3): see fit_start.
    return minimum_norm(system, rhs, int(3), out, reflectors, norms, square)  # noqa: RUF046, UP018
