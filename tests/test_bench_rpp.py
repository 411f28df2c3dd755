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
from besselnav.bench.loop import run_case, task_for
from besselnav.bench.routes import Route, straight_route
from besselnav.bench.sensing import Surroundings
from besselnav.bench.suites import random_circles
from besselnav.bench.world import Case, Limits, World
from helpers import readings_at

EMPTY = World((), (-10.0, 10.0, -10.0, 10.0))
S = RppSettings()


def _ready(controller: RegulatedPurePursuit) -> RegulatedPurePursuit:
    """``controller`` with the benchmark's limits and robot radius, as a reset gives them."""
    controller.limits, controller.robot_radius = Limits().motion, Limits().robot_radius
    return controller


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
    controller = _ready(RegulatedPurePursuit())
    assert controller.regulated(1 / 0.45, 0.1, 5.0, 5.0) == pytest.approx(1.0)
    assert controller.regulated(1 / 0.45, 0.0, 5.0, 5.0) == pytest.approx(2.0 / 3.0)
    assert controller.regulated(1 / 0.05, 0.3, 5.0, 5.0) == pytest.approx(0.25)


def test_the_carrot_is_the_lookahead_distance_along_the_path() -> None:
    points = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.5]])
    assert lookahead_point(0.5, points) == pytest.approx((0.5, 0.0))
    assert lookahead_point(2.25, points) == pytest.approx((2.0, 0.25))
    assert lookahead_point(3.0, points) == (2.0, 0.5)  # past the end: the end


def test_it_turns_in_place_towards_a_path_behind_it() -> None:
    route = straight_route((0.0, 0.0), (-6.0, 0.0))
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.3), (-6.0, 0.0))
    controller = RegulatedPurePursuit(route=lambda _: route)
    limits = Limits()
    controller.reset(task_for(controller, case, limits))
    seen = Surroundings.around(EMPTY, (0, 0), 5)
    v, w = controller.compute_command(readings_at((0.0, 0.0, 0.3), (0.0, 0.0), math.inf, seen))
    # Carrot behind on the left (bearing pi - 0.3): from rest, 8 rad/s^2 * 0.05 s = 0.4 rad/s.
    assert (v, w) == (0.0, pytest.approx(0.4))
    # Turning at 1.8 rad/s with 0.8 rad to go and 2 rad/s^2 to stop with: no faster than
    # sqrt(2 * 2 * 0.8) = 1.79 rad/s; to the right as to the left.
    slow = Limits(max_turn_acceleration=2.0)
    controller.reset(task_for(controller, case, slow))
    for side in (1.0, -1.0):
        pose = (0.0, 0.0, side * (math.pi - 0.8))
        v, w = controller.compute_command(readings_at(pose, (0.0, 1.8 * side), math.inf, seen))
        assert (v, w) == (0.0, pytest.approx(side * math.sqrt(3.2)))
    # Far from the heading, at 1.8 rad/s, within 0.1 rad/s of the applied turn rate.
    readings = readings_at((0.0, 0.0, 0.3), (0.0, 1.0), math.inf, seen)
    assert controller.compute_command(readings) == (0.0, pytest.approx(1.1))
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
    controller.reset(task_for(controller, case, limits))
    seen = Surroundings.around(world, (0.0, 0.0), 5.0)
    readings = readings_at((0.0, 0.0, 0.0), (0.6, 0.0), 0.4, seen)
    assert controller.compute_command(readings) == (0.0, 0.0)
    assert controller.counters()["collision_ahead"] == 1
    # 0.5 m ahead, beyond the carrot: not checked (nav2 stops the projection at the carrot).
    world = World((Circle(0.8, 0.0, 0.3),), (-1.0, 7.0, -2.0, 2.0))
    controller.reset(task_for(controller, Case("t", 0, world, (0.0, 0.0, 0.0), (6.0, 0.0)), limits))
    seen = Surroundings.around(world, (0.0, 0.0), 5.0)
    v, _ = controller.compute_command(readings_at((0.0, 0.0, 0.0), (0.6, 0.0), 0.5, seen))
    assert v == pytest.approx(2.0) and controller.counters()["collision_ahead"] == 0


def test_the_collision_check_follows_the_commanded_arc() -> None:
    # The arc of (1.5 m/s, 3 rad/s) turns left, through (0.28, 0.08) at 0.3 m in the robot's
    # frame; a small circle there is hit, its mirror image to the right is not. The robot stands
    # at (1, 2) facing 0.7 rad.
    controller = _ready(RegulatedPurePursuit())
    pose = (1.0, 2.0, 0.7)
    c, s = math.cos(0.7), math.sin(0.7)

    def world(x: float, y: float) -> np.ndarray:
        return np.array([[1.0 + c * x - s * y, 2.0 + s * x + c * y]])

    for y, hit in ((0.09, True), (-0.09, False)):
        seen = Surroundings(world(0.29, y), np.array([0.05]))
        assert controller._collision_ahead(pose, (1.5, 3.0), 0.5, seen) is hit
    # Only up to the carrot, and only for 1 s: at 0.3 m/s a circle 0.45 m ahead is not checked.
    seen = Surroundings(world(0.5, 0.0), np.array([0.05]))
    assert controller._collision_ahead(pose, (1.5, 0.0), 0.6, seen)
    assert not controller._collision_ahead(pose, (1.5, 0.0), 0.4, seen)
    assert not controller._collision_ahead(pose, (0.3, 0.0), 0.6, seen)
    # Already inside a region: stop.
    seen = Surroundings(world(0.0, 0.1), np.array([0.2]))
    assert controller._collision_ahead(pose, (1.5, 0.0), 0.5, seen)


def test_it_slows_by_its_approach_rule_near_the_end_of_the_route() -> None:
    # 0.3 m of route left, 0.04 m beside it: 2 m/s * hypot(0.3, 0.04) / 0.6 (the straight
    # distance to the end; the end is the carrot, on an arc of radius 1.15 m: no curvature rule).
    route = straight_route((0.0, 0.0), (3.0, 0.0))
    controller = RegulatedPurePursuit(route=lambda _: route)
    limits = Limits()
    controller.reset(task_for(controller, Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (3.0, 0.0)), limits))
    seen = Surroundings.around(EMPTY, (2.7, 0.04), 5.0)
    v, w = controller.compute_command(readings_at((2.7, 0.04, 0.0), (2.0, 0.0), math.inf, seen))
    assert v == pytest.approx(2.0 * math.hypot(0.3, 0.04) / 0.6)
    assert w == pytest.approx(v * 2.0 * -0.04 / (0.3**2 + 0.04**2))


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
        controller.reset(task_for(controller, case, Limits()))
