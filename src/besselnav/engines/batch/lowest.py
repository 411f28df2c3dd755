"""Compiled twin of :func:`besselnav.core.hits.lowest_clearance` for the batch kernel: the lowest
clearance of a segment, every sampled valley that could hold a lower value polished.

Split from :mod:`besselnav.engines.batch.hits` (the first-hit search and the root polish) so that
each file holds one job; the two share the bounds of :mod:`besselnav.engines.batch.basis` and the
clearance of :mod:`besselnav.engines.batch.obstacles`.  Minima are polished by Brent's minimisation,
as scipy's ``minimize_scalar`` runs it for the numpy twin.
"""

from __future__ import annotations

import math

from numba import njit

from ...core.basis import FloatArray
from .basis import speed_bounds
from .layout import Geometry, SharedGrid, Workspace
from .obstacles import clear_at


@njit(cache=True)
def lowest_between(
    x_a: float,
    x_b: float,
    x_c: float,
    f_b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
) -> float:
    """Least clearance near the sample ``x_b`` (value ``f_b``) between its neighbours ``x_a``
    and ``x_c``: Brent's minimisation from that bracket, as scipy's
    ``minimize_scalar(method="brent", bracket=...)`` runs it for
    :func:`besselnav.core.hits.lowest_clearance` (relative tolerance 1.48e-8 in ``s``)."""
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
        fu = clear_at(u, c, mirror, j, geometry)[0]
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
def lowest_within(
    x_1: float, x_2: float, c: FloatArray, mirror: float, j: FloatArray, geometry: Geometry
) -> float:
    """Least clearance a bounded search of the interval between ``x_1`` and ``x_2`` finds (its
    ends not evaluated), as scipy's ``minimize_scalar(method="bounded")`` runs it for
    :func:`besselnav.core.hits.lowest_clearance` (``xatol = 1e-12 max(1, |upper bound|)``)."""
    sqrt_eps, golden_mean = math.sqrt(2.2e-16), 0.5 * (3.0 - math.sqrt(5.0))
    a, b = (x_1, x_2) if x_1 < x_2 else (x_2, x_1)
    xatol = 1e-12 * max(1.0, abs(b))
    fulc = a + golden_mean * (b - a)
    nfc = xf = x = fulc
    rat = e = 0.0
    fx = clear_at(x, c, mirror, j, geometry)[0]
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    for _ in range(499):  # scipy's limit of 500 evaluations
        if not abs(xf - xm) > tol2 - 0.5 * (b - a):
            break
        golden = True
        if abs(e) > tol1:  # a parabolic step, if it is acceptable
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r, e = e, rat
            if abs(p) < abs(0.5 * q * r) and p > q * (a - xf) and p < q * (b - xf):
                rat = p / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 if xm - xf >= 0.0 else -tol1
            else:
                golden = True
        if golden:
            e = (a - xf) if xf >= xm else (b - xf)
            rat = golden_mean * e
        x = xf + (max(abs(rat), tol1) if rat >= 0.0 else -max(abs(rat), tol1))
        fu = clear_at(x, c, mirror, j, geometry)[0]
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
    return fx


@njit(inline="always")
def _sample(
    i: int,
    first: int,
    last: int,
    s0: float,
    s_end: float,
    ends: tuple[float, float, float, float],
    grid: FloatArray,
    d_grid: FloatArray,
    w_grid: FloatArray,
) -> tuple[float, float, float]:
    """``(s, d, w)`` of point ``i`` of ``[s0, grid[first:last], s_end]``, numbered ``first - 1``
    to ``last``; ``ends`` holds ``d`` and ``w`` at ``s0`` and at ``s_end``."""
    if i < first:
        return s0, ends[0], ends[1]
    if i >= last:
        return s_end, ends[2], ends[3]
    return float(grid[i]), float(d_grid[i]), float(w_grid[i])


@njit(inline="always")
def _grid_interval_low(
    g: int,
    grid: FloatArray,
    d_grid: FloatArray,
    w_grid: FloatArray,
    speed_caps: FloatArray,
    accelerations: FloatArray,
) -> float:
    """How low the clearance can fall on the grid's interval ``[grid[g], grid[g + 1]]``, by the
    hit search's bound ``(d_a + d_b - L h) / 2``."""
    width = abs(grid[g + 1] - grid[g])
    speed = min(
        speed_caps[g], 0.5 * (abs(w_grid[g]) + abs(w_grid[g + 1]) + width * accelerations[g])
    )
    return float(0.5 * (d_grid[g] + d_grid[g + 1] - speed * width))


@njit(inline="always")
def _lowest_possible(
    i: int,
    first: int,
    last: int,
    s0: float,
    s_end: float,
    ends: tuple[float, float, float, float],
    shared: SharedGrid,
    c: FloatArray,
    work: Workspace,
) -> float:
    """How low the clearance can fall between points ``i`` and ``i + 1`` of
    ``[s0, grid[first:last], s_end]``, by the hit search's bound ``(d_a + d_b - L h) / 2``."""
    grid = shared[0]
    d_grid, _, _, w_grid, speed_caps, accelerations, _, _, _ = work
    if first <= i < last - 1:
        return _grid_interval_low(i, grid, d_grid, w_grid, speed_caps, accelerations)
    s_a, d_a, w_a = _sample(i, first, last, s0, s_end, ends, grid, d_grid, w_grid)
    s_b, d_b, w_b = _sample(i + 1, first, last, s0, s_end, ends, grid, d_grid, w_grid)
    speed_cap, acceleration = speed_bounds(math.exp(max(s_a, s_b)), c)
    width = abs(s_b - s_a)
    speed = min(speed_cap, 0.5 * (abs(w_a) + abs(w_b) + width * acceleration))
    return 0.5 * (d_a + d_b - speed * width)


@njit(cache=True)
def lowest_clearance(
    s0: float,
    s_end: float,
    d_start: float,
    w_start: float,
    first: int,
    last: int,
    shared: SharedGrid,
    c: FloatArray,
    mirror: float,
    geometry: Geometry,
    work: Workspace,
) -> float:
    """:func:`besselnav.core.hits.lowest_clearance` over ``[s0, grid[first:last], s_end]`` (``d``
    and ``w`` at ``s0`` given), with the speed bound, the floor ``-depth`` and the tolerance
    ``depth`` the analytic engine gives it: every bottom of a sampled valley that could hold a
    lower value polished by Brent's minimisation (an end of the grid by a bounded search of its
    interval), unless the lowest sample is within the tolerance of the floor.

    Three differences from the numpy twin: a bracket is checked and started on the grid's values
    (scipy evaluates its three points again, one at a time), and Brent's minimisation runs from a
    bracket that ties leave not strict (where the twin searches the interval bounded instead;
    both search the same interval), both at rounding level or in ties; and the valleys are pruned
    by this kernel's own speed bounds (its tables' caps and accelerations, where the twin takes
    the hit search's ``speed_bound``), so one engine may polish a valley the other skips, and
    the two results may then differ by up to the tolerance ``depth``."""
    grid, depth = shared[0], shared[7]
    d_grid, _, _, w_grid, speed_caps, accelerations, _, _, _ = work
    d_end, w_end = clear_at(s_end, c, mirror, work[6], geometry)
    best = min(d_start, d_end)
    for g in range(first, last):
        best = min(best, d_grid[g])
    if best - -depth <= depth:
        return best
    ends = (d_start, w_start, d_end, w_end)
    beat = best - depth  # what a polish must find to matter
    # Points first - 1 (the start) to last (the end): the bottoms of the sampled valleys.
    before, here = math.inf, d_start
    for i in range(first - 1, last + 1):
        if i + 1 < last:
            after = d_grid[i + 1]
        else:
            after = d_end if i + 1 == last else math.inf
        if before >= here and after >= here and (before > here or after > here):
            # Between grid points the bound is cheap: most bottoms end here (_polish_bottom
            # applies the same test to every bottom).
            if first < i < last - 1 and not (
                _grid_interval_low(i - 1, grid, d_grid, w_grid, speed_caps, accelerations) < beat
                or _grid_interval_low(i, grid, d_grid, w_grid, speed_caps, accelerations) < beat
            ):
                before, here = here, after
                continue
            found = _polish_bottom(
                i, first, last, s0, s_end, ends, beat, shared, c, mirror, geometry, work
            )
            best = min(best, found)
        before, here = here, after
    return best


@njit(cache=True)
def _polish_bottom(
    i: int,
    first: int,
    last: int,
    s0: float,
    s_end: float,
    ends: tuple[float, float, float, float],
    beat: float,
    shared: SharedGrid,
    c: FloatArray,
    mirror: float,
    geometry: Geometry,
    work: Workspace,
) -> float:
    """Least clearance near the bottom ``i`` of a sampled valley (numbered as in
    :func:`_sample`), or infinity where no value below ``beat`` can lie next to it."""
    grid = shared[0]
    d_grid, w_grid, j = work[0], work[3], work[6]
    low = min(
        _lowest_possible(max(i - 1, first - 1), first, last, s0, s_end, ends, shared, c, work),
        _lowest_possible(min(i, last - 1), first, last, s0, s_end, ends, shared, c, work),
    )
    if not low < beat:
        return math.inf  # no value lower than the lowest sample by the tolerance fits next to it
    s_i, d_i, _ = _sample(i, first, last, s0, s_end, ends, grid, d_grid, w_grid)
    s_before = _sample(i - 1, first, last, s0, s_end, ends, grid, d_grid, w_grid)[0]
    s_after = _sample(i + 1, first, last, s0, s_end, ends, grid, d_grid, w_grid)[0]
    if first <= i < last:
        return lowest_between(s_before, s_i, s_after, d_i, c, mirror, j, geometry)
    return lowest_within(s_i, s_after if i < first else s_before, c, mirror, j, geometry)
