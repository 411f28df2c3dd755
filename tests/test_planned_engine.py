"""``[controller] avoidance = "planned"`` in the engines (engines/planned.py): the chain of
certified segments held to the region geometry by dense sampling, to the ode engine, to the
start fit's equations and to eq. (6) at a hit; the trap examples; the scenario file and the CLI;
the inputs the mode refuses."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import besselnav as bn
from besselnav import cli
from besselnav._validation import ParameterError
from besselnav.core.basis import get_basis
from besselnav.core.obstacles import Circle
from besselnav.engines import AVOIDANCE, check
from besselnav.engines.analytic import trace_analytic
from besselnav.engines.modes import paper_rule
from besselnav.engines.planned import run_planned
from besselnav.io.scenario_file import load_scenario
from besselnav.planning.planner import PlannerSettings
from helpers import refused_by_check_and_run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: The certificate's margin (m): each segment keeps min(margin, half its start's clearance).
MARGIN = PlannerSettings().margin
#: Headings per piece at which the path is sampled for the clearance checks.
DENSE = 20_000


def _planned(name: str) -> bn.Scenario:
    return dataclasses.replace(load_scenario(EXAMPLES / f"{name}.toml"), avoidance="planned")


def _circle_clearance(circles: tuple[Circle, ...], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance to the nearest circle's boundary, by hand (not the package's RegionSet)."""
    return np.min([np.hypot(x - c.x, y - c.y) - c.radius for c in circles], axis=0)


def _pieces(result: bn.SimulationResult) -> list[tuple[int, np.ndarray, float, float, float]]:
    """Per piece: its plan index, C, via heading psi, and its local start and end headings
    (from the result's samples: world heading less psi)."""
    segments = result.planned["segments"]
    firsts = [s["first_piece"] for s in segments]
    out = []
    for k, c in enumerate(result.coefficients):
        plan = max(j for j, first in enumerate(firsts) if first is not None and first <= k)
        psi = segments[plan]["via"][2]
        theta = result.theta[result.segment == k] - psi
        out.append((plan, c, psi, float(theta[0]), float(theta[-1])))
    return out


def _dense_world_path(result: bn.SimulationResult) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Each piece's path on DENSE headings from the closed form X = G(theta) C in its via-pose's
    frame, rotated into the world: (plan index, x, y)."""
    basis, terms = result.scenario.controller.basis, result.scenario.controller.terms
    segments = result.planned["segments"]
    out = []
    for plan, c, psi, start, end in _pieces(result):
        theta = math.copysign(1.0, start) * np.geomspace(abs(start), abs(end), DENSE)
        local = basis.position_matrix(theta, terms) @ c
        qx, qy, _ = segments[plan]["via"]
        x = qx + math.cos(psi) * local[:, 0] - math.sin(psi) * local[:, 1]
        y = qy + math.sin(psi) * local[:, 0] + math.cos(psi) * local[:, 1]
        out.append((plan, x, y))
    return out


# -- the trap examples and the clutter example --------------------------------------------------


@pytest.mark.parametrize("name", ["zeno-trap", "two-circles", "planned-clutter"])
def test_a_planned_run_keeps_its_certified_margin_by_dense_sampling(name: str) -> None:
    scenario = _planned(name)
    result = bn.simulate(scenario)
    assert result.status == "converged" and result.switches == 0
    assert result.final_distance <= scenario.goal.tolerance
    circles = scenario.regions
    assert all(isinstance(c, Circle) for c in circles)
    start_clearance: dict[int, float] = {}
    for plan, x, y in _dense_world_path(result):
        d = _circle_clearance(circles, x, y)
        start_clearance.setdefault(plan, float(d[0]))
        # The certificate: at least the margin, or half the segment's start clearance if less
        # (and 1e-9 m of the certified search's depth).
        assert d.min() >= min(MARGIN, 0.5 * start_clearance[plan]) - 1e-9, (name, plan)
    assert len(start_clearance) == len(result.planned["segments"]) >= 2


@pytest.mark.parametrize("name", ["zeno-trap", "two-circles", "planned-clutter"])
def test_the_ode_engine_agrees_with_the_analytic_engine_on_a_planned_run(name: str) -> None:
    scenario = _planned(name)
    analytic = bn.simulate(scenario)
    ode = bn.simulate(scenario, engine="ode")
    assert ode.status == analytic.status == "converged"
    assert ode.min_clearance > 0.0
    # The same plans (the ode's states differ from the closed form's by its tolerances only).
    via_a = [s["via"] for s in analytic.planned["segments"]]
    via_o = [s["via"] for s in ode.planned["segments"]]
    assert len(via_a) == len(via_o)
    np.testing.assert_allclose(via_o, via_a, atol=1e-7)
    # Every ode sample (eq. 2 integrated) lies on the closed form of its piece: G(theta) C in
    # the via-pose's frame at the integrated heading.
    basis, terms = scenario.controller.basis, scenario.controller.terms
    segments = ode.planned["segments"]
    for k, (plan, c, psi, _, _) in enumerate(_pieces(ode)):
        rows = ode.segment == k
        local = basis.position_matrix(ode.theta[rows] - psi, terms) @ c
        qx, qy, _ = segments[plan]["via"]
        x = qx + math.cos(psi) * local[:, 0] - math.sin(psi) * local[:, 1]
        y = qy + math.sin(psi) * local[:, 0] + math.cos(psi) * local[:, 1]
        np.testing.assert_allclose(ode.x[rows], x, atol=1e-7)
        np.testing.assert_allclose(ode.y[rows], y, atol=1e-7)
    assert ode.path_length == pytest.approx(analytic.path_length, rel=1e-7)
    assert math.hypot(ode.final_x - analytic.final_x, ode.final_y - analytic.final_y) < 1e-7


def test_an_independent_integration_of_each_segment_keeps_clear() -> None:
    """eq. (2) integrated here by solve_ivp in world coordinates, piece by piece, from the
    scenario's start (never from the engine's samples), with the commands of eq. (3)."""
    scenario = _planned("planned-clutter")
    result = bn.simulate(scenario)
    controller = scenario.controller
    basis, terms, a = controller.basis, controller.terms, controller.a
    state = np.array([scenario.start.x, scenario.start.y, scenario.start.theta])
    lowest = math.inf
    for _plan, c, psi, start, end in _pieces(result):
        assert state[2] - psi == pytest.approx(start, abs=1e-9)

        def rhs(_t: float, s: np.ndarray, c: np.ndarray = c, psi: float = psi) -> list[float]:
            u1 = a * float(basis.velocity_row(s[2] - psi, terms) @ c)
            return [u1 * math.cos(s[2]), u1 * math.sin(s[2]), a * (s[2] - psi)]

        duration = math.log(abs(end) / abs(start)) / a
        sol = solve_ivp(rhs, (0.0, duration), state, method="DOP853", rtol=1e-11, atol=1e-13,
                        dense_output=True)  # fmt: skip
        x, y, _ = sol.sol(np.linspace(0.0, duration, 4000))
        lowest = min(lowest, float(_circle_clearance(scenario.regions, x, y).min()))
        state = sol.y[:, -1]
    assert lowest > 0.01
    assert math.hypot(state[0] - scenario.goal.x, state[1] - scenario.goal.y) < 1e-6
    assert state[2] - scenario.goal.theta == pytest.approx(1e-4 * np.sign(state[2]), abs=1e-9)


@pytest.mark.parametrize("name", ["zeno-trap", "two-circles", "planned-clutter"])
def test_each_segment_fits_its_start_and_the_chain_is_continuous(name: str) -> None:
    scenario = _planned(name)
    result = bn.simulate(scenario)
    basis, terms = scenario.controller.basis, scenario.controller.terms
    segments = result.planned["segments"]
    pose = np.array([scenario.start.x, scenario.start.y, scenario.start.theta])
    previous = None
    for k, (plan, c, psi, start, end) in enumerate(_pieces(result)):
        qx, qy, _ = segments[plan]["via"]
        if previous is not None:  # where the previous piece ended, by its own closed form
            p_plan, p_c, p_psi, _, p_end = previous
            px, py, _ = segments[p_plan]["via"]
            local = basis.position_matrix(p_end, terms) @ p_c
            pose = np.array([
                px + math.cos(p_psi) * local[0] - math.sin(p_psi) * local[1],
                py + math.sin(p_psi) * local[0] + math.cos(p_psi) * local[1],
                p_end + p_psi,
            ])  # fmt: skip
        if segments[plan]["first_piece"] == k:  # a planned segment: the start fit (eq. 1)
            assert segments[plan]["theta0"] == pytest.approx(pose[2] - psi, abs=1e-12)
            rel = pose[:2] - [qx, qy]
            x0 = np.array([
                math.cos(psi) * rel[0] + math.sin(psi) * rel[1],
                -math.sin(psi) * rel[0] + math.cos(psi) * rel[1],
            ])  # fmt: skip
            fitted = basis.position_matrix(segments[plan]["theta0"], terms) @ c
            assert np.linalg.norm(fitted - x0) <= 1e-11 * max(1.0, np.linalg.norm(x0))
        previous = (plan, c, psi, start, end)
    # Each piece's first sample is the last one's end: no jump at a hand-over.
    for k in range(1, len(result.coefficients)):
        before, after = (
            np.flatnonzero(result.segment == k - 1)[-1],
            np.flatnonzero(result.segment == k)[0],
        )
        assert (
            math.hypot(result.x[after] - result.x[before], result.y[after] - result.y[before])
            < 1e-9
        )
        assert result.theta[after] == pytest.approx(result.theta[before], abs=1e-12)
        assert result.t[after] == result.t[before]
    # The last segment arrives at the goal pose: its via-pose, at theta_stop of its heading.
    assert segments[-1]["final"] and segments[-1]["via"] == pytest.approx(
        [scenario.goal.x, scenario.goal.y, scenario.goal.theta], abs=1e-12
    )
    assert abs(result.final_theta - scenario.goal.theta) == pytest.approx(1e-4, rel=1e-9)


def test_the_same_inputs_give_the_same_run() -> None:
    scenario = _planned("planned-clutter")
    first, second = bn.simulate(scenario), bn.simulate(scenario)
    for name in ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    assert len(first.coefficients) == len(second.coefficients)
    for c1, c2 in zip(first.coefficients, second.coefficients, strict=True):
        np.testing.assert_array_equal(c1, c2)

    def plans(result: bn.SimulationResult) -> list[dict]:
        return [
            {k: v for k, v in s.items() if k != "planning_ms"} for s in result.planned["segments"]
        ]

    assert plans(first) == plans(second)


def test_the_trap_examples_where_the_paper_switches_need_no_switch_when_planned() -> None:
    for name in ("zeno-trap", "two-circles"):
        paper = bn.simulate(load_scenario(EXAMPLES / f"{name}.toml"))
        planned = bn.simulate(_planned(name))
        assert paper.switches > 0 and planned.switches == 0
        assert planned.status == "converged"
        # The route is near the straight line: the path is within 5 % of the distance.
        start = load_scenario(EXAMPLES / f"{name}.toml").start
        assert planned.path_length <= 1.05 * math.hypot(start.x, start.y)


def test_the_summary_carries_the_plans_and_their_planning_time() -> None:
    summary = bn.simulate(_planned("two-circles")).to_dict()
    assert summary["avoidance"] == "planned"
    planned = summary["planned"]
    assert planned["map_regions"] == 2 and planned["route_length"] > 0.0
    assert all(s["planning_ms"] > 0.0 for s in planned["segments"])
    assert planned["planning_ms"]["total"] == pytest.approx(
        sum(s["planning_ms"] for s in planned["segments"])
    )
    json.dumps(summary)  # every value is JSON


def test_a_region_the_map_lacks_is_met_by_the_papers_switch_and_the_run_plans_around_it() -> None:
    scenario = _planned("zeno-trap")
    ideal = bn.simulate(scenario)
    # A circle across the planned path, half way along it, that the planner's map lacks.
    along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(ideal.x), np.diff(ideal.y)))])
    k = int(np.searchsorted(along, 0.5 * along[-1]))
    normal = np.array([-math.sin(ideal.theta[k]), math.cos(ideal.theta[k])])
    centre = np.array([ideal.x[k], ideal.y[k]]) + 0.1 * normal
    unknown = Circle(float(centre[0]), float(centre[1]), 0.2)
    world = dataclasses.replace(scenario, regions=(*scenario.regions, unknown))
    rule = paper_rule(world)
    result = run_planned(world, "analytic", trace_analytic, rule, known=scenario.regions)
    assert result.switches >= 1 and {e.obstacle for e in result.events} == {2}
    assert result.status == "converged"
    assert result.planned["map_regions"] == 3  # the region met joined the map
    # eq. (6) at the first hit: the position kept, the forward speed times beta.
    controller = scenario.controller
    first = result.events[0]
    assert first.u1_after == pytest.approx(controller.beta * first.u1_before, rel=1e-9)
    assert abs(float(unknown.clearance([first.x, first.y]))) < 1e-8
    # Never inside any region (the paper's switch reverses at the boundary), by dense sampling.
    lowest = min(
        float(_circle_clearance(world.regions, x, y).min()) for _, x, y in _dense_world_path(result)
    )
    assert lowest > -1e-9
    # The path is continuous through the switch: the piece after starts where the hit was.
    rows = np.flatnonzero(np.isclose(result.t, first.t, rtol=0, atol=1e-9))
    assert np.ptp(result.x[rows]) < 1e-9 and np.ptp(result.y[rows]) < 1e-9


def test_no_certified_segment_ends_the_run_stuck() -> None:
    # The goal inside a region: there is no route, so no segment from the start.
    scenario = _planned("goal-inside-region")
    result = bn.simulate(scenario)
    assert result.status == "stuck"
    assert result.path_length == 0.0 and result.final_x == scenario.start.x
    start = scenario.start.position
    assert result.min_clearance == pytest.approx(
        min(float(r.clearance(start)) for r in scenario.regions)
    )
    assert result.planned["segments"] == []


def test_progress_rises_to_one() -> None:
    fractions: list[float] = []
    bn.simulate(_planned("two-circles"), progress=fractions.append)
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) >= 2


# -- the scenario file, the CLI, and what is refused -------------------------------------------


def test_a_planned_scenario_file_runs_through_the_cli(tmp_path: Path, capsys) -> None:
    path = EXAMPLES / "planned-clutter.toml"
    assert cli.main(["check", str(path)]) == 0
    assert "avoidance   planned" in capsys.readouterr().out
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir())
    for name in ("summary.json", "trajectory.csv", "trajectory.png", "timeseries.png"):
        assert name in names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "converged" and summary["avoidance"] == "planned"
    assert summary["scenario"]["controller"]["avoidance"] == "planned"
    assert len(summary["planned"]["segments"]) >= 2
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert rows[0].split(",")[:8] == ["t", "x", "y", "theta", "u1", "u2", "clearance", "segment"]
    assert len(rows) > 900  # [simulation] samples = 1000, shared among the pieces


BASE = "version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n"
CIRCLE = '[[obstacles]]\nshape = "circle"\nx = 0.3\ny = -1.2\nradius = 0.3\n'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '[controller]\navoidance = "planned"\nterms = 4\n',
            r": obstacles: avoidance 'planned' plans over the map of the regions to avoid",
        ),
        (
            '[controller]\navoidance = "planned"\nterms = 2\n' + CIRCLE,
            r": controller\.terms: must be >= 3 ",
        ),
        (
            '[controller]\navoidance = "planed"\nterms = 4\n' + CIRCLE,
            r": controller\.avoidance: unknown mode 'planed' \(did you mean 'planned'\?\)",
        ),
        (
            '[controller]\navoidance = "planned"\nterms = 4\nbasis = "small-angle"\n'
            '[simulation]\nengine = "ode"\n' + CIRCLE,
            r": controller\.basis: avoidance 'planned' needs basis 'bessel'",
        ),
    ],
    ids=["no-regions", "terms-2", "unknown", "small-angle"],
)
def test_bad_planned_input_is_one_line_exit_2_for_check_and_run(
    tmp_path: Path, capsys, monkeypatch, text: str, message: str
) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text(BASE + text)
    monkeypatch.chdir(tmp_path)
    refused_by_check_and_run(path, capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]  # nothing written


def test_three_terms_suffice_as_the_planner_and_the_docs_say() -> None:
    assert AVOIDANCE["planned"].min_terms == 3
    scenario = _planned("two-circles")
    three = dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, terms=3)
    )
    result = bn.simulate(three)
    assert result.status == "converged" and result.switches == 0
    lowest = min(
        float(_circle_clearance(three.regions, x, y).min()) for _, x, y in _dense_world_path(result)
    )
    assert lowest > 0.0
    with pytest.raises(ParameterError, match=r"^terms: must be >= 3 "):
        dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, terms=2))


def test_the_batch_engine_refuses_planned() -> None:
    from besselnav.engines.batch import simulate_batch

    scenario = _planned("zeno-trap")
    with pytest.raises(ParameterError, match=r"avoidance: .*paper's switching rule only"):
        simulate_batch(scenario, np.array([1.5]), np.array([-5.0]), np.array([2.0]))


@pytest.mark.parametrize("basis", ["polynomial", "small-angle"])
def test_a_basis_other_than_bessel_is_refused(basis: str) -> None:
    # The planner screens with the Bessel closed form (and small-angle's G C is not its path).
    scenario = _planned("two-circles")
    controller = dataclasses.replace(scenario.controller, basis=get_basis(basis))
    with pytest.raises(ParameterError, match=r"^basis: avoidance 'planned' needs basis 'bessel'"):
        check(dataclasses.replace(scenario, controller=controller).replace_settings(engine="ode"))


def _convex_polygon_clearance(vertices: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance to a convex polygon's boundary (counter-clockwise vertices), negative inside, by
    hand: the nearest point of each edge, and inside where every edge has the point on its left."""
    points = np.stack([x, y], axis=-1)
    nearest = np.full(len(points), np.inf)
    inside = np.ones(len(points), dtype=bool)
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        edge = b - a
        t = np.clip((points - a) @ edge / (edge @ edge), 0.0, 1.0)
        nearest = np.minimum(nearest, np.linalg.norm(points - (a + t[:, None] * edge), axis=1))
        inside &= edge[0] * (points[:, 1] - a[1]) - edge[1] * (points[:, 0] - a[0]) > 0
    return np.where(inside, -nearest, nearest)


def test_a_polygon_across_the_way_is_planned_round() -> None:
    """A 1 m by 0.2 m rectangle across the straight line from the paper's start to the goal.
    The compiled screening sees circles and walls only; a polygon undoes its first choice, and
    the screening must go on past it (it once stopped there, and the run ended stuck at the
    start although the route was clear)."""
    from besselnav.core.obstacles import Polygon

    start, goal = np.array([1.5, -5.0]), np.zeros(2)
    along = (goal - start) / np.linalg.norm(goal - start)
    across = np.array([-along[1], along[0]])
    middle = 0.5 * (start + goal)
    corners = [
        middle + s * 0.5 * across + t * 0.1 * along for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    vertices = np.array(corners)
    first, second = vertices[1] - vertices[0], vertices[2] - vertices[1]
    if first[0] * second[1] - first[1] * second[0] < 0:  # clockwise: turn it round
        vertices = vertices[::-1]
    scenario = dataclasses.replace(
        bn.Scenario(start=bn.Pose(1.5, -5.0, 2.0)),
        regions=(Polygon(vertices, 0.0),),
        avoidance="planned",
    )
    result = bn.simulate(scenario)
    assert result.status == "converged" and result.switches == 0, result.status
    for _, x, y in _dense_world_path(result):
        assert _convex_polygon_clearance(vertices, x, y).min() > 0.0
