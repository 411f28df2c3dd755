"""Compiled twin of :mod:`besselnav.engines.analytic` for the batch kernel: one segment, and its
path length by Gauss-Legendre quadrature split at cusps.

What is shared by all cases comes in precomputed (by scipy) on the canonical grid of ``s =
log|theta|`` (:data:`.layout.SharedGrid`): ``G``, ``H / a`` and ``H / a`` at each panel's Gauss
nodes, and the per-interval factors of the speed bounds.  Off the grid (a case's own start and end,
bisection points, roots, minima) the closed form is evaluated by
:mod:`besselnav.engines.batch.basis`.
"""

from __future__ import annotations

import math

from numba import njit

from ...core.basis import FloatArray
from .basis import evaluate
from .hits import CLEAR, FALLBACK, brent_root, first_hit
from .layout import Geometry, SharedGrid, Workspace
from .lowest import lowest_clearance
from .obstacles import clear_at, clearance, clearances


@njit(cache=True)
def _gauss(
    a: float,
    b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    nodes: FloatArray,
    weights: FloatArray,
) -> float:
    """``int |w| ds`` over ``[a, b]`` by the Gauss-Legendre rule ``nodes, weights``."""
    half = 0.5 * (b - a)
    middle = 0.5 * (a + b)
    total = 0.0
    for q in range(nodes.shape[0]):
        total += weights[q] * abs(evaluate(middle + half * nodes[q], c, mirror, j)[2])
    return abs(half) * total


@njit(cache=True, inline="always")
def _flips(w_a: float, w_b: float) -> bool:
    """``w`` changes sign between two samples (a zero sample is no change, as in the analytic
    engine's test)."""
    return w_a != 0.0 and w_b != 0.0 and (w_a < 0.0) != (w_b < 0.0)


@njit(cache=True)
def _panel(
    a: float,
    b: float,
    w_a: float,
    w_b: float,
    whole: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
    nodes: FloatArray,
    weights: FloatArray,
) -> float:
    """A panel's length: ``whole`` (its rule), or split at the cusp where ``w`` changes sign
    (``|w|`` has a kink there that would spoil the rule's order)."""
    if not _flips(w_a, w_b):
        return whole
    # bool(...): a plain bool, not numba's literal True, so that brent_root has one compiled
    # specialisation for both flags (and a call from Python finds it cached).
    cusp = brent_root(a, b, w_a, w_b, c, mirror, j, geometry, bool(True))  # noqa: UP018
    return _gauss(a, cusp, c, mirror, j, nodes, weights) + _gauss(
        cusp, b, c, mirror, j, nodes, weights
    )


@njit(cache=True)
def path_length(
    s0: float,
    s_end: float,
    w0: float,
    w_end: float,
    first: int,
    last: int,
    shared: SharedGrid,
    c: FloatArray,
    mirror: float,
    geometry: Geometry,
    work: Workspace,
) -> float:
    """The analytic engine's rule over ``[s0, grid[first:last], s_end]``: 4-point Gauss-Legendre
    on each panel of ``|w|``, split at cusps.

    On a panel where ``w`` provably keeps its sign (``|w_a| + |w_b| > h max|w'|``) the rule
    applied to ``|w|`` is the sign times the rule applied to ``w``, which is linear in ``C``: a run
    of such panels costs one difference of the precomputed tail sums.  Other panels get the
    rule at their nodes, as the analytic engine computes it.
    """
    grid, _, h_nodes, tail_integrals, _, _, _, _, nodes, weights = shared
    _, _, _, w_grid, _, accelerations, j, _, _ = work
    terms = c.shape[0]
    if last == first:
        whole = _gauss(s0, s_end, c, mirror, j, nodes, weights)
        return _panel(s0, s_end, w0, w_end, whole, c, mirror, j, geometry, nodes, weights)
    whole = _gauss(s0, grid[first], c, mirror, j, nodes, weights)
    length = _panel(
        s0, grid[first], w0, w_grid[first], whole, c, mirror, j, geometry, nodes, weights
    )
    run_start, run_sign = first, 0.0
    for g in range(first, last):
        sign = 0.0
        if g < last - 1:
            w_a, w_b = w_grid[g], w_grid[g + 1]
            if abs(w_a) + abs(w_b) > (grid[g] - grid[g + 1]) * accelerations[g]:
                sign = math.copysign(1.0, w_a)
        if sign != run_sign:  # close the run [run_start, g)
            for i in range(terms):
                length += run_sign * (tail_integrals[run_start, i] - tail_integrals[g, i]) * c[i]
            run_start, run_sign = g, sign
        if sign == 0.0 and g < last - 1:
            total = 0.0
            for q in range(nodes.shape[0]):
                v = 0.0
                for i in range(terms):
                    v += h_nodes[g, q, i] * c[i]
                total += weights[q] * abs(v)
            length += _panel(
                grid[g],
                grid[g + 1],
                w_grid[g],
                w_grid[g + 1],
                total * 0.5 * (grid[g] - grid[g + 1]),
                c,
                mirror,
                j,
                geometry,
                nodes,
                weights,
            )
            run_start = g + 1
    tail = grid[last - 1]
    whole = _gauss(tail, s_end, c, mirror, j, nodes, weights)
    return length + _panel(
        tail, s_end, w_grid[last - 1], w_end, whole, c, mirror, j, geometry, nodes, weights
    )


@njit(cache=True)
def trace_segment(
    s0: float,
    c: FloatArray,
    mirror: float,
    start_x: float,
    start_y: float,
    shared: SharedGrid,
    geometry: Geometry,
    has_regions: bool,
    work: Workspace,
) -> tuple[int, float, float, float]:
    """One segment from ``s0``: (outcome, ``s`` at its end, path length, lowest clearance)."""
    grid, on_grid, s_stop = shared[0], shared[1], shared[6]
    interval_speed, interval_acceleration = shared[4], shared[5]
    d_grid, x_grid, y_grid, w_grid, speed_caps, accelerations, j, _, _ = work
    count, terms = grid.shape[0], c.shape[0]
    first = 0  # the first grid point strictly below s0 (the grid descends)
    while first < count and grid[first] >= s0:
        first += 1
    # The closed form on the grid, and the speed bounds of its intervals: this case's share of
    # what the tables give all cases (loops over the grid innermost, which vectorise).
    x_grid[first:] = 0.0
    y_grid[first:] = 0.0
    w_grid[first:] = 0.0
    speed_caps[first:] = 0.0
    accelerations[first:] = 0.0
    for i in range(terms):
        ci, size = c[i], abs(c[i])
        for g in range(first, count):
            x_grid[g] += on_grid[0, i, g] * ci
            y_grid[g] += on_grid[1, i, g] * ci
            w_grid[g] += on_grid[2, i, g] * ci
        for g in range(first, count - 1):
            speed_caps[g] += interval_speed[i, g] * size
            accelerations[g] += interval_acceleration[i, g] * size
    for g in range(first, count):
        x_grid[g] *= mirror
    d0, w0 = clear_at(s0, c, mirror, j, geometry)
    outcome, s_end = CLEAR, s_stop
    if has_regions:
        clearances(x_grid, y_grid, first, geometry, d_grid)
        outcome, s_end = first_hit(s0, d0, w0, first, shared, c, mirror, geometry, work)
        if outcome == FALLBACK:
            return FALLBACK, s0, 0.0, 0.0
    last = first  # one past the last grid point travelled
    while last < count and grid[last] > s_end:
        last += 1
    w_end = clear_at(s_end, c, mirror, j, geometry)[1]
    length = path_length(s0, s_end, w0, w_end, first, last, shared, c, mirror, geometry, work)
    lowest = math.inf
    if has_regions:
        d_start = clearance(start_x, start_y, geometry)
        lowest = lowest_clearance(
            s0, s_end, d_start, w0, first, last, shared, c, mirror, geometry, work
        )
    return outcome, s_end, length, lowest
