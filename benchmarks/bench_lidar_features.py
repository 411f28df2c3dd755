"""``bessel-lidar`` with its map from the returns against its map from fitted features
(:mod:`besselnav.mapping.features`), on the benchmark's lidar sensing, the same cases for both.

    python benchmarks/bench_lidar_features.py [--cases 15] [--seed 1]
                                              [--suites random-circles cylinder-course]
                                              [--json PATH]

Each case of each suite (``--cases``, ``--seed``: the benchmark's, built by its runner) is run
by ``LidarBessel(map_from="returns")`` and ``LidarBessel(map_from="features")`` through the
benchmark's loop (:func:`besselnav.bench.loop.run_case`, ``--sensing lidar``).  A step is timed as
``benchmarks/bench_lidar_step.py`` times it: the sensors' reads but the scan's ray casting (the
scanner's hardware) and the controller's ``compute_command``.  It prints per suite and setting:
successes, collisions, stuck and timed-out runs, the median time ratio of the successes, the
median and 90th percentile of the step (ms), and the median number of regions of the planner's
map at the end; and the medians' ratio, features to returns.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np
from bench_lidar_step import timed_run  # the same timing of a step

from besselnav.bench import metrics
from besselnav.bench.runner import BenchSettings, build_case, tasks
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.world import Limits
from besselnav.controllers.lidar import MAP_FROM, LidarBessel


def run_one(map_from: str, case: Any, limits: Limits) -> dict[str, Any]:
    """One run of ``case``: its outcome, its steps' times (s) and its map's size."""
    record, spent, _ = timed_run(
        LidarBessel(map_from=map_from), case, limits, SensingSettings("lidar")
    )
    ratio = metrics.time_ratio(record.time, case.shortest, limits.max_speed)
    return {
        "status": record.status,
        "time_ratio": ratio if record.success else None,
        "steps": list(spent.values()),
        "map_regions": record.counters.get("map_regions", 0),
        "counters": record.counters,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=15)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--suites", nargs="+", default=["random-circles", "cylinder-course"])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    limits = Limits()
    results: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for suite in args.suites:
        settings = BenchSettings((suite,), ("bessel-lidar",), cases=args.cases, seed=args.seed)
        cases = [build_case(task, settings) for task in tasks(settings)]
        # Compile the kernels (or load their caches) before anything is timed.
        for map_from in MAP_FROM:
            run_one(map_from, cases[0], Limits(time_limit=2.0))
        results[suite] = {m: [] for m in MAP_FROM}
        for i, case in enumerate(cases):
            for map_from in MAP_FROM:
                out = run_one(map_from, case, limits)
                results[suite][map_from].append(out)
                ratio = out["time_ratio"]
                print(
                    f"{suite} {i} {map_from}: {out['status']}, {out['map_regions']} regions, "
                    f"step median {1e3 * statistics.median(out['steps']):.2f} ms, "
                    f"time ratio {ratio if ratio is None else round(ratio, 3)}",
                    file=sys.stderr,
                )
    print(f"{args.cases} cases per suite (seed {args.seed}), lidar sensing, "
          f"{platform.python_version()} on {platform.machine()}")  # fmt: skip
    print(
        "| suite | map from | success | collision | stuck | timeout | time ratio (median) "
        "| step median (ms) | step p90 (ms) | map regions at the end (median) |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    summary: dict[str, Any] = {}
    for suite, by in results.items():
        medians = {}
        for map_from, runs in by.items():
            status = [r["status"] for r in runs]
            ratios = [r["time_ratio"] for r in runs if r["time_ratio"] is not None]
            ms = 1e3 * np.concatenate([r["steps"] for r in runs])
            medians[map_from] = float(np.median(ms))
            row = {
                "success": status.count("success"),
                "collision": status.count("collision"),
                "stuck": status.count("stuck"),
                "timeout": status.count("timeout"),
                "time_ratio": statistics.median(ratios) if ratios else None,
                "step_median_ms": float(np.median(ms)),
                "step_p90_ms": float(np.percentile(ms, 90)),
                "map_regions": statistics.median(r["map_regions"] for r in runs),
                "statuses": status,
                "counters": [r["counters"] for r in runs],
            }
            summary[f"{suite}/{map_from}"] = row
            ratio = f"{row['time_ratio']:.2f}" if row["time_ratio"] is not None else "-"
            print(
                f"| {suite} | {map_from} | {row['success']}/{len(runs)} | {row['collision']} "
                f"| {row['stuck']} | {row['timeout']} | {ratio} | {row['step_median_ms']:.2f} "
                f"| {row['step_p90_ms']:.2f} | {row['map_regions']:.0f} |"
            )
        print(
            f"{suite}: step median, features to returns: "
            f"{medians['features'] / medians['returns']:.2f}"
        )
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
