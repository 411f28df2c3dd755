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
    seen_start: IntArray,
    seen: IntArray,
    walls: FloatArray,
    margin: float,
    order: IntArray,
    longest: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:
    """Lowest sampled clearance, certified bound, length, largest ``|w|`` and the *extent* per
    candidate: an upper bound of ``|p - start| + |p - q|`` over every point ``p`` of the path
    (``q`` its via point), from the samples' sums plus twice the reach of each interval (a point
    between two samples is within that reach of the first).

    Grids ``L`` of ``M`` headings: ``position`` is ``G`` ``(L, M, 2, N)``, ``velocity`` ``H / a``
    ``(L, M, N)``, ``slope[l, m] @ |C|`` the slope bound of ``|dX/dtheta|`` on ``|theta| <=
    top[l, m]`` ``(L, M, N)``, ``ds`` the steps in ``log |theta|`` ``(M - 1,)``.  Candidates
    ``K``: ``coefficients (K, N)``, their ``grid (K,)``, ``rotation (K, 2)`` rows ``(cos psi, sin
    psi)``, via points ``origins (K, 2)`` and ``target (K,)``: target ``j`` tests the circles
    (``centres (n, 2)``, ``radii (n,)``) ``seen[seen_start[j]:seen_start[j + 1]]``; walls
    ``(w, 3)`` rows ``(n_x, n_y, offset)`` with clearance ``n . p - offset``.

    Candidates are screened in ``order`` (cheapest first) until the first that the bound
    certifies (bound at least ``margin``, extent at most ``longest[target]``): its index is
    returned last (-1 if none); candidates not reached keep length ``inf``.
    """
    count, terms = coefficients.shape
    points = position.shape[1]
    lowest = np.full(count, -np.inf)
    bound = np.full(count, -np.inf)
    length = np.full(count, np.inf)
    fastest = np.zeros(count)
    extent = np.full(count, np.inf)
    found = -1
    for k in order:
        c = coefficients[k]
        g = grid[k]
        cos, sin = rotation[k, 0], rotation[k, 1]
        first, last = seen_start[target[k]], seen_start[target[k] + 1]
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
            for index in range(first, last):
                j = seen[index]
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
            if bound[k] >= margin and extent[k] <= longest[target[k]]:
                found = k
                break
    return lowest, bound, length, fastest, extent, found
