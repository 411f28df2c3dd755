"""bessel-lidar (besselnav.controllers.lidar) and the costmap's unseen space it drives by: it never
enters a region, on random worlds it has to discover through its scans (the loop's continuous
collision check judges), and it is given nothing but the scan and the odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.world import Case, Limits, World
from besselnav.controllers.lidar import SPACING, CentreGrid, LidarBessel, _route_clear, sagitta
from besselnav.core.lidar import LaserScanner, Scan
from besselnav.core.obstacles import Circle
from besselnav.loop import Readings, Surroundings
from besselnav.mapping.costmap import RollingCostmap
from helpers import examples

LIMITS = Limits(time_limit=25.0)


def random_case(seed: int) -> Case:
    """Up to six cylinders (0.1 to 0.4 m, inflated by the robot's 0.2 m) between a start at the
    origin and a goal 5 m away, none within 0.6 m of either."""
    rng = np.random.default_rng(seed)
    goal = (5.0, float(rng.uniform(-1.5, 1.5)))
    regions = []
    for _ in range(int(rng.integers(2, 7))):
        c = rng.uniform([0.8, -1.8], [4.2, 1.8])
        if min(np.hypot(*c), np.hypot(c[0] - goal[0], c[1] - goal[1])) < 0.6 + 0.6:
            continue
        regions.append(Circle(float(c[0]), float(c[1]), float(rng.uniform(0.1, 0.4)) + 0.2))
    start = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
    return Case("random", seed, World(tuple(regions), (-1.0, 6.0, -3.0, 3.0)), start, goal)


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=examples(4), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_it_never_enters_a_region(seed: int) -> None:
    case = random_case(seed)
    record = run_case(
        make_controller("bessel-lidar"), case, LIMITS, sensing=SensingSettings("lidar")
    )
    assert record.status != "collision"
    assert record.min_clearance > 0.0


def test_it_reaches_a_goal_behind_a_cylinder_it_could_not_see_from_the_start() -> None:
    # Facing away from the goal: the cylinder and the goal are in the scanner's blind quarter.
    world = World((Circle(2.5, 0.0, 0.5),), (-1.0, 6.0, -3.0, 3.0))
    case = Case("behind", 0, world, (0.0, 0.0, math.pi), (5.0, 0.0))
    controller = make_controller("bessel-lidar")
    assert isinstance(controller, LidarBessel)
    record = run_case(controller, case, LIMITS, sensing=SensingSettings("lidar"))
    assert record.status == "success", record.status
    assert record.min_clearance > 0.0


def test_unseen_space_is_what_no_scan_has_shown() -> None:
    # One beam along +x from the origin, 2 m to a wall: the cells it crossed are seen.
    scanner = LaserScanner(field_of_view=1.0, beams=1, noise=0.0)
    scan = Scan(0, scanner.angles(), np.array([2.0]), (0.0, 0.0), 30.0)
    costmap = RollingCostmap()
    costmap.update(scan, (0.0, 0.0, 0.0))
    here = (0.0, 0.0)
    # On the beam, a point 1 m out has unknown cells beside it (a beam is one cell wide): its
    # disc of 0.2 m is not seen; a disc of a hundredth of a millimetre is.
    on_beam = np.array([[1.0, 0.025]])
    assert costmap.unseen_within(on_beam, 0.2, here)[0]
    assert not costmap.unseen_within(on_beam, 1e-5, here)[0]
    # The start's own disc counts as seen; just beyond it does not.
    assert not costmap.unseen_within(np.array([[0.0, 0.0]]), 0.2, here)[0]
    assert costmap.unseen_within(np.array([[-0.2, 0.0]]), 0.2, here)[0]
    # Outside the window, everything is unseen.
    assert costmap.unseen_within(np.array([[40.0, 0.0]]), 0.01, here)[0]


def fresh_controller() -> LidarBessel:
    """bessel-lidar told a task from the origin to (5, 0) in an empty world, its first segment
    planned."""
    from besselnav.loop import MotionLimits, Task

    controller = LidarBessel()
    controller.reset(
        Task((0.0, 0.0, 0.0), (5.0, 0.0), None, MotionLimits(2.0, 3.0, 4.0, 8.0), 20.0)
    )
    return controller


def readings_with(centres: np.ndarray, radius: float, pose=(0.0, 0.0, 0.0)) -> Readings:
    readings = Readings(1, 0.05, 0.05, (0.0, 0.0))
    readings.pose = pose
    readings.surroundings = Surroundings(centres, np.full(len(centres), radius))
    return readings


def test_the_map_keeps_one_return_circle_within_the_spacing_of_every_return() -> None:
    # 201 returns 1 cm apart along a 2 m wall at y = 1.5.
    controller = fresh_controller()
    wall = np.column_stack([np.linspace(1.0, 3.0, 201), np.full(201, 1.5)])
    controller._new_regions(readings_with(wall, 0.22))
    kept = np.array([(c.x, c.y) for c in controller.planner.regions])
    gaps = np.diff(np.sort(kept[:, 0]))
    # Every return within the spacing of a kept centre; the centres the spacing apart, give or
    # take the returns' own 1 cm.
    nearest = np.min(np.hypot(*(wall[:, None] - kept[None]).transpose(2, 0, 1)), axis=1)
    assert nearest.max() < SPACING
    assert gaps.min() >= SPACING - 1e-9 and gaps.max() <= SPACING + 0.01 + 1e-9
    # Each grown by the sagitta of twice the spacing: then the union of the discs holds the wall
    # grown by 0.22 m (the returns' own radius), checked on a dense grid beside it.
    grown = 0.22 + sagitta(0.22, 2 * SPACING)
    assert all(c.radius == pytest.approx(grown) for c in controller.planner.regions)
    xs = np.linspace(1.0 + SPACING, 3.0 - SPACING, 400)
    for offset in (0.0, 0.1, 0.2, 0.22 - 1e-9):
        points = np.column_stack([xs, np.full_like(xs, 1.5 + offset)])
        inside = np.min(np.hypot(*(points[:, None] - kept[None]).transpose(2, 0, 1)), axis=1)
        assert inside.max() <= grown
    # The same returns again add nothing.
    before = len(controller.planner.regions)
    controller._new_regions(readings_with(wall, 0.22))
    assert len(controller.planner.regions) == before


def test_a_new_circle_on_the_path_ahead_breaks_the_certificate_one_aside_does_not() -> None:
    controller = fresh_controller()
    assert controller.segment is not None
    ahead, _ = controller._ahead(0.0 - controller.psi)
    # A small circle (2 cm) on the path's middle: the path's ends stay clear of it, only its
    # middle comes within the margin; the same circle 3 m aside, either way, does not.
    on_path = ahead[len(ahead) // 2]
    readings = readings_with(np.zeros((0, 2)), 0.22)
    assert controller._breaks_certificate([Circle(on_path[0], on_path[1], 0.02)], readings)
    for dx, dy in ((0.0, 3.0), (3.0, 0.0)):
        aside = Circle(on_path[0] + dx, on_path[1] + dy, 0.02)
        assert not controller._breaks_certificate([aside], readings)


def test_a_new_circle_on_the_segment_beyond_the_path_ahead_breaks_the_certificate() -> None:
    # A circle that joins the map 2 m along the segment, far beyond the predicted path's first
    # metre: it must break the certificate when it joins, since it is never new again. (Before,
    # only the first metre was checked: in the oracle's random-circles case 2 at seed 1 the robot
    # drove its first segment, planned over an empty map, into a circle it had mapped 1.8 m
    # away at its first sample.)  The segment's own path, evaluated densely, says where it runs.
    from besselnav.loop import MotionLimits, Task

    controller = LidarBessel()
    controller.reset(
        Task((0.0, 0.0, 0.3), (5.0, 0.0), None, MotionLimits(2.0, 3.0, 4.0, 8.0), 20.0)
    )
    segment = controller.segment
    assert segment is not None
    theta = 0.3 - controller.psi
    basis = controller.controller.basis
    headings = theta * np.exp(-np.linspace(0.0, 12.0, 20001))
    local = basis.position_matrix(headings, controller.terms) @ controller.coefficients
    qx, qy, psi = segment.via
    path = np.column_stack(
        [
            qx + math.cos(psi) * local[:, 0] - math.sin(psi) * local[:, 1],
            qy + math.sin(psi) * local[:, 0] + math.cos(psi) * local[:, 1],
        ]
    )
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    at = int(np.searchsorted(along, 2.0))
    assert along[-1] > 2.5  # the segment runs on past the circle
    readings = readings_with(np.zeros((0, 2)), 0.22, pose=(0.0, 0.0, 0.3))
    on_path = Circle(float(path[at, 0]), float(path[at, 1]), 0.02)
    assert controller._breaks_certificate([on_path], readings)
    # Moved off the path by the margin and a centimetre more, it keeps the certificate.
    gap = controller.settings.margin + 0.02 + 0.01
    normal = np.array([-(path[at + 1, 1] - path[at - 1, 1]), path[at + 1, 0] - path[at - 1, 0]])
    normal /= np.hypot(*normal)
    for side in (1.0, -1.0):
        aside = path[at] + side * gap * normal
        clearance = np.hypot(path[:, 0] - aside[0], path[:, 1] - aside[1]).min() - 0.02
        assert clearance > controller.settings.margin  # by the dense path, not the code
        assert not controller._breaks_certificate(
            [Circle(float(aside[0]), float(aside[1]), 0.02)], readings
        )


def test_without_scans_the_speed_still_stops_short_of_a_mapped_circle() -> None:
    # The oracle gives no costmap; the map's circles still cap the speed (before, no costmap
    # meant no cap at all).
    controller = fresh_controller()
    theta = -controller.psi
    ahead, along = controller._ahead(theta)
    cx, cy = ahead[len(along) // 2]
    controller.planner.add_regions((Circle(float(cx), float(cy), 0.02),))
    controller._costmap = None
    assert controller._safe_speed(theta) < 2.0


def test_the_route_stands_only_while_it_keeps_its_margin() -> None:
    route = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert _route_clear(route, [Circle(3.0, 0.5, 0.3)], 0.1)
    assert not _route_clear(route, [Circle(3.0, 0.35, 0.3)], 0.1)
    assert not _route_clear(route, [Circle(1.0, -0.2, 0.3)], 0.1)
    # Between the route's vertices, near its start and at its very end, not only at its samples.
    assert not _route_clear(route, [Circle(0.5, 0.35, 0.3)], 0.1)
    assert not _route_clear(route, [Circle(3.5, 0.35, 0.3)], 0.1)
    assert not _route_clear(route, [Circle(4.0, 0.35, 0.3)], 0.1)


def test_the_sagitta_by_hand() -> None:
    # Discs of 0.22 m whose centres are 0.14 m apart: midway, their union reaches
    # sqrt(0.22^2 - 0.07^2) = 0.208567 m from the line, 0.011433 m short of 0.22.
    assert sagitta(0.22, 0.14) == pytest.approx(0.22 - math.sqrt(0.0484 - 0.0049), abs=1e-12)
    assert sagitta(0.22, 0.14) == pytest.approx(0.011433, abs=1e-6)
    assert sagitta(0.3, 0.0) == 0.0


def test_the_map_thins_returns_in_every_direction() -> None:
    # An L of returns 1 cm apart, along x and then along y: no two centres closer than the
    # spacing, whichever way the wall runs.
    controller = fresh_controller()
    along_x = np.column_stack([np.linspace(1.0, 2.0, 101), np.full(101, 1.5)])
    along_y = np.column_stack([np.full(101, 2.0), np.linspace(1.5, 2.5, 101)])
    returns = np.concatenate([along_x, along_y])
    for order in (returns, returns[::-1]):  # the grid's neighbours on either side
        controller = fresh_controller()
        controller._new_regions(readings_with(order, 0.22))
        kept = np.array([(c.x, c.y) for c in controller.planner.regions])
        apart = np.hypot(*(kept[:, None] - kept[None]).transpose(2, 0, 1))
        np.fill_diagonal(apart, np.inf)
        assert apart.min() >= SPACING - 1e-9


def test_the_speed_lets_it_stop_short_of_a_mapped_circle_on_its_path() -> None:
    # A circle of the map across the predicted path halfway along what is checked of it: the
    # speed is the one from which
    # it stops, braking at 4 m/s^2 after one 0.05 s period, within the path's length to where
    # the circle comes within half the margin of it (by hand: v T + v^2 / (2 a) = l).
    controller = fresh_controller()
    theta = -controller.psi
    ahead, along = controller._ahead(theta)
    at = len(along) // 2
    cx, cy = ahead[at]
    controller.planner.add_regions((Circle(float(cx), float(cy), 0.02),))
    controller._costmap = seen_everywhere()
    margin = controller.settings.margin
    clearance = np.hypot(ahead[:, 0] - cx, ahead[:, 1] - cy) - 0.02
    first = int(np.flatnonzero(clearance < 0.5 * margin)[0])
    reach = along[first - 1]
    speed = 4.0 * (-0.05 + math.sqrt(0.05**2 + 2.0 * reach / 4.0))
    assert controller._safe_speed(theta) == pytest.approx(speed, rel=1e-12)
    assert 0.0 < reach < along[at]


def seen_everywhere() -> RollingCostmap:
    """A costmap whose every cell a scan has shown free."""
    costmap = RollingCostmap()
    costmap.centre_on(0.0, 0.0)
    costmap.grid[:] = 0
    return costmap


def test_the_centre_grid_passes_on_every_point_without_a_centre_within_the_spacing() -> None:
    # CentreGrid.unmatched skips the points whose nearest centre is surely within the spacing;
    # every point without one (by the grid's own hypot rule) must be passed on, whatever the
    # tree's rounding, so that the map it builds is the one the point-by-point rule builds.
    rng = np.random.default_rng(7)
    grid = CentreGrid(0.07)
    centres = rng.uniform(0.0, 1.0, (300, 2))
    for x, y in centres.tolist():
        grid.add((x, y))
    direction = rng.normal(size=(2000, 2))
    direction /= np.hypot(*direction.T)[:, None]
    # Points within a few ulps of the spacing from a centre (where a tree's distance and
    # hypot disagree about "< spacing" for some: they round differently), a few nearer and
    # farther, and uniform ones.
    step = 0.07 * (1.0 + rng.integers(-4, 5, 2000) * 1e-16)
    step[:200] *= rng.choice([0.5, 1.5], 200)
    points = np.concatenate(
        [
            centres[rng.integers(0, 300, 2000)] + step[:, None] * direction,
            rng.uniform(0, 1, (400, 2)),
        ]
    )
    passed = set(grid.unmatched(points).tolist())
    for i, (x, y) in enumerate(points.tolist()):
        if not grid.near((x, y), 0.07):
            assert i in passed
        nearest = min(math.hypot(x - cx, y - cy) for cx, cy in centres.tolist())
        if nearest < 0.07 * (1.0 - 2.0 * CentreGrid.SURE):
            assert i not in passed  # surely near: skipped, the point of the tree
    assert CentreGrid(0.07).unmatched(points).tolist() == list(range(len(points)))


@given(st.integers(0, 2**32 - 1))
@settings(max_examples=examples(2), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_on_features_it_never_enters_a_region(seed: int) -> None:
    # The map from fitted features (besselnav.mapping.features), on the same random worlds.
    case = random_case(seed)
    record = run_case(
        LidarBessel(map_from="features"), case, LIMITS, sensing=SensingSettings("lidar")
    )
    assert record.status != "collision"
    assert record.min_clearance > 0.0


def test_features_seen_again_add_no_copies() -> None:
    # A cylinder and a wall, scanned from one pose 12 times with fresh noise, then from 0.5 m
    # further on: the first scan's features hold most of what the others return; a cylinder
    # and a wall re-seen do not pile up (at most a few circles more, for the noisiest returns).
    from besselnav.core.obstacles import RegionSet, Wall
    from besselnav.mapping.features import FeatureSettings

    scanner = LaserScanner()
    world = RegionSet((Circle(1.5, -0.4, 0.3), Wall((0.0, 1.2), (0.0, -1.0))))
    controller = LidarBessel(
        map_from="features", features=FeatureSettings(noise=scanner.noise, robot_radius=0.2)
    )
    from besselnav.loop import MotionLimits, Task

    controller.reset(
        Task((0.0, 0.0, 0.0), (5.0, 0.0), None, MotionLimits(2.0, 3.0, 4.0, 8.0), 20.0)
    )
    counts = []
    for k, x in enumerate([0.0] * 12 + [0.5]):
        exact = scanner.true_ranges(world, x, 0.0, 0.0)
        ranges = scanner.read(exact, *scanner.draws(3, k))
        readings = readings_with(np.zeros((0, 2)), 0.22, pose=(x, 0.0, 0.0))
        readings.k = k
        readings.scan = Scan(k, scanner.angles(), ranges, scanner.offset, scanner.max_range)
        controller._new_regions(readings)
        counts.append(len(controller.planner.known_map.regions))
    kinds = controller.fitted
    assert kinds["circle"] >= 1 and kinds["segment"] >= 1
    # Twelve scans from one place: at most 20 % more regions than the first gave.
    assert counts[11] <= 1.2 * counts[0] + 2, counts
    # And every return of the last scan is held: its disc of the robot's radius inside the map,
    # or (the return circles' rule, module docstring) a circle of the map centred within the
    # spacing of it.
    points = readings.scan.points(0.5, 0.0, 0.0)
    points = points[np.hypot(points[:, 0] - 0.5, points[:, 1]) <= 5.0]
    deep = controller.planner.known_map.clearance(points) <= -0.2 + 1e-9
    circles = [c for c in controller.planner.known_map.regions if isinstance(c, Circle)]
    centres = np.array([(c.x, c.y) for c in circles])
    near = np.hypot(*(points[:, None] - centres[None]).transpose(2, 0, 1)).min(axis=1) < SPACING
    # Held by a chain of circles: the robot's disc about it inside their union (72 points of
    # its boundary, each inside one).
    ring = 0.2 * np.stack([np.cos(np.arange(72) * np.pi / 36), np.sin(np.arange(72) * np.pi / 36)])
    union = np.array(
        [bool(np.all(controller.planner.known_map.clearance(p + ring.T) <= 1e-9)) for p in points]
    )
    assert np.all(deep | near | union), (counts, np.flatnonzero(~(deep | near | union)))
