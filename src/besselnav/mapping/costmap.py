"""A rolling costmap built from laser scans, as robot builders know it from ROS's navigation stack.

A square grid (``resolution`` 0.05 m, ``width`` 10 m by default) that stays centred on the robot,
moving by whole cells as it drives (what leaves the window is forgotten, what enters is unknown).
Each scan, in this order (nav2's obstacle layer's):

1. **clearing**: every cell a beam crossed before its return, or up to the scanner's range for a
   beam with no return, is free (:mod:`._trace_kernel`: exact grid traversal);
2. **marking**: the cell of every return within ``obstacle_range`` is occupied.

Then the **inflation** (nav2's inflation layer): with ``d`` the distance from a cell's centre to
the nearest occupied cell's centre (:func:`scipy.ndimage.distance_transform_edt`, in metres), the
cost is ``LETHAL`` on an occupied cell, ``INSCRIBED`` where ``d <= robot_radius`` (the robot's
centre there would put its disc on the obstacle), ``INSCRIBED - 1`` times ``exp(-scaling (d -
robot_radius))`` up to ``inflation_radius``, and 0 beyond; unknown cells cost ``UNKNOWN_COST``
unless ``unknown_free``.  The distance field ``d`` itself is what the sampling controllers score
against (:meth:`RollingCostmap.clearance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.lidar import Scan
from .cells import FREE, OCCUPIED, UNKNOWN

#: nav2's costs (nav2_costmap_2d/cost_values.hpp).
LETHAL, INSCRIBED, UNKNOWN_COST = 254, 253, 255


@dataclass(frozen=True, slots=True)
class CostmapSettings:
    """A rolling costmap's settings; the defaults are nav2's local costmap's where it has them.

    Parameters
    ----------
    width : float
        Side of the square window, m, ``> 0`` (nav2's default is 3 m; 10 m covers the 5 m within
        which the benchmark's baselines see).
    resolution : float
        Side of a cell, m, ``> 0`` (nav2: 0.05).
    robot_radius : float
        m, ``>= 0``: the inscribed radius of the inflation.
    inflation_radius : float
        m, ``>= robot_radius`` (nav2: 0.55).
    cost_scaling : float
        The inflation's decay, 1/m, ``> 0`` (nav2: 3.0).
    obstacle_range : float
        Returns farther than this are not marked, m, ``> 0`` (nav2: 2.5; here the window's).
    unknown_free : bool
        Unknown cells cost 0 instead of ``UNKNOWN_COST`` (nav2's ``track_unknown_space: false``).
    """

    width: float = 10.0
    resolution: float = 0.05
    robot_radius: float = 0.2
    inflation_radius: float = 0.55
    cost_scaling: float = 3.0
    obstacle_range: float = 5.0
    unknown_free: bool = True

    def __post_init__(self) -> None:
        for name in ("width", "resolution", "cost_scaling", "obstacle_range"):
            object.__setattr__(self, name, check.positive(f"costmap.{name}", getattr(self, name)))
        radius = check.non_negative("costmap.robot_radius", self.robot_radius)
        object.__setattr__(self, "robot_radius", radius)
        inflation = check.finite("costmap.inflation_radius", self.inflation_radius)
        if inflation < radius:
            raise check.ParameterError(
                "costmap.inflation_radius", f"must be >= robot_radius ({radius}), got {inflation}"
            )
        object.__setattr__(self, "inflation_radius", inflation)
        if self.width < 2 * self.resolution:
            raise check.ParameterError("costmap.width", "must hold at least two cells")

    @property
    def cells(self) -> int:
        """Cells along a side."""
        return max(2, round(self.width / self.resolution))


class RollingCostmap:
    """The grid (:data:`FREE`, :data:`OCCUPIED`, :data:`UNKNOWN` per cell, rows along y), its
    window's corner ``origin`` (m) and the inflation and distance field of the last update.

    Parameters
    ----------
    settings : CostmapSettings
    """

    def __init__(self, settings: CostmapSettings | None = None) -> None:
        self.settings = settings or CostmapSettings()
        n = self.settings.cells
        self.grid = np.full((n, n), UNKNOWN, dtype=np.int8)
        #: Where the last return marked in each occupied cell fell, m (nan elsewhere).
        self.returns: FloatArray = np.full((n, n, 2), np.nan)
        #: Grid coordinates (cells) of the window's lower-left corner: the window is always a
        #: whole number of cells from the world's origin, so cells never change their boundaries.
        self.corner = (0, 0)
        self._distance: FloatArray | None = None

    @property
    def origin(self) -> tuple[float, float]:
        """World coordinates of the window's lower-left corner, m."""
        r = self.settings.resolution
        return self.corner[0] * r, self.corner[1] * r

    def centre_on(self, x: float, y: float) -> None:
        """Move the window by whole cells so that ``(x, y)`` (m) is in its middle cell; what
        leaves is forgotten, what enters is unknown."""
        r, n = self.settings.resolution, self.settings.cells
        corner = (math.floor(x / r) - n // 2, math.floor(y / r) - n // 2)
        sx, sy = corner[0] - self.corner[0], corner[1] - self.corner[1]
        if sx or sy:
            moved = np.full_like(self.grid, UNKNOWN)
            moved_returns = np.full_like(self.returns, np.nan)
            keep_x = slice(max(0, -sx), min(n, n - sx))
            keep_y = slice(max(0, -sy), min(n, n - sy))
            from_x = slice(max(0, sx), min(n, n + sx))
            from_y = slice(max(0, sy), min(n, n + sy))
            if keep_x.start < keep_x.stop and keep_y.start < keep_y.stop:
                moved[keep_y, keep_x] = self.grid[from_y, from_x]
                moved_returns[keep_y, keep_x] = self.returns[from_y, from_x]
            self.grid = moved
            self.returns = moved_returns
            self.corner = corner

    def update(self, scan: Scan, pose: tuple[float, float, float]) -> None:
        """Centre the window on ``pose`` (m, m, rad: the robot's pose as it knows it), clear and
        mark with ``scan``, and recompute the inflation's distance field."""
        x, y, theta = pose
        self.centre_on(x, y)
        settings = self.settings
        r = settings.resolution
        mx, my = scan.offset
        c, s = math.cos(theta), math.sin(theta)
        ox, oy = x + c * mx - s * my, y + s * mx + c * my
        returned = scan.returns()
        # Beyond the window's half diagonal from its centre a beam is outside it: traced only
        # that far (the scanner is within a cell of the centre).
        window = math.sqrt(0.5) * settings.width + 2.0 * r
        reach = np.minimum(np.where(returned, scan.ranges, scan.max_range), window)
        angle = theta + scan.angles
        ex, ey = ox + reach * np.cos(angle), oy + reach * np.sin(angle)
        cx, cy = self.corner
        from ._trace_kernel import clear_beams  # numba: only once a scan comes

        clear_beams(self.grid, ox / r - cx, oy / r - cy, ex / r - cx, ey / r - cy)
        marked = returned & (scan.ranges <= min(settings.obstacle_range, window))
        col = np.floor(ex[marked] / r).astype(np.int64) - cx
        row = np.floor(ey[marked] / r).astype(np.int64) - cy
        n = settings.cells
        inside = (col >= 0) & (col < n) & (row >= 0) & (row < n)
        self.grid[row[inside], col[inside]] = OCCUPIED
        self.returns[row[inside], col[inside]] = np.stack([ex[marked], ey[marked]], -1)[inside]
        self._inflate()

    @property
    def distance(self) -> FloatArray:
        """The distance (m) from every cell's centre to the nearest occupied cell's centre
        (``+inf`` without one), of the last update: computed when first asked for (a
        controller that reads only the returns never pays for it)."""
        if self._distance is None:
            self._distance = _distance_to(self.grid == OCCUPIED, self.settings.resolution)
        return self._distance

    def _inflate(self) -> None:
        self._distance = None

    def cost(self) -> np.ndarray[Any, Any]:
        """nav2's cost of every cell (0 .. 255, ``uint8``), from the last update."""
        settings = self.settings
        d = self.distance
        inflated = (INSCRIBED - 1) * np.exp(-settings.cost_scaling * (d - settings.robot_radius))
        cost = np.where(d <= settings.inflation_radius, np.floor(inflated), 0.0)
        cost = np.where(d <= settings.robot_radius, INSCRIBED, cost)
        cost = np.where(self.grid == OCCUPIED, LETHAL, cost)
        if not settings.unknown_free:
            cost = np.where(self.grid == UNKNOWN, UNKNOWN_COST, cost)
        return cost.astype(np.uint8)

    def cell_of(self, points: ArrayLike) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
        """Row and column of the cells holding ``points (..., 2)`` (m); outside the window they
        are out of ``[0, cells)``."""
        p = np.asarray(points, dtype=np.float64)
        r = self.settings.resolution
        col = np.floor(p[..., 0] / r).astype(np.int64) - self.corner[0]
        row = np.floor(p[..., 1] / r).astype(np.int64) - self.corner[1]
        return row, col

    def clearance(self, points: ArrayLike) -> FloatArray:
        """A lower bound (m) of the distance from ``points (..., 2)`` to the nearest return this
        map holds: the distance field at the point's cell, less a cell's diagonal (the point and
        the return may each be anywhere in their cells); ``+inf`` outside the window or when the
        map holds none (unknown space is not an obstacle here; a caller that wants it to be
        checks :meth:`known`)."""
        row, col = self.cell_of(points)
        n = self.settings.cells
        inside = (row >= 0) & (row < n) & (col >= 0) & (col < n)
        out = np.full(row.shape, np.inf)
        out[inside] = self.distance[row[inside], col[inside]]
        return out - math.sqrt(2.0) * self.settings.resolution

    def unseen_within(
        self, points: ArrayLike, radius: float, here: tuple[float, float]
    ) -> np.ndarray[Any, Any]:
        """Whether space the scans have not shown lies within ``radius`` (m) of each of
        ``points (n, 2)``: an unknown cell (or the outside of the window) whose centre is
        within ``radius`` of the centre of the point's cell, the cells within ``radius`` and a
        cell's diagonal of ``here`` (the robot's position, m) excepted (where the robot stands
        there is nothing, seen or not: the scanner does not see the rear of its own disc)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        r, n = self.settings.resolution, self.settings.cells
        row, col = self.cell_of(p)
        pad = math.ceil(radius / r) + 1
        top, left = int(row.min()) - pad, int(col.min()) - pad
        bottom, right = int(row.max()) + pad + 1, int(col.max()) + pad + 1
        # The local window, unknown outside the map's.
        unknown = np.ones((bottom - top, right - left), dtype=bool)
        rows = slice(max(top, 0), min(bottom, n))
        cols = slice(max(left, 0), min(right, n))
        if rows.start < rows.stop and cols.start < cols.stop:
            unknown[rows.start - top : rows.stop - top, cols.start - left : cols.stop - left] = (
                self.grid[rows, cols] == UNKNOWN
            )
        ys = (np.arange(top, bottom) + self.corner[1] + 0.5) * r
        xs = (np.arange(left, right) + self.corner[0] + 0.5) * r
        under = np.hypot(xs[None, :] - here[0], ys[:, None] - here[1]) <= radius + math.sqrt(2) * r
        unknown &= ~under
        distance = _distance_to(unknown, r)
        return np.asarray(distance[row - top, col - left] < radius, dtype=bool)

    def known(self, points: ArrayLike) -> np.ndarray[Any, Any]:
        """Whether the cells of ``points (..., 2)`` are in the window and seen (free or
        occupied)."""
        row, col = self.cell_of(points)
        n = self.settings.cells
        inside = (row >= 0) & (row < n) & (col >= 0) & (col < n)
        out = np.zeros(row.shape, dtype=bool)
        out[inside] = self.grid[row[inside], col[inside]] != UNKNOWN
        return out

    def returns_near(self, around: tuple[float, float], within: float) -> FloatArray:
        """The returns the occupied cells hold (each cell the last return marked in it, where
        it fell, not the cell's centre) within ``within`` (m) of ``around`` (m), shape
        ``(n, 2)``, in the cells' row-major order."""
        occupied = self.grid == OCCUPIED
        points = self.returns[occupied]
        if len(points):
            near = np.hypot(points[:, 0] - around[0], points[:, 1] - around[1]) <= within
            points = points[near]
        return np.asarray(points, dtype=np.float64).reshape(-1, 2)

    def occupied_points(self) -> FloatArray:
        """Centres of the occupied cells, m, shape ``(n, 2)``."""
        rows, cols = np.nonzero(self.grid == OCCUPIED)
        r = self.settings.resolution
        return np.stack([(cols + self.corner[0] + 0.5) * r, (rows + self.corner[1] + 0.5) * r], -1)


def _distance_to(cells: np.ndarray[Any, Any], resolution: float) -> FloatArray:
    """The distance (m) from every cell's centre to the nearest of ``cells`` (True) centre;
    ``+inf`` everywhere when there is none."""
    if not cells.any():
        return np.full(cells.shape, np.inf)
    return np.asarray(ndimage.distance_transform_edt(~cells, sampling=resolution))


__all__ = [
    "FREE",
    "INSCRIBED",
    "LETHAL",
    "OCCUPIED",
    "UNKNOWN",
    "UNKNOWN_COST",
    "CostmapSettings",
    "RollingCostmap",
]
