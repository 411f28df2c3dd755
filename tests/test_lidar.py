"""The laser scanner (besselnav.core.lidar): ray casting against hand-derived intersections, an
independent check by the regions' own clearance, invariance under moving robot and world together,
and the scanner's noise, dropout, range and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from besselnav._validation import ParameterError
from besselnav.core.lidar import LaserScanner, Scan, cast
from besselnav.core.obstacles import Circle, Polygon, RegionSet, Wall
from helpers import examples


def beam(world: tuple, angle: float, origin: tuple[float, float] = (0.0, 0.0)) -> float:
    """The exact range of one beam at ``angle`` (rad) from ``origin``."""
    return float(cast(world, origin[0], origin[1], angle, 1.0, 1)[0])


# Hand-derived intersections, each exact in floating point or to a few ulps -------------------


def test_a_beam_meets_a_circle_at_its_near_side() -> None:
    assert beam((Circle(5.0, 0.0, 1.0),), 0.0) == pytest.approx(4.0, abs=1e-12)


def test_a_tangent_beam_meets_the_circle_at_the_tangent_point() -> None:
    # |o + t e_x - (5, 1)|^2 = 1 has the one root t = 5: the beam touches (5, 0).
    assert beam((Circle(5.0, 1.0, 1.0),), 0.0) == pytest.approx(5.0, abs=1e-9)
    # A hair further off, it passes.
    assert math.isinf(beam((Circle(5.0, 1.0 + 1e-9, 1.0),), 0.0))


def test_a_beam_between_two_touching_circles_stops_where_they_touch() -> None:
    world = (Circle(5.0, 1.0, 1.0), Circle(5.0, -1.0, 1.0))
    assert beam(world, 0.0) == pytest.approx(5.0, abs=1e-9)


def test_a_circle_behind_the_scanner_is_not_seen() -> None:
    assert math.isinf(beam((Circle(-5.0, 0.0, 1.0),), 0.0))


def test_a_circle_at_an_angle() -> None:
    # A circle of radius 1 centred at distance 10 on the bearing 30 degrees: a beam on that
    # bearing meets it at 9; one at 30 + asin(0.5 / 10)... solved by hand: b = 10 cos(d),
    # c = 99, t = b - sqrt(b^2 - 99).
    a = math.radians(30.0)
    world = (Circle(10 * math.cos(a), 10 * math.sin(a), 1.0),)
    assert beam(world, a) == pytest.approx(9.0, abs=1e-12)
    d = math.radians(3.0)
    b = 10 * math.cos(d)
    assert beam(world, a + d) == pytest.approx(b - math.sqrt(b * b - 99.0), abs=1e-12)


def test_the_nearer_region_hides_the_farther() -> None:
    world = (Circle(6.0, 0.0, 1.0), Circle(3.0, 0.0, 0.5), Wall((10.0, 0.0), (-1.0, 0.0)))
    assert beam(world, 0.0) == pytest.approx(2.5, abs=1e-12)


def test_a_wall_with_its_margin() -> None:
    # The half-plane x >= 4 grown by 0.5: its boundary is x = 3.5.
    world = (Wall((4.0, 0.0), (-1.0, 0.0), 0.5),)
    assert beam(world, 0.0) == pytest.approx(3.5, abs=1e-12)
    assert beam(world, math.radians(60.0)) == pytest.approx(7.0, abs=1e-9)
    # Along the wall (cos 90 degrees rounds to 6e-17: the beam would meet it 6e16 m away).
    assert math.isinf(float(cast(world, 0.0, 0.0, math.radians(90.0), 1.0, 1, reach=100.0)[0]))
    assert math.isinf(beam(world, math.pi))


def test_a_polygon_and_its_margin() -> None:
    square = np.array([[2.0, -1.0], [3.0, -1.0], [3.0, 1.0], [2.0, 1.0]])
    assert beam((Polygon(square),), 0.0) == pytest.approx(2.0, abs=1e-12)
    assert beam((Polygon(square, 0.25),), 0.0) == pytest.approx(1.75, abs=1e-12)
    # Through a corner: from (0, 0) at 45 degrees into the square [2, 3] x [2, 3] it meets the
    # vertex (2, 2) at 2 sqrt(2); with a margin of 0.5 the corner's disc at 2 sqrt(2) - 0.5.
    corner = np.array([[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0]])
    diagonal = math.radians(45.0)
    assert beam((Polygon(corner),), diagonal) == pytest.approx(2 * math.sqrt(2), abs=1e-12)
    assert beam((Polygon(corner, 0.5),), diagonal) == pytest.approx(
        2 * math.sqrt(2) - 0.5, abs=1e-12
    )
    # Along y = 0.7 into the square [2, 3] x [1, 2] grown by 0.5: the disc at the vertex (2, 1)
    # is met at x = 2 - sqrt(0.5^2 - 0.3^2) = 1.6.
    low = np.array([[2.0, 1.0], [3.0, 1.0], [3.0, 2.0], [2.0, 2.0]])
    assert beam((Polygon(low, 0.5),), 0.0, (0.0, 0.7)) == pytest.approx(1.6, abs=1e-12)


def test_a_concave_polygon_is_met_at_its_nearest_edge() -> None:
    # A U open to the left: a beam along its axis enters the notch and meets its bottom at 4.
    u = np.array([[2.0, -2.0], [6.0, -2.0], [6.0, 2.0], [2.0, 2.0], [2.0, 1.0], [4.0, 1.0],
                  [4.0, -1.0], [2.0, -1.0]])  # fmt: skip
    assert beam((Polygon(u),), 0.0) == pytest.approx(4.0, abs=1e-12)
    assert beam((Polygon(u, 0.25),), 0.0) == pytest.approx(3.75, abs=1e-12)


@pytest.mark.parametrize(
    "region",
    [
        Circle(0.5, 0.0, 1.0),
        Polygon(np.array([[0.2, -1.0], [1.0, -1.0], [1.0, 1.0], [0.2, 1.0]]), 0.3),
        Wall((0.1, 0.0), (-1.0, 0.0), 0.2),
    ],
    ids=["in a circle", "in a polygon's margin", "in a wall's margin"],
)
def test_a_scanner_inside_a_region_reads_zero(region: object) -> None:
    ranges = cast((region,), 0.0, 0.0, 0.0, 0.1, 8)
    assert np.array_equal(ranges, np.zeros(8))


def test_beyond_reach_is_no_hit() -> None:
    world = (Circle(5.0, 0.0, 1.0), Wall((8.0, 0.0), (-1.0, 0.0)))
    assert math.isinf(float(cast(world, 0.0, 0.0, 0.0, 1.0, 1, reach=3.9)[0]))
    assert float(cast(world, 0.0, 0.0, 0.0, 1.0, 1, reach=4.0)[0]) == pytest.approx(4.0)


# Against the regions' own clearance -----------------------------------------------------------


def random_world(rng: np.random.Generator) -> tuple:
    regions: list[object] = []
    for _ in range(int(rng.integers(1, 8))):
        c = rng.uniform(-6, 6, 2)
        if np.hypot(*c) < 2.0:
            c *= 2.0 / np.hypot(*c)
        regions.append(Circle(float(c[0]), float(c[1]), float(rng.uniform(0.1, 1.0))))
    for _ in range(int(rng.integers(0, 3))):
        c = rng.uniform(-6, 6, 2)
        if np.hypot(*c) < 3.0:
            c *= 3.0 / np.hypot(*c)
        angles = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 6))))
        vertices = c + rng.uniform(0.2, 0.8) * np.stack([np.cos(angles), np.sin(angles)], -1)
        regions.append(Polygon(vertices, float(rng.choice([0.0, rng.uniform(0.0, 0.3)]))))
    if rng.random() < 0.5:
        a = rng.uniform(0, 2 * np.pi)
        n = (math.cos(a), math.sin(a))
        regions.append(Wall((-8.0 * n[0], -8.0 * n[1]), n, 0.1))
    return tuple(regions)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=examples(30), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_every_hit_is_on_a_boundary_and_nothing_comes_before_it(seed: int) -> None:
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    regions = RegionSet(world)
    beams, first = 90, float(rng.uniform(-np.pi, np.pi))
    step = 2 * np.pi / beams
    ranges = cast(world, 0.0, 0.0, first, step, beams)
    angles = first + step * np.arange(beams)
    u = np.stack([np.cos(angles), np.sin(angles)], -1)
    hit = np.isfinite(ranges)
    # A hit is on the boundary of some region: its clearance is zero.
    at_hit = regions.clearance(ranges[hit, None] * u[hit])
    assert np.max(np.abs(at_hit), initial=0.0) < 1e-9
    # Every point of the beam before it (sampled every 5 mm up to 1 mm short, or to 30 m) is
    # free: the clearance is at least the distance still to go, minus the sampling's reach.
    t = np.arange(0.0, 30.0, 0.005)
    for i in range(beams):
        stop = ranges[i] - 1e-3 if hit[i] else 30.0
        ts = t[t < stop]
        assert np.all(regions.clearance(ts[:, None] * u[i]) > 0.0)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=examples(20), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_moving_robot_and_world_together_moves_nothing_in_the_scan(seed: int) -> None:
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    scanner = LaserScanner(beams=180, noise=0.0, offset=(0.1, -0.05), yaw=10.0)
    pose = (0.0, 0.0, float(rng.uniform(-np.pi, np.pi)))
    here = scanner.true_ranges(RegionSet(world), *pose)
    turn, shift = float(rng.uniform(-np.pi, np.pi)), rng.uniform(-20, 20, 2)
    c, s = math.cos(turn), math.sin(turn)
    rotation = np.array([[c, -s], [s, c]])

    def moved(region: object) -> object:
        if isinstance(region, Circle):
            x, y = rotation @ [region.x, region.y] + shift
            return Circle(float(x), float(y), region.radius)
        if isinstance(region, Polygon):
            return Polygon(region.vertices @ rotation.T + shift, region.margin)
        point = rotation @ region.point + shift
        normal = rotation @ region.normal
        return Wall((float(point[0]), float(point[1])), (normal[0], normal[1]), region.margin)

    px, py = rotation @ pose[:2] + shift
    there = scanner.true_ranges(
        RegionSet(tuple(moved(r) for r in world)), float(px), float(py), pose[2] + turn
    )
    assert np.array_equal(np.isinf(here), np.isinf(there))
    finite = np.isfinite(here)
    np.testing.assert_allclose(there[finite], here[finite], rtol=0, atol=1e-9)


def test_many_circles_give_what_one_at_a_time_gives() -> None:
    # The compiled kernel visits only the beams within each circle's width; solved beam by beam
    # against each circle alone (the numpy path for one circle would be the same kernel, so the
    # reference is the closed form written out here), the minimum is the same.
    rng = np.random.default_rng(7)
    centres = rng.uniform(-10, 10, (300, 2))
    centres = centres[np.hypot(*centres.T) > 1.5]
    radii = rng.uniform(0.1, 0.5, len(centres))
    beams, first = 720, -0.75 * np.pi
    step = 1.5 * np.pi / (beams - 1)
    ranges = cast(RegionSet(tuple(Circle(*c, r) for c, r in zip(centres, radii, strict=True))),
                  0.0, 0.0, first, step, beams)  # fmt: skip
    a = first + step * np.arange(beams)
    u = np.stack([np.cos(a), np.sin(a)], -1)
    b = u @ centres.T
    c = np.sum(centres**2, axis=1) - radii**2
    disc = b**2 - c
    with np.errstate(invalid="ignore"):
        t = np.where((disc >= 0) & (b > 0), b - np.sqrt(disc), np.inf)
    np.testing.assert_allclose(ranges, t.min(axis=1), rtol=0, atol=1e-9)


# The scanner -----------------------------------------------------------------------------------


def test_the_beams_span_the_field_of_view() -> None:
    scanner = LaserScanner()
    angles = scanner.angles()
    assert len(angles) == 720
    assert angles[0] == pytest.approx(math.radians(-135.0))
    assert angles[-1] == pytest.approx(math.radians(135.0))
    full = LaserScanner(field_of_view=360.0, beams=4, yaw=90.0).angles()
    np.testing.assert_allclose(np.degrees(full), [-90.0, 0.0, 90.0, 180.0])
    assert LaserScanner(beams=1, yaw=5.0).angles() == pytest.approx([math.radians(5.0)])


def test_the_scanner_sits_where_it_is_mounted() -> None:
    # Mounted 0.2 m ahead and turned to look left, on a robot at (1, 1) facing +y: it is at
    # (1, 1.2) and looks along -x, where a wall at x = -2 is 3 m away.
    scanner = LaserScanner(beams=1, noise=0.0, offset=(0.2, 0.0), yaw=90.0)
    assert scanner.origin(1.0, 1.0, math.pi / 2) == pytest.approx((1.0, 1.2))
    world = RegionSet((Wall((-2.0, 0.0), (1.0, 0.0)),))
    assert scanner.true_ranges(world, 1.0, 1.0, math.pi / 2)[0] == pytest.approx(3.0)


def test_noise_has_the_stated_mean_and_spread() -> None:
    # 100 scans of 720 beams of a wall 5 m ahead: a sample of 72,000 errors.  At a false-alarm
    # rate of 1e-6 (|z| < 4.9), the mean is within 4.9 sigma / sqrt(n) of 0 and the variance
    # within 4.9 sqrt(2 / n) sigma^2 of sigma^2.
    scanner = LaserScanner(field_of_view=1.0, beams=720, noise=0.02)
    ranges = np.full(720, 5.0)
    errors = np.concatenate([scanner.read(ranges, *scanner.draws(3, k)) - 5.0 for k in range(100)])
    n = len(errors)
    assert abs(errors.mean()) < 4.9 * 0.02 / math.sqrt(n)
    assert abs(errors.var() - 0.02**2) < 4.9 * math.sqrt(2 / n) * 0.02**2


def test_dropout_and_no_return() -> None:
    scanner = LaserScanner(beams=720, noise=0.0, dropout=0.1, max_range=10.0)
    ranges = np.full(720, 5.0)
    ranges[:10] = np.inf
    lost = np.concatenate(
        [~np.isfinite(scanner.read(ranges, *scanner.draws(0, k)))[10:] for k in range(100)]
    )
    # Binomial(n, 0.1) within 4.9 standard deviations (false alarm 1e-6).
    n = len(lost)
    assert abs(lost.mean() - 0.1) < 4.9 * math.sqrt(0.1 * 0.9 / n)
    as_range = LaserScanner(beams=720, noise=0.0, max_range=10.0, no_return="range")
    assert np.all(as_range.read(ranges, *as_range.draws(0, 0))[:10] == 10.0)


def test_a_scan_is_a_function_of_its_seed_and_sample() -> None:
    scanner = LaserScanner(beams=16, dropout=0.2)
    a, b = scanner.draws(5, 12), scanner.draws(5, 12)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], scanner.draws(5, 13)[0])
    assert not np.array_equal(a[0], scanner.draws(6, 12)[0])


def test_the_returns_as_points() -> None:
    angles = np.array([0.0, math.pi / 2, math.pi])
    scan = Scan(0, angles, np.array([1.0, np.inf, 2.0]), (0.5, 0.0), 30.0)
    points = scan.points(1.0, 0.0, math.pi / 2)  # the scanner at (1, 0.5), looking along +y
    np.testing.assert_allclose(points, [[1.0, 1.5], [1.0, -1.5]], atol=1e-12)


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"field_of_view": 0.0}, "lidar.field_of_view"),
        ({"field_of_view": 361.0}, "lidar.field_of_view"),
        ({"beams": 0}, "lidar.beams"),
        ({"beams": 2.5}, "lidar.beams"),
        ({"max_range": -1.0}, "lidar.max_range"),
        ({"max_range": math.inf}, "lidar.max_range"),
        ({"noise": -0.1}, "lidar.noise"),
        ({"dropout": 1.5}, "lidar.dropout"),
        ({"no_return": "nan"}, "lidar.no_return"),
        ({"rate": 0.0}, "lidar.rate"),
    ],
)
def test_bad_scanners_name_the_parameter(options: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        LaserScanner(**options)
