"""The planned mode (issue 15, item 2): the planner's certificate, its equations, determinism,
bad input, and the bench controller's fallback and re-planning."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from besselnav import _validation as check
from besselnav.bench.controllers import BesselPlanned, make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.world import Case, Limits, World
from besselnav.core.basis import BESSEL
from besselnav.core.controller import BesselController
from besselnav.core.frames import Goal, Pose
from besselnav.core.obstacles import Circle, RegionSet
from besselnav.engines.hybrid import LocalProblem
from besselnav.engines.ode import trace_ode
from besselnav.loop import Task
from besselnav.planning.planner import Planner
from besselnav.planning.segment import Lattice, PackedMap, evaluate, evaluate_numpy
from besselnav.scenario import Scenario, SimulationSettings
from helpers import examples

MARGIN = 0.04


@st.composite
def worlds(draw: st.DrawFn) -> tuple[tuple[Circle, ...], tuple[float, float, float], tuple]:
    """A few circles in a 6 m box, a start pose and a goal, both clear of every circle."""
    count = draw(st.integers(2, 7))
    floats = st.floats(0.0, 6.0)
    circles = tuple(
        Circle(draw(floats), draw(floats), draw(st.floats(0.15, 0.6))) for _ in range(count)
    )
    start = (draw(floats), draw(floats), draw(st.floats(-math.pi, math.pi)))
    goal = (draw(floats), draw(floats))
    regions = RegionSet(circles)
    assume(float(regions.clearance(np.array(start[:2]))) > 0.15)
    assume(float(regions.clearance(np.array(goal))) > 0.15)
    assume(math.hypot(goal[0] - start[0], goal[1] - start[1]) > 1.0)
    return circles, start, goal


def _world_points(segment, theta):  # type: ignore[no-untyped-def]
    local = BESSEL.position_matrix(theta, len(segment.coefficients)) @ segment.coefficients
    qx, qy, psi = segment.via
    c, s = math.cos(psi), math.sin(psi)
    return np.stack(
        [qx + c * local[:, 0] - s * local[:, 1], qy + s * local[:, 0] + c * local[:, 1]], 1
    )


@settings(
    max_examples=examples(12),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(worlds(), st.sampled_from([3, 4, 5]))
def test_a_path_declared_clear_is_clear_by_the_ode_engine_and_dense_sampling(world, terms):
    circles, start, goal = world
    planner = Planner(circles, goal, None, terms=terms)
    segment = planner.plan(start)
    assume(segment is not None)
    assert segment is not None
    # Dense sampling of the closed form, theta0 -> 0 (log-spaced: the path converges like theta^3).
    theta = segment.theta0 * np.exp(-np.linspace(0.0, 25.0, 20_000))
    lowest = float(RegionSet(circles).clearance(_world_points(segment, theta)).min())
    assert lowest >= MARGIN - 1e-9
    # The ode engine integrates eq. (2) under eq. (3) with this C, from the start pose, against
    # the regions grown by the margin: it must find no hit.
    qx, qy, psi = segment.via
    scenario = Scenario(
        start=Pose(*start),
        controller=BesselController(a=-1.0, beta=-5.0, terms=terms),
        regions=tuple(c.grown(MARGIN - 1e-6) for c in circles),
        goal=Goal(qx, qy, psi),
        settings=SimulationSettings(
            engine="ode", theta_stop=abs(segment.theta0) * 1e-3, rtol=1e-9, atol=1e-11
        ),
    )
    problem = LocalProblem.from_scenario(scenario)
    traced = trace_ode(
        problem, 0.0, problem.start_theta, problem.start_position, segment.coefficients
    )
    assert not traced.hit
    assert traced.min_clearance >= 0.0
    # It converged to the via-pose (the path shrinks like theta^3: 1e-9 of its size).
    assert np.hypot(*traced.end_position) < 1e-6 * max(1.0, segment.length)


@settings(
    max_examples=examples(10),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(worlds(), st.sampled_from([3, 4, 6]))
def test_every_chosen_coefficient_vector_fits_the_start_pose(world, terms):
    circles, start, goal = world
    segment = Planner(circles, goal, None, terms=terms).plan(start)
    assume(segment is not None)
    assert segment is not None
    qx, qy, psi = segment.via
    assert start[2] - psi == pytest.approx(segment.theta0, abs=1e-12)
    local = Goal(qx, qy, psi).to_goal_frame(np.array(start[:2]))
    fitted = BESSEL.position_matrix(segment.theta0, terms) @ segment.coefficients
    # The precision tests/test_controller.py holds eq. (6)'s continuity to.
    np.testing.assert_allclose(fitted, local, rtol=0, atol=1e-11 * np.linalg.norm(local))


def test_the_planner_uses_the_null_space():
    # The minimum-norm fit leaves the higher columns almost unused; the planner's chosen C
    # differs from it by a null-space vector of G(theta0) that is not negligible.
    circles = (Circle(2.0, 0.35, 0.4), Circle(3.2, -0.5, 0.4))
    segments = []
    for start in [(0.0, 0.0, 0.3), (0.0, 0.5, -0.4), (0.2, -0.6, 0.8)]:
        segment = Planner(circles, (5.0, 0.0), None, terms=4).plan(start)
        assert segment is not None
        segments.append(segment)
    assert any(any(z != 0.0 for z in s.null) for s in segments)
    for s in segments:
        qx, qy, psi = s.via
        local = Goal(qx, qy, psi).to_goal_frame(np.array([0.0, 0.0]))
        g0 = BESSEL.position_matrix(s.theta0, 4)
        minimum = np.linalg.lstsq(g0, g0 @ s.coefficients, rcond=None)[0]
        null_part = s.coefficients - minimum
        np.testing.assert_allclose(g0 @ null_part, 0.0, atol=1e-9 * np.abs(s.coefficients).max())
        assert local is not None


def test_the_compiled_screening_matches_its_numpy_twin():
    rng = np.random.default_rng(7)
    circles = tuple(Circle(*rng.uniform(0, 5, 2), rng.uniform(0.1, 0.4)) for _ in range(8))
    regions = RegionSet(circles)
    lattice = Lattice.build(BESSEL, 4, 0.05, 8)
    grid_index = 3
    grid = lattice.grids[grid_index]
    count = 40
    coefficients = rng.normal(size=(count, 4)) * np.array([30.0, 20.0, 10.0, 5.0])
    origins = np.tile([[2.5, 2.5]], (count, 1))
    psi = 0.4
    numpy_twin = evaluate_numpy(grid, coefficients, origins, psi, regions)
    seen = np.ones((1, len(circles)), dtype=bool)
    lowest, bound, length, _, _, found = evaluate(
        lattice, coefficients, np.full(count, grid_index), np.full(count, psi), origins,
        np.zeros(count, dtype=np.int64), np.array([2.5, 2.5]), PackedMap.of(regions), seen,
        -np.inf, np.arange(count), np.full(1, np.inf),
    )  # fmt: skip
    # With margin -inf no candidate is dropped; it stops at the first with bound >= -inf.
    assert found == 0
    np.testing.assert_allclose(lowest[0], numpy_twin.lowest[0], rtol=1e-12)
    np.testing.assert_allclose(bound[0], numpy_twin.bound[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(length[0], numpy_twin.length[0], rtol=1e-12)


def test_same_inputs_same_plan():
    circles = tuple(Circle(x, y, 0.3) for x, y in [(1.5, 0.2), (2.5, -0.6), (3.5, 0.5)])
    a = Planner(circles, (5.0, 0.0), None, terms=4).plan((0.0, 0.0, 0.2))
    b = Planner(circles, (5.0, 0.0), None, terms=4).plan((0.0, 0.0, 0.2))
    assert a is not None and b is not None
    assert a.via == b.via and a.theta0 == b.theta0
    np.testing.assert_array_equal(a.coefficients, b.coefficients)


def _case(regions, start=(0.0, 0.0, 0.3), goal=(6.0, 0.0)) -> Case:  # type: ignore[no-untyped-def]
    return Case("test", 0, World(tuple(regions), (-1.0, 7.0, -3.0, 3.0)), start, goal)


def test_same_case_same_run():
    case = _case([Circle(2.0, 0.2, 0.5), Circle(4.0, -0.4, 0.5)])
    first = run_case(make_controller("bessel-planned"), case, Limits())
    second = run_case(make_controller("bessel-planned"), case, Limits())
    assert first.status == "success"
    np.testing.assert_array_equal(first.x, second.x)
    np.testing.assert_array_equal(first.y, second.y)


def test_bad_input_is_one_parameter_error():
    with pytest.raises(check.ParameterError, match=r"^regions: .*map"):
        Planner(None, (1.0, 0.0))
    with pytest.raises(check.ParameterError, match=r"^terms: must be an integer >= 3"):
        Planner((), (1.0, 0.0), terms=2)
    with pytest.raises(check.ParameterError, match=r"^terms: must be an integer >= 3"):
        BesselPlanned(terms=2)


def test_a_region_missing_from_the_map_is_added_and_avoided():
    blocker = Circle(3.0, 0.0, 0.6)
    case = _case([Circle(1.5, 1.2, 0.3), blocker])
    controller = BesselPlanned()
    original = controller.reset

    def reset_without_blocker(task: Task) -> None:
        # The map the robot was given lacks the blocker; the world (and its sensing) has it.
        original(dataclasses.replace(task, regions=(Circle(1.5, 1.2, 0.3),)))

    controller.reset = reset_without_blocker  # type: ignore[method-assign]
    record = run_case(controller, case, Limits())
    assert controller.appeared >= 1
    assert record.status == "success"
    assert record.min_clearance > 0.0


def test_a_contact_switches_by_eq_6():
    # Blind to the region the map lacks, the robot reaches it; the fallback is the paper's switch.
    case = _case([Circle(3.0, 0.0, 0.5)], start=(0.0, 0.05, 0.0))
    controller = BesselPlanned()
    original = controller.reset

    def reset_blind(task: Task) -> None:
        original(dataclasses.replace(task, regions=()))

    controller.reset = reset_blind  # type: ignore[method-assign]
    controller._new_regions = lambda sensing: False  # type: ignore[method-assign]
    # Slow enough that a sample's travel (5 mm) is below the contact margin: the contact is seen
    # before the region is entered.
    run_case(controller, case, Limits(max_speed=0.1, time_limit=60.0))
    assert controller.switch_log, "the robot never reached the unknown region"
    for theta, before, after, beta in controller.switch_log:
        position = BESSEL.position_matrix(theta, 4)
        velocity = BESSEL.velocity_row(theta, 4)
        # eq. (6) at the precision of tests/test_controller.py: continuity and the speed factor.
        np.testing.assert_allclose(
            position @ after,
            position @ before,
            rtol=0,
            atol=1e-11 * np.linalg.norm(position @ before),
        )
        assert velocity @ after == pytest.approx(beta * (velocity @ before), rel=1e-11)
