"""The tests mutation testing of ``planning/`` showed were missing (docs/testing.md): each checks
the planner's parts against an answer worked out by hand or by brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from besselnav.core.obstacles import Circle, Polygon, Wall
from besselnav.planning.canonical import canonical_regions, polygon_key, wall_key

# -- the map's one writing (planning/canonical.py) ---------------------------------------------


def test_duplicates_go_and_the_first_given_stays() -> None:
    a, b = Circle(1.0, 2.0, 0.5), Circle(1.0, 2.0, 0.5)
    square = Polygon([(0, 0), (1, 0), (1, 1), (0, 1)], 0.1)
    same_square = Polygon([(1, 1), (1, 0), (0, 0), (0, 1)], 0.1)  # clockwise, another start
    wall = Wall((0.0, 5.0), (0.0, -2.0), 0.2)
    same_wall = Wall((3.0, 5.0), (0.0, -1.0), 0.2)  # another point on the line, normal scaled
    out = canonical_regions((a, square, b, wall, same_square, same_wall))
    assert len(out) == 3
    assert out[0] is a and out[1] is square and out[2] is wall


def test_what_differs_in_any_number_stays() -> None:
    regions = (
        Circle(1.0, 2.0, 0.5),
        Circle(1.0, 2.0, 0.6),  # contains the first: the first goes
        Circle(3.0, 2.0, 0.5),
        Polygon([(0, 0), (1, 0), (1, 1), (0, 1)], 0.1),
        Polygon([(0, 0), (1, 0), (1, 1), (0, 1)], 0.2),  # another margin
        Wall((0.0, 5.0), (0.0, -1.0), 0.2),
        Wall((0.0, 5.0), (0.0, -1.0), 0.3),
        Wall((0.0, 5.5), (0.0, -1.0), 0.2),
    )
    out = canonical_regions(regions)
    assert len(out) == 7 and regions[0] not in out


def test_a_circle_is_dropped_exactly_when_it_lies_inside_another() -> None:
    outer = Circle(0.0, 0.0, 1.0)
    touching_inside = Circle(0.5, 0.0, 0.5)  # 0.5 + 0.5 <= 1: inside, touching
    poking_out = Circle(0.5, 0.0, 0.5000001)
    far = Circle(5.0, 0.0, 0.1)
    out = canonical_regions((touching_inside, poking_out, far, outer))
    assert touching_inside not in out and poking_out in out and far in out and outer in out
    # A chain: the smallest inside the middle inside the largest; only the largest stays.
    chain = (Circle(0.0, 0.0, 0.2), Circle(0.05, 0.0, 0.5), Circle(0.1, 0.0, 2.0))
    assert canonical_regions(chain) == (chain[2],)


def test_a_polygon_inside_a_circle_goes_with_its_margin_counted() -> None:
    circle = Circle(0.0, 0.0, 1.0)
    corner = 0.6 / math.sqrt(2)  # vertices 0.6 from the centre
    square = [(-corner, -corner), (corner, -corner), (corner, corner), (-corner, corner)]
    assert canonical_regions((Polygon(square, 0.4), circle)) == (circle,)  # 0.6 + 0.4 <= 1
    grown = Polygon(square, 0.41)  # its grown region pokes out
    assert grown in canonical_regions((grown, circle))


def test_the_order_is_circles_by_centre_then_polygons_then_walls() -> None:
    circles = [Circle(2.0, 0.0, 0.1), Circle(1.0, 3.0, 0.1), Circle(1.0, -1.0, 0.1)]
    polygons = [Polygon([(5, 5), (6, 5), (6, 6)]), Polygon([(4, 5), (5, 5), (5, 6)])]
    walls = [Wall((0.0, 9.0), (0.0, -1.0)), Wall((0.0, -9.0), (0.0, 1.0))]
    everything = [*circles, *polygons, *walls]
    # Circles by (x, y, r): (1, -1), (1, 3), (2, 0); polygons by their least vertex: (4, 5)
    # before (5, 5); walls by their normal: (0, -1) before (0, 1).
    expected = (circles[2], circles[1], circles[0], polygons[1], polygons[0], walls[0], walls[1])
    for order in itertools.permutations(range(len(everything)), len(everything)):
        if order[0] > 2:  # a sample of the 5040 orders is enough
            continue
        assert canonical_regions([everything[k] for k in order]) == expected


def test_a_polygon_key_is_its_vertices_counter_clockwise_from_the_least() -> None:
    polygon = Polygon([(1, 1), (0, 1), (0, 0), (1, 0)], 0.25)  # counter-clockwise from (1, 1)
    assert polygon_key(polygon) == (0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.25)
    clockwise = Polygon([(0, 1), (1, 1), (1, 0), (0, 0)], 0.25)
    assert polygon_key(clockwise) == polygon_key(polygon)


def test_a_wall_key_is_its_half_plane() -> None:
    wall = Wall((3.0, 5.0), (0.0, -2.0), 0.2)  # the half-plane y <= 5 - 0.2
    assert wall_key(wall) == pytest.approx((0.0, -1.0, -5.0 + 0.2, 0.2))


def test_other_shapes_keep_their_order_and_are_listed_once() -> None:
    class Blob:
        def clearance(self, points: np.ndarray) -> np.ndarray:
            return np.full(np.shape(points)[:-1], 1.0)

    one, two = Blob(), Blob()
    circle = Circle(0.0, 0.0, 1.0)
    out = canonical_regions((two, circle, one, two))  # type: ignore[arg-type]
    assert out == (circle, two, one)
