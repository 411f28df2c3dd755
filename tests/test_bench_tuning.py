"""The tuning procedure: held-out cases of the suite itself, one rule for every controller."""

from __future__ import annotations

import math

from besselnav.bench import tuning
from besselnav.bench.controllers import CONTROLLERS
from besselnav.bench.runner import BenchSettings, Task, build_case
from besselnav.bench.suites import COURSE_FILLS, RANDOM_CIRCLE_DENSITIES
from besselnav.bench.world import Limits


def test_the_tuning_cases_are_both_suites_own_at_a_held_out_seed() -> None:
    suites = ("random-circles", "cylinder-course")
    assert tuple(tuning.TUNING_SUITES) == suites
    settings = BenchSettings(suites, ("polar",), seed=tuning.TUNING_SEED)
    cases = tuning.tuning_cases(count=3)
    tasks = [Task(suite, index) for suite in suites for index in range(3)]
    assert len(cases) == len(tasks) == 6
    for task, case in zip(tasks, cases, strict=True):
        built = build_case(task, settings)
        assert case.start == built.start and case.goal == built.goal
        assert case.shortest == built.shortest
        assert case.world.regions == built.world.regions
    assert tuning.TUNING_SEED != 1  # the seed of the reported results
    reported = build_case(
        Task("random-circles", 0), BenchSettings(("random-circles",), ("polar",), seed=1)
    )
    assert reported.start != cases[0].start


def test_the_tuning_cases_span_each_suites_densities_evenly() -> None:
    assert tuning.TUNING_CASES % 3 == 0  # a third of each suite's cases at each density
    densities = [c.density for c in tuning.tuning_cases(count=3)]
    assert densities == [*RANDOM_CIRCLE_DENSITIES, *COURSE_FILLS]


def test_every_controller_with_gains_has_a_grid() -> None:
    # bessel-lidar takes bessel-planned's planner; the exponential variants are bessel-planned's
    # and bessel-guarded's gains on the paper's timing.
    untuned = {"bessel-lidar", "bessel-planned-exponential", "bessel-guarded-exponential"}
    assert set(tuning.GRIDS) == set(CONTROLLERS) - untuned
    for name, grid in tuning.GRIDS.items():
        labels = [label for label, _ in grid]
        assert len(set(labels)) == len(labels) >= 3, name
        for _, factory in grid:
            assert type(factory()) is type(CONTROLLERS[name]()), name


def test_the_score_and_the_choice_follow_the_stated_rule() -> None:
    assert tuning.score_records([(True, 4.0), (False, 1.0), (True, 6.0), (True, 8.0)]) == (
        0.75,
        6.0,
        6.0,
    )
    share, median, mean = tuning.score_records([(False, 1.0)])
    assert share == 0.0 and math.isinf(median) and math.isinf(mean)
    # Success share first, then the median time, then the mean time, then the grid's order.
    assert tuning.choose([(0.5, 1.0, 1.0), (0.6, 9.0, 9.0)]) == 1
    assert tuning.choose([(0.6, 5.0, 1.0), (0.6, 4.0, 9.0)]) == 1
    assert tuning.choose([(0.6, 4.0, 5.0), (0.6, 4.0, 3.0)]) == 1
    assert tuning.choose([(0.6, 4.0, 3.0), (0.6, 4.0, 3.0)]) == 0


def test_the_score_of_a_candidate_runs_the_benchmarks_loop() -> None:
    label, factory = tuning.GRIDS["bessel"][0]
    assert label.startswith("offset=")
    share, _, _ = tuning.score(factory, tuning.tuning_cases(count=2), Limits(time_limit=5.0))
    assert 0.0 <= share <= 1.0
