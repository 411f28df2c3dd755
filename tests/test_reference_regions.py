"""Regions against independent references: exact rational geometry (sympy) for the polygon's
self-crossing check, eq. (4) for a circle's constraint, and dense sampling for the clearances
of regions moved into a goal's frame."""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import ClassVar

import numpy as np
import pytest
from sympy import Point, Rational, Segment

from besselnav import Circle, Goal, Polygon, Wall
from besselnav.core import region_protocol
from besselnav.core.obstacles import RegionSet, Shape, clearances, register_shape


def sympy_is_simple(vertices: list[tuple[int, int]]) -> bool:
    """A closed polygon is simple when its non-neighbouring edges do not meet at all and its
    neighbouring edges meet only in their shared vertex; in exact arithmetic (sympy)."""
    points = [Point(Rational(x), Rational(y)) for x, y in vertices]
    n = len(points)
    if len(set(points)) < n:
        return False
    edges = [Segment(points[k], points[(k + 1) % n]) for k in range(n)]
    for i, j in itertools.combinations(range(n), 2):
        common = edges[i].intersection(edges[j])
        if not common:
            continue
        neighbours = j == i + 1 or (i == 0 and j == n - 1)
        if not neighbours:
            return False
        shared = points[j] if j == i + 1 else points[0]
        if any(not (isinstance(c, Point) and c == shared) for c in common):
            return False
    return True


def random_grid_polygons(
    count: int, seed: int, most_vertices: int = 5
) -> list[list[tuple[int, int]]]:
    # Small integer grids make collinear edges, touching vertices and overlaps common.
    rng = np.random.default_rng(seed)
    return [
        [
            tuple(int(v) for v in rng.integers(0, 4, size=2))
            for _ in range(int(rng.integers(3, most_vertices + 1)))
        ]
        for _ in range(count)
    ]


def polygon_accepted(vertices: list[tuple[int, int]]) -> bool:
    """Whether ``Polygon`` accepts ``vertices``; a refusal must be for crossing itself."""
    try:
        Polygon(vertices)
    except ValueError as error:
        assert "crosses itself" in str(error)
        return False
    return True


@pytest.mark.parametrize("seed", [0, 1])
def test_self_crossing_check_agrees_with_exact_geometry(seed) -> None:
    checked = {True: 0, False: 0}
    for vertices in random_grid_polygons(50, seed):
        simple = sympy_is_simple(vertices)
        assert polygon_accepted(vertices) == simple, vertices
        checked[simple] += 1
    assert min(checked.values()) >= 5  # both kinds were drawn


@pytest.mark.parametrize(
    "vertices",
    [
        [(0, 0), (2, 0), (1, 0), (1, 1)],  # neighbouring edges folding back along a line
        [(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)],  # a vertex touching a non-neighbouring edge
        [(0, 0), (2, 0), (2, 2), (0, 2), (2, 0)],  # a repeated vertex
        [(0, 0), (3, 0), (3, 1), (1, 0), (1, 2)],  # an edge overlapping another along a line
    ],
)
def test_polygons_that_touch_themselves_are_refused(vertices) -> None:
    assert not sympy_is_simple(vertices)
    with pytest.raises(ValueError, match="crosses itself"):
        Polygon(vertices)


def test_circle_constraint_is_eq_4() -> None:
    # phi(X) = delta - |X - X_obs|, written out.
    circle = Circle(0.3, -1.2, 0.3)
    points = np.array([[0.3, -1.2], [1.0, 2.0], [0.6, -1.2], [-0.5, -0.4]])
    expected = [0.3 - math.hypot(x - 0.3, y + 1.2) for x, y in points]
    np.testing.assert_allclose(circle.phi(points), expected, rtol=1e-15, atol=1e-16)


def rotate_into(goal_theta: float, goal_xy: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World points seen from a frame at ``goal_xy`` turned by ``goal_theta`` (clockwise
    rotation of the offsets), written out with cos and sin."""
    c, s = math.cos(goal_theta), math.sin(goal_theta)
    offset = points - goal_xy
    return np.c_[c * offset[:, 0] + s * offset[:, 1], -s * offset[:, 0] + c * offset[:, 1]]


@pytest.mark.parametrize(
    "region",
    [Circle(1.0, 2.0, 0.5), Polygon([[0, 0], [2, 0], [1, 1.5]], 0.1), Wall((0.5, 1.0), (1, 2))],
)
def test_a_region_in_the_goal_frame_is_the_same_set(region) -> None:
    """Sampled densely, the moved region's clearance at the moved points is the original's, for
    a goal whose rotation is far from its own transpose (theta_g = 1.1 rad)."""
    goal = Goal(0.7, -0.4, 1.1)
    moved = region.in_goal_frame(goal)
    points = np.random.default_rng(1).uniform(-3, 3, size=(400, 2))
    np.testing.assert_allclose(
        moved.clearance(rotate_into(1.1, np.array([0.7, -0.4]), points)),
        region.clearance(points),
        atol=1e-12,
    )


def test_wall_normal_is_normalised_and_its_dict_names_every_field() -> None:
    wall = Wall((1.0, -2.0), (3.0, 4.0), margin=0.25)
    assert wall.normal == pytest.approx((0.6, 0.8), rel=1e-15)
    assert wall.to_dict() == {
        "shape": "wall",
        "point": [1.0, -2.0],
        "normal": list(wall.normal),
        "margin": 0.25,
    }
    # Clearance is the signed distance to the line, minus the margin: at (1, -2) + 2 n it is 1.75.
    assert float(wall.clearance(np.array([1.0 + 1.2, -2.0 + 1.6]))) == pytest.approx(1.75)


def test_dicts_of_circles_and_polygons() -> None:
    assert Circle(0.5, -1.0, 0.2).to_dict() == {
        "shape": "circle",
        "x": 0.5,
        "y": -1.0,
        "radius": 0.2,
    }
    square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    assert Polygon(square, 0.1).to_dict() == {"shape": "polygon", "vertices": square, "margin": 0.1}


def test_clearances_stack_one_row_per_region() -> None:
    regions = (Circle(0.0, 0.0, 1.0), Wall((0.0, 2.0), (0.0, -1.0)))
    points = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 3.0]])
    expected = [[-1.0, 4.0, 2.0], [2.0, -2.0, -1.0]]
    np.testing.assert_allclose(clearances(regions, points), expected, atol=1e-15)
    # Documented shape (len(regions), ...): for any shape of points, none included.
    assert clearances((), points).shape == (0, 3)
    assert clearances((), np.zeros(2)).shape == (0,)
    assert clearances((), np.zeros((4, 5, 2))).shape == (0, 4, 5)
    assert clearances(regions, np.zeros((4, 5, 2))).shape == (2, 4, 5)


def _box_clearance(points: np.ndarray, low: tuple[float, float], high: tuple[float, float]):
    """Signed distance to an axis-aligned box, by the textbook formula (outside: the distance to
    the clamped point; inside: minus the distance to the nearest side)."""
    lo, hi = np.asarray(low), np.asarray(high)
    outside = np.linalg.norm(points - np.clip(points, lo, hi), axis=-1)
    inside = np.min(np.concatenate([points - lo, hi - points], axis=-1), axis=-1)
    return np.where(outside > 0, outside, -inside)


@pytest.mark.parametrize(
    ("vertices", "low", "high"),
    [
        # A rectangle whose vertices make x_k / y_(k+1) and x_(k+1) y_k sum alike: a signed area
        # computed with a wrong operation could come out zero and refuse it.
        ([(-1, 1), (2, 1), (2, 2), (-1, 2)], (-1, 1), (2, 2)),
        # Extra vertices along the vertical left side: the corner (-1, 0) is collinear with the
        # non-neighbouring edge from (-1, 3) to (-1, 1), below it; collinear is not touching.
        ([(-1, 0), (2, 0), (2, 4), (-1, 4), (-1, 3), (-1, 1)], (-1, 0), (2, 4)),
    ],
)
def test_simple_rectangles_are_accepted_with_their_box_distance(vertices, low, high) -> None:
    points = np.random.default_rng(5).uniform(-3, 5, size=(500, 2))
    polygon = Polygon(vertices)
    np.testing.assert_allclose(
        polygon.clearance(points), _box_clearance(points, low, high), atol=1e-12
    )


# -- many regions at once: RegionSet against the clearances written out by hand ------------------


def by_hand(circles: list[Circle], walls: list[Wall], points: np.ndarray) -> np.ndarray:
    """Per point, per region: ``|p - c| - r`` for circles, ``(p - q) . n / |n|`` for walls
    (margin 0), circles first as listed, then walls."""
    columns = [np.hypot(points[..., 0] - c.x, points[..., 1] - c.y) - c.radius for c in circles]
    for wall in walls:
        (qx, qy), (nx, ny) = wall.point, wall.normal
        length = math.hypot(nx, ny)
        columns.append(((points[..., 0] - qx) * nx + (points[..., 1] - qy) * ny) / length)
    return np.stack(columns, axis=-1)


def scattered_circles(count: int, seed: int) -> list[Circle]:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-20.0, 20.0, size=(count, 2))
    return [Circle(float(x), float(y), float(r)) for (x, y), r in
            zip(centres, rng.uniform(0.1, 1.5, count), strict=True)]  # fmt: skip


def point_clouds(seed: int) -> list[np.ndarray]:
    """A tight cluster far from the origin, a wide cloud, a single point, a (3, 4, 2) block."""
    rng = np.random.default_rng(seed)
    return [
        np.array([13.0, -7.0]) + rng.normal(scale=0.3, size=(25, 2)),
        rng.uniform(-25.0, 25.0, size=(200, 2)),
        np.array([[3.0, 11.0]]),
        rng.uniform(-5.0, 15.0, size=(3, 4, 2)),
    ]


@pytest.mark.parametrize("count", [0, 1, 2, 5, 40])
@pytest.mark.parametrize("with_wall", [False, True])
def test_a_region_set_is_the_lowest_clearance_of_its_regions(count, with_wall) -> None:
    """Circles packed in arrays (culled above 16 of them), one circle by numpy, walls one by
    one: the set's clearance is the minimum of the clearances by hand, at points of any shape,
    and its nearest region the first with that minimum."""
    circles = scattered_circles(count, seed=count)
    walls = [Wall((0.0, -30.0), (0.3, 1.0))] if with_wall else []
    regions = RegionSet(tuple(circles) + tuple(walls))
    for points in point_clouds(seed=count + 7):
        if not circles and not walls:
            assert regions.clearance(points).shape == points.shape[:-1]
            assert np.all(regions.clearance(points) == np.inf)
            continue
        expected = by_hand(circles, walls, points)
        got = regions.clearance(points)
        assert got.shape == points.shape[:-1]
        np.testing.assert_allclose(got, expected.min(axis=-1), rtol=0, atol=1e-12)
        for point, row in zip(
            points.reshape(-1, 2), expected.reshape(-1, len(circles) + len(walls)), strict=True
        ):
            assert regions.nearest(point) == int(np.argmin(row))


@pytest.mark.parametrize("seed", [2, 3, 4, 5])
def test_self_crossing_check_agrees_with_exact_geometry_on_many_lattice_polygons(seed) -> None:
    """More lattice polygons (up to 7 vertices on a 4 x 4 grid), where edges touching at a
    vertex, collinear edges and overlaps are common: accepted exactly when exact geometry
    finds the polygon simple."""
    for vertices in random_grid_polygons(150, seed, most_vertices=7):
        assert polygon_accepted(vertices) == sympy_is_simple(vertices), vertices


def test_the_edges_of_a_polygon_at_a_vertex_height_count_once() -> None:
    """A diamond with vertices at (+-1, 0), (0, +-1): the point (0.2, 0) lies inside, level with
    two vertices; its clearance is minus its distance to the nearest edge, 0.8 / sqrt(2).  Level
    with them outside, (1.2, 0) is 0.2 from the vertex (1, 0)."""
    diamond = Polygon([(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])
    assert float(diamond.clearance(np.array([0.2, 0.0]))) == pytest.approx(-0.8 / math.sqrt(2))
    assert float(diamond.clearance(np.array([1.2, 0.0]))) == pytest.approx(0.2)
    assert float(diamond.clearance(np.array([-0.2, 0.0]))) == pytest.approx(-0.8 / math.sqrt(2))


def test_polygon_clearances_at_points_of_any_shape_are_those_point_by_point() -> None:
    polygon = Polygon([(0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 2.0)], margin=0.1)
    points = np.random.default_rng(3).uniform(-1.0, 4.0, size=(3, 4, 2))
    one_by_one = [float(polygon.clearance(p)) for p in points.reshape(-1, 2)]
    got = polygon.clearance(points)
    assert got.shape == (3, 4)
    np.testing.assert_allclose(got.ravel(), one_by_one, rtol=0, atol=1e-15)


def test_bounds_and_outlines_written_out() -> None:
    """Bounds ``(x_min, x_max, y_min, y_max)`` and outlines, by hand."""
    assert Circle(1.0, -2.0, 0.5).bounds() == (0.5, 1.5, -2.5, -1.5)
    polygon = Polygon([(2.0, 1.0), (5.0, -1.0), (0.0, 4.0)], margin=0.25)
    assert polygon.bounds() == (-0.25, 5.25, -1.25, 4.25)
    np.testing.assert_array_equal(
        polygon.outline(10.0), [[2.0, 1.0], [5.0, -1.0], [0.0, 4.0], [2.0, 1.0]]
    )
    # A wall through (1, 2) facing +y: its line runs along x, `reach` each way of the point.
    np.testing.assert_allclose(Wall((1.0, 2.0), (0.0, 3.0)).outline(5.0), [[-4.0, 2.0], [6.0, 2.0]])
    # Facing (1, 1) / sqrt(2): along (-1, 1) / sqrt(2) first, then (1, -1) / sqrt(2).
    s = 2.0 / math.sqrt(2.0)
    np.testing.assert_allclose(
        Wall((0.0, 0.0), (1.0, 1.0)).outline(2.0), [[-s, s], [s, -s]], atol=1e-15
    )


def test_a_vertex_list_of_triples_is_refused_naming_the_parameter() -> None:
    with pytest.raises(ValueError, match=r"obstacle\.vertices"):
        Polygon([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclasses.dataclass(frozen=True)
class Blob(Shape):
    """A region of one's own, for what :class:`Shape` provides (its geometry is not used)."""

    SHAPE: ClassVar[str] = "blob"
    PARAMETERS: ClassVar[dict[str, str]] = {
        "centre": "point",
        "corners": "points",
        "anchor": "points",
        "size": "number",
    }
    centre: tuple[float, float]
    corners: np.ndarray
    anchor: np.ndarray
    size: float


def test_a_shape_of_ones_own_is_described_from_its_parameters() -> None:
    blob = Blob(
        (1.0, 2.5), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), np.array([[4.0, 4.0]]), 0.125
    )
    assert (
        blob.describe()
        == "blob centre (1, 2.5), corners of 3 points, anchor of 1 points, size 0.125"
    )


def test_a_shape_name_is_registered_once(monkeypatch) -> None:
    """The same class may be registered again; another class under a taken name may not."""
    # The table register_shape writes to is its own module's (besselnav.core.obstacles gives it).
    monkeypatch.setattr(region_protocol, "SHAPES", dict(region_protocol.SHAPES))
    assert register_shape(Blob) is Blob
    assert register_shape(Blob) is Blob
    assert region_protocol.SHAPES["blob"] is Blob

    class Impostor(Blob):
        pass

    with pytest.raises(ValueError, match="already"):
        register_shape(Impostor)


def test_grown_regions_and_a_wall_described_by_hand() -> None:
    """Growing adds to the radius or the margin (the benchmark grows regions by the robot's
    radius); a wall's description names its point and its (unit) normal."""
    assert Circle(1.0, 2.0, 0.5).grown(0.25) == Circle(1.0, 2.0, 0.75)
    assert Polygon([(0, 0), (1, 0), (0, 1)], margin=0.1).grown(0.25).margin == pytest.approx(0.35)
    assert Wall((1.0, 2.0), (0.0, 1.0), 0.5).grown(0.25).margin == 0.75
    wall = Wall((1.0, 2.0), (3.0, 4.0), 0.5)
    assert wall.describe() == "wall through (1, 2) facing (0.6, 0.8), margin 0.5 m"


def test_culling_many_circles_keeps_a_large_one_whose_centre_is_far() -> None:
    """Among 20 circles, the nearest to points around the origin is one of radius 9 centred 10
    away (clearance 1), though a small one centred 3 away is nearer by its centre (clearance
    2.9): culling judges circles by their clearance, not by their centres."""
    far = [Circle(50.0 + 3.0 * k, 50.0, 0.5) for k in range(18)]
    circles = [Circle(10.0, 0.0, 9.0), Circle(0.0, 3.0, 0.1), *far]
    points = np.random.default_rng(5).normal(scale=0.01, size=(30, 2))
    expected = by_hand(circles, [], points).min(axis=-1)
    np.testing.assert_allclose(RegionSet(tuple(circles)).clearance(points), expected, atol=1e-12)


def test_a_vertex_on_a_straight_edge_is_accepted() -> None:
    """Three vertices in a row along one edge (neighbouring edges continuing in the same
    direction, however short) make a simple polygon: exact geometry agrees."""
    vertices = [(0.0, 0.0), (0.25, 0.0), (0.5, 0.0), (0.5, 0.5)]
    assert sympy_is_simple([(0, 0), (1, 0), (2, 0), (2, 2)])  # the same shape, scaled by 4
    assert Polygon(vertices).bounds() == (0.0, 0.5, 0.0, 0.5)


def test_a_region_class_needs_a_shape_name_and_a_polygon_keeps_its_vertices() -> None:
    class Nameless(Shape):
        pass

    with pytest.raises(TypeError, match="SHAPE"):
        register_shape(Nameless)
    polygon = Polygon([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    with pytest.raises(ValueError):  # read-only: its edges were computed from these
        polygon.vertices[0, 0] = 5.0


@pytest.mark.parametrize("circles", [0, 1, 2, 7])
@pytest.mark.parametrize("with_others", [False, True])
def test_the_clearance_at_one_point_is_the_region_sets_clearance_to_the_bit(
    circles: int, with_others: bool
) -> None:
    """``RegionSet.clearance_at`` (the per-sample loop's) gives what ``clearance`` gives, to the
    bit, at finite points: one circle, several (the compiled kernel), and with a polygon and a
    wall beside them; the points include the circles' centres and points far away."""
    rng = np.random.default_rng(circles + 10 * with_others)
    regions: list[Shape] = [
        Circle(float(x), float(y), float(r))
        for x, y, r in rng.uniform((-3, -3, 0.1), (3, 3, 1), (circles, 3))
    ]
    if with_others:
        regions += [Polygon([(4, 4), (5, 4), (4.5, 5.5)]), Wall((0, -6), (0.3, 1))]
    packed = RegionSet(regions)
    points = np.concatenate(
        [
            rng.uniform(-6, 6, (200, 2)),
            rng.uniform(-1e6, 1e6, (20, 2)),
            np.array(
                [(region.x, region.y) for region in regions if isinstance(region, Circle)]
            ).reshape(-1, 2),
        ]
    )
    expected = packed.clearance(points)
    got = np.array([packed.clearance_at(float(x), float(y)) for x, y in points])
    assert np.array_equal(got, expected)
