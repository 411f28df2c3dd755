"""The analytic engine: the closed-form path, with no time stepping.

Between switches the position is ``X(theta) = G(theta) C`` (eq. 1) and the heading is
``theta(t) = theta0 exp(a t)`` (eq. 3), so a segment is traced in ``s = log|theta|``, which is
linear in time.  Boundary hits are roots of the clearance in ``s``, found by
:func:`besselnav.hits.first_hit` and polished by Brent's method to far better than 1e-12 rad in
``theta``.

Why no hit deeper than ``depth_tolerance`` can be missed, even where the path enters and leaves a
region between two grid points: the search does not trust the grid.  It bounds the path's speed,
``|dX/ds| = |theta| |dX/dtheta| <= S * slope_bound(C, S)`` with ``S`` the largest ``|theta|`` on an
interval, which follows from ``|J_n(x)| <= min(1, |x/2|^n / n!)``, and bisects every interval
whose clearance that bound cannot keep above ``-depth_tolerance``.  The grid spacing below only
sets how much work the search starts from.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.optimize import brentq

from ..basis import FloatArray
from ..controller import BesselController
from ..hits import first_hit, lowest_clearance
from .hybrid import LocalProblem, Segment

#: Spacing of the sample grid in log|theta|.
GRID_SPACING = 0.05


def canonical_grid(s_top: float, s_stop: float) -> FloatArray:
    """The multiples of :data:`GRID_SPACING` strictly between ``s_stop`` and ``s_top``, descending.

    Every segment samples its closed form at these same points (plus its own ends), whatever
    its start, so that the batch engine, which shares one grid among all cases, takes exactly
    the samples the case-by-case engine takes: their lowest clearances and path lengths agree to
    rounding.  The hit search does not depend on the grid, only its cost does.
    """
    top = math.floor(s_top / GRID_SPACING)
    bottom = math.ceil(s_stop / GRID_SPACING)
    multiples = np.arange(top, bottom - 1, -1) * GRID_SPACING
    return np.asarray(multiples[(multiples < s_top) & (multiples > s_stop)], dtype=np.float64)


_NODES, _WEIGHTS = leggauss(4)


def trace_analytic(
    problem: LocalProblem,
    t_start: float,
    theta_start: float,
    position_start: FloatArray,
    coefficients: FloatArray,
) -> Segment:
    """Trace one segment of the closed-form path from ``theta_start`` (see module docstring)."""
    controller = problem.scenario.controller
    settings = problem.scenario.settings
    a, basis, _terms = controller.a, controller.basis, controller.terms
    sign = math.copysign(1.0, theta_start)
    s_start = math.log(abs(theta_start))
    s_stop = math.log(settings.theta_stop)

    def heading(s: FloatArray) -> FloatArray:
        return sign * np.exp(s)

    def position(s: FloatArray) -> FloatArray:
        return controller.position(heading(s), coefficients)

    def clearance(s: FloatArray) -> FloatArray:
        return problem.clearance(position(s))

    def signed_speed(s: FloatArray) -> FloatArray:
        return np.asarray(basis.velocity_row(heading(s), controller.terms) @ coefficients)

    def speed_bound(s_a: FloatArray, s_b: FloatArray) -> FloatArray:
        top = np.exp(np.maximum(s_a, s_b))
        general = top * basis.slope_bound(coefficients, top)
        slope = basis.speed_slope_bound(coefficients, top)
        if slope is None:
            return np.asarray(general)
        # |dX/ds| = |w|: bounded by its values at the ends and a bound of w' (Basis docs).
        # Neighbouring intervals share ends: evaluate each point once.
        points, index = np.unique(np.concatenate([s_a, s_b]), return_inverse=True)
        speeds = np.abs(signed_speed(points))[index]
        ends = speeds[: len(s_a)] + speeds[len(s_a) :]
        return np.asarray(np.minimum(general, 0.5 * (ends + np.abs(s_b - s_a) * slope)))

    grid = np.concatenate([[s_start], canonical_grid(s_start, s_stop), [s_stop]])
    hit = None
    if problem.regions:
        hit = first_hit(clearance, speed_bound, grid, settings.depth_tolerance)
    s_end = hit.parameter if hit is not None else s_stop
    travelled = grid[grid > s_end]
    travelled = np.append(travelled, s_end) if travelled[-1] != s_end else travelled

    def evaluate(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        s = s_start + a * (np.asarray(times) - t_start)
        return position(s), heading(s)

    theta_end = float(heading(np.array(s_end)))
    return Segment(
        coefficients=coefficients,
        t_start=t_start,
        t_end=t_start + (s_end - s_start) / a,
        end_position=position(np.array(s_end)),
        end_theta=theta_end,
        hit=hit is not None,
        path_length=_path_length(controller, coefficients, heading, travelled),
        min_clearance=lowest_clearance(clearance, travelled) if problem.regions else math.inf,
        evaluate=evaluate,
    )


def _path_length(
    controller: BesselController,
    coefficients: FloatArray,
    heading: Callable[[FloatArray], FloatArray],
    s_grid: FloatArray,
) -> float:
    """Integral of ``|dX/ds| = |u1 / a| = |(H/a)(theta) C|`` over ``s_grid``'s span, m.

    4-point Gauss-Legendre on each interval, after splitting intervals at the zeros of ``u1``
    (cusps of the path), where ``|u1|`` has a kink that would spoil the rule's order.
    """

    def signed_speed(s: FloatArray) -> FloatArray:
        row = controller.basis.velocity_row(heading(np.asarray(s)), controller.terms)
        return np.asarray(row @ coefficients)

    on_grid = signed_speed(s_grid)
    crossing = np.flatnonzero(np.sign(on_grid[:-1]) * np.sign(on_grid[1:]) < 0)
    cusps = [
        brentq(lambda s: float(signed_speed(np.array(s))), s_grid[k], s_grid[k + 1], xtol=1e-14)
        for k in crossing
    ]
    edges = np.sort(np.concatenate([s_grid, cusps]))
    lo, hi = edges[:-1], edges[1:]
    half = 0.5 * (hi - lo)
    nodes = (0.5 * (hi + lo))[:, None] + half[:, None] * _NODES
    return float(np.sum(np.abs(half) * (np.abs(signed_speed(nodes)) @ _WEIGHTS)))
