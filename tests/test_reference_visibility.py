"""The shortest route among overlapping regions (planning/visibility.py) against an independent
reference: the exact shortest path among polygons that bracket the regions.

Every region is written twice as polygons, one inside it and one containing it: a circle as the
regular ``N``-gon inscribed in it and the one circumscribed about it; a polygon grown by a margin
as the union over the triangles of its body of the convex hull of those ``N``-gons about the
triangle's corners (the Minkowski sum of a triangle and a disc is the hull of the discs at its
corners); a wall as its half-plane cut to a large box.  A path that avoids the outer polygons
avoids the regions, and one that avoids the regions avoids the inner polygons, so the true
shortest length lies between the two polygons' shortest lengths.  Those are exact: among
polygons a shortest path bends only at obstacle corners that are convex, along lines that
support the obstacle at both ends (Lozano-Perez and Wesley's visibility graph); GEOS (shapely)
decides which of those lines keep out of the obstacles' interior, scipy's Dijkstra the rest.
The bracket is ``O(r theta (pi / N)^2)`` wide for an arc of angle ``theta`` on a disc of radius
``r``: about a millimetre here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from besselnav.core.obstacles import Circle, Polygon, Region, RegionSet, Wall
from besselnav.planning.visibility import (
    TIE_BREAK,
    TOLERANCE,
    RegionMap,
    ShortestPath,
    _arc_free_of_circles,
    _arc_free_of_others,
    _blocked_intervals,
    segment_clearance,
    shortest_path,
)
from helpers import random_cases

#: Sides of the polygons that bracket each disc.
N = 96
#: Half-size (m) of the box the reference's free space is cut from (walls are half-planes).
BOX = 40.0


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def _ngon(x: float, y: float, radius: float) -> NDArray[np.float64]:
    angles = 2 * math.pi * np.arange(N) / N
    return np.stack([x + radius * np.cos(angles), y + radius * np.sin(angles)], axis=1)


def _polygons(regions: tuple[Region, ...], outer: bool) -> shapely.Geometry:
    """The union of polygons inside (``outer`` False) or containing (True) the regions."""
    # The inscribed N-gon's sides lie at r cos(pi / N) from the centre: the circumscribed one's
    # vertices are at r / cos(pi / N).
    scale = 1.0 / math.cos(math.pi / N) if outer else 1.0
    pieces = []
    for region in regions:
        if isinstance(region, Circle):
            pieces.append(shapely.Polygon(_ngon(region.x, region.y, region.radius * scale)))
        elif isinstance(region, Polygon):
            body = shapely.Polygon(region.vertices)
            pieces.append(body)
            if region.margin > 0:
                for triangle in shapely.constrained_delaunay_triangles(body).geoms:
                    corners = np.asarray(triangle.exterior.coords)[:3]
                    discs = [_ngon(x, y, region.margin * scale) for x, y in corners]
                    pieces.append(shapely.MultiPoint(np.concatenate(discs)).convex_hull)
        elif isinstance(region, Wall):
            n = np.asarray(region.normal)
            t = np.array([-n[1], n[0]])
            p = np.asarray(region.point) + region.margin * n  # the grown line
            far = 4 * BOX
            pieces.append(
                shapely.Polygon([p + far * t, p - far * t, p - far * (t + n), p + far * (t - n)])
            )
        else:
            raise TypeError(region)
    return shapely.union_all(pieces)


def reference_length(
    regions: tuple[Region, ...], start: tuple[float, float], goal: tuple[float, float], outer: bool
) -> float:
    """The exact shortest length from ``start`` to ``goal`` among the inner (or outer) polygons,
    inside the box ``[-BOX, BOX]^2``; ``inf`` when not connected."""
    obstacles = _polygons(regions, outer)
    free = shapely.geometry.polygon.orient(
        shapely.box(-BOX, -BOX, BOX, BOX).difference(obstacles), 1.0
    )
    # Every ring's vertices with their neighbours; free space lies left of each ring's edges
    # (exterior counter-clockwise, holes clockwise), so a corner where the ring turns right is
    # convex for the obstacle: the only corners a shortest path bends at.
    vertices, before, after = [], [], []
    for part in getattr(free, "geoms", [free]):
        for ring in (part.exterior, *part.interiors):
            xy = np.asarray(ring.coords)[:-1]
            prev, nxt = np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0)
            turn = _cross(xy - prev, nxt - xy)
            keep = turn < 0
            vertices.append(xy[keep])
            before.append(prev[keep])
            after.append(nxt[keep])
    ends = np.array([start, goal], dtype=float)
    xy = np.concatenate([ends, *vertices])
    # The ends have no neighbours: every line through them supports "them".
    prev = np.concatenate([ends, *before])
    nxt = np.concatenate([ends, *after])
    i, j = np.triu_indices(len(xy), k=1)

    def supports(u: NDArray[np.intp], v: NDArray[np.intp]) -> NDArray[np.bool_]:
        # The line u -> v leaves both of u's neighbours on one side (or on it).
        d = xy[v] - xy[u]
        s1 = _cross(d, prev[u] - xy[u])
        s2 = _cross(d, nxt[u] - xy[u])
        return np.asarray(s1 * s2 >= 0)

    keep = supports(i, j) & supports(j, i)
    i, j = i[keep], j[keep]
    lines = shapely.linestrings(np.stack([xy[i], xy[j]], axis=1))
    shapely.prepare(free)
    seen = shapely.covers(free, lines)
    i, j = i[seen], j[seen]
    weight = np.hypot(*(xy[j] - xy[i]).T)
    graph = coo_matrix((weight, (i, j)), shape=(len(xy), len(xy))).tocsr()
    return float(dijkstra(graph, directed=False, indices=0)[1])


def route_keeps_out(regions: tuple[Region, ...], path: ShortestPath) -> float:
    """The length of ``path`` with its arcs drawn out (consecutive points on one disc's boundary
    joined along it, the short way), after checking every segment and arc free at 1 mm."""
    discs = [(r.x, r.y, r.radius) for r in regions if isinstance(r, Circle)]
    discs += [
        (float(x), float(y), r.margin)
        for r in regions
        if isinstance(r, Polygon) and r.margin > 0
        for x, y in r.vertices
    ]
    packed = RegionSet(regions)
    total = 0.0
    for p, q in zip(path.points[:-1], path.points[1:], strict=True):
        shared = [
            (x, y, r)
            for x, y, r in discs
            if abs(math.hypot(*(p - (x, y))) - r) < 1e-9
            and abs(math.hypot(*(q - (x, y))) - r) < 1e-9
        ]
        if shared:
            x, y, r = shared[0]
            a0 = math.atan2(p[1] - y, p[0] - x)
            turn = math.remainder(math.atan2(q[1] - y, q[0] - x) - a0, 2 * math.pi)
            angles = a0 + turn * np.linspace(0.0, 1.0, max(2, math.ceil(r * abs(turn) / 1e-3)))
            points = np.stack([x + r * np.cos(angles), y + r * np.sin(angles)], axis=1)
            total += r * abs(turn)
        else:
            length = math.hypot(*(q - p))
            points = p + np.linspace(0.0, 1.0, max(2, math.ceil(length / 1e-3)))[:, None] * (q - p)
            total += length
        assert float(packed.clearance(points).min()) >= -1e-9, (p, q)
    return total


def check_route(
    regions: tuple[Region, ...], start: tuple[float, float], goal: tuple[float, float]
) -> ShortestPath:
    """The module's route: between the two references' lengths, free, and as long as it says."""
    path = shortest_path(RegionMap(regions), start, goal)
    lower = reference_length(regions, start, goal, outer=False)
    upper = reference_length(regions, start, goal, outer=True)
    if not math.isfinite(lower):
        assert not path.connected
        return path
    assert path.connected
    assert lower - 1e-9 <= path.length <= upper + 1e-9, (lower, path.length, upper)
    assert route_keeps_out(regions, path) == pytest.approx(path.length, rel=1e-12)
    # No vertex twice in a row: with the ends clear of the regions and no two discs touching,
    # a hop of length 0 (to rounding) is between two nodes at one point, a node counted twice.
    assert np.all(np.hypot(*np.diff(path.points, axis=0).T) > 1e-9)
    return path


def random_world(seed: int) -> tuple[tuple[Region, ...], tuple[float, float], tuple[float, float]]:
    """Overlapping circles, a polygon grown by a margin (sometimes none, sometimes not convex), a
    wall every other seed; start and goal on either side, clear of every region."""
    rng = np.random.default_rng(seed)
    regions: list[Region] = [
        Circle(*rng.uniform(-1.5, 1.5, 2), rng.uniform(0.2, 0.8)) for _ in range(rng.integers(3, 6))
    ]
    margin = float(rng.choice([0.0, rng.uniform(0.05, 0.3)], p=[0.25, 0.75]))
    centre = rng.uniform(-1.0, 1.0, 2)
    if seed % 3 == 2:  # an L
        shape = np.array([(0, 0), (1, 0), (1, 0.3), (0.3, 0.3), (0.3, 1), (0, 1)], dtype=float)
        angle = rng.uniform(0, 2 * math.pi)
        rotation = np.array(
            [[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]
        )
        vertices = centre + shape @ rotation.T
    else:
        cloud = centre + rng.uniform(-0.7, 0.7, (4, 2))
        vertices = np.asarray(shapely.MultiPoint(cloud).convex_hull.exterior.coords)[:-1]
    regions.append(Polygon(vertices, margin=margin))
    if seed % 2:
        regions.append(Wall((0.0, rng.uniform(-2.0, -1.0)), (rng.uniform(-0.3, 0.3), 1.0), 0.1))
    packed = RegionSet(tuple(regions))
    while True:
        bearing = rng.uniform(0, 2 * math.pi)
        start = (3.5 * math.cos(bearing), 3.5 * math.sin(bearing))
        turn = bearing + math.pi + rng.uniform(-0.8, 0.8)
        goal = (rng.uniform(0.5, 3.5) * math.cos(turn), rng.uniform(0.5, 3.5) * math.sin(turn))
        if float(packed.clearance(np.array([start, goal])).min()) > 0.05:
            return tuple(regions), start, goal


@pytest.mark.parametrize("seed", range(random_cases(12, 200)))
def test_the_route_among_overlapping_regions_is_the_bracketed_shortest(seed: int) -> None:
    regions, start, goal = random_world(seed)
    check_route(regions, start, goal)


@pytest.mark.parametrize("seed", range(100, 100 + random_cases(4, 50)))
def test_the_same_at_four_times_the_size(seed: int) -> None:
    """Radii and distances of several metres (the arithmetic of a circle's covered arcs has
    squares and products of them, which metre-sized worlds hide)."""
    regions, start, goal = random_world(seed)
    grown: list[Region] = []
    for r in regions:
        if isinstance(r, Circle):
            grown.append(Circle(4 * r.x, 4 * r.y, 4 * r.radius))
        elif isinstance(r, Polygon):
            grown.append(Polygon(4 * r.vertices, 4 * r.margin))
        elif isinstance(r, Wall):
            grown.append(Wall((4 * r.point[0], 4 * r.point[1]), r.normal, 4 * r.margin))
    check_route(tuple(grown), (4 * start[0], 4 * start[1]), (4 * goal[0], 4 * goal[1]))


def test_a_route_from_a_circle_s_boundary_follows_it() -> None:
    """The start on the unit circle at (-1, 0), the goal at (3, 0), a square far away: along
    the circle from angle pi to the foot of the goal's tangent, then the tangent (by hand)."""
    square = Polygon([(9, 9), (10, 9), (10, 10), (9, 10)], 0.1)
    path = shortest_path(RegionMap((Circle(0.0, 0.0, 1.0), square)), (-1.0, 0.0), (3.0, 0.0))
    expected = math.pi - math.acos(1 / 3) + math.sqrt(8.0)
    assert path.length == pytest.approx(expected, rel=1e-12)


def test_a_route_squeezes_through_the_point_where_two_circles_touch() -> None:
    """Unit circles at (0, 0) and (0, 2) touch at (0, 1); from (-0.5, 0.9) to (0.5, 0.9) the
    route goes over the first through that point (by hand: two tangents and the arc between)."""
    regions = (Circle(0.0, 0.0, 1.0), Circle(0.0, 2.0, 1.0))
    path = shortest_path(RegionMap(regions), (-0.5, 0.9), (0.5, 0.9))
    # (The touching point is a vertex twice, a foot on each circle.)
    assert route_keeps_out(regions, path) == pytest.approx(path.length, rel=1e-12)
    d = math.hypot(0.5, 0.9)
    foot = math.atan2(0.9, 0.5) + math.acos(1 / d)  # the right-hand tangent's foot, from +x
    expected = 2 * math.sqrt(d * d - 1) + (math.pi - 2 * foot)
    assert path.length == pytest.approx(expected, rel=1e-12)


def test_a_polygon_without_a_margin_is_gone_around() -> None:
    """The square [-1, 1]^2 with no margin between start and goal: over its top by hand, whether
    the way in would cross its edges or run along its diagonal from corner to corner."""
    square = (Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)], 0.0),)
    across = check_route(square, (-3.0, 0.0), (3.0, 0.0))
    assert across.length == pytest.approx(2 * math.hypot(2.0, 1.0) + 2.0, rel=1e-12)
    diagonal = check_route(square, (-3.0, -3.0), (3.0, 3.0))
    assert diagonal.length == pytest.approx(2 * math.hypot(2.0, 4.0), rel=1e-12)


@pytest.mark.parametrize("depth", [1e-4, 5e-4])
def test_a_small_circle_on_a_corner_s_arc_is_gone_around(depth: float) -> None:
    """A circle of radius 2 mm that reaches ``depth`` into the arc of the square's corner (1, 1)
    the route follows (grown by 0.3): the route keeps out of it and stays in the bracket."""
    angle = math.radians(73)
    reach = 0.3 + 0.002 - depth
    tiny = Circle(1 + reach * math.cos(angle), 1 + reach * math.sin(angle), 0.002)
    regions = (Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)], 0.3), tiny)
    path = check_route(regions, (-3.0, 0.0), (3.0, 0.05))
    assert len(path.points) > 6  # around the circle, not along the corner's arc alone


def test_a_route_s_segment_clearance_is_geos_distance() -> None:
    """``segment_clearance`` of short segments (a few cm to a metre, many cutting a corner)
    against a small polygon with a margin, one without (not convex) and a circle: GEOS's distance
    between the segment and the polygon's body (or the circle's centre), less the margin (or
    radius), for segments that keep out of the bodies; ``-inf`` for those that enter one."""
    triangle = Polygon([(0.0, 0.0), (0.4, 0.1), (0.1, 0.5)], 0.05)
    notch = Polygon([(1.0, 0.0), (1.6, 0.0), (1.6, 0.6), (1.3, 0.2), (1.0, 0.6)])
    circle = Circle(1.0, 1.0, 0.2)
    bodies = [shapely.Polygon(p.vertices) for p in (triangle, notch)]
    rng = np.random.default_rng(5)
    corners = np.concatenate([triangle.vertices, notch.vertices])
    a = np.concatenate([rng.uniform(-0.5, 2.0, (300, 2)), corners[rng.integers(0, 8, 300)]])
    a[300:] += rng.normal(0.0, 0.03, (300, 2))  # near a corner
    b = a + rng.uniform(-0.6, 0.6, (600, 2)) * rng.uniform(0.05, 1.0, (600, 1))
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    expected = np.minimum.reduce(
        [
            shapely.distance(lines, bodies[0]) - triangle.margin,
            shapely.distance(lines, bodies[1]),
            shapely.distance(lines, shapely.Point(circle.x, circle.y)) - circle.radius,
        ]
    )
    # A line enters a body when it meets the body's inside (GEOS's relate: interior-interior).
    enters = shapely.relate_pattern(bodies[0], lines, "T********") | shapely.relate_pattern(
        bodies[1], lines, "T********"
    )
    assert 100 < enters.sum() < 500
    lowest = segment_clearance(RegionMap((circle, triangle, notch)), a, b)
    assert np.all(lowest[enters] == -np.inf)
    assert np.allclose(lowest[~enters], expected[~enters], rtol=0.0, atol=1e-12)


def test_an_arc_is_kept_out_of_a_polygon_that_reaches_into_its_disc() -> None:
    """A thin triangle pokes 5 cm into the top of a circle the route goes over (a wall closes
    the way below): the route goes round its tip, not along the circle's arc through it (with
    and without a margin)."""
    circle = Circle(0.0, 0.0, 1.0)
    wall = Wall((0.0, -0.6), (0.0, 1.0))
    for margin in (0.0, 0.02):
        tip = Polygon([(0.0, 0.95), (0.05, 1.3), (-0.05, 1.3)], margin)
        path = check_route((circle, tip, wall), (-3.0, 0.0), (3.0, 0.05))
        assert float(path.points[:, 1].max()) > 1.0  # over the top, round the tip


def test_an_arc_is_kept_out_of_each_circle_that_covers_part_of_it() -> None:
    """A small circle sits on the top of the circle the route goes over, another on its side
    out of the way: the route goes round the first, not along the arc through it."""
    big = Circle(0.0, 0.0, 1.0)
    top, side = Circle(0.2, 1.05, 0.1), Circle(1.05, -0.3, 0.1)
    path = check_route((big, top, side, Wall((0.0, -0.6), (0.0, 1.0))), (-3.0, 0.0), (3.0, 0.05))
    assert float(path.points[:, 1].max()) > 1.1  # over the small circle


def test_a_route_along_an_arc_lists_each_point_it_passes_once() -> None:
    """The route goes over a circle past the feet of the tangents from a small triangle's
    corners (no margin): each is a vertex of the route once (the inner tangents of a point and
    a disc are its outer ones, not nodes of their own)."""
    triangle = Polygon([(2.5, 1.05), (2.7, 1.05), (2.6, 1.25)])
    regions = (Circle(0.0, 0.0, 1.0), triangle, Wall((0.0, -0.6), (0.0, 1.0)))
    path = check_route(regions, (-3.0, 0.0), (3.0, 0.05))
    assert len(path.points) > 4  # feet of the triangle's tangents on the way


@pytest.mark.parametrize("depth", [5e-4, 8e-4])
def test_an_arc_is_refused_where_a_sample_lies_inside_a_polygon(depth: float) -> None:
    """The flat tip of a triangle without a margin reaches ``depth`` (less than half the arcs'
    2 mm sampling) into the top of the circle the route goes over, over 2.5 mm or more of the
    arc: a sample lies inside it, the route goes round the triangle."""
    y = 1.0 - depth
    tip = Polygon([(0.0, y), (0.05, y + 0.02), (-0.05, y + 0.02)])
    regions = (Circle(0.0, 0.0, 1.0), tip, Wall((0.0, -0.6), (0.0, 1.0)))
    path = check_route(regions, (-3.0, 0.0), (3.0, 0.05))
    assert float(path.points[:, 1].max()) == pytest.approx(y + 0.02, abs=1e-12)  # its top


def test_a_tie_goes_to_the_route_passing_on_the_right_in_every_frame() -> None:
    """A circle centred on the line from start to goal: both ways round are equally short; in
    every frame (rotated, shifted) the route passes the circle on its right (over the top,
    seen from the start towards the goal in the first frame)."""
    for angle in np.linspace(0.0, 2 * math.pi, 9)[:-1] + 0.1:
        rotation = np.array(
            [[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]
        )
        shift = 30.0 * np.array([math.cos(3 * angle), math.sin(2 * angle - 1.0)])
        points = rotation @ np.array([(-3.0, 3.0, 0.0), (0.0, 0.0, 0.0)]) + shift[:, None]
        start, goal, centre = points.T
        path = shortest_path(
            RegionMap((Circle(centre[0], centre[1], 1.0),)), tuple(start), tuple(goal)
        )
        back = (path.points - shift) @ rotation
        assert back[:, 1].min() > -1e-9 and back[:, 1].max() > 0.9, angle


def test_refusals_and_an_unreachable_goal() -> None:
    """A start or goal inside a region is refused by its name (the start first when both are);
    an unreachable goal has an infinite length and no points, shape (0, 2)."""
    world = RegionMap((Circle(0.0, 0.0, 1.0), Circle(5.0, 0.0, 1.0)))
    with pytest.raises(ValueError, match="goal"):
        shortest_path(world, (2.5, 0.0), (5.0, 0.0))
    with pytest.raises(ValueError, match="start"):
        shortest_path(world, (0.0, 0.0), (5.0, 0.0))
    # The goal in a pocket closed by three circles around it.
    closed = RegionMap(tuple(Circle(math.cos(t), math.sin(t), 0.9) for t in (0.0, 2.1, 4.2)))
    path = shortest_path(closed, (5.0, 0.0), (0.0, 0.0))
    assert not path.connected and path.points.shape == (0, 2)


def test_a_circle_covers_the_arc_between_the_points_where_the_boundaries_meet() -> None:
    """``_blocked_intervals``: each interval of a disc's boundary that another circle covers ends
    where the two boundaries cross (on both circles, to rounding), at sizes from centimetres to
    tens of metres; ``_arc_free_of_circles``: an arc that starts or ends just past an interval
    is free, one that reaches into it is not."""
    rng = np.random.default_rng(2)
    for scale in (0.05, 1.0, 30.0):
        for _ in range(20):
            ri, rj = scale * rng.uniform(0.2, 2.0, 2)
            d = abs(ri - rj) + (ri + rj - abs(ri - rj)) * rng.uniform(0.02, 0.98)
            angle = rng.uniform(-math.pi, math.pi)
            centres = np.array(
                [[1.0, -2.0], [1.0 + d * math.cos(angle), -2.0 + d * math.sin(angle)]]
            )
            middle, half, covered = _blocked_intervals(centres, np.array([ri, rj]), 0)
            assert not covered and len(middle) == 1
            for end in (middle[0] - half[0], middle[0] + half[0]):
                p = centres[0] + ri * np.array([math.cos(end), math.sin(end)])
                assert math.hypot(*(p - centres[1])) == pytest.approx(rj, abs=1e-12 * scale)
            gap = (2 * math.pi - 2 * half[0]) / 3  # uncovered arcs shorter than this
            lo, hi = middle[0] + half[0] + 1e-6, middle[0] + half[0] + gap
            before = (middle[0] - half[0] - gap, middle[0] - half[0] - 1e-6)
            # The last arc holds the whole interval, its start written a turn later.
            around = middle[0] - half[0] - 0.1 + 2 * math.pi
            arcs = (
                np.array([lo, before[0], lo - 2e-6, around]),
                np.array([hi, before[1], hi, around + 2 * half[0] + 0.2]),
            )
            free = _arc_free_of_circles(*arcs, middle, half)
            assert free.tolist() == [True, True, False, False]


def test_a_segment_that_cuts_a_corner_by_a_hair_is_inside_the_margin() -> None:
    """A segment through a triangle's corner 1e-12 m inside it: inside the margin (0.05 m)."""
    triangle = Polygon([(0.0, 0.0), (0.4, 0.1), (0.1, 0.5)], 0.05)
    v = np.array([0.4, 0.1])
    inward = (np.array([0.0, 0.0]) - v) / math.hypot(0.4, 0.1) + (
        np.array([0.1, 0.5]) - v
    ) / math.hypot(0.3, 0.4)
    inward /= math.hypot(*inward)
    across = np.array([-inward[1], inward[0]])
    p = v + 1e-12 * inward
    lowest = segment_clearance(
        RegionMap((triangle,)), (p - 0.3 * across)[None], (p + 0.3 * across)[None]
    )
    assert lowest[0] <= -0.05 + 1e-9


def test_a_near_tie_goes_to_the_shorter_route_beyond_the_tie_break_s_reach() -> None:
    """The unit circle 1.1e-9 m above the line from (-3, 0) to (3, 0): under it is shorter by
    1.5e-9 m (by hand, two tangents and the arc between, each way).  The tie break may prefer
    a route longer by at most TIE_BREAK times the area between the two (under 12 m^2 here, the
    box [-3, 3] x [-1, 1]): 1.2e-9 m, so the route must go under."""

    def around(e: float, top: bool) -> float:
        total, feet = 0.0, []
        for x in (-3.0, 3.0):
            dist = math.hypot(x, e)
            total += math.sqrt(dist * dist - 1)
            off = math.acos(1 / dist)
            phi = math.atan2(-e, x)
            feet.append(phi - off if top == (x < 0) else phi + off)
        return total + abs(math.remainder(feet[1] - feet[0], 2 * math.pi))

    e = 1.125e-9
    shorter = around(e, top=False)
    assert around(e, top=True) - shorter > TIE_BREAK * 12.0 + 2e-10
    path = shortest_path(RegionMap((Circle(0.0, e, 1.0),)), (-3.0, 0.0), (3.0, 0.0))
    assert path.points[:, 1].max() <= 0.0 and path.length == pytest.approx(shorter, abs=1e-14)


def test_an_arc_is_sampled_at_most_2_mm_apart() -> None:
    """An arc 3 mm long across the top (or the right) of the unit circle, the sharp tip of a
    triangle without a margin 10 micrometres into its middle: the sample there (samples at most
    ARC_SAMPLING, 2 mm, apart: three of them) refuses it."""
    tip = Polygon([(0.0, 1.0 - 1e-5), (0.01, 1.02), (-0.01, 1.02)])
    half = 0.0015
    centre = np.zeros(2)
    assert not _arc_free_of_others([tip], centre, 1.0, math.pi / 2 - half, math.pi / 2 + half)
    assert _arc_free_of_others([tip], centre, 1.0, math.pi / 2 + 1e-4, math.pi / 2 + 0.1)
    # The same across the angle 0 (the rightmost point).
    right = Polygon([(1.0 - 1e-5, 0.0), (1.02, 0.01), (1.02, -0.01)])
    assert not _arc_free_of_others([right], centre, 1.0, -half, half)


def test_a_route_along_a_corner_s_arc_lists_the_foot_of_a_corner_s_tangent_once() -> None:
    """As above on a polygon's corner disc (margin 0.5 m) with the triangle's corner (no margin)
    listed before it (the discs' order is by ``x``): the route from (1, 3) to (3, 1) goes round
    the corner (2, 2), past the foot of the triangle corner's tangent at 45 degrees, once.  By
    hand: two tangents of ``sqrt(2 - 0.25)`` m and an arc of ``pi - 2 arccos(0.5 / sqrt 2)`` rad
    on a radius of 0.5 m."""
    square = Polygon([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)], margin=0.5)
    # A corner on the tangent to the corner disc at 45 degrees, 1.5 sqrt 2 m from its foot.
    foot = 2.0 + 0.5 * math.sqrt(0.5)
    triangle = Polygon([(foot - 1.5, foot + 1.5), (0.5, 4.5), (0.3, 4.0)])
    path = check_route((square, triangle), (1.0, 3.0), (3.0, 1.0))
    by_hand = 2 * math.sqrt(2.0 - 0.25) + 0.5 * (math.pi - 2 * math.acos(0.5 / math.sqrt(2.0)))
    assert path.length == pytest.approx(by_hand, rel=1e-12)
    assert np.any(np.all(np.abs(path.points - foot) < 1e-9, axis=1))  # the foot is on the way


def test_csgraph_reads_a_zero_stored_in_a_sparse_graph_as_an_edge() -> None:
    """What the search's comment on its weights (and the equivalence of a floor of ``-1e-300``
    for ``1e-300``) rests on: scipy's Dijkstra takes a zero stored in a CSR matrix, as the
    search builds it (``coo_matrix(...).tocsr()``), for an edge of weight 0, and a zero of a
    dense array for no edge."""
    weights, rows, cols = np.array([0.0, 1.0]), np.array([0, 1]), np.array([1, 2])
    sparse = coo_matrix((weights, (rows, cols)), shape=(3, 3)).tocsr()
    assert sparse.nnz == 2
    assert dijkstra(sparse, indices=0).tolist() == [0.0, 0.0, 1.0]
    assert dijkstra(sparse.toarray(), indices=0).tolist() == [0.0, math.inf, math.inf]


def test_the_compiled_segment_test_is_geos_distance_to_each_circle() -> None:
    """``segments_free_of_circles`` (the compiled test behind ``segments_free``) against GEOS's
    distance from each segment to each circle's centre, less its radius: a segment is blocked
    when that is below ``-TOLERANCE`` for some circle.  Segments of every length from 0 to
    5 m (many below 1 m, a tenth of length 0, inside a circle or not), near and far from twenty
    circles; cases within 1e-7 m of the tolerance are left out (a tie), and the tie itself is
    checked exactly: a circle of radius ``TOLERANCE`` through whose centre a segment passes
    (clearance exactly ``-TOLERANCE``: free)."""
    from besselnav.planning._visibility_kernel import segments_free_of_circles

    rng = np.random.default_rng(11)
    centres = rng.uniform(-2.0, 2.0, (20, 2))
    radii = rng.uniform(0.05, 0.5, 20)
    a = rng.uniform(-2.5, 2.5, (2000, 2))
    b = a + rng.normal(0.0, 1.0, (2000, 2)) * rng.uniform(0.0, 1.5, (2000, 1))
    b[:200] = a[:200]  # length 0
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    lines[:200] = shapely.points(a[:200])
    gap = np.stack(
        [
            shapely.distance(lines, shapely.Point(*c)) - r
            for c, r in zip(centres, radii, strict=True)
        ],
        axis=1,
    ).min(axis=1)
    clear = np.abs(gap + TOLERANCE) > 1e-7
    free = segments_free_of_circles(a, b, centres, radii, TOLERANCE)
    assert 300 < int((~free[clear]).sum()) < 1700
    assert int((~free[:200]).sum()) > 10  # points inside a circle
    assert np.array_equal(free[clear], gap[clear] >= -TOLERANCE)
    tie = segments_free_of_circles(
        np.array([[-1.0, 0.0]]),
        np.array([[1.0, 0.0]]),
        np.zeros((1, 2)),
        np.array([TOLERANCE]),
        TOLERANCE,
    )
    assert tie.tolist() == [True]
