"""Certified detection of the first boundary hit along a path.

A path can dip into a region and leave it again between two samples, or inside one integrator
step (scipy's ``solve_ivp`` documents that such events are missed).  Sampling alone can therefore
never prove that a hit was not missed.  What can is a bound on how fast the clearance can change.

The clearance ``d(p)`` (signed distance to the nearest region boundary) is 1-Lipschitz in the
position, so ``|dd/dp| <= |dX/dp| <= L`` on an interval where the path's speed is bounded by
``L``.  On an interval ``[p_a, p_b]`` of length ``h`` this gives

    min d  >=  (d(p_a) + d(p_b) - L h) / 2,

and if that lower bound exceeds ``-depth`` no hit deeper than ``depth`` can hide in the interval.
Intervals that cannot be cleared this way are bisected until they are (the bound tightens
linearly with ``h``) or until they contain a sign change.  Only intervals before the first sign
change matter, so everything after it is discarded.  The root of the first sign change is polished
with Brent's method, and the stretch leading to it is certified in the same way, so that no other
crossing deeper than ``depth`` can precede it.  The search therefore cannot miss a hit deeper
than ``depth``, as long as ``L`` is a true bound: the bases provide one
(:meth:`besselnav.core.basis.Basis.slope_bound`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .basis import FloatArray
from .rules import MAX_LEVELS, MAX_PIECES, ROOT_RTOL, ROOT_XTOL, certified, entering

#: ``clearance(p)``: smallest signed clearance over all regions at parameters ``p`` (1-D array).
ClearanceFunction = Callable[[FloatArray], FloatArray]
#: ``speed_bound(p_a, p_b)``: upper bounds of ``|dX/dp|`` over each interval (vectorised).
SpeedBound = Callable[[FloatArray, FloatArray], FloatArray]

_FIRST_STRETCH = 16  # grid points searched before the rest of a long grid


#: Why a speed bound beyond floating point (an overflowed ``C``) ends the search.
_UNBOUNDED = (
    "hit detection cannot resolve the path: its speed bound is beyond floating point "
    "(inf or nan), so no stretch of it can be certified"
)


class ResolutionError(RuntimeError):
    """The path moves farther than the depth tolerance within one floating-point step of its
    parameter, so hits can no longer be resolved (coefficients grown huge after many switches)."""


@dataclass(frozen=True, slots=True)
class Hit:
    """The first entry into a region: where along the path (``parameter``) it happens."""

    parameter: float


def first_hit(
    clearance: ClearanceFunction,
    speed_bound: SpeedBound,
    grid: FloatArray,
    depth: float,
    root_tolerance: float = ROOT_XTOL,
) -> Hit | None:
    """First parameter, in the order of ``grid``, where the clearance falls to zero.

    Parameters
    ----------
    clearance, speed_bound
        See :data:`ClearanceFunction` and :data:`SpeedBound`.
    grid : ndarray, shape (n,)
        Monotone parameters in travel order (increasing or decreasing), ``n >= 2``; the first is
        the start of the path.  Its spacing only affects cost, not correctness.
    depth : float
        Hits shallower than this (m) may be missed; deeper ones are not.
    root_tolerance : float
        Absolute tolerance of the root in the parameter.

    Returns
    -------
    Hit or None
        None when the clearance provably stays above ``-depth`` over the whole grid.

    Raises
    ------
    ResolutionError
        When the parameter's floating-point resolution is too coarse to certify the path, or
        its speed bound is beyond floating point (inf or nan).

    Notes
    -----
    Certifying the stretch just before a root, or just after a start on a boundary (as after
    every switch), needs intervals of width ``~ depth / L`` there.  Bisection would reach them one
    level at a time; instead such stretches get geometrically shrinking intervals in one go, so
    the common case is decided by two vectorised evaluations and one root polish.
    """
    grid = np.asarray(grid, dtype=np.float64)
    # A path that hits often does so soon (as right after a switch): search the first stretch of
    # the grid on its own, and the rest only if that stretch is certified clear.
    if len(grid) > 2 * _FIRST_STRETCH:
        found = _search(clearance, speed_bound, grid[: _FIRST_STRETCH + 1], depth, root_tolerance)
        if found is not None:
            return found
        return _search(
            clearance, speed_bound, grid[_FIRST_STRETCH:], depth, root_tolerance, close_in=False
        )
    return _search(clearance, speed_bound, grid, depth, root_tolerance)


def _search(
    clearance: ClearanceFunction,
    speed_bound: SpeedBound,
    grid: FloatArray,
    depth: float,
    root_tolerance: float,
    close_in: bool = True,
) -> Hit | None:
    """:func:`first_hit` on ``grid``; ``close_in``: ``grid[0]`` starts the path (it may lie on a
    boundary, and it is closed in on geometrically)."""
    increasing = grid[-1] > grid[0]
    if close_in:  # closing in on the start from the second grid point, listed in travel order
        pieces = _pieces(speed_bound, float(grid[0]), float(grid[1]), depth)
        grid = np.concatenate([[grid[0]], _towards(grid[1], grid[0], pieces)[::-1], grid[1:]])
    values = clearance(grid)
    lo, hi = grid[:-1], grid[1:]
    d_lo, d_hi = values[:-1], values[1:]
    root: float | None = None  # polished root of the first bracket, once it is known

    def slack_of(a: FloatArray, b: FloatArray) -> FloatArray:
        """How far the clearance can fall below the chord on each interval (times two)."""
        slack = np.asarray(speed_bound(a, b) * np.abs(b - a))
        if not np.all(np.isfinite(slack)):  # no interval could ever be certified
            raise ResolutionError(_UNBOUNDED)
        return slack

    slack = slack_of(lo, hi)  # kept per interval: only new intervals need their bound
    for _ in range(MAX_LEVELS):
        hits = entering(d_lo, d_hi, depth)
        first = int(np.argmax(hits)) if hits.any() else len(lo)
        uncertain = ~hits & ~certified(d_lo, d_hi, slack, depth)
        uncertain[first:] = False
        if first < len(lo) and root is None and d_lo[first] > 0.0:
            a, b = float(lo[first]), float(hi[first])
            root, d_root = _polish(clearance, a, b, root_tolerance)
            # Certify the approach to the root: no earlier crossing may hide inside [a, root].
            approach = _towards(a, root, _pieces(speed_bound, a, root, depth))
            if approach.size:
                points = np.concatenate([[a], approach, [root]])
                d_points = clearance(points)
                # The root's clearance is within rounding of 0, and an evaluation of it within
                # a longer array can round to the other side: keep the polished value, which
                # closes the bracket.
                d_points[-1] = d_root
                lo = np.concatenate([lo[:first], points[:-1]])
                hi = np.concatenate([hi[:first], points[1:]])
                d_lo = np.concatenate([d_lo[:first], d_points[:-1]])
                d_hi = np.concatenate([d_hi[:first], d_points[1:]])  # d(root) <= 0: the bracket
                slack = np.concatenate([slack[:first], slack_of(points[:-1], points[1:])])
                continue
        if not uncertain.any():
            break
        split = uncertain
        keep = np.zeros(len(lo), dtype=bool)
        keep[~uncertain] = np.arange(len(lo))[~uncertain] <= first
        middle = 0.5 * (lo[split] + hi[split])
        if np.any((middle == lo[split]) | (middle == hi[split])):
            raise ResolutionError(
                "hit detection cannot resolve the path: it moves more than the depth tolerance "
                "within one floating-point step"
            )
        d_middle = clearance(middle)
        slack = np.concatenate(
            [slack[keep], slack_of(lo[split], middle), slack_of(middle, hi[split])]
        )
        lo = np.concatenate([lo[keep], lo[split], middle])
        hi = np.concatenate([hi[keep], middle, hi[split]])
        d_lo, d_hi = (
            np.concatenate([d_lo[keep], d_lo[split], d_middle]),
            np.concatenate([d_hi[keep], d_middle, d_hi[split]]),
        )
        order = np.argsort(lo if increasing else -lo, kind="stable")
        lo, hi, d_lo, d_hi = lo[order], hi[order], d_lo[order], d_hi[order]
        slack = slack[order]
        new_entering = entering(d_lo, d_hi, depth)
        if root is not None and new_entering.any():
            # A bisection found a sign change that ends before the polished root (the bracket
            # that ends at the root itself is no such thing): that root is not first.
            earlier = hi[int(np.argmax(new_entering))]
            if (earlier < root) if increasing else (earlier > root):
                root = None
    else:  # pragma: no cover - needs a speed bound that does not shrink with the interval
        raise RuntimeError("hit detection did not settle: is the speed bound finite?")

    hits = entering(d_lo, d_hi, depth)
    if not hits.any():
        return None
    first = int(np.argmax(hits))
    if d_lo[first] <= 0.0:
        # Every interval before this one is certified, so the path has stayed on the boundary
        # since its start.  A segment starts where the last one switched and must leave the
        # boundary: a path that sinks in at once is rounding noise, not motion.
        raise ResolutionError("the path re-enters the region at the very start of its segment")
    if root is not None and float(hi[first]) == root:
        found = root
    else:
        found = _polish(clearance, float(lo[first]), float(hi[first]), root_tolerance)[0]
    if close_in and found == grid[0]:
        raise ResolutionError("the path re-enters the region at the very start of its segment")
    return Hit(found)


def _pieces(speed_bound: SpeedBound, start: float, end: float, depth: float) -> int:
    """How many halvings bring an interval down to where its speed bound certifies it.

    Closer than ``depth / L`` no certificate needs a point; rounding noise lives there.
    """
    reach = float(speed_bound(np.array([start]), np.array([end]))[0]) * abs(end - start)
    if not math.isfinite(reach):
        raise ResolutionError(_UNBOUNDED)
    return int(np.clip(math.ceil(math.log2(max(reach / depth, 1.0))) + 1, 1, MAX_PIECES))


def _towards(start: float, end: float, pieces: int) -> FloatArray:
    """Points between ``start`` and ``end`` closing in on ``end`` geometrically (excluding both).

    ``end + (start - end) 2^-k`` for k = 1..pieces, in that order (from ``start`` towards
    ``end``), stopping where floating point runs out.
    """
    gaps = (start - end) * np.exp2(-np.arange(1, pieces + 1))
    points = end + gaps
    return np.asarray(points[(points != end) & (points != start)], dtype=np.float64)


def _polish(
    clearance: ClearanceFunction, a: float, b: float, tolerance: float
) -> tuple[float, float]:
    """The root of the clearance in ``[a, b]`` (``d(a) > 0 >= d(b)``), on its inner side, and the
    clearance there (``<= 0``).

    Brent's method gives the root to ``tolerance``; the point returned is then moved, by at most a
    few tolerances, to where the clearance is ``<= 0``, so that it closes a bracket.  An end
    whose clearance rounds to the other side when evaluated alone is returned as the root.
    """

    def scalar_clearance(p: float) -> float:
        return float(clearance(np.array([p]))[0])

    # The bracket's values came from an evaluation of many points; one point evaluated alone
    # can round to the other side of 0 (vectorised and scalar paths of the special functions
    # differ in the last bits).  Such an end is the root, to rounding.
    d_a, d_b = scalar_clearance(a), scalar_clearance(b)
    if d_b > 0.0:
        return b, 0.0
    if d_a <= 0.0:
        return a, d_a
    root = float(brentq(scalar_clearance, a, b, xtol=tolerance, rtol=ROOT_RTOL))
    step = math.copysign(max(tolerance, 2 * ROOT_RTOL * abs(root)), b - a)
    for k in range(12):
        value = scalar_clearance(root)
        if value <= 0.0 or root == b:
            return root, min(value, 0.0) if root == b else value
        root = min(root + step * 2.0**k, b) if b > a else max(root + step * 2.0**k, b)
    return b, min(scalar_clearance(b), 0.0)


def lowest_clearance(
    clearance: ClearanceFunction,
    grid: FloatArray,
    speed_bound: SpeedBound | None = None,
    floor: float = -math.inf,
    tolerance: float = 0.0,
) -> float:
    """Minimum of the clearance over the grid's span: the lowest sample, or a lower minimum
    between samples found by polishing every sampled valley that could hold one.

    A sample no neighbour of which is lower, and at least one higher (beyond an end of the grid
    counts as higher), is the bottom of a sampled valley; a flat bottom has two, its ends.  Each
    bottom is polished by Brent's minimisation from the bracket of it and its two neighbours (a
    bounded search between them where ties leave no strict bracket); an end of the grid, which
    has one neighbour, by a bounded search of the interval next to it.  The least value found is
    returned, so a minimum between samples is found wherever the samples fall towards it from
    both sides (or from an end's neighbour towards the end), to Brent's tolerance (``1.48e-8``
    relative in the parameter; an error ``dp`` there costs ``d'' dp^2 / 2``).  A dip narrower
    than the spacing, where the samples keep falling or rising past it, cannot be seen in them
    and may be missed.

    Parameters
    ----------
    clearance : ClearanceFunction
        See :data:`ClearanceFunction`.
    grid : ndarray, shape (n,)
        Monotone parameters, ``n >= 1``.
    speed_bound : SpeedBound, optional
        A true bound of ``|dX/dp|`` (see :func:`first_hit`): a valley whose intervals cannot fall
        more than ``tolerance`` below the lowest sample (``min d >= (d_a + d_b - L h) / 2``) is
        not polished, which saves its cost.  Without it every valley is polished.
    floor, tolerance : float
        A value the clearance is known to stay above over the span (the hit search certifies
        ``-depth`` up to the first hit), and how far above the true minimum the result may lie:
        when the lowest sample is within ``tolerance`` of ``floor`` no polish could improve on
        it by more, and none is run.  The defaults polish always.
    """
    grid = np.asarray(grid, dtype=np.float64)
    values = clearance(grid)
    best = float(np.min(values))
    if len(grid) < 2 or best - floor <= tolerance:
        return best
    last = len(grid) - 1
    padded = np.concatenate([[np.inf], values, [np.inf]])
    before, after = padded[:-2], padded[2:]
    bottoms = (before >= values) & (after >= values) & ((before > values) | (after > values))
    candidates = np.flatnonzero(bottoms)
    if speed_bound is not None and candidates.size:
        # The two intervals next to each bottom (at an end of the grid, its one interval twice).
        sides = np.concatenate([np.maximum(candidates - 1, 0), np.minimum(candidates, last - 1)])
        lo, hi = grid[sides], grid[sides + 1]
        reach = np.abs(hi - lo) * speed_bound(lo, hi)
        lowest = 0.5 * (values[sides] + values[sides + 1] - reach)
        could_beat = np.minimum(*np.split(lowest, 2)) < best - tolerance
        candidates = candidates[could_beat]

    def scalar(p: float) -> float:
        return float(clearance(np.array([p]))[0])

    for k in candidates:
        if 0 < k < last:
            found = _bracketed_minimum(
                scalar, float(grid[k - 1]), float(grid[k]), float(grid[k + 1])
            )
        else:
            found = _bounded_minimum(scalar, float(grid[k]), float(grid[1 if k == 0 else last - 1]))
        best = min(best, found)
    return best


def _bracketed_minimum(scalar: Callable[[float], float], a: float, b: float, c: float) -> float:
    """Least value Brent's minimisation finds from the bracket ``(a, b, c)`` (``d(b)`` no higher
    than either end), or a bounded search of the interval between ``a`` and ``c`` where the
    bracket is not strict."""
    try:
        # scipy evaluates the three points again, one at a time; at rounding level a value can
        # then differ from the vectorised one and the bracket fail its check.
        return float(minimize_scalar(scalar, bracket=(a, b, c)).fun)
    except ValueError:  # no strict bracket (a tie): search the interval instead
        return _bounded_minimum(scalar, a, c)


def _bounded_minimum(scalar: Callable[[float], float], a: float, b: float) -> float:
    """Least value a bounded search of the interval between ``a`` and ``b`` finds (its ends,
    samples already, are not evaluated)."""
    lo, hi = min(a, b), max(a, b)
    found = minimize_scalar(
        scalar, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * max(1.0, abs(hi))}
    )
    return float(found.fun)
