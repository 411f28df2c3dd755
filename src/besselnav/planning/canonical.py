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
a region it meets is on the map by identity.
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


def _outermost(circles: list[Circle]) -> list[Circle]:
    """The circles of ``circles`` (no two equal) that lie inside no other one."""
    if len(circles) < 2:
        return circles
    centres = np.array([(c.x, c.y) for c in circles], dtype=np.float64)
    radii = np.array([c.radius for c in circles], dtype=np.float64)
    inside = np.zeros(len(circles), dtype=bool)
    for low in range(0, len(circles), _BLOCK):  # rows by blocks: no (n x n) array for big maps
        rows = slice(low, low + _BLOCK)
        distance = np.hypot(
            centres[rows, None, 0] - centres[None, :, 0],
            centres[rows, None, 1] - centres[None, :, 1],
        )
        within = distance + radii[rows, None] <= radii[None, :]
        within[np.arange(within.shape[0]), np.arange(low, low + within.shape[0])] = False
        inside[rows] = within.any(axis=1)
    return [c for c, hidden in zip(circles, inside, strict=True) if not hidden]


def _polygon_inside(polygon: Polygon, circle: Circle) -> bool:
    reach = circle.radius - polygon.margin
    return reach >= 0.0 and all(
        math.hypot(x - circle.x, y - circle.y) <= reach for x, y in polygon.vertices
    )


def canonical_regions(regions: Iterable[Region]) -> tuple[Region, ...]:
    """The canonical writing of ``regions`` (see the module docstring): the same tuple for every
    writing of the same map, up to which of two exact duplicates is kept (the first given)."""
    circles: dict[tuple[float, float, float], Circle] = {}
    polygons: dict[tuple[float, ...], Polygon] = {}
    walls: dict[tuple[float, ...], Wall] = {}
    others: list[Region] = []
    for region in regions:
        if isinstance(region, Circle):
            circles.setdefault((region.x, region.y, region.radius), region)
        elif isinstance(region, Polygon):
            polygons.setdefault(polygon_key(region), region)
        elif isinstance(region, Wall):
            walls.setdefault(wall_key(region), region)
        elif not any(region is known for known in others):
            others.append(region)
    kept = _outermost(list(circles.values()))
    kept.sort(key=lambda c: (c.x, c.y, c.radius))
    shapes = [
        p for key, p in sorted(polygons.items()) if not any(_polygon_inside(p, c) for c in kept)
    ]
    return (*kept, *shapes, *(w for _, w in sorted(walls.items())), *others)
