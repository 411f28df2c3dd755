"""The analytic and ode engines against each other, against brute force, and against the physics."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from besselnav import (
    BesselController,
    Circle,
    Goal,
    Polygon,
    Pose,
    Scenario,
    SimulationSettings,
    Wall,
    paper_scenario,
    simulate,
)
from besselnav.engines import check


@pytest.fixture(scope="module")
def paper_runs():
    return {engine: simulate(paper_scenario("bessel", engine)) for engine in ("analytic", "ode")}


def test_engines_agree_on_the_paper_example(paper_runs) -> None:
    exact, integrated = paper_runs["analytic"], paper_runs["ode"]
    assert exact.switches == integrated.switches == 1
    assert abs(exact.events[0].theta - integrated.events[0].theta) < 1e-8
    assert math.hypot(exact.final_x - integrated.final_x, exact.final_y - integrated.final_y) < 1e-8
    assert exact.path_length == pytest.approx(integrated.path_length, rel=1e-8)
    assert exact.status == integrated.status == "converged"


def test_paper_example_physics(paper_runs) -> None:
    for result in paper_runs.values():
        event = result.events[0]
        assert event.u1_after / event.u1_before == pytest.approx(-5.0, rel=1e-10)
        obstacle = result.scenario.regions[0]
        assert abs(float(obstacle.clearance([event.x, event.y]))) < 1e-9
        assert result.min_clearance > -1e-9
        assert result.final_distance < 1e-3
        # Samples at the switch: the time appears twice, with the position continuous.
        k = int(np.flatnonzero(np.diff(result.segment))[0])
        assert result.t[k] == result.t[k + 1]
        assert result.x[k] == pytest.approx(result.x[k + 1], abs=1e-9)
        assert result.u1[k + 1] / result.u1[k] == pytest.approx(-5.0, rel=1e-6)


def test_analytic_hit_is_a_root_to_1e_12_rad(paper_runs) -> None:
    """The event heading against a bisection of the closed form's clearance in theta."""
    result = paper_runs["analytic"]
    controller = result.scenario.controller
    obstacle = result.scenario.regions[0]
    c0 = result.coefficients[0]

    def clearance(theta: float) -> float:
        return float(obstacle.clearance(controller.position(theta, c0)))

    lo, hi = 1.7, 2.0  # inside, outside
    assert clearance(lo) < 0 < clearance(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if clearance(mid) <= 0 else (lo, mid)
    assert abs(result.events[0].theta - hi) < 1e-12


def test_time_follows_the_heading_law(paper_runs) -> None:
    result = paper_runs["analytic"]
    np.testing.assert_allclose(result.theta, 2.0 * np.exp(-0.0001 * result.t), rtol=1e-12)
    np.testing.assert_allclose(result.u2, -0.0001 * result.theta, rtol=1e-15)
    assert result.final_theta == pytest.approx(1e-4, rel=1e-12)


def brute_force_first_entry(result, positions_of_theta, coefficients, theta_from, theta_to):
    thetas = np.geomspace(theta_from, theta_to, 2_000_001)
    points = positions_of_theta(thetas, coefficients)
    inside = np.min([r.clearance(points) for r in result.scenario.regions], axis=0) <= 0
    return thetas[np.argmax(inside)] if inside.any() else None


def small_region_on_the_path(depth: float) -> Circle:
    """A circle of radius 4 mm reaching ``depth`` across the paper path at theta = 1.9."""
    controller = BesselController()
    c0 = controller.fit(1.5, -5.0, 2.0)
    point = controller.position(1.9, c0)
    tangent = controller.position(1.9 + 1e-7, c0) - controller.position(1.9 - 1e-7, c0)
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    radius = 0.004
    centre = point + normal * (radius - depth)
    return Circle(float(centre[0]), float(centre[1]), radius)


@pytest.mark.parametrize("engine", ["analytic", "ode"])
@pytest.mark.parametrize("depth", [1e-4, 1e-7])
def test_a_small_region_crossed_inside_one_coarse_step_is_caught(engine, depth) -> None:
    region = small_region_on_the_path(depth)
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0), regions=(region,), settings=SimulationSettings(engine=engine)
    )
    # The region is crossed in a chord of 2 sqrt(2 r depth) <= 1.8 mm, while a step of either
    # engine covers centimetres: first show that sampling at the solver's own steps misses it.
    controller = scenario.controller
    c0 = controller.fit(1.5, -5.0, 2.0)
    if engine == "ode":
        a = controller.a

        def rhs(_t, s):
            u1 = controller.forward_speed(s[2], c0)
            return [u1 * math.cos(s[2]), u1 * math.sin(s[2]), a * s[2]]

        def event(_t, s):
            return float(region.clearance(s[:2]))

        event.terminal, event.direction = True, -1
        plain = solve_ivp(
            rhs, (0, 1e5), [1.5, -5.0, 2.0], method="DOP853", rtol=1e-11, atol=1e-13, events=[event]
        )
        assert plain.t_events[0].size == 0, "precondition: scipy's own event detection misses it"
    else:
        step = np.exp(np.arange(math.log(2.0), math.log(1.8), -0.02))
        on_grid = region.clearance(controller.position(step, c0))
        assert on_grid.min() > 0, "precondition: the initial search grid misses it"

    result = simulate(scenario)
    assert result.switches >= 1
    expected = brute_force_first_entry(result, controller.position, c0, 1.95, 1.85)
    assert expected is not None
    assert result.events[0].theta == pytest.approx(expected, abs=1e-6)
    assert abs(float(region.clearance([result.events[0].x, result.events[0].y]))) < 1e-9


def test_hits_shallower_than_the_tolerance_may_pass_but_deeper_ones_do_not() -> None:
    # 1e-8 m deep: above the default depth tolerance of 1e-9 m, so it must be caught.
    region = small_region_on_the_path(1e-8)
    result = simulate(Scenario(start=Pose(1.5, -5.0, 2.0), regions=(region,)))
    assert result.switches >= 1


@pytest.mark.parametrize("engine", ["analytic", "ode"])
def test_a_bracket_at_a_root_that_rounds_the_other_way_is_kept(engine) -> None:
    # Found by the batch engine's cross-check (examples/polygon-and-wall.toml, goal moved): the
    # clearance at a polished root, within rounding of 0, came out positive when evaluated again
    # among other points, and a misread of which bracket came first dropped it; the search then
    # reported no hit and the path crossed the wall 0.2 m deep.
    scenario = Scenario(
        start=Pose(0.27891480039632643, -4.283619783410029, -1.0720677006118957),
        controller=BesselController(a=-0.01),
        regions=(
            Polygon(
                [[0.1, -1.6], [0.7, -1.6], [0.7, -1.3], [0.4, -1.3], [0.4, -0.9], [0.1, -0.9]], 0.05
            ),
            Wall((0.0, 1.2), (0.0, -1.0), 0.05),
        ),
        goal=Goal(0.3, 0.2, 0.4),
        settings=SimulationSettings(engine=engine),
    )
    result = simulate(scenario)
    assert result.switches >= 1
    assert result.min_clearance > -1e-9


@pytest.mark.parametrize("engine", ["analytic", "ode"])
def test_goal_pose_away_from_the_origin_is_reached_in_world_coordinates(engine) -> None:
    goal = Goal(2.0, 1.0, 0.8)
    scenario = Scenario(
        start=Pose(-1.0, -3.0, 2.3),
        controller=BesselController(a=-0.01),
        regions=(Circle(0.5, -1.0, 0.4),),
        goal=goal,
        settings=SimulationSettings(engine=engine),
    )
    result = simulate(scenario)
    assert result.status == "converged"
    assert math.hypot(result.final_x - 2.0, result.final_y - 1.0) < 1e-6
    assert result.final_theta == pytest.approx(0.8 + 1e-4, abs=1e-8)
    assert result.x[0] == pytest.approx(-1.0) and result.y[0] == pytest.approx(-3.0)
    assert result.theta[0] == pytest.approx(2.3)


def test_negative_start_heading() -> None:
    result = simulate(Scenario(start=Pose(2.0, 3.0, -1.5), regions=(Circle(1.0, 1.5, 0.3),)))
    other = simulate(
        Scenario(
            start=Pose(2.0, 3.0, -1.5),
            regions=(Circle(1.0, 1.5, 0.3),),
            settings=SimulationSettings(engine="ode"),
        )
    )
    assert result.status == other.status == "converged"
    assert np.all(result.theta < 0)
    assert result.switches == other.switches
    for e1, e2 in zip(result.events, other.events, strict=True):
        assert e1.theta == pytest.approx(e2.theta, abs=1e-8)


GOAL_INSIDE = Circle(0.0, 0.05, 0.2)  # the goal (origin) lies inside: infinite switching


def test_goal_inside_a_region_switches_until_max_switches_and_never_enters() -> None:
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0),
        regions=(GOAL_INSIDE,),
        settings=SimulationSettings(max_switches=20),
    )
    result = simulate(scenario)
    assert result.status == "max_switches"
    assert result.switches == 20
    assert result.min_clearance > -1e-9
    for event in result.events:
        assert abs(float(GOAL_INSIDE.clearance([event.x, event.y]))) < 1e-9
        assert event.u1_after / event.u1_before == pytest.approx(-5.0, rel=1e-9)
    thetas = [e.theta for e in result.events]
    assert all(b < a for a, b in itertools.pairwise(thetas))


@pytest.fixture(scope="module")
def many_switches():
    """39 switches down to theta ~ 1e-6, where C has grown to ~1e30: the ill-conditioned regime."""
    return {
        engine: simulate(
            Scenario(
                start=Pose(1.5, -5.0, 2.0),
                regions=(GOAL_INSIDE,),
                settings=SimulationSettings(engine=engine, theta_stop=1e-6),
            )
        )
        for engine in ("analytic", "ode")
    }


def test_many_switches_keep_the_clearance(many_switches) -> None:
    for result in many_switches.values():
        assert result.switches > 30
        assert result.min_clearance > -1e-9
        assert np.all(result.clearance > -1e-9)
        assert np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.y))
        for event in result.events:
            assert abs(float(GOAL_INSIDE.clearance([event.x, event.y]))) < 1e-9


def test_engines_agree_switch_by_switch_over_many_switches(many_switches) -> None:
    exact, integrated = many_switches["analytic"], many_switches["ode"]
    assert exact.switches == integrated.switches
    for e1, e2 in zip(exact.events, integrated.events, strict=True):
        assert e1.theta == pytest.approx(e2.theta, rel=1e-7)
        assert math.hypot(e1.x - e2.x, e1.y - e2.y) < 1e-7
    assert exact.final_x == pytest.approx(integrated.final_x, rel=1e-6)


def test_infinite_switching_excursions_grow_rather_than_settle(many_switches) -> None:
    """With the goal inside a region the robot does not settle (Theorem 1 claims X(t) tends to a
    constant): each switch multiplies |u1| by about 1.6 and the excursions between switches grow
    until one of them runs hundreds of metres out, after which the pattern repeats at smaller
    theta.  Both engines agree on this switch by switch (test above)."""
    result = many_switches["analytic"]
    distance = np.hypot(result.x, result.y)
    excursions = [distance[result.segment == k].max() for k in range(1, result.switches + 1)]
    assert max(excursions) > 100.0
    growing = [b > a for a, b in itertools.pairwise(excursions)]
    assert sum(growing) > 0.8 * len(growing)


def test_precision_loss_ends_the_run_cleanly() -> None:
    """Switching on towards theta = 1e-12 exhausts double precision (C ~ 1e50); the run says so."""
    result = simulate(
        Scenario(
            start=Pose(1.5, -5.0, 2.0),
            regions=(GOAL_INSIDE,),
            settings=SimulationSettings(theta_stop=1e-12),
        )
    )
    assert result.status == "precision_lost"
    assert result.min_clearance > -1e-9
    assert abs(float(GOAL_INSIDE.clearance([result.final_x, result.final_y]))) < 1e-9
    assert len(result.coefficients) == result.switches + 1


def test_max_switches_zero_stops_at_the_first_contact() -> None:
    result = simulate(paper_scenario().replace_settings(max_switches=0))
    assert result.status == "max_switches"
    assert result.switches == 0
    assert abs(result.min_clearance) < 1e-9


def test_no_regions_converges_and_reports_no_clearance() -> None:
    result = simulate(Scenario(start=Pose(1.5, -5.0, 2.0), controller=BesselController(terms=2)))
    assert result.status == "converged"
    assert result.min_clearance == math.inf
    assert result.to_dict()["min_clearance"] is None


def test_small_angle_controller_stops_short_of_the_goal() -> None:
    """Corollary 2's model is not its motion: from theta0 = 2 (not << sqrt 2) it misses the goal."""
    result = simulate(paper_scenario("small-angle", "ode"))
    assert result.status == "stopped"
    assert result.final_distance > 0.1


def test_small_angle_basis_is_refused_by_the_analytic_engine() -> None:
    # The scenario's fields are valid; what the engine needs of it is asked when it runs.
    scenario = paper_scenario("small-angle", "analytic")
    with pytest.raises(ValueError, match="engine: 'analytic' needs a basis"):
        check(scenario)
    with pytest.raises(ValueError, match="engine: 'analytic' needs a basis"):
        simulate(scenario)


def test_result_arrays_are_read_only(paper_runs) -> None:
    with pytest.raises(ValueError):
        paper_runs["analytic"].x[0] = 1.0


def test_analytic_path_length_against_adaptive_quadrature(paper_runs) -> None:
    """Path length = integral of |dX/ds| over each segment, by quad split at the cusps."""
    from scipy.integrate import quad
    from scipy.optimize import brentq

    result = paper_runs["analytic"]
    controller = result.scenario.controller

    def signed_speed(s: float, c: np.ndarray) -> float:
        return float(controller.basis.velocity_row(math.exp(s), 3) @ c)

    def length(c: np.ndarray, lo: float, hi: float) -> float:
        s = np.linspace(lo, hi, 20001)
        u = np.array([signed_speed(x, c) for x in s])
        cusps = [
            brentq(signed_speed, s[k], s[k + 1], args=(c,), xtol=1e-15)
            for k in np.flatnonzero(np.sign(u[:-1]) * np.sign(u[1:]) < 0)
        ]
        edges = [lo, *cusps, hi]
        return sum(
            quad(lambda x: abs(signed_speed(x, c)), a, b, epsabs=1e-13, epsrel=1e-13)[0]
            for a, b in itertools.pairwise(edges)
        )

    s_hit = math.log(result.events[0].theta)
    expected = length(result.coefficients[0], s_hit, math.log(2.0)) + length(
        result.coefficients[1], math.log(1e-4), s_hit
    )
    assert result.path_length == pytest.approx(expected, rel=1e-11)
