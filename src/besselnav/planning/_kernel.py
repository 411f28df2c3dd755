"""The compiled screening loop behind :func:`besselnav.planning.segment.evaluate` (its numpy
twin: :func:`besselnav.planning.segment.evaluate_numpy`, which ``tests/test_planned.py``
compares it with).

One candidate at a time: its path ``X = G C`` on the screening grid, taken to the world frame,
its clearance to the circles and walls sample by sample, the certified bound between samples and
its length.  A candidate whose sampled clearance falls below the margin is dropped at that sample
(its lowest clearance is then that sample's, and its bound and length are not computed): most
candidates end within a few samples.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..core.basis import FloatArray

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@numba.njit(cache=True, nogil=True)
def screen(
    position: FloatArray,
    velocity: FloatArray,
    slope: FloatArray,
    top: FloatArray,
    ds: FloatArray,
    coefficients: FloatArray,
    grid: IntArray,
    rotation: FloatArray,
    origins: FloatArray,
    target: IntArray,
    start: tuple[float, float],
    centres: FloatArray,
    radii: FloatArray,
    seen: BoolArray,
    walls: FloatArray,
    margin: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Lowest sampled clearance, certified bound, length, largest ``|w|`` and the *extent* per
    candidate: an upper bound of ``|p - start| + |p - q|`` over every point ``p`` of the path
    (``q`` its via point), from the samples' sums plus twice the reach of each interval (a point
    between two samples is within that reach of the first).

    Grids ``L`` of ``M`` headings: ``position`` is ``G`` ``(L, M, 2, N)``, ``velocity`` ``H / a``
    ``(L, M, N)``, ``slope[l, m] @ |C|`` the slope bound of ``|dX/dtheta|`` on ``|theta| <=
    top[l, m]`` ``(L, M, N)``, ``ds`` the steps in ``log |theta|`` ``(M - 1,)``.  Candidates
    ``K``: ``coefficients (K, N)``, their ``grid (K,)``, ``rotation (K, 2)`` rows ``(cos psi, sin
    psi)``, via points ``origins (K, 2)`` and ``target (K,)``, the row of ``seen (J, n)`` that
    says which circles (``centres (n, 2)``, ``radii (n,)``) to test; walls ``(w, 3)`` rows
    ``(n_x, n_y, offset)`` with clearance ``n . p - offset``.
    """
    count, terms = coefficients.shape
    points = position.shape[1]
    lowest = np.empty(count)
    bound = np.full(count, -np.inf)
    length = np.full(count, np.inf)
    fastest = np.zeros(count)
    extent = np.full(count, np.inf)
    for k in range(count):
        c = coefficients[k]
        g = grid[k]
        cos, sin = rotation[k, 0], rotation[k, 1]
        mask = seen[target[k]]
        low = np.inf
        low_bound = np.inf
        total = 0.0
        far = 0.0
        top_w = 0.0
        previous_d = 0.0
        previous_w = 0.0
        previous_e = 0.0
        alive = True
        for m in range(points):
            lx = 0.0
            ly = 0.0
            w = 0.0
            for i in range(terms):
                lx += position[g, m, 0, i] * c[i]
                ly += position[g, m, 1, i] * c[i]
                w += velocity[g, m, i] * c[i]
            px = origins[k, 0] + cos * lx - sin * ly
            py = origins[k, 1] + sin * lx + cos * ly
            ellipse = math.hypot(px - start[0], py - start[1]) + math.hypot(
                px - origins[k, 0], py - origins[k, 1]
            )
            d = np.inf
            for j in range(len(radii)):
                if mask[j]:
                    dx, dy = px - centres[j, 0], py - centres[j, 1]
                    d = min(d, math.sqrt(dx * dx + dy * dy) - radii[j])
            for j in range(walls.shape[0]):
                d = min(d, walls[j, 0] * px + walls[j, 1] * py - walls[j, 2])
            low = min(low, d)
            if d < margin:
                alive = False
                break
            w = abs(w)
            top_w = max(top_w, w)
            if m > 0:
                reach = 0.0
                for i in range(terms):
                    reach += slope[g, m - 1, i] * abs(c[i])
                reach *= top[g, m - 1] - top[g, m]
                far = max(far, previous_e + 2.0 * reach)
                low_bound = min(low_bound, 0.5 * (previous_d + d - reach))
                total += 0.5 * (previous_w + w) * ds[m - 1]
            previous_d, previous_w, previous_e = d, w, ellipse
        lowest[k] = low
        if alive:
            tail = 0.0
            for i in range(terms):
                tail += slope[g, points - 1, i] * abs(c[i])
            tail *= top[g, points - 1]
            bound[k] = min(low_bound, previous_d - tail)
            length[k] = total
            fastest[k] = top_w
            extent[k] = max(far, previous_e + 2.0 * tail)
    return lowest, bound, length, fastest, extent
