"""The shortest collision-free path of a point among inflated regions: the path ratio's denominator.

A shortest path among discs (and polygons grown by a margin, whose corners are discs of radius
``margin``) is made of straight segments tangent to the discs and of arcs along their boundaries;
it bends nowhere else (a straight boundary, a wall, cannot bend a shortest path).  So it is the
shortest path in the **tangent visibility graph**: nodes at the start, the goal and the points where
a common tangent of two discs touches them; edges along every tangent segment that stays free, and
along every free arc of a disc's boundary between two of its nodes.  Dijkstra's algorithm on that
graph gives the exact length (up to rounding); :func:`shortest_path` also says when start and goal
are not connected.

Free is decided exactly for circles (the distance from a circle's centre to a segment; the arcs of
a disc's boundary covered by a circle are intervals of angle) and polygons (segment to segment
distances, and whether a segment passes through the body, which alone decides for a polygon
without a margin), and for arcs against polygons and walls by samples 2 mm apart: an arc with a
sample inside one is refused, and one kept may pass between two samples into a polygon's or a
wall's region by 1 mm at most (the clearance is 1-Lipschitz), as a sharp corner of a polygon
without a margin reaching into a disc can.  A tolerance of 1e-9 m lets paths touch boundaries.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.basis import FloatArray
from ..core.obstacles import Polygon, Region, RegionSet, Wall
from .canonical import canonical_regions

#: Clearance at or above -TOLERANCE (m) counts as free: shortest paths touch boundaries.
TOLERANCE = 1e-9
#: Spacing (m) of the samples that check an arc against polygons and walls.
ARC_SAMPLING = 0.002
#: Weight (1/m) of a path's signed area (m^2) beside its length in the search: it decides exact
#: ties only (see shortest_path), and no chosen path is longer than the shortest by more than
#: this times the area between them (1e-8 m for 100 m^2).
TIE_BREAK = 1e-10
#: Segments checked against all circles at once, at most (bounds the temporary arrays).
_BLOCK = 4096


@dataclass(frozen=True)
class ShortestPath:
    """The shortest free path from start to goal.

    ``length`` is ``inf`` when the goal cannot be reached; ``points`` are the path's vertices
    (tangent points), ``(n, 2)``; the arcs between consecutive tangent points on one disc are not
    drawn out.
    """

    length: float
    points: FloatArray

    @property
    def connected(self) -> bool:
        """Whether the goal can be reached (the length is finite)."""
        return math.isfinite(self.length)


class Obstacles(Protocol):
    """What the search reads of a map: its regions, its circles packed in arrays and its
    clearance (:class:`RegionMap`, or the benchmark's ``World``)."""

    @property
    def regions(self) -> tuple[Region, ...]:
        """Every region of the map."""
        ...

    @property
    def circles(self) -> tuple[FloatArray, FloatArray]:
        """The circles' centres ``(n, 2)`` and radii ``(n,)``, m."""
        ...

    def clearance(self, points: ArrayLike) -> FloatArray:
        """The map's clearance (m) at points ``(..., 2)`` (m), shape ``(...)``: the least over
        its regions, negative inside one."""
        ...


@dataclass(frozen=True, eq=False)
class RegionMap:
    """Regions as :class:`Obstacles`: a :class:`besselnav.core.obstacles.RegionSet` with its
    circles as one ``(centres, radii)`` pair."""

    regions: tuple[Region, ...]
    packed: RegionSet = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "packed", RegionSet(tuple(self.regions)))

    @property
    def circles(self) -> tuple[FloatArray, FloatArray]:
        """The circles' centres ``(n, 2)`` and radii ``(n,)``, m."""
        return self.packed.centres, self.packed.radii

    def clearance(self, points: ArrayLike) -> FloatArray:
        """The regions' clearance (m) at points ``(..., 2)`` (m), shape ``(...)``
        (:meth:`besselnav.core.obstacles.RegionSet.clearance`)."""
        return self.packed.clearance(points)


def discs(world: Obstacles) -> tuple[FloatArray, FloatArray]:
    """Centres ``(n, 2)`` and radii ``(n,)`` (m) of every disc a shortest path may bend around: the
    world's circles (first, in their order), then the polygons' corners, each once (a vertex
    that two polygons share with the same margin is one disc) and sorted by ``(x, y, r)``, so
    that neither the polygons' order nor their vertices' does.  A path's vertices lie on these
    discs' boundaries, and between two of them on one disc it follows the boundary."""
    centres, radii = world.circles
    corners = sorted(
        {
            (float(x), float(y), float(region.margin))
            for region in world.regions
            if isinstance(region, Polygon)
            for x, y in region.vertices
        }
    )
    extra = np.array(corners, dtype=np.float64).reshape(-1, 3)
    return np.concatenate([centres, extra[:, :2]]).reshape(-1, 2), np.concatenate(
        [radii, extra[:, 2]]
    )


def _tangents(
    c1: FloatArray, r1: FloatArray, c2: FloatArray, r2: FloatArray, side: float, sign: float
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Common tangents of disc pairs: touching points on each, and whether the tangent exists.

    With unit normal ``n`` the line ``n.x + k = 0`` lies at signed distance ``r1`` from ``c1`` and
    ``side r2`` from ``c2`` (``side`` +1 for an outer tangent, -1 for an inner one), so
    ``n.(c2 - c1) = side r2 - r1`` and ``n = (q/D) u + sign sqrt(1 - (q/D)^2) v`` with ``u`` the
    unit vector from ``c1`` to ``c2`` and ``v`` its left normal.  The feet are ``c1 - r1 n`` and
    ``c2 - side r2 n``.
    """
    d = c2 - c1
    distance = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        u = d / distance[:, None]
        q = (side * r2 - r1) / distance
        valid = (distance > 0.0) & (np.abs(q) <= 1.0)
        w = np.sqrt(np.clip(1.0 - q * q, 0.0, None))
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    n = q[:, None] * u + sign * w[:, None] * v
    return c1 - r1[:, None] * n, c2 - (side * r2)[:, None] * n, valid


def _point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from points ``p (..., 2)`` to segments ``[a, b]`` (broadcasting), m."""
    ab = b - a
    length2 = np.einsum("...k,...k->...", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(length2 > 0, np.einsum("...k,...k->...", p - a, ab) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    nearest = a + t[..., None] * ab
    return np.asarray(np.hypot(*np.moveaxis(p - nearest, -1, 0)))


def _segments_meet(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Whether segments ``[a, b]`` and ``[c, d]`` cross properly (broadcasting)."""

    def cross(o: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
        return np.asarray(
            (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1])
            - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])
        )

    d1, d2 = cross(c, d, a), cross(c, d, b)
    d3, d4 = cross(a, b, c), cross(a, b, d)
    return np.asarray((d1 * d2 < 0) & (d3 * d4 < 0))


def _enters_body(polygon: Polygon, a: FloatArray, b: FloatArray) -> NDArray[np.bool_]:
    """Whether each segment ``[a_i, b_i]`` passes through the inside of ``polygon``'s body (not
    its margin) deeper than :data:`TOLERANCE`.

    Between two consecutive points where a segment meets the body's boundary it lies wholly
    inside or wholly outside (or along an edge), so the middles of those pieces decide.  The
    points are among the segment's ends and its crossings with the edges' lines (a vertex lies
    on the lines of its two edges, and one of a run of edges along the segment's line ends it);
    a superset does no harm (more pieces, each still decided by its middle).
    Needed without a margin: a segment from corner to corner across the body, or through it,
    is at distance 0 from the edges, the clearance of a segment that touches them from outside.
    """
    v0 = np.asarray(polygon.vertices, dtype=float)
    edge = np.roll(v0, -1, axis=0) - v0
    ab = b - a
    to_vertex = v0[None] - a[:, None, :]  # (m, k, 2)

    def cross(p: FloatArray, q: FloatArray) -> FloatArray:
        return np.asarray(p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0])

    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = cross(edge[None], to_vertex) / cross(edge[None], ab[:, None, :])
    ends = np.broadcast_to(np.array([0.0, 1.0]), (len(a), 2))
    t = np.concatenate([ends, crossing], axis=1)
    t = np.sort(np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0), axis=1)
    middle = 0.5 * (t[:, 1:] + t[:, :-1])
    points = a[:, None, :] + middle[..., None] * ab[:, None, :]
    return np.asarray((polygon.clearance(points) < -polygon.margin - TOLERANCE).any(axis=1))


def segments_free(world: Obstacles, a: FloatArray, b: FloatArray) -> NDArray[np.bool_]:
    """Whether each segment ``[a_i, b_i]`` keeps clear of every region (to :data:`TOLERANCE`)."""
    # numba loads only when a segment is tested: the CLI's parser imports this module (through
    # the bench's suites) for every command.
    from ._visibility_kernel import segments_free_of_circles

    centres, radii = world.circles
    free = segments_free_of_circles(a, b, centres, radii, TOLERANCE)
    others = [r for r in world.regions if isinstance(r, Polygon | Wall)]
    if others and free.any():
        keep = np.flatnonzero(free)
        rest = RegionMap(tuple(others))
        free[keep] = segment_clearance(rest, a[keep], b[keep]) >= -TOLERANCE
    return free


def segment_clearance(world: Obstacles, a: FloatArray, b: FloatArray) -> FloatArray:
    """Lowest clearance (m) along each segment ``[a_i, b_i]`` to the world's regions, shape (m,).

    Exact for circles, walls and the polygons a segment keeps out of (the clearance to a
    half-plane is linear along a segment, to a polygon the distance between segments less the
    margin); ``-inf`` for a segment that enters a polygon's body (an end inside it, or a piece
    between two of the points where it meets the edges deeper inside than :data:`TOLERANCE`),
    whose clearance there is below ``-margin`` and not computed.
    """
    centres, radii = world.circles
    lowest = np.full(len(a), np.inf)
    if len(radii):
        for start in range(0, len(a), _BLOCK):
            sa, sb = a[start : start + _BLOCK, None, :], b[start : start + _BLOCK, None, :]
            distance = _point_segment_distance(centres[None, :, :], sa, sb)
            lowest[start : start + _BLOCK] = (distance - radii).min(axis=1)
    for region in world.regions:
        if isinstance(region, Wall):
            lowest = np.minimum(lowest, np.minimum(region.clearance(a), region.clearance(b)))
        elif isinstance(region, Polygon):
            v0 = np.asarray(region.vertices, dtype=float)
            v1 = np.roll(v0, -1, axis=0)
            ends = np.minimum(
                _point_segment_distance(a[:, None, :], v0[None], v1[None]),
                _point_segment_distance(b[:, None, :], v0[None], v1[None]),
            ).min(axis=1)
            corners = np.minimum(
                _point_segment_distance(v0[None], a[:, None, :], b[:, None, :]),
                _point_segment_distance(v1[None], a[:, None, :], b[:, None, :]),
            ).min(axis=1)
            crossing = _segments_meet(a[:, None, :], b[:, None, :], v0[None], v1[None]).any(axis=1)
            distance = np.where(crossing, 0.0, np.minimum(ends, corners))
            inside = (region.clearance(a) < -region.margin) | (region.clearance(b) < -region.margin)
            distance = np.where(inside | _enters_body(region, a, b), -np.inf, distance)
            lowest = np.minimum(lowest, distance - region.margin)
    return lowest


def _blocked_intervals(
    centres: FloatArray, radii: FloatArray, i: int
) -> tuple[FloatArray, FloatArray, bool]:
    """Angles ``(middle, half_width)`` of disc ``i``'s boundary covered by the other discs,
    and whether the whole boundary is covered."""
    d = centres - centres[i]
    distance = np.hypot(d[:, 0], d[:, 1])
    others = np.arange(len(radii)) != i
    overlap = others & (distance < radii[i] + radii - TOLERANCE)
    if np.any(overlap & (distance + radii[i] <= radii + TOLERANCE)):
        return np.empty(0), np.empty(0), True  # inside another circle
    overlap &= distance + radii > radii[i] + TOLERANCE  # a circle inside i covers no boundary
    dd, rj = distance[overlap], radii[overlap]
    cos_half = np.clip((radii[i] ** 2 + dd**2 - rj**2) / (2 * radii[i] * dd), -1.0, 1.0)
    middle = np.arctan2(d[overlap, 1], d[overlap, 0])
    return middle, np.arccos(cos_half), False


def _arc_free_of_circles(
    lo: FloatArray, hi: FloatArray, middle: FloatArray, half: FloatArray
) -> FloatArray:
    """Whether arcs ``[lo, hi]`` (angles, ``0 <= hi - lo <= 2 pi``) miss every blocked interval
    ``[middle - half, middle + half]``."""
    if not len(middle):
        return np.ones(len(lo), dtype=bool)
    two_pi = 2 * math.pi
    # Each interval relative to the arc's start: [s, s + 2 half], s in [0, 2 pi).
    s = np.mod(middle[None, :] - half[None, :] - lo[:, None], two_pi)
    width = (hi - lo)[:, None]
    hits = (s < width) | (s + 2 * half[None, :] > two_pi)
    return np.asarray(~hits.any(axis=1))


def _arc_free_of_others(
    others: list[Polygon | Wall], centre: FloatArray, radius: float, lo: float, hi: float
) -> bool:
    """Whether the arc keeps clear of the polygons and walls ``others`` (sampled, see module)."""
    if not others:
        return True
    count = max(2, math.ceil(radius * (hi - lo) / ARC_SAMPLING) + 1)
    angles = np.linspace(lo, hi, count)
    points = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    # A sample inside a region refuses the arc (it was let 1 mm in before: a route crossed the
    # tip of a polygon without a margin reaching 0.8 mm into a circle's arc); between samples
    # an arc can still dip into a region by half a step at most (the clearance is 1-Lipschitz).
    return all(float(r.clearance(points).min()) >= -TOLERANCE for r in others)


def shortest_path(
    world: Obstacles, start: tuple[float, float], goal: tuple[float, float]
) -> ShortestPath:
    """The shortest path for a point from ``start`` to ``goal`` among ``world``'s regions.

    Raises
    ------
    ValueError
        If ``start`` or ``goal`` lies inside a region.
    """
    for name, point in (("start", start), ("goal", goal)):
        if float(world.clearance(np.asarray(point, dtype=float))) < -TOLERANCE:
            raise ValueError(f"{name} {tuple(point)} lies inside a region")
    if tuple(map(float, start)) == tuple(map(float, goal)):
        return ShortestPath(0.0, np.array([start, start], dtype=float))  # no segment to find
    # The graph of the map's one writing: the same path whatever the order of the regions, the
    # orientation of the polygons, or duplicates and nested circles (see .canonical).
    world = RegionMap(canonical_regions(world.regions))
    centres, radii = discs(world)
    count = len(radii)
    # Discs of radius 0 (corners of polygons without a margin) and the two end points are nodes.
    points = np.vstack([centres, np.asarray([start, goal], dtype=float)])
    sizes = np.concatenate([radii, [0.0, 0.0]])
    source, target = count, count + 1
    i, j = np.triu_indices(len(sizes), k=1)
    feet_a, feet_b, owner_a, owner_b = [], [], [], []
    for side, sign in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
        keep = np.ones(len(i), dtype=bool)
        if side < 0:  # inner tangents duplicate the outer ones when a disc is a point
            keep = (sizes[i] > 0) & (sizes[j] > 0)
        ta, tb, valid = _tangents(points[i], sizes[i], points[j], sizes[j], side, sign)
        keep &= valid
        feet_a.append(ta[keep])
        feet_b.append(tb[keep])
        owner_a.append(i[keep])
        owner_b.append(j[keep])
    a, b = np.concatenate(feet_a), np.concatenate(feet_b)
    oa, ob = np.concatenate(owner_a), np.concatenate(owner_b)
    # Segments that enter a region (their feet included) are not free.
    free = segments_free(world, np.ascontiguousarray(a), np.ascontiguousarray(b))
    a, b, oa, ob = a[free], b[free], oa[free], ob[free]

    # Nodes: one per point disc, one per foot on a disc of positive radius.
    on_disc = sizes > 0
    node_xy: list[FloatArray] = [points]  # node k < len(points) is disc k's point (if radius 0)
    next_id = len(points)

    def node_ids(feet: FloatArray, owner: NDArray[Any]) -> NDArray[np.int64]:
        nonlocal next_id
        ids = owner.astype(np.int64).copy()
        round_ = on_disc[owner]
        ids[round_] = next_id + np.arange(int(round_.sum()))
        next_id += int(round_.sum())
        node_xy.append(feet[round_])
        return ids

    ia, ib = node_ids(a, oa), node_ids(b, ob)
    xy = np.vstack(node_xy)
    owners = np.concatenate([np.arange(len(points)), oa[on_disc[oa]], ob[on_disc[ob]]])
    rows: list[NDArray[Any]] = [ia, ib]
    cols: list[NDArray[Any]] = [ib, ia]
    weights: list[FloatArray] = [np.hypot(*(b - a).T)] * 2

    # Arcs along each disc between consecutive feet, where free.
    circle_count = len(world.circles[1])
    others = [r for r in world.regions if isinstance(r, Polygon | Wall)]
    for disc in np.flatnonzero(on_disc):
        nodes = np.flatnonzero((owners == disc) & (np.arange(len(owners)) >= len(points)))
        if len(nodes) < 2:
            continue
        offset = xy[nodes] - points[disc]
        angle = np.arctan2(offset[:, 1], offset[:, 0])
        order = np.argsort(angle)
        nodes, angle = nodes[order], angle[order]
        lo = angle
        hi = np.append(angle[1:], angle[0] + 2 * math.pi)
        if disc < circle_count:
            middle, half, covered = _blocked_intervals(*world.circles, int(disc))
        else:
            # A polygon's corner: the circles cover intervals of its boundary as they do a
            # circle's (its own polygon bounds the arc, checked with the others below).
            centres_c, radii_c = world.circles
            middle, half, covered = _blocked_intervals(
                np.vstack([centres_c, points[disc][None]]),
                np.append(radii_c, sizes[disc]),
                len(radii_c),
            )
        if covered:
            continue
        ok = _arc_free_of_circles(lo, hi, middle, half)
        # Only the polygons and walls that reach into the disc can cover part of its boundary.
        near = [r for r in others if float(r.clearance(points[disc])) < sizes[disc] + TOLERANCE]
        for k in map(int, np.flatnonzero(ok)):
            if not _arc_free_of_others(near, points[disc], float(sizes[disc]), lo[k], hi[k]):
                continue
            m = (k + 1) % len(nodes)
            length = float(sizes[disc]) * float(hi[k] - lo[k])
            rows += [nodes[k : k + 1], nodes[m : m + 1]]
            cols += [nodes[m : m + 1], nodes[k : k + 1]]
            weights += [np.array([length]), np.array([length])]

    # One edge per pair of nodes, the shortest (a sparse matrix would add duplicates up).  An
    # edge of length 0 (two nodes at one point) stays an edge either way: csgraph reads a zero
    # stored in a sparse matrix as an edge of weight 0 (only a dense array's zeros are no
    # edges), and the weights below are floored at 1e-300 all the same.
    row, col, weight = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    order = np.lexsort((weight, col, row))
    row, col, weight = row[order], col[order], weight[order]
    first = np.ones(len(row), dtype=bool)
    first[1:] = (row[1:] != row[:-1]) | (col[1:] != col[:-1])
    row, col, weight = row[first], col[first], weight[first]
    # Ties between shortest paths (a world symmetric about the line from start to goal) go to
    # the one that passes its regions on the right, i.e. the least signed area between it and
    # that line: each directed edge a -> b adds TIE_BREAK times its share of the shoelace sum,
    # (a - s) x (b - s) / 2, which no rotation or translation of the world changes, so the same
    # path is found in every frame.  (Rounding, which does change, decided such ties before.)
    rel_a, rel_b = xy[row] - xy[source], xy[col] - xy[source]
    area = 0.5 * (rel_a[:, 0] * rel_b[:, 1] - rel_a[:, 1] * rel_b[:, 0])
    from scipy.sparse import coo_matrix  # here: scipy.sparse costs ~0.3 s to import
    from scipy.sparse.csgraph import dijkstra

    graph = coo_matrix(
        (np.maximum(weight + TIE_BREAK * area, 1e-300), (row, col)), shape=(len(xy), len(xy))
    ).tocsr()
    distances, predecessors = dijkstra(graph, indices=source, return_predecessors=True)
    if not math.isfinite(float(distances[target])):
        return ShortestPath(math.inf, np.empty((0, 2)))
    path = [target]
    while path[-1] != source:
        path.append(int(predecessors[path[-1]]))
    path.reverse()
    edge = {(int(r), int(c)): float(w) for r, c, w in zip(row, col, weight, strict=True)}
    length = math.fsum(edge[(a, b)] for a, b in itertools.pairwise(path))
    return ShortestPath(length, xy[path])
