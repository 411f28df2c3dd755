"""Compiled twin of :mod:`besselnav.core.obstacles` (with the polygon of
:mod:`besselnav.core.polygon`) for the batch kernel: the signed clearance.

The regions come packed in one array (:data:`.layout.Geometry`, packed by
:func:`besselnav.engines.batch.pack_regions`); the clearance is each region's
``clearance`` (circle, wall, polygon grown by a margin, even-odd rule inside) and the smallest
over all of them, as :meth:`besselnav.engines.hybrid.LocalProblem.clearance` takes it.
"""

from __future__ import annotations

import math

from numba import njit

from ...core.basis import FloatArray
from .basis import evaluate
from .layout import Geometry


@njit(cache=True, inline="always")
def clearance(x: float, y: float, geometry: Geometry) -> float:
    """Smallest signed clearance over all regions (as :mod:`besselnav.core.obstacles` defines
    it)."""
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
def clearances(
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
def clear_at(
    s: float, c: FloatArray, mirror: float, j: FloatArray, geometry: Geometry
) -> tuple[float, float]:
    """Clearance (m) of the closed-form position at ``s = log|theta|``, and the speed factor
    ``w = (H/a) C`` there (:func:`besselnav.engines.batch.basis.evaluate`; ``j`` is its scratch
    array of Bessel values).
    """
    x, y, w = evaluate(s, c, mirror, j)
    return clearance(x, y, geometry), w
