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
    outer = Circle(2.0, -3.0, 1.0)
    touching_inside = Circle(2.5, -3.0, 0.5)  # |c - c'| + r = 0.5 + 0.5 = 1, exactly: inside
    poking_out = Circle(2.0, -2.5, 0.5000001)
    far = Circle(5.0, 0.0, 0.1)
    out = canonical_regions((touching_inside, poking_out, far, outer))
    assert out == (outer, poking_out, far)  # sorted by (x, y): (2, -3), (2, -2.5), (5, 0)
    # Two circles only, the smaller inside: the pair is tested too.
    assert canonical_regions((touching_inside, outer)) == (outer,)
    assert canonical_regions((outer, touching_inside)) == (outer,)
    # A chain: the smallest inside the middle inside the largest; only the largest stays.
    chain = (Circle(0.0, 0.0, 0.2), Circle(0.05, 0.0, 0.5), Circle(0.1, 0.0, 2.0))
    assert canonical_regions(chain) == (chain[2],)


def test_containment_is_read_along_both_axes() -> None:
    # Inside along y but not along x: a swap of the coordinates would call it outside (or the
    # other way round).
    outer = Circle(0.0, 0.0, 1.0)
    along_y = Circle(0.0, 0.6, 0.4)  # 0.6 + 0.4 = 1: inside
    beside = Circle(0.6, 0.1, 0.45)  # hypot(0.6, 0.1) + 0.45 > 1: not inside
    assert canonical_regions((outer, along_y, beside)) == (outer, beside)
    assert canonical_regions((Circle(3.0, 7.0, 1.0), Circle(3.0, 7.6, 0.4))) == (
        Circle(3.0, 7.0, 1.0),
    )


def test_containment_of_more_circles_than_one_block_is_brute_force() -> None:
    # 1,250 circles (more than one block of 1,024 rows): a grid of them, inside every fifth a
    # smaller one, beside every tenth one poking out; the brute force over every pair decides.
    rng = np.random.default_rng(5)
    big = [Circle(float(x), float(y), 0.3) for x in range(40) for y in range(25)]
    small = [
        Circle(c.x + float(rng.uniform(-0.1, 0.1)), c.y + float(rng.uniform(-0.1, 0.1)), 0.15)
        for c in big[::5]
    ]
    escaping = [Circle(c.x + 0.2, c.y, 0.15) for c in big[1::20]]  # 0.2 + 0.15 > 0.3: out
    every = big + small + escaping
    assert len(every) > 1024
    expected = [
        c
        for c in every
        if not any(
            d is not c and math.hypot(c.x - d.x, c.y - d.y) + c.radius <= d.radius for d in every
        )
    ]
    assert len(expected) == len(big) + len(escaping)
    assert canonical_regions(every[::-1]) == tuple(
        sorted(expected, key=lambda c: (c.x, c.y, c.radius))
    )


def test_a_polygon_inside_a_circle_goes_with_its_margin_counted() -> None:
    circle = Circle(2.0, 3.0, 1.0)
    # Vertices 0.5 from the centre at most, the first exactly (hypot(0.5, 0) = 0.5): with a
    # margin of 0.5 the grown polygon just fits.
    fits = Polygon([(2.5, 3.0), (2.0, 3.3), (1.7, 3.0), (2.0, 2.6)], 0.5)
    assert canonical_regions((fits, circle)) == (circle,)
    grown = Polygon(fits.vertices, 0.5000001)  # its grown region pokes out
    assert canonical_regions((grown, circle)) == (circle, grown)
    # One vertex inside, the others out: not inside.
    straddling = Polygon([(2.0, 3.0), (4.0, 3.0), (2.0, 5.0)], 0.0)
    assert canonical_regions((straddling, circle)) == (circle, straddling)
    # Inside one circle of two is enough to go.
    other = Circle(9.0, 9.0, 0.5)
    assert canonical_regions((fits, other, circle)) == (circle, other)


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
    # A triangle with no symmetry, small (area 0.0375 m^2, below any unit), in every writing.
    writings = [
        [(0.1, 0.2), (0.4, 0.25), (0.2, 0.5)],  # counter-clockwise from the least vertex
        [(0.4, 0.25), (0.2, 0.5), (0.1, 0.2)],
        [(0.2, 0.5), (0.4, 0.25), (0.1, 0.2)],  # clockwise
        [(0.1, 0.2), (0.2, 0.5), (0.4, 0.25)],
    ]
    for vertices in writings:
        assert polygon_key(Polygon(vertices, 0.05)) == (0.1, 0.2, 0.4, 0.25, 0.2, 0.5, 0.05)


def test_a_wall_key_is_its_half_plane() -> None:
    wall = Wall((3.0, 5.0), (3.0, 4.0), 0.2)  # normal (0.6, 0.8): n . p = 1.8 + 4 = 5.8
    key = wall_key(wall)
    assert key == pytest.approx((0.6, 0.8, 5.8 + 0.2, 0.2), abs=1e-15)
    # Another point on the same line, the normal scaled: the same half-plane.
    same = Wall((3.0 + 0.8 * 7.0, 5.0 - 0.6 * 7.0), (6.0, 8.0), 0.2)
    assert wall_key(same) == pytest.approx(key, abs=1e-14)


def test_other_shapes_keep_their_order_and_are_listed_once() -> None:
    class Blob:
        def clearance(self, points: np.ndarray) -> np.ndarray:
            return np.full(np.shape(points)[:-1], 1.0)

    one, two = Blob(), Blob()
    circle = Circle(0.0, 0.0, 1.0)
    out = canonical_regions((two, circle, one, two))  # type: ignore[arg-type]
    assert out == (circle, two, one)
