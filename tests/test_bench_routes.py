"""The shared global route of the planned controllers (``rpp``, ``mppi-planned``,
``dwa-planned``): the benchmark's shortest path with its arcs drawn out, one object per case, and
nav2's path handler over it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from besselnav import Circle, Wall
from besselnav.bench import runner
from besselnav.bench.controllers import DwaPlanned, Mppi, MppiPlanned, RegulatedPurePursuit
from besselnav.bench.controllers.dwa_planned import path_terms
from besselnav.bench.loop import run_case, task_for
from besselnav.bench.routes import (
    ROUTE_MARGIN,
    PathHandler,
    Route,
    build_route,
    route_for,
    straight_route,
)
from besselnav.bench.runner import BenchSettings, Task, run_task
from besselnav.bench.suites import cylinder_course, random_circles
from besselnav.bench.world import Case, Limits, World
from besselnav.planning.visibility import RegionMap, shortest_path
from helpers import HALL_SDF, run_in_process

PLANNED = (MppiPlanned, RegulatedPurePursuit, DwaPlanned)


def test_every_planned_controller_of_a_case_gets_the_same_route_object() -> None:
    case = random_circles(0, 1, Limits())
    route = route_for(task_for(MppiPlanned(), case, Limits()))
    for controller in (factory() for factory in PLANNED):
        assert controller.map_given
        controller.reset(task_for(controller, case, Limits()))
        assert controller.route is route
    # Another case (even with equal contents but another world object) has its own.
    other = random_circles(0, 1, Limits())
    assert route_for(task_for(MppiPlanned(), other, Limits())) is not route
    # A controller not given the map has no route.
    with pytest.raises(ValueError, match="needs the map"):
        route_for(task_for(Mppi(), case, Limits()))


def test_the_runner_gives_every_controller_of_a_case_one_route(monkeypatch) -> None:
    seen: list[tuple[int, Route]] = []
    for cls in PLANNED:

        def spy(self, task, reset=cls.reset):
            reset(self, task)
            seen.append((len(seen) // 3, self.route))

        monkeypatch.setattr(cls, "reset", spy)
    # The measured runs only: a fresh process's first case also warms each controller up
    # (runner._warm_up), which resets it on the same case once more.
    monkeypatch.setattr(runner, "_warm_up", lambda *args: None)
    names = ("mppi-planned", "rpp", "dwa-planned")
    settings = BenchSettings(("random-circles",), names, cases=2, limits=Limits(time_limit=0.5))
    for index in (0, 1):
        run_task(Task("random-circles", index), settings)
    assert len(seen) == 6
    first, second = seen[:3], seen[3:]
    assert all(route is first[0][1] for _, route in first)
    assert all(route is second[0][1] for _, route in second)
    assert first[0][1] is not second[0][1]


@pytest.mark.parametrize("build", [random_circles, cylinder_course])
@pytest.mark.parametrize("index", [0, 1, 2])
def test_the_route_is_the_shortest_path_at_the_margin_with_its_arcs(build, index) -> None:
    case = build(index, 1, Limits())
    route = route_for(task_for(RegulatedPurePursuit(), case, Limits()))
    grown = RegionMap(tuple(r.grown(route.margin) for r in case.world.regions))
    path = shortest_path(grown, case.start[:2], case.goal)
    assert route.margin == ROUTE_MARGIN
    assert np.array_equal(route.vertices, path.points)
    # Dijkstra's length (tangents and arcs) against the samples' polyline: a chord of at most
    # 5 cm on an arc of radius >= 0.3 m (turning by d <= 1/6 rad) is shorter than its arc by a
    # share d^2 / 24 < 1.2e-3, and never longer.
    assert path.length * (1.0 - 1.2e-3) <= route.length <= path.length + 1e-9
    assert np.all(np.hypot(*np.diff(route.points, axis=0).T) <= 0.05 + 1e-12)
    # Every sample keeps the margin from the inflated regions.
    assert float(case.world.clearance(route.points).min()) >= ROUTE_MARGIN - 1e-6
    assert route.points[0] == pytest.approx(case.start[:2])
    assert route.points[-1] == pytest.approx(case.goal)


def test_the_route_does_not_depend_on_how_the_map_is_listed() -> None:
    # bessel-planned's planner reads the map's one writing; so does the route: the regions
    # reversed, and a circle listed twice, give the same samples.
    case = random_circles(1, 1, Limits())
    regions = case.world.regions
    route = build_route(regions, case.start[:2], case.goal)
    for listing in (regions[::-1], (*regions, regions[0])):
        again = build_route(listing, case.start[:2], case.goal)
        assert np.array_equal(again.points, route.points)


def test_the_arcs_are_drawn_where_chords_would_cut_into_the_margin() -> None:
    # Round one circle: the shortest path is tangent, arc, tangent.
    world = World((Circle(2.0, 0.0, 0.5),), (-1.0, 5.0, -2.0, 2.0))
    route = build_route(world.regions, (0.0, 0.0), (4.0, 0.0))
    radius = 0.5 + ROUTE_MARGIN
    assert len(route.vertices) == 4  # start, two tangent points, goal
    tangent = math.sqrt(2.0**2 - radius**2)
    sweep = math.pi - 2.0 * math.acos(radius / 2.0)
    chords = math.ceil(sweep * radius / 0.05)  # the arc's samples: equal chords of <= 5 cm
    polyline = 2 * tangent + chords * 2.0 * radius * math.sin(sweep / (2 * chords))
    assert route.length == pytest.approx(polyline, rel=1e-12)
    on_arc = np.abs(np.hypot(route.points[:, 0] - 2.0, route.points[:, 1]) - radius) < 1e-9
    assert on_arc.sum() == chords + 1  # the two tangent points and the samples between
    straight = Route.through(route.vertices)
    middle = np.linspace(straight.points[1], straight.points[2], 50)
    assert float(world.clearance(middle).min()) < ROUTE_MARGIN - 0.02  # the chord cuts in
    assert float(world.clearance(route.points).min()) >= ROUTE_MARGIN - 1e-9


def test_the_route_falls_back_to_smaller_margins_when_the_way_closes() -> None:
    # A corridor 0.16 m wide: closed (the start within the margin) at 0.1 m, open at 0.05 m.
    walls = (Wall((0.0, 0.08), (0.0, -1.0)), Wall((0.0, -0.08), (0.0, 1.0)))
    world = World(walls, (-1.0, 5.0, -1.0, 1.0))
    route = build_route(world.regions, (0.0, 0.0), (4.0, 0.0))
    assert route.margin == pytest.approx(ROUTE_MARGIN / 2)
    assert route.length == pytest.approx(4.0)


def test_the_path_handler_prunes_behind_and_cuts_at_the_window() -> None:
    route = straight_route((0.0, 0.0), (10.0, 0.0))
    handler = PathHandler(route, search_distance=5.0, prune_distance=3.0, window=2.0)
    local = handler.local((1.02, 0.3))
    assert local.points[0] == pytest.approx((1.0, 0.0))  # the nearest route point
    # Within 2 m of the robot: up to x = 1.02 + sqrt(4 - 0.09).
    assert local.points[-1, 0] == pytest.approx(2.95)
    assert local.along[0] == 0.0 and local.length == pytest.approx(1.95)
    assert handler.start == 20
    # Pruned: a robot seen back at the start is matched no farther back than x = 1.
    assert handler.local((0.0, 0.0)).points[0] == pytest.approx((1.0, 0.0))
    # The search reaches only search_distance along the route beyond the last match.
    far = PathHandler(route, search_distance=5.0, prune_distance=3.0, window=20.0)
    assert far.local((8.0, 0.0)).points[0] == pytest.approx((5.0, 0.0))
    # At the goal: never the last point alone.
    end = PathHandler(route, 20.0, 3.0, 2.0).local((10.0, 0.0))
    assert len(end.points) == 2 and end.points[-1] == pytest.approx((10.0, 0.0))


def test_dwb_style_path_terms_by_hand() -> None:
    route = straight_route((0.0, 0.0), (2.0, 0.0))
    local = PathHandler(route, 5.0, 5.0, 5.0).local((0.0, 0.0))
    path_dist, goal_dist = path_terms(np.array([0.5, 1.0]), np.array([0.3, -0.1]), local)
    assert path_dist == pytest.approx([0.3, 0.1])
    assert goal_dist == pytest.approx([0.3 + 1.5, 0.1 + 1.0])


@pytest.mark.parametrize("controller", PLANNED)
def test_a_planned_controller_reaches_the_goal_round_a_circle(controller) -> None:
    world = World((Circle(4.0, 0.1, 0.8),), (-1.0, 9.0, -4.0, 4.0))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (8.0, 0.0))
    record = run_case(controller(), case, Limits(time_limit=20.0))
    assert record.status == "success" and record.min_clearance > 0.0


def test_the_command_line_runs_the_new_controllers_round_a_post_and_a_crate(tmp_path) -> None:
    # A Gazebo world: a cylinder (a circle) and a box (a polygon, whose grown corners the route
    # bends round).
    (tmp_path / "hall.sdf").write_text(HALL_SDF)
    out = tmp_path / "out"
    names = "rpp,mppi-planned,dwa-planned,mppi"
    done = run_in_process(
        "bench", str(tmp_path / "hall.sdf"), "--controllers", names, "--start", "0", "0", "0",
        "--goal", "6", "1.2", "--time-limit", "20", "--workers", "1", "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    runs = json.loads((out / "bench.json").read_text())["runs"]
    assert [r["controller"] for r in runs] == names.split(",")
    assert all(r["status"] == "success" for r in runs), [r["status"] for r in runs]
