"""The compiled part of :class:`besselnav.mapping.costmap.RollingCostmap`: clearing along beams
by exact grid traversal (Amanatides and Woo, "A fast voxel traversal algorithm", 1987).

A module of its own so that numba is imported only when a costmap is updated.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..core.basis import FloatArray
from .cells import FREE, UNKNOWN


@numba.njit(cache=True, nogil=True)
def clear_beams(
    grid: np.ndarray,
    ox: float,
    oy: float,
    ex: FloatArray,
    ey: FloatArray,
) -> None:
    """Mark FREE every cell of ``grid`` (rows y, columns x; coordinates in cells, the grid's
    corner at 0) that the segment from ``(ox, oy)`` to each ``(ex[i], ey[i])`` passes through,
    the last cell (where the beam ended) excepted: the cells the beam crossed, found by stepping
    from cell boundary to cell boundary, nothing sampled.  Parts outside the grid are skipped."""
    rows, cols = grid.shape
    for i in range(len(ex)):
        dx, dy = ex[i] - ox, ey[i] - oy
        cx, cy = math.floor(ox), math.floor(oy)
        end_x, end_y = math.floor(ex[i]), math.floor(ey[i])
        step_x = 1 if dx > 0 else -1
        step_y = 1 if dy > 0 else -1
        # The segment's parameter (0 at the origin, 1 at the end) at the next x and y boundary,
        # and its increase from one boundary to the next.
        if dx != 0.0:
            next_x = ((cx + (step_x > 0)) - ox) / dx
            delta_x = abs(1.0 / dx)
        else:
            next_x, delta_x = math.inf, math.inf
        if dy != 0.0:
            next_y = ((cy + (step_y > 0)) - oy) / dy
            delta_y = abs(1.0 / dy)
        else:
            next_y, delta_y = math.inf, math.inf
        limit = abs(end_x - cx) + abs(end_y - cy)
        for _ in range(limit):
            if 0 <= cx < cols and 0 <= cy < rows:
                grid[cy, cx] = FREE
            if next_x < next_y:
                cx += step_x
                next_x += delta_x
            else:
                cy += step_y
                next_y += delta_y
            if cx == end_x and cy == end_y:
                break


def warm() -> None:
    """Compile (or load from numba's cache) the kernel on a one-cell beam."""
    grid = np.full((2, 2), UNKNOWN, dtype=np.int8)
    clear_beams(grid, 0.5, 0.5, np.array([1.5]), np.array([0.5]))
