"""The global route of a case, shared by every controller that is given the map.

``rpp``, ``mppi-planned`` and ``dwa-planned`` are given what ``bessel-planned`` is given, the
case's whole map at the start (``task.regions``), and follow a global route over it, as a robot
running the ROS 2 navigation stack follows the path of its global planner.  The route is the
benchmark's exact shortest path (:func:`besselnav.planning.visibility.shortest_path`, the tangent
visibility graph) among the regions grown by a further :data:`ROUTE_MARGIN` (0.1 m), tried at
half, a quarter of it and none if that closes the way: ``bessel-planned``'s planner's rule,
called here (:func:`besselnav.planning.route.route_path`, which
:meth:`besselnav.planning.planner.Planner.plan_route` calls), so both follow the same shortest
path.
A path at the margin of 0 would touch the inflated regions at every tangent point, where any
tracking error is a collision; nav2's planners likewise keep off obstacles by the costmap's
inflation.

The shortest path's vertices are tangent points; between two of them on one disc it follows the
disc's boundary.  :func:`build_route` draws those arcs out (a chord would cut into the disc by its
sagitta; ``bessel-planned``'s planner resamples the chords, which its certified segments leave)
and samples the whole path every :data:`ROUTE_SPACING` (0.05 m, the resolution of nav2's default
costmaps, at which its planners give one pose per cell).

:func:`route_for` builds one :class:`Route` per map, start and goal and returns that same object
to every controller of the case (a small cache keyed by the map's tuple of regions, the one
object the benchmark gives every controller of a case, and the start and goal: the runner builds
a case once and runs every controller on it in one process).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..core.basis import FloatArray
from ..core.obstacles import Region
from ..loop.protocols import Task
from ..planning.canonical import canonical_regions
from ..planning.planner import PlannerSettings
from ..planning.route import route_path
from ..planning.visibility import RegionMap, ShortestPath, discs

#: Extra growth of the regions for the route, m (``bessel-planned``'s planner's).
ROUTE_MARGIN = PlannerSettings().route_margin
#: Spacing of the route's samples, m.
ROUTE_SPACING = 0.05
#: A point lies on a disc's boundary to this, m; a chord is tangent to a disc to this (cosine).
_ON_BOUNDARY = 1e-6


@dataclass(frozen=True, eq=False)
class Route:
    """A path sampled every ``spacing`` m or less: what a global planner hands its follower.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        The samples, m, world frame, from the start to the goal (``n >= 2``).
    along : ndarray, shape (n,)
        Path length from the start to each sample, m (``along[0] = 0``).
    yaws : ndarray, shape (n,)
        Direction of travel at each sample (of the piece that leaves it; the last sample takes
        the last piece's), rad.
    margin : float
        The extra growth of the regions the path keeps clear of, m.
    vertices : ndarray, shape (k, 2)
        The shortest path's own vertices (start, tangent points, goal).
    """

    points: FloatArray
    along: FloatArray
    yaws: FloatArray
    margin: float
    vertices: FloatArray

    @property
    def length(self) -> float:
        """m."""
        return float(self.along[-1])

    @classmethod
    def through(
        cls, points: FloatArray, margin: float = 0.0, vertices: FloatArray | None = None
    ) -> Route:
        """The route through ``points`` (n, 2) as given (no resampling), repeated points
        dropped."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 0.0])
        p = p[keep]
        if len(p) < 2:
            p = np.vstack([p, p])  # start at the goal: one point twice, length 0
        step = np.diff(p, axis=0)
        along = np.concatenate([[0.0], np.cumsum(np.hypot(step[:, 0], step[:, 1]))])
        yaws = np.arctan2(step[:, 1], step[:, 0])
        yaws = np.concatenate([yaws, yaws[-1:]])
        return cls(p, along, yaws, margin, p.copy() if vertices is None else vertices)


def straight_route(
    start: tuple[float, float], goal: tuple[float, float], spacing: float = ROUTE_SPACING
) -> Route:
    """The straight line from ``start`` to ``goal``, sampled every ``spacing`` m or less: the
    path of a global planner that knows no obstacle."""
    a, b = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    count = max(1, math.ceil(math.dist(start, goal) / spacing))
    t = np.linspace(0.0, 1.0, count + 1)
    return Route.through(a + t[:, None] * (b - a), vertices=np.vstack([a, b]))


def build_route(
    regions: tuple[Region, ...],
    start: tuple[float, float],
    goal: tuple[float, float],
    margin: float = ROUTE_MARGIN,
    spacing: float = ROUTE_SPACING,
) -> Route:
    """The route of the module docstring from ``start`` to ``goal`` (m) among ``regions`` (grown
    by the robot's radius already).

    Raises
    ------
    ValueError
        If no path joins them even at a margin of 0.
    """
    # The map's one writing, as bessel-planned's planner passes it: the same route whatever the
    # listing (the shortest path is found on it in any case; the arcs' discs are its own).
    found = route_path(canonical_regions(regions), start, goal, margin)
    if found is None:
        raise ValueError(f"no free path from {start} to {goal}")
    path, grown, grow = found
    return _sampled(path, grown, grow, spacing)


#: The last few routes built: key -> (the map's regions, the route).
_ROUTES: OrderedDict[tuple[int, tuple[float, ...]], tuple[tuple[Region, ...], Route]] = (
    OrderedDict()
)
_CACHED_ROUTES = 8


def route_for(task: Task) -> Route:
    """The route of ``task`` (:func:`build_route` over its map from its start to its goal), one
    object per map, start and goal: every controller of a case gets this same object.

    Raises
    ------
    ValueError
        If the task gives no map (``task.regions`` is None), or no path joins start and goal.
    """
    regions = task.regions
    if regions is None:
        raise ValueError("a route needs the map: this task gives none (task.regions is None)")
    start = (float(task.start[0]), float(task.start[1]))
    key = (id(regions), (*start, *task.goal))
    hit = _ROUTES.get(key)
    if hit is not None and hit[0] is regions:  # the id of a map no longer held may be reused
        _ROUTES.move_to_end(key)
        return hit[1]
    route = build_route(regions, start, task.goal)
    _ROUTES[key] = (regions, route)
    while len(_ROUTES) > _CACHED_ROUTES:
        _ROUTES.popitem(last=False)
    return route


def _sampled(path: ShortestPath, grown: RegionMap, margin: float, spacing: float) -> Route:
    """``path``'s polyline with its arcs drawn out, sampled every ``spacing`` m or less."""
    vertices = np.asarray(path.points, dtype=np.float64)
    centres, radii = discs(grown)
    pieces = [vertices[:1]]
    for i in range(1, len(vertices)):
        a, b = vertices[i - 1], vertices[i]
        arc = _arc_between(vertices, i, centres, radii)
        if arc is None:
            length = float(np.hypot(*(b - a)))
            count = max(1, math.ceil(length / spacing))
            t = np.arange(1, count + 1) / count
            pieces.append(a + t[:, None] * (b - a))
        else:
            centre, radius, start_angle, sweep = arc
            count = max(1, math.ceil(abs(sweep) * radius / spacing))
            angles = start_angle + sweep * np.arange(1, count + 1) / count
            pieces.append(centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1))
            pieces[-1][-1] = b  # the vertex itself, not its rounding
    return Route.through(np.vstack(pieces), margin, vertices)


def _arc_between(
    vertices: FloatArray, i: int, centres: FloatArray, radii: FloatArray
) -> tuple[FloatArray, float, float, float] | None:
    """The arc from vertex ``i - 1`` to vertex ``i`` if the shortest path follows a disc's
    boundary there: ``(centre, radius, start angle, signed sweep)``, else None (a straight
    piece).

    Both ends lie on the disc's boundary and the chord is not tangent to the disc at its start (a
    tangent segment may end on a second disc that passes through its start).  The arc turns the
    way the path arrived at its start: a shortest path leaves a tangent segment along the disc,
    never back.
    """
    if i < 2 or not len(radii):
        return None  # the path leaves the start (a point) by a straight tangent
    a, b, before = vertices[i - 1], vertices[i], vertices[i - 2]
    chord = b - a
    chord_length = float(np.hypot(*chord))
    if chord_length == 0.0:
        return None
    on_a = np.abs(np.hypot(*(a - centres).T) - radii) <= _ON_BOUNDARY
    on_b = np.abs(np.hypot(*(b - centres).T) - radii) <= _ON_BOUNDARY
    for k in np.flatnonzero(on_a & on_b & (radii > 0.0)):
        centre, radius = centres[k], float(radii[k])
        out = (a - centre) / radius
        if abs(float(out @ chord)) / chord_length < _ON_BOUNDARY:
            continue  # the chord is tangent at a: a straight segment to another disc
        arrival = a - before
        counter = float(out[0] * arrival[1] - out[1] * arrival[0])  # > 0: anticlockwise
        start_angle = math.atan2(out[1], out[0])
        end = b - centre
        sweep = math.atan2(end[1], end[0]) - start_angle
        if counter > 0.0:
            sweep = sweep % (2.0 * math.pi)
        elif counter < 0.0:
            sweep = -((-sweep) % (2.0 * math.pi))
        else:
            sweep = math.remainder(sweep, 2.0 * math.pi)  # no arrival direction: the short way
        return centre, radius, start_angle, sweep
    return None


@dataclass(frozen=True, eq=False)
class LocalPath:
    """The part of a route a local controller is handed at one sample (nav2's transformed
    plan): ``points (n, 2)`` from the route point nearest the robot, ``along (n,)`` their path
    length from the first (m), ``yaws (n,)``, and its ``length`` (m)."""

    points: FloatArray
    along: FloatArray
    yaws: FloatArray

    @property
    def length(self) -> float:
        """The local path's length along it, m."""
        return float(self.along[-1])


@dataclass
class PathHandler:
    """nav2's path handler (``nav2_controller::FeasiblePathHandler``) over a :class:`Route`.

    At each call, the route point nearest the robot among those within ``search_distance`` m
    of path beyond the last one found (the route behind it is pruned, as nav2 prunes the global
    plan; never the last point, so two remain), and from there the points within
    ``prune_distance`` m of path and, without a gap, within ``window`` m of the robot (nav2 cuts
    the plan at its local costmap's edge).

    Parameters
    ----------
    route : Route
    search_distance, prune_distance, window : float
        m.
    """

    route: Route
    search_distance: float
    prune_distance: float
    window: float
    start: int = 0

    def local(self, position: tuple[float, float]) -> LocalPath:
        """The local path for a robot at ``position`` (m); advances :attr:`start`."""
        route = self.route
        along, points = route.along, route.points
        last = len(along) - 1
        upper = int(np.searchsorted(along, along[self.start] + self.search_distance, "right"))
        candidates = points[self.start : max(upper, self.start + 1)]
        offset = candidates - np.asarray(position, dtype=np.float64)
        closest = self.start + int(np.argmin(np.hypot(offset[:, 0], offset[:, 1])))
        closest = min(closest, max(last - 1, 0))
        end = int(np.searchsorted(along, along[closest] + self.prune_distance, "right"))
        far = np.hypot(*(points[closest:end] - np.asarray(position, dtype=np.float64)).T)
        outside = np.flatnonzero(far > self.window)
        if outside.size:
            end = closest + int(outside[0])
        end = min(max(end, closest + 2), last + 1)
        self.start = closest
        return LocalPath(
            points[closest:end], along[closest:end] - along[closest], route.yaws[closest:end]
        )
