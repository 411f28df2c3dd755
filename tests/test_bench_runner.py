"""The benchmark runner: the same results from 1 or 2 processes, a Dask cluster, a resumed run."""

from __future__ import annotations

import json
import math

import pytest

from besselnav._validation import ParameterError
from besselnav.bench.report import bench_csv, bench_json, bench_md
from besselnav.bench.runner import (
    MEASURED,
    SUMMARY_MEASURED,
    BenchSettings,
    collect,
    run_bench,
)
from besselnav.bench.world import Limits

SMALL = BenchSettings(
    ("random-circles", "cylinder-course"),
    ("polar", "bessel"),
    cases=2,
    seed=3,
    limits=Limits(time_limit=20.0),
)


def computed(results: dict) -> dict:
    """The results without what is measured on the machine (compute times, deadline misses)."""
    data = json.loads(bench_json(results))
    for run in data["runs"]:
        for name in MEASURED:
            run.pop(name)
    for suites in data["summary"].values():
        for row in suites.values():
            for name in SUMMARY_MEASURED:
                row.pop(name)
    return data


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> dict:
    return run_bench(SMALL, tmp_path_factory.mktemp("serial"), workers=1)


def test_two_processes_give_the_same_results(serial, tmp_path) -> None:
    parallel = run_bench(SMALL, tmp_path, workers=2)
    assert computed(parallel) == computed(serial)
    assert len(serial["runs"]) == 2 * 2 * 2  # suites x cases x controllers


def test_a_dask_cluster_gives_the_same_results(serial, tmp_path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run_bench(SMALL, tmp_path, scheduler=cluster.scheduler_address)
    assert computed(remote) == computed(serial)


def test_a_resumed_run_runs_only_what_is_missing_and_ends_the_same(serial, tmp_path) -> None:
    seen = []

    def stop_after_two(done: int, total: int) -> None:
        seen.append(done)
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_bench(SMALL, tmp_path, progress=stop_after_two)
    chunks = sorted(p.name for p in (tmp_path / "chunks").glob("*-*.json"))
    assert len(chunks) == 2
    counted = []
    resumed = run_bench(SMALL, tmp_path, resume=True, progress=lambda d, t: counted.append(d))
    assert counted[0] == 2 and counted[-1] == 4  # started from the two chunks already there
    assert computed(resumed) == computed(serial)
    assert computed(collect(SMALL, tmp_path)) == computed(serial)


def test_resume_refuses_chunks_of_other_settings(tmp_path) -> None:
    run_bench(BenchSettings(("cylinder-course",), ("polar",), cases=1), tmp_path)
    other = BenchSettings(("cylinder-course",), ("polar",), cases=1, seed=9)
    with pytest.raises(ParameterError, match="other settings"):
        run_bench(other, tmp_path, resume=True)


def test_the_files_hold_every_run_and_the_summary(serial) -> None:
    data = json.loads(bench_json(serial))
    assert set(data) == {"settings", "runs", "summary", "paired"}
    for run in data["runs"]:
        assert {
            "suite",
            "case",
            "controller",
            "status",
            "time",
            "path_length",
            "path_ratio",
            "min_clearance",
            "effort",
            "compute_us_median",
            "switches",
        } <= set(run)
        if run["status"] == "success":
            # The denominator is a lower bound of any successful path (see runner.run_task).
            assert run["path_ratio"] >= 1.0 - 1e-9
    for suites in data["summary"].values():
        for row in suites.values():
            shares = [row[k] for k in ("success", "collision", "timeout", "stuck", "other")]
            assert math.isclose(sum(shares), 1.0) and all(0 <= s <= 1 for s in shares)
    rows = bench_csv(serial).splitlines()
    assert len(rows) == 1 + len(data["runs"]) and rows[0].startswith("suite,case,world")
    table = bench_md(serial)
    assert table.count("\n| polar |") == 2 and "path ratio" in table


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"suites": ("random-circle",)}, "did you mean 'random-circles'"),
        ({"controllers": ("dwaa",)}, "did you mean 'dwa'"),
        ({"cases": 0}, "cases"),
        ({"start": (0.0, 0.0, 0.0), "goal": (1.0, 1.0)}, "SDF worlds only"),
    ],
)
def test_bad_settings_name_what_is_wrong(changes, message) -> None:
    import dataclasses

    with pytest.raises(ParameterError, match=message):
        dataclasses.replace(SMALL, **changes)


def test_a_controller_is_warmed_up_once_per_process_and_the_warm_up_changes_no_run(
    monkeypatch,
) -> None:
    # The warm-up keeps numba's compile out of the measured steps (runner._warm_up); it must
    # leave every run as it would be without it, the measured times aside.
    from besselnav.bench import runner

    task = runner.Task("random-circles", 0)
    settings = BenchSettings(("random-circles",), ("polar", "bessel-planned"), cases=1, seed=3)
    called = []
    real = runner.run_case

    def counted(controller, case, limits, *args, **kwargs):
        called.append(limits.time_limit)
        return real(controller, case, limits, *args, **kwargs)

    monkeypatch.setattr(runner, "run_case", counted)
    # The run without a warm-up first, so that nothing the warm-up leaves in the process (a
    # cache, a random stream) is there yet when it runs.
    monkeypatch.setattr(runner, "_WARMED", set())
    real_warm_up = runner._warm_up
    monkeypatch.setattr(runner, "_warm_up", lambda *args: None)
    cold = runner.run_task(task, settings)
    monkeypatch.setattr(runner, "_warm_up", real_warm_up)
    called.clear()
    warmed = runner.run_task(task, settings)
    again = runner.run_task(task, settings)
    assert called == [runner.WARM_UP_SECONDS, 100.0] * 2 + [100.0] * 2

    def unmeasured(chunk: dict) -> list[dict]:
        runs = [{k: v for k, v in run.items() if k not in MEASURED} for run in chunk["runs"]]
        for run in runs:  # the planner's own timing (controllers/planned.py) is measured too
            run["counters"] = {k: v for k, v in run["counters"].items() if "_us_" not in k}
        return runs

    assert unmeasured(warmed) == unmeasured(cold) == unmeasured(again)
