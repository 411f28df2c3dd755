"""The batch engine against the case-by-case analytic engine, field by field."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.special import jv

from besselnav import (
    Circle,
    Goal,
    Pose,
    Scenario,
    SimulationSettings,
    load_scenario,
    paper_scenario,
    simulate,
)
from besselnav.engines.batch import STATUS_NAMES, simulate_batch
from besselnav.engines.batch.basis import bessel_orders
from helpers import random_cases

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def case_by_case(scenario: Scenario, x, y, theta):
    rows = []
    for xk, yk, tk in zip(x, y, theta, strict=True):
        try:
            case = dataclasses.replace(scenario, start=Pose(xk, yk, tk))
        except ValueError:
            rows.append(None)
            continue
        rows.append(simulate(case))
    return rows


def assert_equal_to_case_by_case(scenario, x, y, theta, batch) -> None:
    for k, result in enumerate(case_by_case(scenario, x, y, theta)):
        if result is None:
            assert STATUS_NAMES[batch.status[k]] == "rejected", k
            continue
        assert STATUS_NAMES[batch.status[k]] == result.status, k
        assert batch.switches[k] == result.switches, k
        assert batch.final_distance[k] == pytest.approx(result.final_distance, abs=1e-9), k
        # 1e-9 m, or rounding for paths so long that 1e-9 m is below it: summing thousands of
        # panels of a path kilometres long (a robot bounced along a wall) costs ~1e-13 of it.
        assert batch.path_length[k] == pytest.approx(result.path_length, abs=1e-9, rel=1e-12), k
        if math.isfinite(result.min_clearance):
            assert batch.min_clearance[k] == pytest.approx(result.min_clearance, abs=1e-9), k
        if result.events:
            first = result.events[0]
            assert (
                math.hypot(batch.first_switch[k, 0] - first.x, batch.first_switch[k, 1] - first.y)
                < 1e-9
            ), k
        else:
            assert np.all(np.isnan(batch.first_switch[k])), k


@pytest.fixture(scope="module")
def random_starts():
    rng = np.random.default_rng(11)
    n = random_cases(500, 1500)  # the case-by-case runs are the test's time
    return rng.uniform(-3, 3, n), rng.uniform(-6, 2, n), rng.uniform(-3.1, 3.1, n)


def test_batch_equals_case_by_case_on_random_starts(random_starts) -> None:
    scenario = paper_scenario()
    x, y, theta = random_starts
    batch = simulate_batch(scenario, x, y, theta)
    assert (batch.switches >= 2).sum() > 0.02 * len(x)  # several switches are exercised
    assert not batch.fallback.any()  # every case here is the kernel's own
    assert batch.counts()["rejected"] > 0  # and starts inside the region
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)


def test_batch_equals_case_by_case_with_max_switches_and_two_regions() -> None:
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0),
        regions=(Circle(0.0, 0.05, 0.2), Circle(1.2, -2.0, 0.35)),
        settings=SimulationSettings(max_switches=6),
    )
    rng = np.random.default_rng(12)
    n = random_cases(150, 300)
    x, y, theta = rng.uniform(-3, 3, n), rng.uniform(-5, 3, n), rng.uniform(-3.0, 3.0, n)
    batch = simulate_batch(scenario, x, y, theta)
    assert batch.counts()["max_switches"] > 0.06 * n  # the premise: many reach the limit
    assert batch.fallback.mean() < 0.05
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)


def test_chunking_does_not_change_results(random_starts) -> None:
    x, y, theta = (v[:400] for v in random_starts)
    whole = simulate_batch(paper_scenario(), x, y, theta, chunk=400)
    pieces = simulate_batch(paper_scenario(), x, y, theta, chunk=37)
    for name in ("status", "switches"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(pieces, name))
    for name in ("final_distance", "min_clearance", "path_length", "first_switch"):
        np.testing.assert_allclose(
            getattr(whole, name), getattr(pieces, name), rtol=1e-12, atol=1e-15
        )


def test_no_regions() -> None:
    scenario = Scenario(start=Pose(1.0, 1.0, 1.0))
    x, y, theta = np.array([1.5, -2.0]), np.array([-5.0, 1.0]), np.array([2.0, -1.0])
    batch = simulate_batch(scenario, x, y, theta)
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)
    assert np.all(batch.min_clearance == np.inf)


def test_polygon_wall_and_goal_pose_equal_case_by_case() -> None:
    # The kernel packs polygons and walls itself; a goal pose moves everything into its frame.
    scenario = dataclasses.replace(
        load_scenario(EXAMPLES / "polygon-and-wall.toml"), goal=Goal(0.3, 0.2, 0.4)
    )
    rng = np.random.default_rng(13)
    n = random_cases(125, 250)
    x, y, theta = rng.uniform(-2, 3, n), rng.uniform(-5, 1, n), rng.uniform(-3.0, 3.0, n)
    batch = simulate_batch(scenario, x, y, theta)
    assert (batch.switches >= 1).sum() > 0.08 * n
    assert batch.counts()["rejected"] > 0  # starts inside the polygon or behind the wall
    assert batch.fallback.mean() < 0.1
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)


def test_precision_lost_after_many_switches_equals_case_by_case() -> None:
    # Two regions that bounce the robot between them until double precision runs out.
    scenario = load_scenario(EXAMPLES / "zeno-trap.toml")
    rng = np.random.default_rng(14)
    n = 60
    x, y, theta = rng.uniform(1.4, 1.6, n), rng.uniform(-5.1, -4.9, n), rng.uniform(1.9, 2.1, n)
    batch = simulate_batch(scenario, x, y, theta)
    # Cases the kernel ran itself (the rest went to the case-by-case engine: no comparison).
    assert (
        np.count_nonzero((batch.status == STATUS_NAMES.index("precision_lost")) & ~batch.fallback)
        > 5
    )
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)


def test_goal_inside_a_region_equals_case_by_case() -> None:
    # The robot bounces off a region around the goal until the hits speed up so much that their
    # place is no longer resolved to the depth tolerance (precision_lost); before that criterion
    # the two engines' final positions drifted apart by 1e-9 after 19 switches (seed 21).
    scenario = load_scenario(EXAMPLES / "goal-inside-region.toml")
    rng = np.random.default_rng(21)
    n = random_cases(60, 120)
    x, y, theta = rng.uniform(-3, 3, n), rng.uniform(-6, 2, n), rng.uniform(-3.1, 3.1, n)
    batch = simulate_batch(scenario, x, y, theta)
    assert batch.switches.max() > 10
    assert_equal_to_case_by_case(scenario, x, y, theta, batch)


@pytest.mark.parametrize("top", [3, 4, 13, 45])
def test_kernel_bessel_functions_match_scipy(top) -> None:
    # The kernel evaluates J_n itself (series below 4, Miller's recurrence above): compare with
    # scipy's jv over the headings a path can have, to absolute rounding level, and relatively
    # for J_1 at small headings (where many orders make the series underflow).
    out = np.empty(top + 1)
    worst = 0.0
    for x in np.concatenate([np.geomspace(1e-8, 4.0, 400), np.linspace(4.0, 40.0, 400)]):
        bessel_orders(float(x), top, out)
        worst = max(worst, float(np.max(np.abs(out - jv(np.arange(top + 1), x)))))
        if x < 1e-3:
            assert out[1] == pytest.approx(jv(1, x), rel=1e-14)
    assert worst < 8e-15


@pytest.mark.parametrize(
    ("scenario", "message"),
    [
        (paper_scenario("bessel", "ode"), "engine: the batch engine is analytic"),
        (paper_scenario("small-angle", "ode"), "engine: the batch engine is analytic"),
        (paper_scenario("polynomial", "analytic"), "basis: the batch engine runs the exact"),
    ],
)
def test_scenarios_the_batch_engine_cannot_take(scenario, message) -> None:
    with pytest.raises(ValueError, match=message):
        simulate_batch(scenario, np.array([1.0]), np.array([1.0]), np.array([1.0]))


def test_bad_start_arrays() -> None:
    with pytest.raises(ValueError, match="starts: x, y and theta must be non-empty"):
        simulate_batch(paper_scenario(), np.array([]), np.array([]), np.array([]))
    with pytest.raises(ValueError, match="starts: x, y and theta must be non-empty"):
        simulate_batch(paper_scenario(), np.array([1.0]), np.array([1.0, 2.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="starts: must all be finite"):
        simulate_batch(paper_scenario(), np.array([np.nan]), np.array([1.0]), np.array([1.0]))
