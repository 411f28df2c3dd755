"""The benchmark's time ratio and the BARN Challenge's score (besselnav.bench.metrics), against
the formula's values worked by hand, and as the runner and the report carry them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav.bench import metrics
from besselnav.bench.report import bench_md
from besselnav.bench.runner import BenchSettings, run_task, summarise, tasks
from besselnav.bench.world import Limits


@pytest.mark.parametrize(
    ("time", "expected"),
    [
        # t_opt = 10 m / 2 m/s = 5 s: full score (t_opt / 2 t_opt) up to 10 s, then t_opt / t,
        # and t_opt / 8 t_opt from 40 s on.
        (3.0, 0.5),
        (10.0, 0.5),
        (12.5, 0.4),
        (20.0, 0.25),
        (40.0, 0.125),
        (400.0, 0.125),
    ],
)
def test_the_score_of_a_success_is_the_optimal_time_over_the_clipped_time(time, expected) -> None:
    assert metrics.score(True, time, 10.0, 2.0) == pytest.approx(expected, rel=1e-15)
    assert metrics.score(False, time, 10.0, 2.0) == 0.0
    assert metrics.time_ratio(time, 10.0, 2.0) == pytest.approx(time / 5.0, rel=1e-15)


@pytest.mark.parametrize(("shortest", "speed"), [(math.inf, 2.0), (0.0, 2.0), (5.0, math.inf)])
def test_no_route_or_no_speed_limit_has_no_score(shortest, speed) -> None:
    assert math.isnan(metrics.score(True, 3.0, shortest, speed))
    assert math.isnan(metrics.time_ratio(3.0, shortest, speed))


def test_the_runner_reports_each_runs_ratio_and_score_and_the_summary_their_median_and_mean():
    settings = BenchSettings(
        suites=("random-circles",), controllers=("polar", "bessel-planned"), cases=2, seed=1
    )
    runs = [run for task in tasks(settings) for run in run_task(task, settings)["runs"]]
    limits = Limits()
    for run in runs:
        t_opt = run["shortest"] / limits.max_speed
        if run["status"] == "success":
            assert run["time_ratio"] == pytest.approx(run["time"] / t_opt, rel=1e-12)
            clipped = min(max(run["time"], 2 * t_opt), 8 * t_opt)
            assert run["score"] == pytest.approx(t_opt / clipped, rel=1e-12)
        else:
            assert run["time_ratio"] is None and run["score"] == 0.0
    summary = summarise(runs, settings)
    for controller in settings.controllers:
        mine = [r for r in runs if r["controller"] == controller]
        row = summary[controller]["random-circles"]
        assert row["score_mean"] == pytest.approx(sum(r["score"] for r in mine) / len(mine))
        ratios = sorted(r["time_ratio"] for r in mine if r["time_ratio"] is not None)
        if ratios:
            middle = len(ratios) // 2
            median = (
                ratios[middle] if len(ratios) % 2 else (ratios[middle - 1] + ratios[middle]) / 2
            )
            assert row["time_ratio_median"] == pytest.approx(median)
    table = bench_md({"settings": _settings_dict(settings), "summary": summary})
    assert "| time ratio | score |" in table and "clip(t, 2 t_opt, 8 t_opt)" in table


def _settings_dict(settings: BenchSettings) -> dict[str, object]:
    """The settings as bench.json holds them (the runner's ``to_dict``, and what was skipped)."""
    return {**settings.to_dict(), "skipped": []}


@pytest.mark.parametrize(("successes", "runs"), [(0, 6), (5, 6), (6, 6), (43, 200), (1, 1)])
def test_the_success_interval_is_wilsons_worked_by_hand(successes, runs) -> None:
    z = 1.959963984540054  # the normal's 97.5 % quantile
    p = successes / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z / (1 + z * z / runs) * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs))
    low, high = metrics.success_interval(successes, runs)
    assert low == pytest.approx(max(0.0, centre - half), abs=1e-12)
    assert high == pytest.approx(min(1.0, centre + half), abs=1e-12)
    assert metrics.success_interval(0, 0) is None


def test_the_median_interval_has_the_width_the_medians_normal_limit_gives() -> None:
    # The median of n normal draws is asymptotically normal with standard deviation
    # sqrt(pi / 2) sigma / sqrt(n): a 95 % interval about 2 x 1.96 x 1.2533 sigma / sqrt(n) wide.
    rng = np.random.default_rng(3)
    values = list(rng.normal(10.0, 2.0, 400))
    low, high = metrics.median_interval(values, seed=1)
    expected = 2 * 1.959964 * math.sqrt(math.pi / 2) * 2.0 / math.sqrt(400)
    assert low < float(np.median(values)) < high
    assert high - low == pytest.approx(expected, rel=0.25)
    assert metrics.median_interval(values, seed=1) == (low, high)  # seeded: the same again
    assert metrics.median_interval([1.0], seed=1) is None
    assert metrics.median_interval([2.0, 2.0, 2.0]) == (2.0, 2.0)


def _run(controller: str, case: int, status: str, ratio: float) -> dict[str, object]:
    success = status == "success"
    return {
        "suite": "s",
        "case": case,
        "controller": controller,
        "status": status,
        "path_ratio": ratio if success else None,
        "time_ratio": 2 * ratio if success else None,
        "score": 0.5 / ratio if success else 0.0,
    }


def test_the_paired_medians_are_over_the_cases_every_compared_controller_solved() -> None:
    # a solves cases 0-3, b solves 1-3 and c only case 0 (less than half: not compared).
    runs = [
        _run("a", 0, "success", 1.0),
        _run("a", 1, "success", 1.1),
        _run("a", 2, "success", 1.2),
        _run("a", 3, "success", 1.9),
        _run("b", 0, "collision", 0.0),
        _run("b", 1, "success", 1.5),
        _run("b", 2, "success", 1.3),
        _run("b", 3, "success", 1.4),
        _run("c", 0, "success", 1.0),
        _run("c", 1, "stuck", 0.0),
        _run("c", 2, "stuck", 0.0),
        _run("c", 3, "stuck", 0.0),
    ]
    table = metrics.paired(runs, ("a", "b", "c"))["s"]
    assert table["cases"] == 3 and table["left_out"] == ["c"]  # cases 1, 2, 3
    a, b = table["controllers"]["a"], table["controllers"]["b"]
    assert a["path_ratio_median"] == pytest.approx(1.2) and b["path_ratio_median"] == 1.4
    assert a["time_ratio_median"] == pytest.approx(2.4) and b["time_ratio_median"] == 2.8
    assert a["score_mean"] == pytest.approx((0.5 / 1.1 + 0.5 / 1.2 + 0.5 / 1.9) / 3)
    low, high = a["path_ratio_ci"]
    assert 1.1 <= low <= 1.2 <= high <= 1.9


def test_bench_md_has_a_table_for_the_controllers_given_the_map_and_one_for_the_others() -> None:
    row = {
        "runs": 1, "success": 1.0, "collision": 0.0, "timeout": 0.0, "stuck": 0.0, "other": 0.0,
        "time_median": 5.0, "path_ratio_median": 1.1, "compute_us_median": 10.0,
        "clearance_median": 0.25, "effort_median": 3.0, "jerk_median": 0.5,
    }  # fmt: skip
    summary = {name: {"s": dict(row)} for name in ("dwa", "bessel-planned", "rpp", "bessel")}
    settings = _settings_dict(
        BenchSettings(
            suites=("random-circles",), controllers=("dwa", "bessel-planned", "rpp", "bessel")
        )
    )
    given, rest = bench_md({"settings": settings, "summary": summary}).split("**Map not given.**")
    assert given.startswith("**Map given.** Each controller is given the whole map at the start")
    assert "| bessel-planned | s |" in given and "| rpp | s |" in given and "| dwa |" not in given
    assert "at each sample: bessel-planned, rpp: the true pose, the regions within 5 m" in given
    assert "| dwa | s |" in rest and "| bessel | s |" in rest and "| rpp |" not in rest
    assert "; bessel: the heading, the distance to the nearest region." in rest
    assert "dwa: the true pose, the regions within 5 m" in rest
    assert "| 0.250 | 3.0 | 0.50 | 10 |" in given  # clearance, effort, mean |dv/dt|, compute


def test_a_share_is_not_rounded_to_all_or_none() -> None:
    from besselnav.bench.report import _share

    assert _share(199 / 200) == "99.5 %" and _share(1 / 200) == "0.5 %"
    assert _share(1.0) == "100 %" and _share(0.0) == "0 %" and _share(0.5) == "50 %"


def test_holms_correction_worked_by_hand() -> None:
    # Sorted 0.01, 0.02, 0.03, 0.04 against 0.05/4 = 0.0125, 0.05/3 = 0.0167, ...: the first
    # passes, the second (0.02 > 0.0167) stops the procedure; 0.01, 0.015, 0.02 against 0.0167,
    # 0.025, 0.05 all pass.
    assert metrics.holm([0.03, 0.01, 0.04, 0.02]) == [False, True, False, False]
    assert metrics.holm([0.02, 0.01, 0.015]) == [True, True, True]
    assert metrics.holm([]) == []


def test_the_paired_tests_against_the_reference_worked_by_hand() -> None:
    # Ten cases both solve, "a" slower on every one: Wilcoxon's exact two-sided p for ten
    # differences of one sign is 2 / 2^10. The reference alone solves 9 more cases and "a" alone
    # one: McNemar's exact p is that of 1 success in 10 fair tosses, 2 (1 + 10) / 2^10. Holm
    # over the two: 0.00195 <= 0.05 / 2 and 0.0215 <= 0.05, both significant.
    runs = []
    for case in range(10):
        runs.append(_run("bessel-planned", case, "success", 1.0 + 0.01 * case))
        runs.append(_run("a", case, "success", 1.5 + 0.02 * case))
    for case in range(10, 19):
        runs.append(_run("bessel-planned", case, "success", 1.0))
        runs.append(_run("a", case, "stuck", 0.0))
    runs.append(_run("bessel-planned", 19, "stuck", 0.0))
    runs.append(_run("a", 19, "success", 1.2))
    table = metrics.paired(runs, ("bessel-planned", "a"))["s"]
    assert table["reference"] == "bessel-planned" and table["cases"] == 10
    row = table["controllers"]["a"]
    assert row["time_ratio_p"] == pytest.approx(2 / 2**10, rel=1e-12)
    assert row["success_p"] == pytest.approx(2 * 11 / 2**10, rel=1e-12)
    assert row["time_ratio_significant"] and row["success_significant"]
    assert table["controllers"]["bessel-planned"]["time_ratio_p"] is None
