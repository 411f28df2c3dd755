"""The analytic engine: the closed-form path, with no time stepping.

Between switches the position is ``X(theta) = G(theta) C`` (eq. 1) and the heading is
``theta(t) = theta0 exp(a t)`` (eq. 3), so a segment is traced in ``s = log|theta|``, which is
linear in time.  Boundary hits are roots of the clearance in ``s``, found by
:func:`besselnav.core.hits.first_hit` and polished by Brent's method to far better than 1e-12 rad in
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
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from ..core.basis import Basis, BesselTypeBasis, FloatArray
from ..core.controller import BesselController
from ..core.hits import first_hit, lowest_clearance
from ..core.rules import CUSP_XTOL, GRID_SPACING, PANEL_NODES, PANEL_WEIGHTS, ROOT_RTOL
from ..result import SimulationResult
from ..scenario import Scenario
from .hybrid import LocalProblem
from .modes import run_traced
from .traced_result import Segment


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


def simulate_analytic(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` with the analytic engine: the hybrid loop over :func:`trace_analytic`."""
    return run_traced(scenario, "analytic", trace_analytic, progress)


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

    def signed_speed(s: FloatArray) -> FloatArray:
        return np.asarray(basis.velocity_row(heading(s), controller.terms) @ coefficients)

    speeds = _SpeedMemo(signed_speed)

    def clearance(s: FloatArray) -> FloatArray:
        # The speed at the same points comes from the same j_n: kept for the speed bound.
        if np.size(s) == 1 and isinstance(basis, BesselTypeBasis):  # as in root polishing
            x, y, w = basis.closed_form_at(float(heading(np.ravel(s)[0])), coefficients)
            speeds.add(s, np.array([w]))
            return problem.clearance(np.array([[x, y]])).reshape(np.shape(s))
        g, h = _position_and_velocity(basis, heading(s), controller.terms)
        speeds.add(s, h @ coefficients)
        return problem.clearance(g @ coefficients)

    def speed_bound(s_a: FloatArray, s_b: FloatArray) -> FloatArray:
        top = np.exp(np.maximum(s_a, s_b))
        general = top * basis.slope_bound(coefficients, top)
        slope = basis.speed_slope_bound(coefficients, top)
        if slope is None:
            return np.asarray(general)
        # |dX/ds| = |w|: bounded by its values at the ends and a bound of w' (Basis docs).
        ends = np.abs(speeds.at(s_a)) + np.abs(speeds.at(s_b))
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
        path_length=_path_length(controller, coefficients, heading, travelled, speeds),
        min_clearance=(
            # Up to its hit the hit search certifies the clearance above -depth.
            lowest_clearance(
                clearance,
                travelled,
                speed_bound,
                -settings.depth_tolerance,
                settings.depth_tolerance,
            )
            if problem.regions
            else math.inf
        ),
        evaluate=evaluate,
    )


def _position_and_velocity(
    basis: Basis, theta: FloatArray, terms: int
) -> tuple[FloatArray, FloatArray]:
    if isinstance(basis, BesselTypeBasis):
        return basis.position_and_velocity(theta, terms)
    return basis.position_matrix(theta, terms), basis.velocity_row(theta, terms)


class _SpeedMemo:
    """The speed ``w`` at every ``s`` where the hit search evaluated the clearance.

    The search bounds the speed on intervals whose ends it has evaluated already; looking them
    up costs a sort, evaluating them again costs the Bessel functions.
    """

    def __init__(self, evaluate: Callable[[FloatArray], FloatArray]) -> None:
        self.evaluate = evaluate
        self.keys = np.empty(0)
        self.values = np.empty(0)
        self.pending: list[tuple[FloatArray, FloatArray]] = []

    def add(self, s: FloatArray, w: FloatArray) -> None:
        self.pending.append((np.ravel(s), np.ravel(w)))

    def at(self, s: FloatArray) -> FloatArray:
        if self.pending:
            keys = np.concatenate([self.keys, *(k for k, _ in self.pending)])
            values = np.concatenate([self.values, *(v for _, v in self.pending)])
            order = np.argsort(keys, kind="stable")
            self.keys, self.values, self.pending = keys[order], values[order], []
        index = np.minimum(np.searchsorted(self.keys, s), max(len(self.keys) - 1, 0))
        if len(self.keys) and np.all(self.keys[index] == s):
            return np.asarray(self.values[index])
        return self.evaluate(np.asarray(s))  # a point the search did not evaluate: rare


#: The canonical panels' Gauss rule of ``H / a`` is tabulated up to this ``|theta|``.
_TABLE_TOP = 64.0


@lru_cache(maxsize=32)
def _panel_rules(basis: Basis, terms: int, k_min: int) -> FloatArray:
    """4-point Gauss-Legendre integrals of ``(H/a)(e^s)`` over the canonical panels
    ``[k h, (k+1) h]``, ``h`` = :data:`GRID_SPACING`, for ``k = k_min ..`` up to ``|theta| =``
    :data:`_TABLE_TOP`: row ``k - k_min``, one column per term."""
    k = np.arange(k_min, math.ceil(math.log(_TABLE_TOP) / GRID_SPACING))
    half = 0.5 * GRID_SPACING
    nodes = ((k + 0.5) * GRID_SPACING)[:, None] + half * PANEL_NODES
    rows = basis.velocity_row(np.exp(nodes), terms)  # (panels, 4, N)
    table = np.asarray(half * np.einsum("q,kqn->kn", PANEL_WEIGHTS, rows), dtype=np.float64)
    table.flags.writeable = False
    return table


def _path_length(
    controller: BesselController,
    coefficients: FloatArray,
    heading: Callable[[FloatArray], FloatArray],
    s_grid: FloatArray,
    speeds: _SpeedMemo,
) -> float:
    """Integral of ``|dX/ds| = |u1 / a| = |(H/a)(theta) C|`` over ``s_grid``'s span, m.

    4-point Gauss-Legendre on each interval, after splitting intervals at the zeros of ``u1``
    (cusps of the path), where ``|u1|`` has a kink that would spoil the rule's order.

    ``s_grid`` is the segment's start, the canonical grid points it passes and its end.  On a
    canonical panel where ``w = (H/a) C`` provably keeps its sign (``|w_a| + |w_b| > h max|w'|``,
    :meth:`besselnav.core.basis.Basis.speed_slope_bound`), the rule applied to ``|w|`` is the sign
    times the rule applied to ``w``, which is linear in ``C``: a row of a table computed once per
    basis.
    """
    basis, terms = controller.basis, controller.terms
    sign = math.copysign(1.0, float(heading(np.array(0.0))))
    signed_speed = speeds.evaluate
    on_grid = speeds.at(s_grid)
    lo, hi = s_grid[:-1], s_grid[1:]
    tabulated = np.zeros(len(lo), dtype=bool)
    total = 0.0
    if len(lo) > 2:
        # Panels 1 .. n-2 join canonical grid points (the first and last start or end the segment).
        k = np.rint(hi[1:-1] / GRID_SPACING).astype(int)
        k_min = math.floor(float(s_grid[-1]) / GRID_SPACING) - 1
        table = _panel_rules(basis, terms, k_min)
        slope = basis.speed_slope_bound(coefficients, np.exp(lo[1:-1]))
        inside = k - k_min < len(table)
        if slope is not None and inside.any():
            room = np.abs(on_grid[1:-2]) + np.abs(on_grid[2:-1])
            certain = inside & (room > GRID_SPACING * slope)
            rules = table[np.minimum(k - k_min, len(table) - 1)] @ coefficients
            total += float(np.sum(np.where(certain, np.sign(on_grid[1:-2]) * sign * rules, 0.0)))
            tabulated[1:-1] = certain
    # Every other interval: the rule at its nodes, split at a cusp where w changes sign.
    rest = np.flatnonzero(~tabulated)
    crossing = rest[np.sign(on_grid[rest]) * np.sign(on_grid[rest + 1]) < 0]
    cusps = [
        brentq(
            lambda s: float(signed_speed(np.array(s))),
            s_grid[k],
            s_grid[k + 1],
            xtol=CUSP_XTOL,
            rtol=ROOT_RTOL,
        )
        for k in crossing
    ]
    # Pieces: each untabulated interval, or its two halves around a cusp.
    pieces_lo = np.concatenate([lo[np.setdiff1d(rest, crossing)], lo[crossing], cusps])
    pieces_hi = np.concatenate([hi[np.setdiff1d(rest, crossing)], cusps, hi[crossing]])
    half = 0.5 * (pieces_hi - pieces_lo)
    nodes = (0.5 * (pieces_hi + pieces_lo))[:, None] + half[:, None] * PANEL_NODES
    return total + float(np.sum(np.abs(half) * (np.abs(signed_speed(nodes)) @ PANEL_WEIGHTS)))
