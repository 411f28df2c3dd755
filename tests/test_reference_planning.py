"""The tests mutation testing of ``planning/`` showed were missing (docs/testing.md): each checks
the planner's parts against an answer worked out by hand or by brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from besselnav import _validation as check
from besselnav.core.basis import BESSEL
from besselnav.core.obstacles import Circle, Polygon, RegionSet, Wall
from besselnav.planning.canonical import canonical_regions, polygon_key, wall_key
from besselnav.planning.planner import Planner, PlannerSettings
from besselnav.planning.segment import (
    SCREEN_SPAN,
    Lattice,
    PackedMap,
    evaluate,
    evaluate_numpy,
    headings,
)
from besselnav.planning.visibility import RegionMap, segment_clearance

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


# -- the screening grids and the lattice (planning/segment.py) -----------------------------------

TERMS = 4


def test_a_grid_carries_the_start_fit_and_its_null_space_at_theta0() -> None:
    # G(theta0) P X0 = X0 and G(theta0) Z = 0, with G from the basis at theta0 itself; P X0 is
    # the least-norm solution (numpy's lstsq, another route to it).
    for theta0 in (1.86, -0.4, 3.0):
        grid = headings(BESSEL, TERMS, theta0)
        g0 = BESSEL.position_matrix(np.array(theta0), TERMS)
        assert grid.theta[0] == theta0
        np.testing.assert_allclose(grid.position[0], g0, rtol=1e-14, atol=1e-15)
        x0 = np.array([-3.0, -1.0])
        np.testing.assert_allclose(g0 @ (grid.fit @ x0), x0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g0 @ grid.null, 0.0, atol=1e-12)
        assert np.linalg.matrix_rank(grid.null) == TERMS - 2
        least = np.linalg.lstsq(g0, x0, rcond=None)[0]
        np.testing.assert_allclose(grid.fit @ x0, least, rtol=1e-10, atol=1e-12)


def test_the_lattice_gives_the_nearest_value_of_the_same_sign_in_log_theta() -> None:
    lattice = Lattice.build(BESSEL, TERMS, 0.05, 64)
    half = len(lattice.values) // 2
    assert np.all(lattice.values[:half] > 0) and np.all(lattice.values[half:] < 0)
    rng = np.random.default_rng(2)
    for theta0 in [*rng.uniform(-math.pi, math.pi, 200), 0.05, -0.05, math.pi, 0.5, 0.99, 1.0]:
        same_sign = np.flatnonzero(np.sign(lattice.values) == np.sign(theta0))
        gap = np.abs(np.log(np.abs(lattice.values[same_sign])) - math.log(abs(theta0)))
        assert lattice.nearest(theta0) == same_sign[int(np.argmin(gap))]
    # Beyond the lattice's range: its end of the same sign.
    assert lattice.nearest(0.001) == 0 and lattice.nearest(-0.001) == half
    assert lattice.nearest(10.0) == half - 1 and lattice.nearest(-10.0) == 2 * half - 1
    # A heading of 0 (or a subnormal one) has no logarithm: still an end of the smallest values,
    # without a math domain error.
    assert lattice.nearest(0.0) in (0, half)
    assert lattice.nearest(5e-324) == 0 and lattice.nearest(-5e-324) == half


def _candidates(count: int, seed: int) -> tuple[Lattice, int, np.ndarray, np.ndarray, float]:
    lattice = Lattice.build(BESSEL, TERMS, 0.05, 8)
    g = 5
    grid = lattice.grids[g]
    rng = np.random.default_rng(seed)
    start = np.array([-2.5, -1.0])
    z = rng.uniform(-1.5, 1.5, (count, TERMS - 2))
    coefficients = (grid.fit @ start)[None, :] + z @ grid.null.T
    # Via points 0.3 m apart along a line: paths side by side, each its own.
    origins = np.array([[1.3 + 0.1 * k, -0.7 + 0.3 * k] for k in range(count)])
    return lattice, g, coefficients, origins, 0.9


def _evaluate(lattice, g, coefficients, origins, psi, regions, margin):  # type: ignore[no-untyped-def]
    count = len(coefficients)
    packed = PackedMap.of(RegionSet(regions))
    start = origins[0] + np.array(
        [[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]]
    ) @ (lattice.grids[g].position[0] @ coefficients[0])
    return evaluate(
        lattice, coefficients, np.full(count, g), np.full(count, psi), origins,
        np.zeros(count, dtype=np.int64), start, packed,
        np.ones((1, len(packed.radii)), dtype=bool), margin, np.arange(count), np.full(1, np.inf),
    )  # fmt: skip


def test_the_screening_against_circles_and_a_polygon_is_its_twin_on_every_region() -> None:
    # A far circle (so that the kernel has one) and a polygon across some of the paths: the
    # kernel certifies in order against the circle, the polygon undoes what it crosses, and
    # the screening goes on.  The first certified must be the first in order that the numpy
    # twin, on every region, bounds above the margin; every candidate the kernel reached keeps
    # its values; the polygon's own lowest clearance counts.
    lattice, g, coefficients, origins, psi = _candidates(40, 3)
    twin_paths = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(()))
    # A square on the first candidates' paths, a third of the way along the first.
    centre = twin_paths.points[len(lattice.grids[g].theta) // 3, 0]
    polygon = Polygon(centre + np.array([[-0.4, -0.2], [0.4, -0.2], [0.4, 0.2], [-0.4, 0.2]]))
    regions = (Circle(40.0, 40.0, 1.0), polygon)
    margin = 0.04
    lowest, bound, length, fastest, _, found = _evaluate(
        lattice, g, coefficients, origins, psi, regions, margin
    )
    twin = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(regions))
    good = np.flatnonzero((twin.lowest >= margin) & (twin.bound >= margin))
    crossing = np.flatnonzero(twin.lowest < margin)
    assert crossing.size and crossing[0] < good[0]  # the polygon undoes an earlier choice
    assert found == good[0]
    for k in range(found + 1):  # each reached: dropped by the polygon, or the one found
        assert lowest[k] == pytest.approx(twin.lowest[k], abs=1e-12)
        if twin.lowest[k] < margin:
            assert bound[k] == -np.inf and length[k] == np.inf
    np.testing.assert_allclose(bound[found], twin.bound[found], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(length[found], twin.length[found], rtol=1e-12)
    np.testing.assert_allclose(fastest[found], twin.top_speed[found], rtol=1e-12)


def test_the_screening_certifies_none_when_a_polygon_undoes_every_choice() -> None:
    lattice, g, coefficients, origins, psi = _candidates(12, 4)
    # A polygon across every path's end (the via points lie on a line): none keeps the margin.
    low, high = origins.min(axis=0) - 0.5, origins.max(axis=0) + 0.5
    polygon = Polygon([(low[0], low[1]), (high[0], low[1]), (high[0], high[1]), (low[0], high[1])])
    twin = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet((polygon,)))
    assert np.all(twin.lowest < 0.04) and twin.lowest.max() > -np.inf
    lowest, bound, length, _, _, found = _evaluate(
        lattice, g, coefficients, origins, psi, (Circle(40.0, 40.0, 1.0), polygon), 0.04
    )
    assert found == -1
    # Each candidate still reported: its lowest sample against the polygon (computed here from
    # the paths alone), no bound, no length.
    paths = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(()))
    np.testing.assert_allclose(lowest, polygon.clearance(paths.points).min(axis=0), atol=1e-12)
    assert np.all(bound == -np.inf) and np.all(length == np.inf)


def test_the_numpy_twin_and_the_kernel_agree_on_every_candidate() -> None:
    # Lowest clearance, bound, length and top speed, candidate by candidate (a margin of -inf:
    # none is dropped, and the kernel stops at the first; so each is screened on its own).
    lattice, g, coefficients, origins, psi = _candidates(25, 5)
    regions = (Circle(1.0, 0.5, 0.3), Circle(-0.5, -1.5, 0.4))
    twin = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(regions))
    for k in range(len(coefficients)):
        lowest, bound, length, fastest, _, found = _evaluate(
            lattice, g, coefficients[k : k + 1], origins[k : k + 1], psi, regions, -np.inf
        )
        assert found == 0
        assert lowest[0] == pytest.approx(twin.lowest[k], abs=1e-12)
        assert bound[0] == pytest.approx(twin.bound[k], abs=1e-9)
        assert length[0] == pytest.approx(twin.length[k], rel=1e-12)
        assert fastest[0] == pytest.approx(twin.top_speed[k], rel=1e-12)
        # The top speed is the largest |w| on the grid, by hand.
        w = np.abs(lattice.grids[g].velocity @ coefficients[k])
        assert twin.top_speed[k] == pytest.approx(w.max(), rel=1e-12)


def test_a_grid_runs_from_theta0_to_theta0_e_minus_the_span_quadratically_in_s() -> None:
    grid = headings(BESSEL, TERMS, 1.2)
    m = len(grid.theta)
    np.testing.assert_allclose(grid.s, SCREEN_SPAN * (np.arange(m) / (m - 1)) ** 2, rtol=1e-15)
    np.testing.assert_allclose(grid.theta, 1.2 * np.exp(-grid.s), rtol=1e-15)
    assert grid.theta[-1] == pytest.approx(1.2 * math.exp(-SCREEN_SPAN), rel=1e-15)


def test_the_null_space_is_in_metres_at_the_start() -> None:
    # Its columns, scaled back by each column's length of G(theta0), are orthonormal: a unit of
    # z moves the path's coefficients by one equilibrated unit (docs of segment.py).
    for theta0 in (0.3, 1.86, -2.6):
        grid = headings(BESSEL, TERMS, theta0)
        g0 = BESSEL.position_matrix(np.array(theta0), TERMS)
        lengths = np.linalg.norm(g0, axis=0)
        scaled = lengths[:, None] * grid.null
        np.testing.assert_allclose(scaled.T @ scaled, np.eye(TERMS - 2), atol=1e-12)


def test_the_screening_reads_walls_with_their_margin() -> None:
    # The kernel's rows (n_x, n_y, n . p + margin) against the Wall's own clearance (the twin).
    lattice, g, coefficients, origins, psi = _candidates(15, 6)
    twin_paths = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(()))
    lowest_y = float(twin_paths.points[..., 1].min())
    wall = Wall((0.0, lowest_y - 0.3), (0.3, 1.0), 0.1)  # below every path, tilted, grown
    regions = (Circle(40.0, 40.0, 1.0), wall)
    twin = evaluate_numpy(lattice.grids[g], coefficients, origins, psi, RegionSet(regions))
    assert np.isfinite(twin.lowest).all() and twin.lowest.max() < 10.0  # the wall is nearest
    for k in range(len(coefficients)):
        lowest, bound, *_ = _evaluate(
            lattice, g, coefficients[k : k + 1], origins[k : k + 1], psi, regions, -np.inf
        )
        assert lowest[0] == pytest.approx(twin.lowest[k], abs=1e-12)
        assert bound[0] == pytest.approx(twin.bound[k], abs=1e-9)


def test_the_circles_a_short_path_can_meet_are_all_kept() -> None:
    # Brute force: points on each disc whose distances to start and end sum to at most the
    # length are points a path of that length can reach; their circles must be kept.  Radii
    # above and below 1 m (2 r against 2 / r).
    rng = np.random.default_rng(8)
    centres = rng.uniform(-4.0, 4.0, (300, 2))
    radii = rng.choice([0.2, 0.6, 1.5, 2.5], 300)
    packed = PackedMap.of(
        RegionSet(tuple(Circle(*c, r) for c, r in zip(centres, radii, strict=True)))
    )
    start, end = np.array([-1.0, 0.5]), np.array([2.0, -0.5])
    angles = np.linspace(0.0, 2 * math.pi, 180, endpoint=False)
    for length in (3.3, 4.0, 6.0):
        kept = packed.within(start, end, length)
        for c, r, keep in zip(centres, radii, kept, strict=True):
            disc = c + r * np.stack([np.cos(angles), np.sin(angles)], 1)
            reach = np.hypot(*(disc - start).T) + np.hypot(*(disc - end).T)
            if reach.min() <= length:
                assert keep
        assert 0 < kept.sum() < len(kept)  # and some are left out


def test_a_circle_is_left_out_exactly_when_its_ellipse_sum_exceeds_the_length() -> None:
    # The documented rule by hand: start (0, 0), end (4, 0); a circle at (2, 3) of radius 0.5
    # has |c - start| + |c - end| - 2 r = 2 sqrt(13) - 1 = 6.2111 m, one at (2, 0) of radius
    # 0.5 (on the segment) 2 + 2 - 1 = 3 m, exactly in binary.
    packed = PackedMap.of(RegionSet((Circle(2.0, 3.0, 0.5), Circle(2.0, 0.0, 0.5))))
    start, end = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    far = 2.0 * math.sqrt(13.0) - 1.0
    assert packed.within(start, end, far - 1e-9).tolist() == [False, True]
    assert packed.within(start, end, far + 1e-9).tolist() == [True, True]
    # At exactly its sum a circle is kept (a path of that length can touch it); below, not.
    assert packed.within(start, end, 3.0).tolist() == [False, True]
    assert packed.within(start, end, math.nextafter(3.0, 0.0)).tolist() == [False, False]


def test_the_screening_over_two_grids_with_circles_and_a_polygon() -> None:
    # Candidates of two lattice grids, interleaved in order; a circle on some of their paths
    # (the kernel drops those at the sample where they come within the margin) and a polygon
    # on others (numpy undoes the kernel's choice).  The first certified is the first in order
    # that its twin, on its own grid and every region, bounds above the margin; every candidate
    # before it was reached and keeps a finite lowest clearance below the margin.
    lattice, g, coefficients, origins, psi = _candidates(30, 7)
    other_g = 3
    other_grid = lattice.grids[other_g]
    start = np.array([-2.5, -1.0])
    rng = np.random.default_rng(9)
    other = (other_grid.fit @ start)[None, :] + rng.uniform(-1.5, 1.5, (30, 2)) @ other_grid.null.T
    grids = np.array([g, other_g] * 30)
    both = np.empty((60, TERMS))
    both[0::2], both[1::2] = coefficients, other
    places = np.repeat(origins, 2, axis=0)
    paths = [
        evaluate_numpy(
            lattice.grids[grids[k]], both[k : k + 1], places[k : k + 1], psi, RegionSet(())
        )
        for k in range(60)
    ]
    third = len(lattice.grids[g].theta) // 3
    on_1 = paths[1].points[third, 0]
    on_0 = paths[0].points[third, 0]
    circle = Circle(float(on_1[0]), float(on_1[1]), 0.1)  # drops candidate 1 (and neighbours)
    polygon = Polygon(on_0 + np.array([[-0.3, -0.15], [0.3, -0.15], [0.3, 0.15], [-0.3, 0.15]]))
    regions = (circle, polygon)
    twin = [
        evaluate_numpy(
            lattice.grids[grids[k]], both[k : k + 1], places[k : k + 1], psi, RegionSet(regions)
        )
        for k in range(60)
    ]
    twin_lowest = np.array([t.lowest[0] for t in twin])
    twin_bound = np.array([t.bound[0] for t in twin])
    packed = PackedMap.of(RegionSet(regions))
    lowest, bound, length, _, _, found = evaluate(
        lattice, both, grids.astype(np.int64), np.full(60, psi), places,
        np.zeros(60, dtype=np.int64), places[0], packed, np.ones((1, 1), dtype=bool), 0.04,
        np.arange(60), np.full(1, np.inf),
    )  # fmt: skip
    good = np.flatnonzero((twin_lowest >= 0.04) & (twin_bound >= 0.04))
    assert found == good[0] and found >= 3
    by_circle = [k for k in range(found) if circle.clearance(twin[k].points[:, 0]).min() < 0.04]
    by_polygon = [k for k in range(found) if k not in by_circle]
    assert by_circle and by_polygon  # both ways of losing a candidate happen before it
    for k in by_circle:  # dropped at a sample: that sample's clearance, no bound, no length
        assert -np.inf < lowest[k] < 0.04 and bound[k] == -np.inf and length[k] == np.inf
    for k in by_polygon:  # screened whole: the twin's numbers, or dropped by the polygon
        assert lowest[k] == pytest.approx(twin_lowest[k], abs=1e-12)
        if twin_lowest[k] < 0.04:
            assert bound[k] == -np.inf and length[k] == np.inf
        else:
            assert bound[k] == pytest.approx(twin_bound[k], abs=1e-9) and bound[k] < 0.04
    assert bound[found] == pytest.approx(twin_bound[found], abs=1e-9)


# -- the planner's settings and its last segment (planning/planner.py) ---------------------------


def test_planner_settings_refuse_a_theta0_grid_with_a_value_not_above_zero() -> None:
    for grid in ((0.5, -0.1), (0.0, 1.0), ()):
        with pytest.raises(check.ParameterError, match="theta0_grid"):
            PlannerSettings(theta0_grid=grid)
    # The documented floors are accepted: one target, and the exact goal heading off by default.
    settings = PlannerSettings(targets=1)
    assert settings.targets == 1 and settings.exact_goal_heading is False


FAR_AWAY = (Circle(10.0, 10.0, 0.5),)


def _local(segment, start):  # type: ignore[no-untyped-def]
    """``start`` (world) in the frame of ``segment``'s via-pose."""
    qx, qy, psi = segment.via
    c, s = math.cos(psi), math.sin(psi)
    rel = np.asarray(start) - (qx, qy)
    return np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])


def test_a_segment_to_the_goal_is_final_and_never_hands_over() -> None:
    segment = Planner(FAR_AWAY, (1.0, 0.5)).plan((0.0, 0.0, 0.0))
    assert segment is not None
    assert segment.via[:2] == (1.0, 0.5)  # the goal, in reach: the target
    assert segment.final and segment.handover == 0.0
    # Its C is the start fit plus the null space at its z, in units of the start's distance to
    # the target (PlannerSettings.null_grid): sqrt(1 + 0.25) m, by hand.
    assert any(segment.null)
    lattice = Lattice.build(BESSEL, TERMS, 0.05, 64)  # the planner's (0.05 rad, 64 a sign)
    grid = lattice.grids[int(np.flatnonzero(lattice.values == segment.theta0)[0])]
    expected = grid.fit @ _local(segment, (0.0, 0.0)) + math.sqrt(1.25) * grid.null @ segment.null
    np.testing.assert_allclose(segment.coefficients, expected, rtol=1e-9, atol=1e-9)


def test_progress_along_the_route_by_its_nearest_sample_ahead() -> None:
    planner = Planner(FAR_AWAY, (3.0, 1.0))
    assert planner.progress_at((1.0, 0.0), 0.0) == 0.0  # no route yet
    route = planner.plan_route((0.0, 0.0))
    assert route is not None and route.length == pytest.approx(math.sqrt(10.0), rel=1e-12)
    # Only the last sample (at the goal, sqrt(10) m along) at or beyond the floor: its length.
    assert planner.progress_at((3.0, 1.0), route.length - 0.1) == route.length
    assert planner.progress_at((3.0, 1.0), route.length + 1.0) == route.length + 1.0  # none


def test_the_last_segment_arrives_at_the_goal_s_heading_turning_the_short_way() -> None:
    # Heading 0, goal heading -4 rad: the start heading less the goal's is 4 rad, which is
    # 4 - 2 pi = -2.2832 rad the short way round; the via-pose is the goal at heading
    # 0 - theta0 = 2 pi - 4 (the goal's heading, modulo 2 pi).
    settings = PlannerSettings(exact_goal_heading=True)
    planner = Planner(FAR_AWAY, (2.0, 0.5), goal_theta=-4.0, settings=settings)
    segment = planner.plan((0.0, 0.0, 0.0))
    assert segment is not None and segment.final
    assert segment.theta0 == pytest.approx(4.0 - 2.0 * math.pi, abs=1e-12)
    assert segment.via[:2] == (2.0, 0.5)
    assert segment.via[2] == pytest.approx(2.0 * math.pi - 4.0, abs=1e-12)
    # Its predicted length and top speed are its path's: a dense evaluation (100,000 headings),
    # its polyline length and its largest |dX/ds| (s = log(theta0 / theta)); the prediction is a
    # trapezoid rule on the 72 screening headings, 0.4 % long here.
    s = np.linspace(0.0, 12.0, 100_001)
    path = BESSEL.position_matrix(segment.theta0 * np.exp(-s), TERMS) @ segment.coefficients
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert segment.length == pytest.approx(steps.sum(), rel=1e-2)
    assert segment.top_speed == pytest.approx((steps / np.diff(s)).max(), rel=2e-3)


# -- a segment's clearance (planning/visibility.py) ----------------------------------------------


def test_a_segment_s_clearance_is_its_lowest_over_dense_samples() -> None:
    # Exact for circles and walls; for a polygon the distance between segments less its margin
    # (the docstring); a segment into the polygon's body (an end inside it, or through it)
    # counts -inf.  Against the regions' own clearance at 4,001 points of each segment (their
    # lowest within half a step of the segment's).
    polygon = Polygon([(0.0, 0.0), (2.0, 0.0), (2.5, 1.5), (0.5, 1.0)], 0.1)
    others = (Circle(-1.0, 2.0, 0.4), Circle(3.0, -1.0, 0.6), Wall((0.0, -3.0), (0.0, 1.0)))
    world = RegionMap((*others, polygon))
    rng = np.random.default_rng(11)
    a = rng.uniform(-2.5, 4.5, (60, 2))
    b = a + rng.uniform(-3.0, 3.0, (60, 2))
    a[0], b[0] = (-2.0, 2.0), (0.0, 2.2)  # through the first circle, nearer than the rest
    a[1], b[1] = (1.0, 0.5), (5.0, 0.5)  # from inside the polygon out
    a[2], b[2] = (-3.0, 0.5), (1.2, 0.6)  # from outside in
    lowest = segment_clearance(world, a, b)
    points = a[None] + np.linspace(0.0, 1.0, 4_001)[:, None, None] * (b - a)[None]
    dense = np.minimum(RegionSet(others).clearance(points), polygon.clearance(points)).min(axis=0)
    half_step = 0.5 * np.hypot(*(b - a).T) / 4_000
    ends_inside = (polygon.clearance(a) < -0.1) | (polygon.clearance(b) < -0.1)
    inside = polygon.clearance(points).min(axis=0) < -0.1 - 1e-9
    assert inside[1] and inside[2] and inside.sum() < 20
    assert np.any(inside & ~ends_inside)  # some segments cross the body, ends outside
    assert np.all((lowest == -np.inf) == inside)
    assert np.any(dense[~inside] < -0.05)  # and some its margin only
    # The first passes 0.2 / |(2, 0.2)| m from the circle's centre, by hand.
    assert lowest[0] == pytest.approx(0.2 / math.hypot(2.0, 0.2) - 0.4, abs=1e-12)
    assert np.all(lowest[~inside] <= dense[~inside] + 1e-12)
    assert np.all(lowest[~inside] >= dense[~inside] - half_step[~inside] - 1e-12)
