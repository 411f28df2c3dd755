"""The compiled loop behind :func:`besselnav.core.obstacles.circle_clearance` (its numpy twin:
``min_j (hypot(p - c_j) - r_j)`` over an ``(points, circles)`` array, which
``tests/test_regions.py`` compares it with).

A module of its own so that numba is imported only when a world of several circles asks for it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .basis import FloatArray


@numba.njit(cache=True, nogil=True)
def nearest_circle(points: FloatArray, centres: FloatArray, radii: FloatArray) -> FloatArray:
    """``min_j |p_i - c_j| - r_j`` for points ``(m, 2)``, circles ``(n, 2)``, ``(n,)``."""
    out = np.empty(len(points))
    for i in range(len(points)):
        best = np.inf
        px, py = points[i, 0], points[i, 1]
        for j in range(len(radii)):
            dx, dy = px - centres[j, 0], py - centres[j, 1]
            best = min(best, math.sqrt(dx * dx + dy * dy) - radii[j])
        out[i] = best
    return out


@numba.njit(cache=True, nogil=True)
def nearest_circle_at(px: float, py: float, centres: FloatArray, radii: FloatArray) -> float:
    """``min_j |p - c_j| - r_j`` for one point ``(px, py)``: :func:`nearest_circle`'s arithmetic
    (the same value to the bit), without an array of points."""
    best = np.inf
    for j in range(len(radii)):
        dx, dy = px - centres[j, 0], py - centres[j, 1]
        best = min(best, math.sqrt(dx * dx + dy * dy) - radii[j])
    return best
