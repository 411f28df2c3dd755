"""``rpp`` (nav2's Regulated Pure Pursuit) against geometry and hand-computed regulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav import Circle, Wall
from besselnav._validation import ParameterError
from besselnav.bench.controllers import RegulatedPurePursuit, RppSettings
from besselnav.bench.controllers.rpp import (
    approach_constraint,
    cost_constraint,
    curvature_constraint,
    lookahead_point,
)
from besselnav.bench.loop import run_case
from besselnav.bench.routes import Route, straight_route
from besselnav.bench.sensing import Sensing, Surroundings
from besselnav.bench.suites import random_circles
from besselnav.bench.world import Case, Limits, World

EMPTY = World((), (-10.0, 10.0, -10.0, 10.0))
S = RppSettings()


def _circle_route(radius: float, turn: float) -> Route:
    """Anticlockwise round the circle of ``radius`` centred at ``(0, radius)`` from the origin,
    heading +x, through ``turn`` rad, sampled every 5 cm or less."""
    count = math.ceil(radius * turn / 0.05)
    angle = -math.pi / 2 + np.linspace(0.0, turn, count + 1)
    return Route.through(np.stack([radius * np.cos(angle), radius + radius * np.sin(angle)], 1))


def _follow(route: Route, world: World = EMPTY) -> tuple[object, RegulatedPurePursuit]:
    goal = (float(route.points[-1, 0]), float(route.points[-1, 1]))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), goal)
    controller = RegulatedPurePursuit(route=lambda _: route)
    return run_case(controller, case, Limits(time_limit=30.0)), controller


def test_it_follows_a_straight_route_at_the_top_speed() -> None:
    record, _ = _follow(straight_route((0.0, 0.0), (12.0, 0.0)))
    assert record.status == "success"
    assert np.abs(record.y).max() <= 0.02
    cruising = (record.x[:-1] > 2.0) & (record.x[:-1] < 10.0)
    assert np.allclose(record.v[cruising], 2.0)  # no regulation applies


def test_it_follows_a_circular_route_within_2_cm_at_constant_speed() -> None:
    radius = 2.0  # wider than min_radius (0.9 m): no slowing for the curvature
    record, _ = _follow(_circle_route(radius, 1.5 * math.pi))
    assert record.status == "success"
    off = np.abs(np.hypot(record.x, record.y - radius) - radius)
    assert off.max() <= 0.02
    angle = np.arctan2(record.y - radius, record.x) + math.pi / 2
    cruising = (angle[:-1] > 1.0) & (angle[:-1] < 4.0)
    assert cruising.sum() > 20 and np.allclose(record.v[cruising], 2.0)
    assert np.allclose(record.omega[cruising], 2.0 / radius, rtol=0.01)


def test_on_a_tight_circle_it_slows_by_its_curvature_rule() -> None:
    # Radius 0.7 m < min_radius 0.9 m: v = 2 m/s * 0.7 / 0.9 (nav2's curvature heuristic).
    radius = 0.7
    record, _ = _follow(_circle_route(radius, 1.5 * math.pi))
    assert record.status == "success"
    angle = np.arctan2(record.y - radius, record.x) + math.pi / 2
    steady = (angle[:-1] > 2.0) & (angle[:-1] < 3.5)
    assert steady.sum() > 10
    assert np.allclose(record.v[steady], 2.0 * radius / 0.9, rtol=0.02)
    off = np.abs(np.hypot(record.x, record.y - radius) - radius)[:-1]
    assert off[steady].max() <= 0.02


def test_beside_a_wall_it_slows_by_its_proximity_rule() -> None:
    # A wall 0.2 m from the route (after inflation): d = 0.2 + 0.2 m robot radius = 0.4 m from
    # the centre, under cost_scaling_dist 0.6 m: v = 2 m/s * 0.4 / 0.6.
    world = World((Wall((0.0, 0.2), (0.0, -1.0)),), (-1.0, 13.0, -2.0, 1.0))
    record, controller = _follow(straight_route((0.0, 0.0), (12.0, 0.0)), world)
    assert record.status == "success" and controller.collision_ahead == 0
    steady = (record.x[:-1] > 3.0) & (record.x[:-1] < 10.0)
    assert np.allclose(record.v[steady], 2.0 * 0.4 / 0.6, rtol=1e-9)


def test_the_regulation_rules_by_hand() -> None:
    # Curvature: on a radius below 0.9 m, scaled by radius / 0.9.
    assert curvature_constraint(2.0, 1 / 0.45, 0.9) == pytest.approx(1.0)
    assert curvature_constraint(2.0, -1 / 0.3, 0.9) == pytest.approx(2.0 / 3.0)
    assert curvature_constraint(2.0, 1 / 0.8999, 0.9) == pytest.approx(2.0 * 0.8999 / 0.9)
    assert curvature_constraint(2.0, 1 / 0.95, 0.9) == 2.0
    assert curvature_constraint(2.0, 0.0, 0.9) == 2.0
    # Proximity: d = robot radius + clearance under 0.6 m: v * d / 0.6.
    assert cost_constraint(2.0, 0.1, 0.2, S) == pytest.approx(1.0)
    assert cost_constraint(2.0, 0.0, 0.2, S) == pytest.approx(2.0 / 3.0)
    assert cost_constraint(2.0, 0.45, 0.2, S) == 2.0  # d = 0.65 m
    # Approach: within 0.6 m of path left, by the straight distance to the end over 0.6 m, no
    # lower than 0.05 m/s.
    assert approach_constraint(2.0, 0.3, 0.3, S) == pytest.approx(1.0)
    assert approach_constraint(2.0, 0.3, 0.01, S) == pytest.approx(0.05)
    assert approach_constraint(2.0, 0.7, 0.3, S) == 2.0
    assert approach_constraint(0.02, 0.3, 0.3, S) == 0.02  # never above the speed given
    # The controller takes the lower of curvature and proximity, then at least 0.25 m/s.
    controller = RegulatedPurePursuit()
    controller.limits = Limits()
    assert controller.regulated(1 / 0.45, 0.1, 5.0, 5.0) == pytest.approx(1.0)
    assert controller.regulated(1 / 0.45, 0.0, 5.0, 5.0) == pytest.approx(2.0 / 3.0)
    assert controller.regulated(1 / 0.05, 0.3, 5.0, 5.0) == pytest.approx(0.25)


def test_the_carrot_is_the_lookahead_distance_along_the_path() -> None:
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert lookahead_point(0.5, points) == pytest.approx((0.5, 0.0))
    assert lookahead_point(1.25, points) == pytest.approx((1.0, 0.25))
    assert lookahead_point(3.0, points) == (1.0, 1.0)  # past the end: the end


def test_it_turns_in_place_towards_a_path_behind_it() -> None:
    route = straight_route((0.0, 0.0), (-6.0, 0.0))
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.3), (-6.0, 0.0))
    controller = RegulatedPurePursuit(route=lambda _: route)
    limits = Limits()
    controller.reset(case, limits)
    sensing = Sensing(0, limits.period, (0.0, 0.0), math.inf, Surroundings.around(EMPTY, (0, 0), 5))
    v, w = controller.command(0.0, (0.0, 0.0, 0.3), sensing)
    # Carrot behind on the left (bearing pi - 0.3): from rest, 8 rad/s^2 * 0.05 s = 0.4 rad/s.
    assert (v, w) == (0.0, pytest.approx(0.4))
    # Turning at 1.8 rad/s with 1 rad to go and 1 rad/s^2 to stop with: no faster than
    # sqrt(2 * 1 * 1) rad/s.
    slow = Limits(max_turn_acceleration=1.0)
    controller.reset(case, slow)
    sensing = Sensing(1, slow.period, (0.0, 1.8), math.inf, sensing.surroundings)
    v, w = controller.command(0.05, (0.0, 0.0, math.pi - 1.0), sensing)
    assert (v, w) == (0.0, pytest.approx(math.sqrt(2.0)))
    record = run_case(RegulatedPurePursuit(route=lambda _: route), case, limits)
    assert record.status == "success" and record.counters["rotating"] > 0


def test_it_stops_for_a_region_ahead_within_the_carrot() -> None:
    # A circle on the route 0.4 m ahead: the held command would enter it before the carrot,
    # 0.6 m/s * 0.75 s = 0.45 m ahead.
    route = straight_route((0.0, 0.0), (6.0, 0.0))
    world = World((Circle(0.7, 0.0, 0.3),), (-1.0, 7.0, -2.0, 2.0))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (6.0, 0.0))
    controller = RegulatedPurePursuit(route=lambda _: route)
    limits = Limits()
    controller.reset(case, limits)
    seen = Surroundings.around(world, (0.0, 0.0), 5.0)
    sensing = Sensing(0, limits.period, (0.6, 0.0), 0.4, seen)
    assert controller.command(0.0, (0.0, 0.0, 0.0), sensing) == (0.0, 0.0)
    assert controller.counters()["collision_ahead"] == 1


def test_it_reaches_the_goal_of_a_benchmark_case() -> None:
    case = random_circles(3, 1, Limits())
    record = run_case(RegulatedPurePursuit(), case, Limits())
    assert record.status == "success" and record.min_clearance > 0.0


@pytest.mark.parametrize(
    ("settings", "name"),
    [
        ({"lookahead_time": 0.0}, "lookahead_time"),
        ({"min_lookahead_dist": 1.0, "max_lookahead_dist": 0.5}, "min_lookahead_dist"),
        ({"min_speed": -0.1}, "min_speed"),
        ({"cost_scaling_dist": math.nan}, "cost_scaling_dist"),
    ],
)
def test_bad_settings_are_refused_by_name(settings, name) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        RppSettings(**settings)


def test_an_inflation_inside_the_robot_is_refused_by_name() -> None:
    controller = RegulatedPurePursuit(RppSettings(inflation_radius=0.1))
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (1.0, 0.0))
    with pytest.raises(ParameterError, match=r"^inflation_radius:"):
        controller.reset(case, Limits())
