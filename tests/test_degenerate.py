"""Degenerate worlds (issue #32, item 2): a clear status or a one-line error, never a hang, a
traceback or a wrong ``converged``.

Each world is run by the library (the analytic engine in the three avoidance modes, the ode
engine in the planned one) and given to ``besselnav check`` and ``besselnav run``.  A status is
*clear* when it is one of the engines' statuses; ``converged`` is *right* only if the run ended
within the goal's tolerance and never went into a region by more than the depth tolerance, both
checked here from the run's samples against the region written out by hand.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import besselnav as bn
from besselnav import Circle, Polygon, Pose, Scenario
from besselnav._validation import ParameterError
from besselnav.core.rules import STATUS_NAMES
from besselnav.planning.planner import Planner
from besselnav.planning.visibility import RegionMap, shortest_path
from helpers import at_most, refused_by_check_and_run, run_in_process

START = Pose(1.5, -5.0, 2.0)
#: No run of these worlds may take longer (s): a hang fails the test instead of the suite.
SECONDS = 120


def _hand_clearance(regions: tuple[bn.Region, ...], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Smallest clearance to circles written out by hand, other shapes by their own method."""
    out = np.full(np.shape(x), np.inf)
    for region in regions:
        if isinstance(region, Circle):
            out = np.minimum(
                out, np.sqrt((x - region.x) ** 2 + (y - region.y) ** 2) - region.radius
            )
        else:
            out = np.minimum(out, region.clearance(np.stack([x, y], -1)))
    return out


def _runs(scenario: Scenario) -> Iterator[tuple[str, str, bn.SimulationResult]]:
    for mode, engine in [
        ("paper", "analytic"),
        ("guarded", "analytic"),
        ("planned", "analytic"),
        ("planned", "ode"),
    ]:
        with at_most(SECONDS):
            run = bn.simulate(dataclasses.replace(scenario, avoidance=mode), engine=engine)
        yield mode, engine, run


def assert_clear(run: bn.SimulationResult) -> None:
    """A status of the engines', and ``converged`` only where it is true."""
    assert run.status in STATUS_NAMES
    if run.status == "converged":
        goal = run.scenario.goal
        assert math.hypot(run.final_x - goal.x, run.final_y - goal.y) <= goal.tolerance
        depth = run.scenario.settings.depth_tolerance
        assert _hand_clearance(run.scenario.regions, run.x, run.y).min() >= -depth - 1e-12


# -- the library --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("region", "name"),
    [
        (Circle(1.5, -4.5, 0.5), "circle"),
        (Polygon([(1.0, -5.0), (2.0, -5.0), (1.5, -4.0)]), "polygon"),
    ],
)
def test_a_start_on_a_boundary_is_refused_by_name(region: bn.Region, name: str) -> None:
    assert float(region.clearance(START.position)) == 0.0  # on it, to the bit
    with pytest.raises(ParameterError, match=r"start: .* on the boundary of obstacles\[0\]"):
        Scenario(start=START, regions=(region,))


@pytest.mark.parametrize(
    "region", [Circle(0.5, 0.0, 0.5), Polygon([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])]
)
def test_a_goal_on_a_boundary_gives_a_clear_status(region: bn.Region) -> None:
    scenario = Scenario(start=START, regions=(region,))
    assert float(region.clearance(scenario.goal.position)) == 0.0
    (warning,) = bn.scenario.goal_warnings(scenario)
    assert "on the boundary of obstacles[0]" in warning
    for mode, _engine, run in _runs(scenario):
        assert_clear(run)
        if mode == "planned":  # no certificate can keep a margin at a goal on the boundary
            assert run.status == "stuck"


@pytest.mark.parametrize("offset", [0.0, 1e-12, 1e-7])
def test_a_start_on_the_goal_turns_there_and_converges(offset: float) -> None:
    # Within the goal's tolerance from the start: every mode turns to the goal heading there.
    # (The planned mode ended stuck for 1e-12 and 1e-7 m, and exactly on the goal it routed out
    # to a tangent point 0.45 m away and back: the route of a point to itself had no edge.)
    scenario = Scenario(start=Pose(offset, 0.0, 1.0), regions=(Circle(1.0, 1.0, 0.3),))
    for _mode, _engine, run in _runs(scenario):
        assert run.status == "converged"
        assert_clear(run)
        assert run.path_length <= 10 * offset + 1e-12
        assert (
            abs(run.final_theta - run.scenario.goal.theta)
            <= 1.01 * run.scenario.settings.theta_stop
        )
    route = shortest_path(RegionMap((Circle(1.0, 1.0, 0.3),)), (0.0, 0.0), (0.0, 0.0))
    assert route.length == 0.0 and np.array_equal(route.points, [[0.0, 0.0], [0.0, 0.0]])


def test_a_region_of_radius_zero_is_refused_by_name() -> None:
    with pytest.raises(ParameterError, match=r"obstacle.radius: must be > 0"):
        Circle(0.5, -2.0, 0.0)
    with pytest.raises(ParameterError, match=r"obstacle.vertices: .*crosses itself"):
        Polygon([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)])  # a polygon of no area


@pytest.mark.parametrize("kind", ["identical", "nested"])
def test_hundreds_of_regions_on_one_point_run_as_the_outermost_alone(kind: str) -> None:
    outer = Circle(0.8, -2.5, 0.4)
    if kind == "identical":
        many = tuple(Circle(0.8, -2.5, 0.4) for _ in range(300))
    else:
        many = tuple(Circle(0.8, -2.5, 0.4 * (k + 1) / 300) for k in range(300))
    runs_alone = {(m, e): r for m, e, r in _runs(Scenario(start=START, regions=(outer,)))}
    for mode, engine, run in _runs(Scenario(start=START, regions=many)):
        assert_clear(run)
        one = runs_alone[(mode, engine)]
        assert run.status == one.status and len(run.events) == len(one.events)
        np.testing.assert_allclose(run.x, one.x, atol=1e-9, rtol=0)
        np.testing.assert_allclose(run.y, one.y, atol=1e-9, rtol=0)


def _ring(centre: tuple[float, float], count: int = 12) -> tuple[Circle, ...]:
    """Circles of radius 0.3 on a circle of radius 0.8: overlapping, they close it."""
    return tuple(
        Circle(centre[0] + 0.8 * math.cos(a), centre[1] + 0.8 * math.sin(a), 0.3)
        for a in (2 * math.pi * k / count for k in range(count))
    )


@pytest.mark.parametrize("enclosed", ["goal", "start"])
def test_a_world_with_no_free_route_ends_without_converging(enclosed: str) -> None:
    ring = _ring((0.0, 0.0) if enclosed == "goal" else (START.x, START.y))
    scenario = Scenario(start=START, regions=ring)
    planner = Planner(ring, (0.0, 0.0), None, 3)
    assert planner.plan_route((START.x, START.y)) is None  # no route, at any margin
    for mode, _engine, run in _runs(scenario):
        assert_clear(run)
        assert run.status != "converged"
        if mode == "planned":
            assert run.status == "stuck" and run.path_length == 0.0


def test_a_sliver_polygon_moved_into_a_via_pose_frame_still_runs() -> None:
    # A valid triangle of 3e-43 m^2: in a via-pose's frame its rounding made it fail the
    # crossing test (ParameterError from inside the planned engine), and an edge shrunk to a
    # point gave 0 / 0 in its clearance (a nan, then a ResolutionError).
    sliver = Polygon([[2.0, 0.0], [1.75, 1.19079335e-105], [2.0, 2.60535980e-042]])
    moved = sliver.in_goal_frame(bn.Goal(0.3, 0.2, 1.1))
    assert np.isfinite(moved.clearance(np.array([[0.0, 0.0], [1.9, 0.0]]))).all()
    scenario = Scenario(start=Pose(3.0, 0.0, -1.0), regions=(Circle(1.5, 0.0, 0.5), sliver))
    for _mode, _engine, run in _runs(scenario):
        assert_clear(run)


# -- the command line ---------------------------------------------------------------------------


def _toml(start: tuple[float, float, float], obstacles: list[str], avoidance: str = "paper") -> str:
    x, y, theta = start
    return (
        f'version = 1\nname = "degenerate"\n[robot]\nx = {x!r}\ny = {y!r}\ntheta = {theta!r}\n'
        f'[controller]\nterms = 3\navoidance = "{avoidance}"\n'
        + "".join(f"[[obstacles]]\n{o}\n" for o in obstacles)
    )


def _circle(x: float, y: float, r: float) -> str:
    return f'shape = "circle"\nx = {x!r}\ny = {y!r}\nradius = {r!r}'


def _stub_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """Figures are not what these tests are about: an empty file stands for each."""
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "trajectory_figure", lambda _result: Blank())
    monkeypatch.setattr(plotting, "timeseries_figure", lambda _result: Blank())


@pytest.mark.parametrize(
    ("obstacles", "message"),
    [
        (
            [_circle(1.5, -4.5, 0.5)],
            r"robot: must lie outside .* on the boundary of obstacles\[0\]",
        ),
        ([_circle(0.5, -2.0, 0.0)], r"obstacles\[0\]\.radius: must be > 0"),
    ],
    ids=["start-on-boundary", "radius-zero"],
)
def test_the_cli_refuses_a_degenerate_world_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], obstacles: list[str], message: str
) -> None:
    path = tmp_path / "world.toml"
    path.write_text(_toml((1.5, -5.0, 2.0), obstacles))
    refused_by_check_and_run(path, capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["world.toml"]


#: The goal (the origin) closed in by twelve overlapping circles.
RING = [_circle(c.x, c.y, c.radius) for c in _ring((0.0, 0.0))]


@pytest.mark.parametrize(
    ("start", "obstacles", "avoidance", "statuses"),
    [
        ((1.5, -5.0, 2.0), [_circle(0.5, 0.0, 0.5)], "planned", {"stuck"}),
        ((0.0, 0.0, 1.0), [_circle(1.0, 1.0, 0.3)], "planned", {"converged"}),
        ((1.5, -5.0, 2.0), [_circle(0.8, -2.5, 0.4)] * 300, "planned", {"converged"}),
        ((1.5, -5.0, 2.0), RING, "paper", {"precision_lost", "max_switches"}),
        ((1.5, -5.0, 2.0), RING, "planned", {"stuck"}),
    ],
    ids=[
        "goal-on-boundary",
        "start-on-goal",
        "300-on-one-point",
        "no-route-paper",
        "no-route-planned",
    ],
)
def test_the_cli_runs_a_degenerate_world_to_a_clear_status(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    start: tuple[float, float, float],
    obstacles: list[str],
    avoidance: str,
    statuses: set[str],
) -> None:
    _stub_figures(monkeypatch)
    path = tmp_path / "world.toml"
    path.write_text(_toml(start, obstacles, avoidance))
    checked = run_in_process("check", str(path))
    assert checked.returncode == 0 and "Traceback" not in checked.stderr
    with at_most(SECONDS):
        ran = run_in_process("run", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert ran.returncode == 0 and "Traceback" not in ran.stderr, ran.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] in statuses


def test_a_polygon_the_map_lacks_is_met_switched_at_and_added() -> None:
    # The planned engine asks whether the region it met is on the map (``in``): a Polygon's
    # dataclass equality compared vertex arrays with ``==`` and raised (ValueError: operands
    # could not be broadcast) for a map holding another polygon.
    from besselnav.engines.analytic import trace_analytic
    from besselnav.engines.modes import rule_for
    from besselnav.engines.planned import run_planned

    far = Polygon([(5.0, 5.0), (6.0, 5.0), (6.0, 6.0)])
    across = Polygon([(-0.8, -2.6), (0.9, -2.6), (0.9, -2.2), (-0.8, -2.2)])
    scenario = Scenario(start=Pose(0.25, -4.0, 2.2), regions=(far, across), avoidance="planned")
    with at_most(SECONDS):
        run = run_planned(scenario, "analytic", trace_analytic, rule_for(scenario), known=(far,))
    assert len(run.events) == 1 and run.planned["map_regions"] == 2
    assert_clear(run)
    # Equal polygons are equal, any others not, and both can be hashed.
    assert far == Polygon([(5.0, 5.0), (6.0, 5.0), (6.0, 6.0)]) and far != across
    assert len({far, across, Polygon([(5.0, 5.0), (6.0, 5.0), (6.0, 6.0)])}) == 2
