"""The benchmark's time ratio and the BARN Challenge's score (besselnav.bench.metrics), against
the formula's values worked by hand, and as the runner and the report carry them."""

from __future__ import annotations

import math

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
    from dataclasses import asdict

    data = asdict(settings)
    data["skipped"] = []
    return data
