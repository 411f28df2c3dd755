"""The route the planner follows: the shortest path among the regions grown by the route's
margin (:func:`route_path`), its polyline, its corners, sampled along its length
(:func:`resampled`), so that its targets and the robot's progress are read along it."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..core.basis import FloatArray
from ..core.obstacles import Region
from .visibility import RegionMap, ShortestPath, shortest_path

__all__ = ["SAME_POINT", "STRAIGHT", "Route", "corners", "resampled", "route_path"]

#: A route vertex whose turn is at most this (rad) is no corner: the route goes straight on.
STRAIGHT = 1e-9
#: Route vertices at most this far (m) from the previous one kept are the same point.
SAME_POINT = 1e-9


@dataclass
class Route:
    """The route's samples ``points (n, 2)``, their route length from the start ``along (n,)``
    and the total ``length``."""

    points: FloatArray
    along: FloatArray
    length: float


def route_path(
    regions: tuple[Region, ...],
    start: tuple[float, float],
    goal: tuple[float, float],
    margin: float,
) -> tuple[ShortestPath, RegionMap, float] | None:
    """The route's shortest path from ``start`` to ``goal`` (m): among ``regions`` grown by
    ``margin`` (m), then by half, a quarter of it and none while that closes the way (or puts the
    start or the goal inside a grown region).  The planner passes its map's one writing
    (:func:`.canonical.canonical_regions`), on which the shortest path is found in any case.

    Returns
    -------
    (ShortestPath, RegionMap, float) or None
        The path, the grown map it was found on and the growth used (m); None if no path joins
        them even with no growth.
    """
    for grow in (margin, margin / 2, margin / 4, 0.0):
        grown = RegionMap(tuple(r.grown(grow) for r in regions) if grow else regions)
        try:
            path = shortest_path(grown, start, goal)
        except ValueError:  # the start (or goal) lies within the grown margin
            continue
        if path.connected:
            return path, grown, grow
    return None


def resampled(points: FloatArray, spacing: float) -> Route:
    """The polyline through ``points`` sampled every ``spacing`` m (its corners kept: vertices
    where it goes straight on are dropped first, so that a route along a boundary written in
    pieces, with a vertex where two touch, is sampled as the same route written in one)."""
    pts = corners(np.asarray(points, dtype=np.float64))
    out = [pts[:1]]
    along = [np.zeros(1)]
    total = 0.0
    for a, b in itertools.pairwise(pts):
        length = float(np.hypot(*(b - a)))
        if length == 0.0:
            continue
        steps = max(1, math.ceil(length / spacing))
        t = np.arange(1, steps + 1) / steps
        out.append(a + t[:, None] * (b - a))
        along.append(total + t * length)
        total += length
    return Route(np.vstack(out), np.concatenate(along), total)


def corners(points: FloatArray) -> FloatArray:
    """``points (n, 2)`` less repeated points (within :data:`SAME_POINT` m of the last one
    kept: the feet of two tangents on one disc can be a rounding apart) and the vertices where
    the polyline goes straight on (a turn of at most :data:`STRAIGHT` rad)."""
    kept = [points[0]]
    for p in points[1:]:
        if float(np.hypot(*(p - kept[-1]))) > SAME_POINT:
            kept.append(p)
    if len(kept) > 1 and float(np.hypot(*(points[-1] - kept[-1]))) > 0.0:
        kept[-1] = points[-1]  # the goal itself, not a point a rounding from it
    out = [kept[0]]
    for b, c in itertools.pairwise(kept[1:]):
        ab, bc = b - out[-1], c - b
        cross = float(ab[0] * bc[1] - ab[1] * bc[0])
        scale = float(np.hypot(*ab) * np.hypot(*bc))
        if float(np.dot(ab, bc)) <= 0.0 or abs(cross) > STRAIGHT * scale:
            out.append(b)
    if len(kept) > 1:
        out.append(kept[-1])
    return np.array(out).reshape(-1, 2)
