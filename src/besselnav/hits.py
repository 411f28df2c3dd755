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
change matter, so everything after it is discarded.  The first bracket is bisected until it is
short enough that no other crossing deeper than ``depth`` can precede its root, and the root is then
polished with Brent's method.  The search therefore cannot miss a hit deeper than ``depth``, as long
as ``L`` is a true bound: the bases provide one (:meth:`besselnav.basis.Basis.slope_bound`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .basis import FloatArray

#: ``clearance(p)``: smallest signed clearance over all regions at parameters ``p`` (1-D array).
ClearanceFunction = Callable[[FloatArray], FloatArray]
#: ``speed_bound(p_a, p_b)``: upper bounds of ``|dX/dp|`` over each interval (vectorised).
SpeedBound = Callable[[FloatArray, FloatArray], FloatArray]

_MAX_LEVELS = 200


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
    root_tolerance: float = 1e-15,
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
    """
    grid = np.asarray(grid, dtype=np.float64)
    values = clearance(grid)
    lo, hi = grid[:-1], grid[1:]
    d_lo, d_hi = values[:-1], values[1:]
    increasing = grid[-1] > grid[0]

    for _ in range(_MAX_LEVELS):
        slack = speed_bound(lo, hi) * np.abs(hi - lo)
        # An interval holds a hit when it ends on or inside a boundary, having started outside,
        # or when it ends deeper than `depth` (possible only where the path starts on a boundary).
        entering = (d_hi <= 0.0) & ((d_lo > 0.0) | (d_hi <= -depth))
        first = int(np.argmax(entering)) if entering.any() else len(lo)
        # A bracket is final once no other crossing deeper than `depth` fits inside it.
        bracket_open = first < len(lo) and slack[first] > 2.0 * depth
        uncertain = ~entering & (0.5 * (d_lo + d_hi - slack) <= -depth)
        uncertain[first:] = False
        if not uncertain.any() and not bracket_open:
            break
        split = uncertain
        if bracket_open:
            split[first] = True
        keep = np.zeros(len(lo), dtype=bool)
        if first < len(lo) and not bracket_open:
            keep[first] = True
        middle = 0.5 * (lo[split] + hi[split])
        if np.any((middle == lo[split]) | (middle == hi[split])):
            raise ResolutionError(
                "hit detection cannot resolve the path: it moves more than the depth tolerance "
                "within one floating-point step"
            )
        d_middle = clearance(middle)
        lo = np.concatenate([lo[keep], lo[split], middle])
        hi = np.concatenate([hi[keep], middle, hi[split]])
        d_lo, d_hi = (
            np.concatenate([d_lo[keep], d_lo[split], d_middle]),
            np.concatenate([d_hi[keep], d_middle, d_hi[split]]),
        )
        order = np.argsort(lo if increasing else -lo, kind="stable")
        lo, hi, d_lo, d_hi = lo[order], hi[order], d_lo[order], d_hi[order]
    else:  # pragma: no cover - needs a speed bound that does not shrink with the interval
        raise RuntimeError("hit detection did not settle: is the speed bound finite?")

    entering = (d_hi <= 0.0) & ((d_lo > 0.0) | (d_hi <= -depth))
    if not entering.any():
        return None
    first = int(np.argmax(entering))
    a, b = float(lo[first]), float(hi[first])
    if d_lo[first] <= 0.0:
        root = a
    else:

        def scalar_clearance(p: float) -> float:
            return float(clearance(np.array([p]))[0])

        root = brentq(scalar_clearance, a, b, xtol=root_tolerance, rtol=4 * np.finfo(float).eps)
    if root == grid[0]:
        # A segment starts where the last one switched, and leaves the boundary: a path that
        # re-enters at once is rounding noise, not motion.
        raise ResolutionError("the path re-enters the region at the very start of its segment")
    return Hit(float(root))


def lowest_clearance(clearance: ClearanceFunction, grid: FloatArray) -> float:
    """Minimum of the clearance over the grid's span, polished around the lowest sample.

    The polish is a bounded scalar minimisation between the neighbours of the lowest sample,
    so a minimum between two samples is found rather than the lower of the two.
    """
    grid = np.asarray(grid, dtype=np.float64)
    values = clearance(grid)
    k = int(np.argmin(values))
    best = float(values[k])
    if 0 < k < len(grid) - 1:
        lo, hi = sorted((float(grid[k - 1]), float(grid[k + 1])))
        found = minimize_scalar(
            lambda p: float(clearance(np.array([p]))[0]),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12 * max(1.0, abs(hi))},
        )
        best = min(best, float(found.fun))
    return best
