"""Compiled tracing of one segment per case, for the batch engine (numba, one thread per core).

This is the case-by-case analytic engine's segment (:func:`besselnav.engines.analytic.
trace_analytic` with :func:`besselnav.hits.first_hit` and :func:`besselnav.hits.lowest_clearance`)
written as scalar loops that numba compiles, so that a case costs microseconds instead of the
hundreds of numpy calls a vectorised search makes.  It is an independent implementation of the
same rules, not a copy of the same calls: tests hold the two to 1e-9 on thousands of cases.

What is shared by all cases comes in precomputed (by scipy) on the canonical grid of ``s =
log|theta|``: ``G``, ``H / a`` and ``H / a`` at each panel's Gauss nodes, and the per-interval
factors of the speed bounds.  Off the grid (a case's own start and end, bisection points, roots,
minima) the closed form is evaluated here, with ``J_n`` from Miller's backward recurrence.

The certified hit search is :mod:`besselnav.hits`'s argument with a tighter bound: along the path
``dX/ds = w(s) [cos theta, sin theta]`` with ``w = (H/a)(theta) C``, so ``|dX/ds| = |w|``, and on an
interval of width ``h`` ``max |w| <= (|w(a)| + |w(b)| + h max|w'|) / 2``, where ``max |w'|`` comes
from ``|J_n(x)| <= min(1, |x/2|^n / n!)``; the smaller of that and the term-by-term bound is used.
Uncertain intervals are bisected depth first in travel order, so the first entering interval found
is the first hit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from ...basis import FloatArray

#: The regions, goal frame, packed in one array (one reference to count per call, where a tuple
#: of arrays cost a third of an evaluation of the closed form): the numbers of circles, walls
#: and polygons, then each circle as x, y, r, each wall as a point, its unit normal and margin,
#: each polygon as its vertex count, margin and vertices x0, y0, x1, y1, ...
Geometry = FloatArray
#: What all cases share: the grid (descending ``s``); on it, ``G``'s two rows and ``H / a``,
#: ``(3, N, M)``; ``H / a`` at each panel's Gauss nodes ``(M-1, 4, N)``; the panel integrals of
#: ``H / a`` summed from each panel to the grid's end ``(M, N)``; per term and interval, the
#: factors of the speed and acceleration bounds ``(N, M-1)``; ``s_stop``; the depth tolerance;
#: the Gauss-Legendre nodes and weights.
SharedGrid = tuple[
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    float,
    float,
    FloatArray,
    FloatArray,
]
#: Per case: its clearance, x, y and speed on the grid, the bounds of its speed and of the
#: speed's slope on each grid interval, then scratch: J_n values, the bisection stack, a bracket.
Workspace = tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray,
]  # fmt: skip
#: Per case, for the fit and the switches: ``[G; H/a]`` (3, N), Householder vectors (N, 3), the
#: coefficients before and after a switch and the right-hand side (3, N + 3), row and column
#: norms (2, N + 3), a triangular factor (3, 3).
Solver = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]

#: Outcome flags of one segment.
CLEAR, HIT, FALLBACK = 0, 1, 2

_BLOCK = 16  # cases per allocation of scratch arrays in trace_cases
_MAX_LEVELS = 200  # bisection depth before a case is handed to the case-by-case engine
_PIECES = 60  # most geometric refinement points near a start or a root
_RESCALE = 1e250
_EPS = 2.220446049250313e-16


#: ``1 / (k (n + k))``, the ratios of successive terms of the power series of ``J_n`` (over
#: ``-x^2/4``), for orders ``n < 64`` and terms ``k < 48``.
_SERIES_RATIOS = 1.0 / np.maximum(
    np.arange(48.0)[None, :] * (np.arange(64.0)[:, None] + np.arange(48.0)[None, :]), 1.0
)
_SERIES_LIMIT = 4.0  # |x| up to which the series of J_n, n >= 2, loses less than a digit


@njit(cache=True)
def _bessel_pair_series(x: float, n: int) -> tuple[float, float]:
    """``J_(n-1)(x)`` and ``J_n(x)`` by their power series, ``0 < x <= 4``, ``n >= 3``.

    ``J_n(x) = (x/2)^n / n! sum_k (-x^2/4)^k / (k! (n+1)...(n+k))``; for these orders and
    arguments the sum of the terms' magnitudes exceeds the result by less than 10 times.
    """
    quarter = -0.25 * x * x
    term_low = term_high = total_low = total_high = 1.0
    for k in range(1, 48):
        term_low *= quarter * _SERIES_RATIOS[n - 1, k]
        term_high *= quarter * _SERIES_RATIOS[n, k]
        total_low += term_low
        total_high += term_high
        if abs(term_low) < 1e-17 * abs(total_low):
            break
    leading = 1.0  # (x/2)^(n-1) / (n-1)!
    for k in range(1, n):
        leading *= 0.5 * x / k
    return leading * total_low, leading * (0.5 * x / n) * total_high


@njit(cache=True)
def bessel_orders(x: float, top: int, out: FloatArray) -> None:
    """``J_0(x) .. J_top(x)`` into ``out[0 .. top]`` for ``x > 0``, ``top >= 3``.

    Downwards, ``J_n`` is the dominant solution of ``J_(n-1) = (2n/x) J_n - J_(n+1)``, so
    rounding errors do not grow when the recurrence runs that way.  For ``x <= 4`` it starts
    from the power series of the two highest orders; above, from an order far beyond both
    ``top`` and ``x`` (where ``J_n`` is negligible) with rescaling against overflow, normalised
    by ``J_0 + 2 sum J_2k = 1`` (Miller's algorithm).
    """
    if x <= _SERIES_LIMIT:
        out[top - 1], out[top] = _bessel_pair_series(x, top)
        if abs(out[top - 1]) < 1e-280:
            # Underflowed (many orders, tiny x): nothing to recur from; each order on its own.
            for n in range(1, top + 1, 2):
                out[n - 1], out[n] = _bessel_pair_series(x, n)
            if top % 2 == 0:
                out[top - 1], out[top] = _bessel_pair_series(x, top)
            return
        two_over_x = 2.0 / x
        for n in range(top - 1, 0, -1):
            out[n - 1] = n * two_over_x * out[n] - out[n + 1]
        return
    larger = max(float(top), x)
    start = int(larger) + 16 + int(math.sqrt(40.0 * larger))
    start += start % 2
    two_over_x = 2.0 / x
    above, current, norm = 0.0, 1e-300, 0.0  # J_(n+1), J_n (unnormalised), sum of even orders
    for i in range(top + 1):
        out[i] = 0.0
    for n in range(start, 0, -1):
        below = n * two_over_x * current - above  # J_(n-1)
        above, current = current, below
        if abs(current) > _RESCALE:
            current /= _RESCALE
            above /= _RESCALE
            norm /= _RESCALE
            for i in range(n - 1, top + 1):
                out[i] /= _RESCALE
        if n - 1 <= top:
            out[n - 1] = current
        if (n - 1) % 2 == 0 and n - 1 > 0:
            norm += current
    norm = 2.0 * norm + current
    for i in range(top + 1):
        out[i] /= norm


@njit(cache=True, inline="always")
def _evaluate(s: float, c: FloatArray, mirror: float, j: FloatArray) -> tuple[float, float, float]:
    """Goal-frame position ``(x, y)`` and speed ``w = (H/a) C`` at ``s`` (eqs. 1 and 3)."""
    theta = math.exp(s)
    terms = c.shape[0]
    bessel_orders(theta, terms + 1, j)
    cos, sin = math.cos(theta), math.sin(theta)
    x = y = w = 0.0
    power = theta
    for i in range(1, terms + 1):
        power *= theta  # theta^(i+1)
        along = power * j[i]
        across = power * j[i + 1]
        ci = c[i - 1]
        x += ci * (cos * along + sin * across)
        y += ci * (sin * along - cos * across)
        w += ci * (2 * i + 1) * along
    return mirror * x, y, w


@njit(cache=True, inline="always")
def clearance(x: float, y: float, geometry: Geometry) -> float:
    """Smallest signed clearance over all regions (as :mod:`besselnav.obstacles` defines it)."""
    best = math.inf
    at = 3
    for _ in range(int(geometry[0])):  # circles: x, y, r
        dx, dy = x - geometry[at], y - geometry[at + 1]
        best = min(best, math.sqrt(dx * dx + dy * dy) - geometry[at + 2])  # hypot: 10x slower
        at += 3
    for _ in range(int(geometry[1])):  # walls: a point, the unit normal, the margin
        d = (x - geometry[at]) * geometry[at + 2] + (y - geometry[at + 1]) * geometry[at + 3]
        best = min(best, d - geometry[at + 4])
        at += 5
    return min(best, _polygons_clearance(x, y, geometry, at))


@njit(cache=True, inline="always")
def _polygons_clearance(x: float, y: float, geometry: Geometry, at: int) -> float:
    """Smallest clearance to the polygons, whose records start at ``geometry[at]``."""
    best = math.inf
    for _ in range(int(geometry[2])):  # polygons: vertex count, margin, vertices
        count, margin, first = int(geometry[at]), geometry[at + 1], at + 2
        nearest = math.inf
        crossings = 0
        for e in range(count):
            f = first + 2 * ((e + 1) % count)
            sx, sy = geometry[first + 2 * e], geometry[first + 2 * e + 1]
            ex, ey = geometry[f] - sx, geometry[f + 1] - sy
            ox, oy = x - sx, y - sy
            along = min(max((ox * ex + oy * ey) / (ex * ex + ey * ey), 0.0), 1.0)
            nx, ny = ox - along * ex, oy - along * ey
            nearest = min(nearest, nx * nx + ny * ny)
            # Even-odd rule: edges crossed by a ray towards +x.
            if (sy > y) != (geometry[f + 1] > y):
                if x < sx + (y - sy) * ex / ey:
                    crossings += 1
        distance = math.sqrt(nearest)
        best = min(best, (-distance if crossings % 2 == 1 else distance) - margin)
        at = first + 2 * count
    return best


@njit(cache=True)
def _clearances(
    x: FloatArray, y: FloatArray, first: int, geometry: Geometry, out: FloatArray
) -> None:
    """:func:`clearance` of the points ``first:`` into ``out``: circles and walls region by region
    over the points (loops that vectorise), polygons point by point."""
    count = x.shape[0]
    out[first:] = math.inf
    at = 3
    for _ in range(int(geometry[0])):
        cx, cy, r = geometry[at], geometry[at + 1], geometry[at + 2]
        for g in range(first, count):
            dx, dy = x[g] - cx, y[g] - cy
            out[g] = min(out[g], math.sqrt(dx * dx + dy * dy) - r)
        at += 3
    for _ in range(int(geometry[1])):
        px, py, nx, ny = geometry[at], geometry[at + 1], geometry[at + 2], geometry[at + 3]
        margin = geometry[at + 4]
        for g in range(first, count):
            out[g] = min(out[g], (x[g] - px) * nx + (y[g] - py) * ny - margin)
        at += 5
    if geometry[2] > 0:
        for g in range(first, count):
            out[g] = min(out[g], _polygons_clearance(x[g], y[g], geometry, at))


@njit(cache=True, inline="always")
def _bounds(top: float, c: FloatArray) -> tuple[float, float]:
    """Bounds of ``|w|`` and ``|dw/ds|`` for ``|theta| <= top``, term by term.

    ``w = sum (2i+1) C_i theta^(i+1) J_i`` and ``dw/ds = sum (2i+1) C_i (theta^(i+1) J_i +
    theta^(i+2) J_(i-1))`` (from ``d/dx [x^n J_n] = x^n J_(n-1)``); every term grows with
    ``|theta|`` once ``J_n`` is replaced by ``min(1, |x/2|^n / n!)``.
    """
    speed = acceleration = 0.0
    power = top  # top^(i+1), from i = 1
    below = 1.0  # bound of J_(i-1)
    monomial = 1.0  # (top/2)^i / i!
    for i in range(1, c.shape[0] + 1):
        power *= top
        monomial *= 0.5 * top / i
        here = min(1.0, monomial)
        weight = (2 * i + 1) * abs(c[i - 1])
        speed += weight * power * here
        acceleration += weight * (power * here + power * top * below)
        below = here
    return speed, acceleration


@njit(cache=True, inline="always")
def _clear_at(
    s: float, c: FloatArray, mirror: float, j: FloatArray, geometry: Geometry
) -> tuple[float, float]:
    x, y, w = _evaluate(s, c, mirror, j)
    return clearance(x, y, geometry), w


@njit(cache=True, inline="always")
def _entering(d_a: float, d_b: float, depth: float) -> bool:
    # Ends on or inside a boundary having started outside, or ends deeper than `depth` (possible
    # only where the path starts on a boundary).
    return d_b <= 0.0 and (d_a > 0.0 or d_b <= -depth)


@njit(cache=True)
def _scan(
    a: float,
    b: float,
    d_a: float,
    d_b: float,
    w_a: float,
    w_b: float,
    speed_cap: float,
    acceleration: float,
    c: FloatArray,
    mirror: float,
    depth: float,
    j: FloatArray,
    stack: FloatArray,
    bracket: FloatArray,
    geometry: Geometry,
    root: float,
) -> int:
    """Certify ``[a, b]`` (travel order) or find its first entering sub-interval.

    ``speed_cap`` and ``acceleration`` bound ``|w|`` and ``|w'|`` on the whole interval (they stay
    valid on its parts).  Returns CLEAR, HIT (``bracket`` = ``s_a, s_b, d_a, d_b``) or FALLBACK
    (floating point cannot split an interval further, or too many levels).

    With ``root`` (NaN for none) equal to ``b``, the scan certifies the approach to a polished
    root: an entering interval that ends there is the bracket only once the bound proves that
    no deeper crossing hides inside it; until then it is split, so that bisection closes in on
    the root only as far as the bound needs (the case-by-case engine lays out a fixed geometric
    sequence of points for the same purpose).
    """
    top = 0
    stack[0, 0], stack[0, 1], stack[0, 2] = a, b, d_a
    stack[0, 3], stack[0, 4], stack[0, 5] = d_b, w_a, w_b
    while top >= 0:
        lo, hi, d_lo, d_hi, w_lo, w_hi = (
            stack[top, 0],
            stack[top, 1],
            stack[top, 2],
            stack[top, 3],
            stack[top, 4],
            stack[top, 5],
        )
        top -= 1
        width = abs(hi - lo)
        speed = min(speed_cap, 0.5 * (abs(w_lo) + abs(w_hi) + width * acceleration))
        certified = 0.5 * (d_lo + d_hi - speed * width) > -depth
        if _entering(d_lo, d_hi, depth) and (hi != root or certified):
            bracket[0], bracket[1], bracket[2], bracket[3] = lo, hi, d_lo, d_hi
            return HIT
        if certified:
            continue  # no hit deeper than `depth` fits in this interval
        middle = 0.5 * (lo + hi)
        if middle == lo or middle == hi or top + 2 >= stack.shape[0]:
            return FALLBACK
        d_mid, w_mid = _clear_at(middle, c, mirror, j, geometry)
        top += 1  # the later half below, the earlier one on top: depth first in travel order
        stack[top, 0], stack[top, 1], stack[top, 2] = middle, hi, d_mid
        stack[top, 3], stack[top, 4], stack[top, 5] = d_hi, w_mid, w_hi
        top += 1
        stack[top, 0], stack[top, 1], stack[top, 2] = lo, middle, d_lo
        stack[top, 3], stack[top, 4], stack[top, 5] = d_mid, w_lo, w_mid
    return CLEAR


@njit(cache=True)
def _root(
    a: float,
    b: float,
    d_a: float,
    d_b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
    speed_root: bool,
) -> float:
    """The zero in ``[a, b]`` of the clearance (or, with ``speed_root``, of ``w``), by Brent's
    method as scipy's ``brentq`` (xtol 1e-15 or 1e-14, rtol 4 eps), given the end values."""
    xtol = 1e-14 if speed_root else 1e-15
    rtol = 4 * _EPS
    x_pre, x_cur, f_pre, f_cur = a, b, d_a, d_b
    x_blk = f_blk = s_pre = s_cur = 0.0
    if f_pre == 0.0:
        return x_pre
    if f_cur == 0.0:
        return x_cur
    for _ in range(100):
        if f_pre != 0.0 and f_cur != 0.0 and (f_pre < 0.0) != (f_cur < 0.0):
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = 0.5 * (xtol + rtol * abs(x_cur))
        s_bis = 0.5 * (x_blk - x_cur)
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
            if 2 * abs(s_try) < min(abs(s_pre), 3 * abs(s_bis) - delta):
                s_pre, s_cur = s_cur, s_try
            else:
                s_pre = s_cur = s_bis
        else:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else math.copysign(delta, s_bis)
        d, w = _clear_at(x_cur, c, mirror, j, geometry)
        f_cur = w if speed_root else d
    return x_cur


@njit(cache=True)
def _inner_side(
    root: float,
    b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
) -> float:
    """Move a root by a few tolerances towards ``b`` until the clearance there is ``<= 0``, so
    that it closes a bracket (as :func:`besselnav.hits._polish`)."""
    step = math.copysign(max(1e-15, 8 * _EPS * abs(root)), b - root)
    for k in range(12):
        if _clear_at(root, c, mirror, j, geometry)[0] <= 0.0 or root == b:
            return root
        root = min(root + step * 2.0**k, b) if b > root else max(root + step * 2.0**k, b)
    return b


@njit(cache=True)
def _lowest_between(
    x_a: float,
    x_b: float,
    x_c: float,
    f_b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
) -> float:
    """Least clearance near the lowest sample ``x_b`` (value ``f_b``) between its neighbours
    ``x_a`` and ``x_c``: Brent's minimisation from that bracket, as scipy's
    ``minimize_scalar(method="brent", bracket=...)`` runs it for
    :func:`besselnav.hits.lowest_clearance` (relative tolerance 1.48e-8 in ``s``)."""
    tol, mintol, cg = 1.48e-8, 1.0e-11, 0.3819660
    x = w = v = x_b
    fw = fv = fx = f_b
    a, b = (x_a, x_c) if x_a < x_c else (x_c, x_a)
    deltax = rat = 0.0
    for _ in range(500):
        tol1 = tol * abs(x) + mintol
        tol2 = 2.0 * tol1
        xmid = 0.5 * (a + b)
        if abs(x - xmid) < tol2 - 0.5 * (b - a):
            break
        if abs(deltax) <= tol1:
            deltax = (a - x) if x >= xmid else (b - x)  # a golden-section step
            rat = cg * deltax
        else:  # a parabolic step, if it is useful
            tmp1 = (x - w) * (fx - fv)
            tmp2 = (x - v) * (fx - fw)
            p = (x - v) * tmp2 - (x - w) * tmp1
            tmp2 = 2.0 * (tmp2 - tmp1)
            if tmp2 > 0.0:
                p = -p
            tmp2 = abs(tmp2)
            dx_temp = deltax
            deltax = rat
            if p > tmp2 * (a - x) and p < tmp2 * (b - x) and abs(p) < abs(0.5 * tmp2 * dx_temp):
                rat = p / tmp2
                u = x + rat
                if (u - a) < tol2 or (b - u) < tol2:
                    rat = tol1 if xmid - x >= 0 else -tol1
            else:
                deltax = (a - x) if x >= xmid else (b - x)
                rat = cg * deltax
        if abs(rat) < tol1:  # move by at least tol1
            u = x + tol1 if rat >= 0 else x - tol1
        else:
            u = x + rat
        fu = _clear_at(u, c, mirror, j, geometry)[0]
        if fu > fx:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, w, fv, fw = w, u, fw, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
        else:
            if u >= x:
                a = x
            else:
                b = x
            v, w, x = w, x, u
            fv, fw, fx = fw, fx, fu
    return fx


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
        total += weights[q] * abs(_evaluate(middle + half * nodes[q], c, mirror, j)[2])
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
    cusp = _root(a, b, w_a, w_b, c, mirror, j, geometry, True)
    return _gauss(a, cusp, c, mirror, j, nodes, weights) + _gauss(
        cusp, b, c, mirror, j, nodes, weights
    )


@njit(cache=True)
def _first_hit(
    s0: float,
    d0: float,
    w0: float,
    first: int,
    shared: SharedGrid,
    c: FloatArray,
    mirror: float,
    geometry: Geometry,
    work: Workspace,
) -> tuple[int, float]:
    """:func:`besselnav.hits.first_hit` on ``[s0, grid below s0, s_stop]``: (outcome, root)."""
    grid, _, _, _, _, _, s_stop, depth, _, _ = shared
    d_grid, _, _, w_grid, speed_caps, accelerations, j, stack, bracket = work
    count = grid.shape[0]
    d_stop, w_stop = _clear_at(s_stop, c, mirror, j, geometry)
    # Intervals in travel order: [s0, grid[first]] (g = first - 1), the grid's, [grid[-1], s_stop].
    # A start on a boundary (after a switch) needs fine intervals next to it: the depth-first
    # bisection makes them as fine as the bound needs.
    outcome = CLEAR
    g = first - 1
    while outcome == CLEAR and g < count:
        if g < first:
            lo, d_lo, w_lo = s0, d0, w0
        else:
            lo, d_lo, w_lo = grid[g], d_grid[g], w_grid[g]
        if g + 1 < count:
            hi, d_hi, w_hi = grid[g + 1], d_grid[g + 1], w_grid[g + 1]
        else:
            hi, d_hi, w_hi = s_stop, d_stop, w_stop
        if first <= g < count - 1:
            speed_cap, acceleration = speed_caps[g], accelerations[g]
        else:
            speed_cap, acceleration = _bounds(math.exp(lo), c)
        g += 1
        width = abs(hi - lo)
        speed = min(speed_cap, 0.5 * (abs(w_lo) + abs(w_hi) + width * acceleration))
        if not _entering(d_lo, d_hi, depth) and 0.5 * (d_lo + d_hi - speed * width) > -depth:
            continue  # _scan's first test, inline: most intervals end here
        outcome = _scan(
            lo,
            hi,
            d_lo,
            d_hi,
            w_lo,
            w_hi,
            speed_cap,
            acceleration,
            c,
            mirror,
            depth,
            j,
            stack,
            bracket,
            geometry,
            math.nan,
        )
    # Polish the first bracket's root, then certify the approach to it: a crossing found there
    # is an earlier bracket, whose root comes next.
    for _ in range(8):
        if outcome != HIT:
            return outcome, s_stop
        a, b, d_a, d_b = bracket[0], bracket[1], bracket[2], bracket[3]
        if d_a <= 0.0:
            return FALLBACK, s0  # re-enters at the very start of its segment: rounding noise
        root = _root(a, b, d_a, d_b, c, mirror, j, geometry, False)
        root = _inner_side(root, b, c, mirror, j, geometry)
        if root == s0:
            return FALLBACK, s0
        d_root, w_root = _clear_at(root, c, mirror, j, geometry)
        w_a = _clear_at(a, c, mirror, j, geometry)[1]
        speed_cap, acceleration = _bounds(math.exp(max(a, root)), c)
        outcome = _scan(
            a,
            root,
            d_a,
            d_root,
            w_a,
            w_root,
            speed_cap,
            acceleration,
            c,
            mirror,
            depth,
            j,
            stack,
            bracket,
            geometry,
            root,
        )
        if outcome == HIT and bracket[1] == root:
            return HIT, root
        if outcome == CLEAR:  # cannot happen: the last interval ends inside, at the root
            return FALLBACK, s0
    return FALLBACK, s0


@njit(cache=True)
def _path_length(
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
def _lowest(
    s0: float,
    s_end: float,
    d_start: float,
    first: int,
    last: int,
    shared: SharedGrid,
    c: FloatArray,
    mirror: float,
    geometry: Geometry,
    work: Workspace,
) -> float:
    """:func:`besselnav.hits.lowest_clearance` over ``[s0, grid[first:last], s_end]``: the
    lowest sample (the first among equals), polished between its neighbours."""
    grid = shared[0]
    d_grid, _, _, _, _, _, j, _, _ = work
    count = grid.shape[0]
    d_end = _clear_at(s_end, c, mirror, j, geometry)[0]
    best, where = d_start, -1
    for g in range(first, last):
        if d_grid[g] < best:
            best, where = d_grid[g], g
    if d_end < best:
        best, where = d_end, count
    if not first <= where < last:
        return best
    before = s0 if where == first else grid[where - 1]
    after = s_end if where == last - 1 else grid[where + 1]
    return min(best, _lowest_between(before, grid[where], after, best, c, mirror, j, geometry))


@njit(cache=True)
def _trace_one(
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
    d0, w0 = _clear_at(s0, c, mirror, j, geometry)
    outcome, s_end = CLEAR, s_stop
    if has_regions:
        _clearances(x_grid, y_grid, first, geometry, d_grid)
        outcome, s_end = _first_hit(s0, d0, w0, first, shared, c, mirror, geometry, work)
        if outcome == FALLBACK:
            return FALLBACK, s0, 0.0, 0.0
    last = first  # one past the last grid point travelled
    while last < count and grid[last] > s_end:
        last += 1
    w_end = _clear_at(s_end, c, mirror, j, geometry)[1]
    length = _path_length(s0, s_end, w0, w_end, first, last, shared, c, mirror, geometry, work)
    lowest = math.inf
    if has_regions:
        d_start = clearance(start_x, start_y, geometry)
        lowest = _lowest(s0, s_end, d_start, first, last, shared, c, mirror, geometry, work)
    return outcome, s_end, length, lowest


# -- whole cases: the start fit (eq. 1), segments and switches (eq. 6) ---------------------------

#: The batch engine's statuses: names, and the numbers the kernel returns (their indices).
STATUS_NAMES = ("converged", "stopped", "max_switches", "precision_lost", "singular", "rejected")
CONVERGED, STOPPED, MAX_SWITCHES, PRECISION_LOST, SINGULAR, REJECTED = range(len(STATUS_NAMES))
#: Below this equilibrated condition number a system for ``C`` is certainly regular, above the
#: next certainly singular (the case-by-case engine's limit is 1e13); in between, and wherever
#: the estimate is in doubt, the case goes to the case-by-case engine.
_REGULAR, _SINGULAR = 1e11, 1e15


@njit(cache=True)
def _closed_form(theta: float, terms: int, j: FloatArray, system: FloatArray) -> None:
    """``G(theta)`` into ``system[0:2]`` and ``H(theta) / a`` into ``system[2]`` (eqs. 1, 3)."""
    bessel_orders(theta, terms + 1, j)
    cos, sin = math.cos(theta), math.sin(theta)
    power = theta
    for i in range(1, terms + 1):
        power *= theta  # theta^(i+1)
        along, across = power * j[i], power * j[i + 1]
        system[0, i - 1] = cos * along + sin * across
        system[1, i - 1] = sin * along - cos * across
        system[2, i - 1] = (2 * i + 1) * along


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
def _minimum_norm(
    matrix: FloatArray,
    rhs: FloatArray,
    rows: int,
    out: FloatArray,
    reflectors: FloatArray,
    norms: FloatArray,
    square: FloatArray,
) -> float:
    """:func:`besselnav.switching.minimum_norm_solution` of the first ``rows`` rows: ``C`` into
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
            if not condition < _SINGULAR:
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
def _trace_case(
    x0: float,
    y0: float,
    relative: float,
    shared: SharedGrid,
    geometry: Geometry,
    has_regions: bool,
    limits: tuple[float, float, float, int],
    work: Workspace,
    solver: Solver,
    result: FloatArray,
) -> tuple[int, int, bool]:
    """One case, as :func:`besselnav.engines.hybrid.run_hybrid` runs it: (status, switches,
    fallback); ``result`` gets the final distance, lowest clearance, path length and the
    first switch's goal-frame position."""
    theta_stop, beta, tolerance, max_switches = limits
    depth = shared[7]
    j = work[6]
    system, reflectors, vectors, norms, square = solver
    terms = system.shape[1]
    c, after, rhs = vectors[0, :terms], vectors[1, :terms], vectors[2, :3]
    if abs(relative) <= theta_stop or not clearance(x0, y0, geometry) > 0.0:
        return REJECTED, 0, False
    mirror = -1.0 if relative < 0.0 else 1.0
    s = math.log(abs(relative))
    # Fit in the mirrored problem: G(|theta0|) C = diag(sign, 1) X0 (eq. 1).
    rhs[0], rhs[1] = mirror * x0, y0
    _closed_form(abs(relative), terms, j, system)
    if not _minimum_norm(system, rhs, 2, c, reflectors, norms, square) < _REGULAR:
        return STOPPED, 0, True
    px, py = x0, y0
    switches, lowest, length = 0, math.inf, 0.0
    while True:
        outcome, s_end, piece, low = _trace_one(
            s, c, mirror, px, py, shared, geometry, has_regions, work
        )
        if outcome == FALLBACK:
            return STOPPED, switches, True
        length += piece
        lowest = min(lowest, low)
        ex, ey, w_end = _evaluate(s_end, c, mirror, j)
        result[0], result[1], result[2] = math.hypot(ex, ey), lowest, length
        if outcome == CLEAR:
            return (CONVERGED if result[0] <= tolerance else STOPPED), switches, False
        if switches >= max_switches:
            return MAX_SWITCHES, switches, False
        # A switch here is resolved only to max(1, |beta|) |w| times the root's tolerance in s
        # (hybrid._hit_rounding): beyond depth / 4 it would be noise.
        speed = abs(w_end) * max(1.0, abs(beta))
        if speed * (1e-15 + 8 * _EPS * abs(s_end)) > depth / 4:
            return PRECISION_LOST, switches, False
        # Eq. (6): continuity of G C and u1 multiplied by beta.
        _closed_form(math.exp(s_end), terms, j, system)
        for r in range(3):
            total = 0.0
            for i in range(terms):
                total += system[r, i] * c[i]
            rhs[r] = total
        rhs[2] *= beta
        condition = _minimum_norm(system, rhs, 3, after, reflectors, norms, square)
        if not condition < _REGULAR:
            if condition < _SINGULAR:
                return STOPPED, switches, True
            return SINGULAR, switches, False
        # Rounding to expect in X = G C where the next segment starts (hybrid._position_rounding).
        rounding = 0.0
        for r in range(2):
            total = 0.0
            for i in range(terms):
                total += abs(system[r, i]) * abs(after[i])
            rounding = max(rounding, 8 * _EPS * total)
        if rounding > depth / 4:
            return PRECISION_LOST, switches, False
        if switches == 0:
            result[3], result[4] = ex, ey
        switches += 1
        c[:] = after
        s, px, py = s_end, ex, ey


@njit(parallel=True, cache=True)
def trace_cases(
    start: FloatArray,
    relative: FloatArray,
    shared: SharedGrid,
    geometry: Geometry,
    has_regions: bool,
    limits: tuple[float, float, float, int],
    terms: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_], FloatArray]:
    """Every case from goal-frame ``start[k]`` with relative heading ``relative[k]``.

    ``limits`` is ``(theta_stop, beta, goal tolerance, max_switches)``.  Returns status,
    switches, fallback (the case must be run by the case-by-case engine) and ``(K, 5)`` rows of
    final distance, lowest clearance, path length and the first switch's goal-frame x, y (NaN
    where there is none).  Cases run in parallel, independent of each other.
    """
    count = start.shape[0]
    points = shared[0].shape[0]
    status = np.empty(count, dtype=np.int64)
    switches = np.empty(count, dtype=np.int64)
    fallback = np.zeros(count, dtype=np.bool_)
    results = np.full((count, 5), np.nan)
    blocks = (count + _BLOCK - 1) // _BLOCK
    for block in prange(blocks):  # scratch allocated once per block of cases, not per case
        work = (
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(terms + 2),
            np.empty((_MAX_LEVELS + 2, 6)),
            np.empty(4),
        )
        solver = (
            np.empty((3, terms)),
            np.empty((terms, 3)),
            np.empty((3, terms + 3)),
            np.empty((2, terms + 3)),
            np.empty((3, 3)),
        )
        for k in range(block * _BLOCK, min(count, (block + 1) * _BLOCK)):
            status[k], switches[k], fallback[k] = _trace_case(
                start[k, 0],
                start[k, 1],
                relative[k],
                shared,
                geometry,
                has_regions,
                limits,
                work,
                solver,
                results[k],
            )
    return status, switches, fallback, results
