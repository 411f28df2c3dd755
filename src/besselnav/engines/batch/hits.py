"""Compiled twin of :mod:`besselnav.core.hits` for the batch kernel: the certified first-hit search
and the root polish (the lowest clearance is :mod:`.lowest`).

The certified hit search is :mod:`besselnav.core.hits`'s argument with a tighter bound: along the
path ``dX/ds = w(s) [cos theta, sin theta]`` with ``w = (H/a)(theta) C``, so ``|dX/ds| = |w|``, and
on an interval of width ``h`` ``max |w| <= (|w(a)| + |w(b)| + h max|w'|) / 2``, where ``max |w'|``
comes from ``|J_n(x)| <= min(1, |x/2|^n / n!)``; the smaller of that and the term-by-term bound is
used. Uncertain intervals are bisected depth first in travel order, so the first entering interval
found is the first hit.  Roots are polished by Brent's method and minima by Brent's minimisation, as
scipy's ``brentq`` and ``minimize_scalar`` run them for the numpy twin.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from numba import njit

from ..._moved import moved
from ...core import rules
from ...core.basis import FloatArray
from ...core.rules import CUSP_XTOL, ROOT_RTOL, ROOT_XTOL
from .basis import speed_bounds
from .layout import Geometry, SharedGrid, Workspace
from .obstacles import clear_at

#: Outcome flags of a search (and of one segment).
CLEAR, HIT, FALLBACK = 0, 1, 2

# The rules of rules.py, compiled from the same source as the numpy search uses.
entering = njit(inline="always")(rules.entering)
certified = njit(inline="always")(rules.certified)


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
        clear = certified(d_lo, d_hi, speed * width, depth)
        if entering(d_lo, d_hi, depth) and (hi != root or clear):
            bracket[0], bracket[1], bracket[2], bracket[3] = lo, hi, d_lo, d_hi
            return HIT
        if clear:
            continue  # no hit deeper than `depth` fits in this interval
        middle = 0.5 * (lo + hi)
        if middle == lo or middle == hi or top + 2 >= stack.shape[0]:
            return FALLBACK
        d_mid, w_mid = clear_at(middle, c, mirror, j, geometry)
        top += 1  # the later half below, the earlier one on top: depth first in travel order
        stack[top, 0], stack[top, 1], stack[top, 2] = middle, hi, d_mid
        stack[top, 3], stack[top, 4], stack[top, 5] = d_hi, w_mid, w_hi
        top += 1
        stack[top, 0], stack[top, 1], stack[top, 2] = lo, middle, d_lo
        stack[top, 3], stack[top, 4], stack[top, 5] = d_mid, w_lo, w_mid
    return CLEAR


@njit(cache=True)
def brent_root(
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
    xtol = CUSP_XTOL if speed_root else ROOT_XTOL
    rtol = ROOT_RTOL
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
        d, w = clear_at(x_cur, c, mirror, j, geometry)
        f_cur = w if speed_root else d
    return x_cur


@njit(cache=True)
def inner_side(
    root: float,
    b: float,
    c: FloatArray,
    mirror: float,
    j: FloatArray,
    geometry: Geometry,
) -> float:
    """Move a root by a few tolerances towards ``b`` until the clearance there is ``<= 0``, so
    that it closes a bracket (as :func:`besselnav.core.hits._polish`)."""
    step = math.copysign(max(ROOT_XTOL, 2 * ROOT_RTOL * abs(root)), b - root)
    for k in range(12):
        if clear_at(root, c, mirror, j, geometry)[0] <= 0.0 or root == b:
            return root
        root = min(root + step * 2.0**k, b) if b > root else max(root + step * 2.0**k, b)
    return b


@njit(cache=True)
def first_hit(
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
    """:func:`besselnav.core.hits.first_hit` on ``[s0, grid below s0, s_stop]``: (outcome, root)."""
    grid, _, _, _, _, _, s_stop, depth, _, _ = shared
    d_grid, _, _, w_grid, speed_caps, accelerations, j, stack, bracket = work
    count = grid.shape[0]
    d_stop, w_stop = clear_at(s_stop, c, mirror, j, geometry)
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
            speed_cap, acceleration = speed_bounds(math.exp(lo), c)
        g += 1
        width = abs(hi - lo)
        speed = min(speed_cap, 0.5 * (abs(w_lo) + abs(w_hi) + width * acceleration))
        if not entering(d_lo, d_hi, depth) and certified(d_lo, d_hi, speed * width, depth):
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
        # bool(...): one compiled specialisation for both flags (see analytic._panel).
        root = brent_root(a, b, d_a, d_b, c, mirror, j, geometry, bool(False))  # noqa: UP018
        root = inner_side(root, b, c, mirror, j, geometry)
        if root == s0:
            return FALLBACK, s0
        d_root, w_root = clear_at(root, c, mirror, j, geometry)
        w_a = clear_at(a, c, mirror, j, geometry)[1]
        speed_cap, acceleration = speed_bounds(math.exp(max(a, root)), c)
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


if not TYPE_CHECKING:  # the lowest-clearance searches have a module of their own
    __getattr__ = moved(
        __name__,
        {
            name: "besselnav.engines.batch.lowest"
            for name in ("lowest_between", "lowest_within", "lowest_clearance")
        },
    )
