"""One way of writing a map: what the planner and the shortest path read instead of the listing.

The same set of regions can be written in many ways: a region listed twice, the regions in
another order, a circle nested inside another, a polygon's vertices clockwise or
counter-clockwise, from another first vertex.  The clearance of the map (the smallest over its
regions) is the same in every writing, but the tangent visibility graph is not: its nodes are
numbered in the order of the regions, so a tie between two shortest paths was broken by the
listing, and a circle listed twice counted as covered by its copy, so that no path could follow
either copy's boundary (``examples/planned-clutter.toml`` with its circles listed twice had no
route).  :func:`canonical_regions` gives the one writing both use:

- exact duplicates dropped (circles with the same centre and radius; polygons with the same
  vertices, in either orientation and from any first vertex, and the same margin; walls with
  the same normal, point and margin);
- regions that lie inside another dropped where containment is exact and cheap to decide: a
  circle inside a circle (``|c1 - c2| + r1 <= r2``), a polygon grown by its margin inside a
  circle (each vertex within ``r - margin`` of the centre: a disc is convex).  Neither changes
  the map's clearance outside the container, which is all a path of the free space meets;
- the rest sorted: circles by ``(x, y, radius)``, then polygons by their canonical vertices and
  margin, then walls by normal, offset and margin, then any other registered shape in the order
  given (nothing is known of its geometry).

The regions returned are the objects given (none is rebuilt), so a caller can still ask whether
a region it meets is on the map by identity.  :class:`CanonicalMap` keeps the writing of a map
that grows (the planner's, as ``bessel-lidar``'s scans add circles), from what each addition
changes; :func:`canonical_regions` is its writing of one listing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from ..core.obstacles import Circle, Polygon, Region, Wall

#: Rows of the circle-in-circle test evaluated at once.
_BLOCK = 1024


def polygon_key(polygon: Polygon) -> tuple[float, ...]:
    """The vertices of ``polygon`` counter-clockwise from the lexicographically least one,
    flattened, then its margin: equal for every writing of the same polygon."""
    points = [(float(x), float(y)) for x, y in polygon.vertices]
    area = sum(
        x0 * y1 - x1 * y0
        for (x0, y0), (x1, y1) in zip(points, points[1:] + points[:1], strict=True)
    )
    if area < 0.0:
        points.reverse()
    first = points.index(min(points))
    ordered = points[first:] + points[:first]
    return (*(v for p in ordered for v in p), float(polygon.margin))


def wall_key(wall: Wall) -> tuple[float, ...]:
    """``(n_x, n_y, dot(n, point) + margin, margin)``: walls with equal keys are the same
    half-plane (grown by the same margin)."""
    nx, ny = wall.normal
    offset = nx * wall.point[0] + ny * wall.point[1] + wall.margin
    return (nx, ny, offset, wall.margin)


def _inside_any(
    centres: np.ndarray, radii: np.ndarray, rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """For each circle of ``rows`` (indices into ``centres (n, 2)``, ``radii (n,)``), whether it
    lies inside a circle of ``cols`` other than itself: ``|c_i - c_j| + r_i <= r_j``."""
    inside = np.zeros(len(rows), dtype=bool)
    if not len(rows) or not len(cols):
        return inside
    for low in range(0, len(rows), _BLOCK):  # rows by blocks: no (n x n) array for big maps
        block = rows[low : low + _BLOCK]
        distance = np.hypot(
            centres[block, None, 0] - centres[None, cols, 0],
            centres[block, None, 1] - centres[None, cols, 1],
        )
        within = distance + radii[block, None] <= radii[None, cols]
        within &= block[:, None] != cols[None, :]
        inside[low : low + len(block)] = within.any(axis=1)
    return inside


def _polygon_inside(polygon: Polygon, circle: Circle) -> bool:
    reach = circle.radius - polygon.margin
    return reach >= 0.0 and all(
        math.hypot(x - circle.x, y - circle.y) <= reach for x, y in polygon.vertices
    )


def canonical_regions(regions: Iterable[Region]) -> tuple[Region, ...]:
    """The canonical writing of ``regions`` (see the module docstring): the same tuple for every
    writing of the same map, up to which of two exact duplicates is kept (the first given)."""
    return CanonicalMap(regions).regions


class CanonicalMap:
    """:func:`canonical_regions` of every region added so far, kept up to date as regions come.

    A map that grows a few circles at a time (``bessel-lidar``'s, from its scans, hundreds of
    circles) is made canonical from what each addition changes: the new circles are tested
    against every circle, and only the circles still visible against the new ones.  A circle
    once inside another stays inside (circles are only added), so the hidden ones are exactly
    those the whole test would find, by the same comparisons.

    Parameters
    ----------
    regions : iterable of Region
        The first regions.
    """

    def __init__(self, regions: Iterable[Region] = ()) -> None:
        self._keys: set[tuple[float, float, float]] = set()
        self._circles: list[Circle] = []
        self._centres = np.zeros((0, 2), dtype=np.float64)
        self._radii = np.zeros(0, dtype=np.float64)
        self._hidden = np.zeros(0, dtype=bool)
        self._polygons: dict[tuple[float, ...], Polygon] = {}
        self._walls: dict[tuple[float, ...], Wall] = {}
        self._others: list[Region] = []
        #: The canonical writing of every region added so far.
        self.regions: tuple[Region, ...] = ()
        self.add(regions)

    def add(self, regions: Iterable[Region]) -> tuple[Region, ...]:
        """Add ``regions`` and return the canonical writing of all of them (:attr:`regions`)."""
        fresh: list[Circle] = []
        for region in regions:
            if isinstance(region, Circle):
                key = (region.x, region.y, region.radius)
                if key not in self._keys:
                    self._keys.add(key)
                    fresh.append(region)
            elif isinstance(region, Polygon):
                self._polygons.setdefault(polygon_key(region), region)
            elif isinstance(region, Wall):
                self._walls.setdefault(wall_key(region), region)
            elif not any(region is known for known in self._others):
                self._others.append(region)
        if fresh:
            old = len(self._circles)
            self._circles.extend(fresh)
            centres = np.concatenate([self._centres, [(c.x, c.y) for c in fresh]])
            radii = np.concatenate([self._radii, [c.radius for c in fresh]])
            hidden = np.concatenate([self._hidden, np.zeros(len(fresh), dtype=bool)])
            every, new = np.arange(len(radii)), np.arange(old, len(radii))
            hidden[old:] = _inside_any(centres, radii, new, every)
            visible = np.flatnonzero(~hidden[:old])
            hidden[visible] = _inside_any(centres, radii, visible, new)
            self._centres, self._radii, self._hidden = centres, radii, hidden
        kept = [
            c for c, hidden in zip(self._circles, self._hidden.tolist(), strict=True) if not hidden
        ]
        kept.sort(key=lambda c: (c.x, c.y, c.radius))
        shapes = [
            p
            for _, p in sorted(self._polygons.items())
            if not any(_polygon_inside(p, c) for c in kept)
        ]
        walls = (w for _, w in sorted(self._walls.items()))
        self.regions = (*kept, *shapes, *walls, *self._others)
        return self.regions
