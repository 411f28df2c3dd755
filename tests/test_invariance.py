"""The answer must not depend on how the world is written (issue #32, item 1).

The same set of regions can be listed in many ways: a region twice, in another order, a circle
nested inside another, a polygon split into two that touch, a polygon's vertices clockwise, the
whole world (start and goal with it) translated and rotated.  For each, the analytic and ode
engines under the ``paper``, ``guarded`` and ``planned`` avoidance modes, and the planner itself,
must give the same run: the same status, the same switches (at the same place and time, on the
same region), the same path to 1e-9 m and, in the planned mode, the same segments (via-poses,
start headings, hand-overs).  The comparison is between two runs of the package, each on one
writing: what is checked is that the result is a function of the geometry alone, which a wrong
result on one writing would break (``examples/planned-clutter.toml`` with its circles listed twice
had no route and ended ``stuck``; with its first circle twice it took another route).

The benchmark's controllers are checked through ``besselnav.bench.loop.run_case`` alone, on the
writings that leave the benchmark's world a world of the same kind (duplicates, order, nesting).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import besselnav as bn
from besselnav.core.obstacles import Circle, Polygon, Region, RegionSet, Wall
from besselnav.io.scenario_file import load_scenario
from besselnav.planning.canonical import polygon_key
from besselnav.planning.planner import Planner
from helpers import examples

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: Largest difference (m, rad) allowed between two writings' paths, switches and plans.
SAME = 1e-9
MODES = ("paper", "guarded", "planned")
ENGINES = ("analytic", "ode")


# -- rewriting a world --------------------------------------------------------------------------


def _rotate(point: Any, angle: float, shift: tuple[float, float]) -> np.ndarray:
    """``point (..., 2)`` rotated by ``angle`` (rad) about the origin, then shifted (m): written
    out with cos and sin, not the package's frames."""
    p = np.asarray(point, dtype=np.float64)
    c, s = math.cos(angle), math.sin(angle)
    return np.stack(
        [c * p[..., 0] - s * p[..., 1] + shift[0], s * p[..., 0] + c * p[..., 1] + shift[1]], -1
    )


def _moved_region(region: Region, angle: float, shift: tuple[float, float]) -> Region:
    if isinstance(region, Circle):
        x, y = _rotate((region.x, region.y), angle, shift)
        return Circle(float(x), float(y), region.radius)
    if isinstance(region, Polygon):
        return Polygon(_rotate(region.vertices, angle, shift), region.margin)
    assert isinstance(region, Wall)
    point = _rotate(region.point, angle, shift)
    normal = _rotate(region.normal, angle, (0.0, 0.0))
    return Wall(
        (float(point[0]), float(point[1])), (float(normal[0]), float(normal[1])), region.margin
    )


def moved(scenario: bn.Scenario, angle: float, shift: tuple[float, float]) -> bn.Scenario:
    """The whole world, start and goal with it, rotated by ``angle`` and shifted by ``shift``."""
    start, goal = scenario.start, scenario.goal
    sx, sy = _rotate((start.x, start.y), angle, shift)
    gx, gy = _rotate((goal.x, goal.y), angle, shift)
    return dataclasses.replace(
        scenario,
        start=bn.Pose(float(sx), float(sy), start.theta + angle),
        goal=dataclasses.replace(goal, x=float(gx), y=float(gy), theta=goal.theta + angle),
        regions=tuple(_moved_region(r, angle, shift) for r in scenario.regions),
    )


def reversed_polygons(regions: tuple[Region, ...], first: int = 1) -> tuple[Region, ...]:
    """Each polygon's vertices in the other orientation, starting from another vertex."""
    out: list[Region] = []
    for region in regions:
        if isinstance(region, Polygon):
            vertices = np.roll(region.vertices[::-1], first, axis=0)
            out.append(Polygon(vertices, region.margin))
        else:
            out.append(region)
    return tuple(out)


def nested_in(circle: Circle, share: float, angle: float, touching: bool) -> Circle:
    """A circle inside ``circle``: radius ``share`` of its, its centre towards ``angle``, its
    boundary touching ``circle``'s from inside (or a tenth of the free distance short of it)."""
    radius = share * circle.radius
    room = circle.radius - radius
    reach = room if touching else 0.9 * room
    # The nested circle must stay inside in floating point too (the containment test is exact
    # on the numbers given): shrink its offset until it does.
    while True:
        x = circle.x + reach * math.cos(angle)
        y = circle.y + reach * math.sin(angle)
        if math.hypot(x - circle.x, y - circle.y) + radius <= circle.radius:
            return Circle(x, y, radius)
        reach = math.nextafter(reach, 0.0)


# -- comparing two runs ---------------------------------------------------------------------------


def _region_key(region: Region) -> tuple[Any, ...]:
    if isinstance(region, Circle):
        return ("circle", region.x, region.y, region.radius)
    if isinstance(region, Polygon):
        return ("polygon", *polygon_key(region))
    return (type(region).__name__, repr(region))


def _same(points: np.ndarray) -> np.ndarray:
    return points


def assert_same_run(
    a: bn.SimulationResult,
    b: bn.SimulationResult,
    back: Callable[[np.ndarray], np.ndarray] = _same,
    turn: float = 0.0,
    regions: tuple[Callable[[int], Any], Callable[[int], Any]] | None = None,
) -> None:
    """``b`` is ``a``'s run on another writing of its world: ``back`` takes ``b``'s world points
    ``(n, 2)`` into ``a``'s, ``turn`` is what ``b``'s headings have more, ``regions`` maps each
    run's event region index to something comparable (default: the region's geometry)."""
    assert a.status == b.status
    assert len(a.x) == len(b.x)
    np.testing.assert_allclose(
        back(np.stack([b.x, b.y], -1)), np.stack([a.x, a.y], -1), rtol=0, atol=SAME
    )
    np.testing.assert_allclose(b.theta - turn, a.theta, rtol=0, atol=SAME)
    np.testing.assert_allclose(b.t, a.t, rtol=1e-12, atol=SAME)
    assert abs(a.path_length - b.path_length) <= SAME * max(1.0, a.path_length)
    assert abs(a.min_clearance - b.min_clearance) <= SAME
    key_a = regions[0] if regions else (lambda k: _region_key(a.scenario.regions[k]))
    key_b = regions[1] if regions else (lambda k: _region_key(b.scenario.regions[k]))
    assert len(a.events) == len(b.events)
    for ea, eb in zip(a.events, b.events, strict=True):
        assert abs(ea.t - eb.t) <= SAME * max(1.0, ea.t)
        assert abs(ea.theta - (eb.theta - turn)) <= SAME
        np.testing.assert_allclose(
            back(np.array([[eb.x, eb.y]]))[0], [ea.x, ea.y], atol=SAME, rtol=0
        )
        assert key_a(ea.obstacle) == key_b(eb.obstacle)
    if a.planned is None:
        assert b.planned is None
        return
    plans_a, plans_b = a.planned["segments"], b.planned["segments"]
    assert len(plans_a) == len(plans_b)
    for pa, pb in zip(plans_a, plans_b, strict=True):
        via_a, via_b = np.array(pa["via"]), np.array(pb["via"])
        np.testing.assert_allclose(back(via_b[None, :2])[0], via_a[:2], atol=SAME, rtol=0)
        assert abs(via_b[2] - turn - via_a[2]) <= SAME
        for name in ("theta0", "handover", "predicted_length"):
            assert abs(pa[name] - pb[name]) <= SAME, name
        assert pa["final"] == pb["final"] and pa["first_piece"] == pb["first_piece"]
        if pa["certified_clearance"] is None:
            assert pb["certified_clearance"] is None
        else:
            assert abs(pa["certified_clearance"] - pb["certified_clearance"]) <= SAME


def rewritten(scenario: bn.Scenario, regions: tuple[Region, ...]) -> bn.Scenario:
    return dataclasses.replace(scenario, regions=regions)


def runs(scenario: bn.Scenario, mode: str, engine: str) -> bn.SimulationResult:
    return bn.simulate(dataclasses.replace(scenario, avoidance=mode), engine=engine)


# -- the example ------------------------------------------------------------------------


CLUTTER = load_scenario(EXAMPLES / "planned-clutter.toml")


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(
    "writing",
    ["first twice", "all twice", "reversed", "shuffled", "nested", "nested touching"],
)
def test_the_clutter_example_is_planned_the_same_however_it_is_written(
    writing: str, engine: str
) -> None:
    regions = CLUTTER.regions
    circles = [r for r in regions if isinstance(r, Circle)]
    other = {
        "first twice": (regions[0], *regions),
        "all twice": regions + regions,
        "reversed": regions[::-1],
        "shuffled": tuple(regions[k] for k in (3, 0, 4, 2, 1)),
        "nested": (*regions, nested_in(circles[1], 0.5, 1.0, touching=False)),
        "nested touching": (nested_in(circles[2], 0.4, -2.0, touching=True), *regions),
    }[writing]
    a = runs(CLUTTER, "planned", engine)
    b = runs(rewritten(CLUTTER, other), "planned", engine)
    # The example's own description: converged along 13 segments, 5.48 m, 0.064 m clear.
    assert a.status == "converged" and len(a.planned["segments"]) == 13
    assert_same_run(a, b)


def test_the_route_of_every_writing_of_the_clutter_example_is_the_same() -> None:
    # The finding, at its root: with a circle listed twice the tangent visibility graph
    # counted each copy as covered by the other (no path along either's boundary).
    goal = (CLUTTER.goal.x, CLUTTER.goal.y)
    start = (CLUTTER.start.x, CLUTTER.start.y)
    regions = CLUTTER.regions
    routes = []
    for other in (regions, (regions[0], *regions), regions + regions, regions[::-1]):
        route = Planner(other, goal, None, 4).plan_route(start)
        assert route is not None
        routes.append(route)
    for route in routes[1:]:
        assert route.points.shape == routes[0].points.shape
        assert np.array_equal(route.points, routes[0].points)
        assert route.length == routes[0].length


@pytest.mark.parametrize("mode", ["paper", "guarded"])
@pytest.mark.parametrize("writing", ["all twice", "reversed", "nested"])
def test_the_switching_modes_on_the_clutter_example(mode: str, writing: str) -> None:
    regions = CLUTTER.regions
    other = {
        "all twice": regions + regions,
        "reversed": regions[::-1],
        "nested": (nested_in(regions[0], 0.6, 0.5, touching=False), *regions),  # type: ignore[arg-type]
    }[writing]
    for engine in ENGINES:
        a = runs(CLUTTER, mode, engine)
        b = runs(rewritten(CLUTTER, other), mode, engine)
        assert a.events  # the modes switch on this example: the region of a hit is compared
        assert_same_run(a, b)


def _engines(mode: str) -> tuple[str, ...]:
    # The ode engine integrates the guarded mode's long cascades of slow switches for a minute:
    # the analytic engine alone there (the clutter example above runs both in every mode).
    return ("analytic",) if mode == "guarded" else ENGINES


# -- polygons: orientation, pieces that touch ------------------------------------------------------


#: A world of polygons and a circle across the straight line from the start to the goal.
POLYGON_WORLD = bn.Scenario(
    start=bn.Pose(0.3, -4.5, 1.6),
    regions=(
        Polygon([(-0.6, -3.4), (0.7, -3.1), (0.4, -2.6), (-0.5, -2.8)], 0.05),
        Polygon([(0.1, -1.9), (0.9, -1.6), (0.6, -1.1)], 0.0),
        Circle(-0.2, -0.8, 0.25),
    ),
)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("first", [0, 2])
@pytest.mark.parametrize("heading", [1.6, 1.9])
def test_a_polygon_written_clockwise_is_the_same_polygon(
    mode: str, first: int, heading: float
) -> None:
    # At heading 1.9 the guarded mode grazes the first polygon at each of its switches and ends
    # precision_lost: the most sensitive run of this world (it ended converged when the polygon
    # was written clockwise, before its clearance was made the same to the bit).
    world = dataclasses.replace(POLYGON_WORLD, start=bn.Pose(0.3, -4.5, heading))
    other = reversed_polygons(world.regions, first)
    for engine in _engines(mode):
        a = runs(world, mode, engine)
        b = runs(rewritten(world, other), mode, engine)
        assert_same_run(a, b)


#: A rectangle across the way, and the same rectangle as two that share an edge.
WHOLE = Polygon([(-0.8, -2.6), (0.9, -2.6), (0.9, -2.2), (-0.8, -2.2)], 0.05)
HALVES = (
    Polygon([(-0.8, -2.6), (0.2, -2.6), (0.2, -2.2), (-0.8, -2.2)], 0.05),
    Polygon([(0.2, -2.6), (0.9, -2.6), (0.9, -2.2), (0.2, -2.2)], 0.05),
)


@pytest.mark.parametrize("mode", MODES)
def test_a_polygon_written_as_two_that_touch_is_the_same_region(mode: str) -> None:
    # Outside the two halves their smallest clearance is the whole's, to rounding; the planner's
    # route must not bend at the shared edge's corners (they lie inside the grown whole, and the
    # route's straight runs through them are dropped as corners).
    world = bn.Scenario(start=bn.Pose(0.25, -4.0, 2.2), regions=(WHOLE, Circle(-0.4, -1.0, 0.2)))
    split = rewritten(world, (*HALVES, world.regions[1]))
    points = np.random.default_rng(4).uniform((-2, -5), (2, 1), (4000, 2))
    whole = RegionSet(world.regions).clearance(points)
    outside = whole >= 0.0
    assert outside.sum() > 3000
    np.testing.assert_allclose(
        RegionSet(split.regions).clearance(points)[outside], whole[outside], rtol=0, atol=1e-15
    )
    for engine in _engines(mode):
        a = runs(world, mode, engine)
        b = runs(split, mode, engine)
        assert_same_run(a, b, regions=(lambda k: 0 if k == 0 else 1, lambda k: 0 if k < 2 else 1))


def test_a_map_has_the_same_clearance_to_the_bit_however_it_is_written() -> None:
    # What the engines' hit search reads: a guarded run's switches on a region grazed again and
    # again (the speed cut tenfold at each) turn a difference in the last bit of the clearance
    # into another end (``precision_lost`` against ``converged`` for the polygon world at start
    # heading 1.9 written clockwise, ``cascade`` at different places for a circle listed twice),
    # so a writing must not change a single bit: one circle is computed as the compiled kernel
    # computes several, and each edge of a polygon is walked from the same end in every writing.
    points = np.random.default_rng(1).normal((0.0, -3.0), 2.0, (20_000, 2))
    circle = Circle(0.3, -2.1, 0.4)
    once = RegionSet((circle,)).clearance(points)
    assert np.array_equal(once, RegionSet((circle, circle)).clearance(points))
    assert np.array_equal(
        once, RegionSet((circle, nested_in(circle, 0.5, 1.0, True))).clearance(points)
    )
    polygons = tuple(r for r in POLYGON_WORLD.regions if isinstance(r, Polygon))
    for first in range(4):
        for polygon, other in zip(polygons, reversed_polygons(polygons, first), strict=True):
            assert np.array_equal(polygon.clearance(points), other.clearance(points))
            assert np.array_equal(
                polygon.clearance(points),
                Polygon(np.roll(polygon.vertices, first, 0), polygon.margin).clearance(points),
            )


# -- the whole world moved -----------------------------------------------------------------------

#: A circle exactly on the straight line from the start to the goal: the two ways around it are
#: equally short, and the rounding of each frame chose between them (the route passed below the
#: circle in one frame and above it in another) until exact ties were given to the path passing
#: the regions on its right, a rule no rotation changes.
SYMMETRIC = bn.Scenario(
    start=bn.Pose(-2.9699774898013365, 0.4233600241796016, 2.7569261172515085),
    regions=(Circle(-1.499369729376256, 0.2137299717128007, 0.15),),
)


def _index(k: int) -> int:
    return k


#: The moved world lists its regions in the same order: a switch's region is compared by index.
BY_INDEX = (_index, _index)


def _back(angle: float, shift: tuple[float, float]) -> Callable[[np.ndarray], np.ndarray]:
    def back(points: np.ndarray) -> np.ndarray:
        return _rotate(_rotate(points, 0.0, (-shift[0], -shift[1])), -angle, (0.0, 0.0))

    return back


@pytest.mark.parametrize(
    ("angle", "shift"), [(1.0, (0.0, 0.0)), (2.2246969238521768, (0.0, 0.0)), (-2.5, (31.0, -17.5))]
)
@pytest.mark.parametrize("world", ["symmetric", "clutter", "polygons"])
def test_the_whole_world_moved_is_planned_and_driven_the_same(
    world: str, angle: float, shift: tuple[float, float]
) -> None:
    scenario = {"symmetric": SYMMETRIC, "clutter": CLUTTER, "polygons": POLYGON_WORLD}[world]
    other = moved(scenario, angle, shift)
    for mode in MODES:
        a = runs(scenario, mode, "analytic")
        b = runs(other, mode, "analytic")
        assert_same_run(a, b, back=_back(angle, shift), turn=angle, regions=BY_INDEX)


def test_a_tie_between_two_routes_goes_to_the_one_passing_on_the_right() -> None:
    start = (SYMMETRIC.start.x, SYMMETRIC.start.y)
    circle = SYMMETRIC.regions[0]
    # The circle's centre is on the line from the start to the goal (the origin), to rounding.
    assert abs(start[0] * circle.y - start[1] * circle.x) < 1e-15
    for angle, shift in [(0.0, (0.0, 0.0)), (1.0, (0.0, 0.0)), (-2.5, (31.0, -17.5))]:
        moved_world = moved(SYMMETRIC, angle, shift)
        planner = Planner(moved_world.regions, (moved_world.goal.x, moved_world.goal.y), None, 3)
        route = planner.plan_route((moved_world.start.x, moved_world.start.y))
        assert route is not None
        points = _back(angle, shift)(route.points)
        # Seen from the start towards the goal, the route bends to the left of the circle's
        # centre line... the circle is on the route's right: the route's points are left of
        # the line (positive cross product with the direction to the goal).
        way = -np.asarray(start)
        cross = way[0] * (points[:, 1] - start[1]) - way[1] * (points[:, 0] - start[0])
        assert cross.max() > 0.1 and cross.min() > -1e-9


# -- random worlds ------------------------------------------------------------------------------


@st.composite
def worlds(draw: st.DrawFn, polygons: bool = False) -> bn.Scenario:
    """A goal pose, a start 3 to 6 m from it, 1 to 5 circles (and a polygon) between them."""
    goal_theta = draw(st.floats(-math.pi, math.pi))
    goal = bn.Goal(draw(st.floats(-2, 2)), draw(st.floats(-2, 2)), goal_theta)
    bearing = draw(st.floats(-math.pi, math.pi))
    distance = draw(st.floats(3.0, 6.0))
    start = (goal.x + distance * math.cos(bearing), goal.y + distance * math.sin(bearing))
    heading = goal_theta + draw(st.floats(0.2, 3.0)) * draw(st.sampled_from([-1.0, 1.0]))
    regions: list[Region] = []
    for _ in range(draw(st.integers(1, 5))):
        share = draw(st.floats(0.15, 0.85))
        side = draw(st.floats(-1.0, 1.0))
        x = start[0] + share * (goal.x - start[0]) - side * math.sin(bearing)
        y = start[1] + share * (goal.y - start[1]) + side * math.cos(bearing)
        regions.append(Circle(x, y, draw(st.floats(0.15, 0.5))))
    if polygons:
        share = draw(st.floats(0.3, 0.7))
        cx = start[0] + share * (goal.x - start[0])
        cy = start[1] + share * (goal.y - start[1])
        count = draw(st.integers(3, 6))
        # Vertices around a centre, each in its own sector of the turn: a simple polygon, never
        # a sliver (slivers are tests/test_degenerate.py's).
        turn = draw(st.floats(0.0, 2 * math.pi))
        jitter = st.floats(-0.3, 0.3)
        angles = [turn + (k + draw(jitter)) * 2 * math.pi / count for k in range(count)]
        sizes = [draw(st.floats(0.2, 0.6)) for _ in range(count)]
        vertices = [
            (cx + r * math.cos(t), cy + r * math.sin(t)) for t, r in zip(angles, sizes, strict=True)
        ]
        regions.append(Polygon(vertices, draw(st.sampled_from([0.0, 0.05]))))
    clear = RegionSet(tuple(regions))
    assume(float(clear.clearance(np.array(start))) > 0.1)
    assume(float(clear.clearance(np.array([goal.x, goal.y]))) > 0.1)
    return bn.Scenario(start=bn.Pose(*start, heading), regions=tuple(regions), goal=goal)


#: Ends of a run that the engines themselves report as beyond their resolution: the hit's place
#: not resolved to the depth tolerance, or the guarded mode's cascade of ever slower switches
#: (speeds of 1e-8 m/s, whose switch times a rounding moves by 1e-4 s).
UNRESOLVED = ("precision_lost", "cascade")


def _compare(a: bn.SimulationResult, b: bn.SimulationResult, exact: bool, **kw: Any) -> None:
    """:func:`assert_same_run`; for a writing whose numbers differ by rounding (``exact``
    false: the world moved) and a run that ended unresolved in either frame, only its first
    switch, which no cascade has yet amplified.  Such runs can end differently in the two
    frames (``cascade`` after 14 switches in one, ``converged`` after 11 in the other, for a
    world turned by 0.73 rad): a limit of the guarded mode, not of the writing, and stated in
    the report of issue #32.  Writings that change no number (``exact``) are held to the whole
    run whatever its end."""
    if exact or not {a.status, b.status} & set(UNRESOLVED):
        assert_same_run(a, b, **kw)
        return
    back = kw.get("back", _same)
    assert a.events and b.events
    ea, eb = a.events[0], b.events[0]
    assert abs(ea.t - eb.t) <= SAME * max(1.0, ea.t)
    np.testing.assert_allclose(back(np.array([[eb.x, eb.y]]))[0], [ea.x, ea.y], atol=SAME, rtol=0)


WRITINGS = ("twice", "permuted", "nested", "nested touching", "moved")


@settings(
    max_examples=examples(8),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(world=worlds(polygons=True), writing=st.sampled_from(WRITINGS), data=st.data())
def test_every_mode_runs_the_same_on_every_writing_of_a_random_world(
    world: bn.Scenario, writing: str, data: st.DataObject
) -> None:
    regions = world.regions
    back: Callable[[np.ndarray], np.ndarray] = _same
    turn = 0.0
    keys = None
    if writing == "twice":
        k = data.draw(st.integers(0, len(regions) - 1))
        at = data.draw(st.integers(0, len(regions)))
        other = rewritten(world, (*regions[:at], regions[k], *regions[at:]))
    elif writing == "permuted":
        other = rewritten(world, tuple(data.draw(st.permutations(regions))))
    elif writing in ("nested", "nested touching"):
        circles = [r for r in regions if isinstance(r, Circle)]
        outer = data.draw(st.sampled_from(circles))
        inner = nested_in(
            outer,
            data.draw(st.floats(0.05, 0.9)),
            data.draw(st.floats(-3, 3)),
            writing == "nested touching",
        )
        other = rewritten(
            world, (*regions, inner) if data.draw(st.booleans()) else (inner, *regions)
        )
    else:
        angle = data.draw(st.floats(-math.pi, math.pi))
        shift = (data.draw(st.floats(-50, 50)), data.draw(st.floats(-50, 50)))
        other = moved(world, angle, shift)
        turn = angle
        back = _back(angle, shift)
        keys = BY_INDEX

    for mode in MODES:
        a = runs(world, mode, "analytic")
        b = runs(other, mode, "analytic")
        _compare(a, b, writing != "moved", back=back, turn=turn, regions=keys)
