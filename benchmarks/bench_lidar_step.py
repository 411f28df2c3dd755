"""Cost of one control step of ``bessel-lidar`` on a laser scanner, from the scan to the command
(issue 25's target: median <= 5 ms on one core), against ``bessel-planned`` on the oracle's
readings measured in this same process on the same cases.

    python benchmarks/bench_lidar_step.py [--cases 5] [--seed 1] [--suite random-circles]
                                          [--json PATH]

A step of ``bessel-lidar`` is everything a robot would compute at a sample: the odometry's
update, the scan (the ray casting stands for the scanner's hardware, and is counted apart), the
costmap's update and the readings built from it (``ScanMapReader``), and the controller's
``compute_command`` (its map's update and any planning).  Both controllers run every case of the
suite (``--cases``, ``--seed``) through the benchmark's loop; each step is timed by wrapping the
sensors' ``read`` and the controller's ``compute_command``.  It prints the median, the 90th
percentile and the largest step (ms) of each and their medians' ratio.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from besselnav.bench import loop as bench_loop
from besselnav.bench.controllers import make_controller
from besselnav.bench.runner import BenchSettings, build_case, tasks
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.world import Limits


def timed_run(
    controller: Any, case: Any, limits: Limits, sensing: SensingSettings | None
) -> tuple[Any, dict[int, float], dict[int, float]]:
    """One run of ``case`` by ``controller`` through the benchmark's loop, every step timed: its
    record, the step's time (s) per sample (the sensors' reads but the scan's casting, and
    ``compute_command``) and the scan's casting per sample."""
    spent: dict[int, float] = defaultdict(float)
    cast: dict[int, float] = defaultdict(float)
    original = bench_loop.sensors_for

    def timed_sensors(*args: Any) -> list[Any]:
        made = original(*args)
        for sensor in made:
            read = sensor.read
            into = cast if type(sensor).__name__ == "LidarReader" else spent

            def wrapped(sample: Any, readings: Any, read: Any = read, into: Any = into) -> None:
                start = time.perf_counter()
                read(sample, readings)
                into[readings.k] += time.perf_counter() - start

            sensor.read = wrapped
        return made

    compute = controller.compute_command

    def timed_compute(readings: Any) -> Any:
        start = time.perf_counter()
        out = compute(readings)
        spent[readings.k] += time.perf_counter() - start
        return out

    controller.compute_command = timed_compute
    bench_loop.sensors_for = timed_sensors  # type: ignore[assignment]
    try:
        record = bench_loop.run_case(controller, case, limits, sensing=sensing)
    finally:
        bench_loop.sensors_for = original
    return record, spent, cast


def steps(name: str, sensing: SensingSettings | None, cases: list[Any]) -> dict[str, list[float]]:
    """Per-step times (s) of ``name`` on ``cases``: the whole step, and the scan's casting."""
    whole: list[float] = []
    casting: list[float] = []
    for case in cases:
        _, spent, cast = timed_run(make_controller(name), case, Limits(), sensing)
        whole += list(spent.values())
        casting += [cast[k] for k in spent]
    return {"step": whole, "cast": casting}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--suite", default="random-circles")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    settings = BenchSettings((args.suite,), ("bessel-lidar",), cases=args.cases, seed=args.seed)
    cases = [build_case(task, settings) for task in tasks(settings)]
    lidar = steps("bessel-lidar", SensingSettings("lidar"), cases[:1])  # compile, load caches
    lidar = steps("bessel-lidar", SensingSettings("lidar"), cases)
    oracle = steps("bessel-planned", None, cases)
    print(
        f"{args.suite}, {args.cases} cases (seed {args.seed}), "
        f"{platform.python_version()} on {platform.machine()}"
    )
    print(
        "| per step (ms) | median | 90th percentile | largest | samples |\n|---|---:|---:|---:|---:|"
    )
    rows = {
        "bessel-lidar, scan to command (casting apart)": lidar["step"],
        "the scan's ray casting": lidar["cast"],
        "bessel-planned on the oracle": oracle["step"],
    }
    numbers = {}
    for label, values in rows.items():
        ms = 1e3 * np.asarray(values)
        numbers[label] = {
            "median": float(np.median(ms)),
            "p90": float(np.percentile(ms, 90)),
            "max": float(ms.max()),
        }
        print(
            f"| {label} | {statistics.median(ms):.2f} | {np.percentile(ms, 90):.2f} "
            f"| {ms.max():.1f} | {len(ms)} |"
        )
    ratio = numbers["bessel-lidar, scan to command (casting apart)"]["median"] / max(
        numbers["bessel-planned on the oracle"]["median"], 1e-9
    )
    print(f"ratio of the medians, bessel-lidar to bessel-planned: {ratio:.2f}")
    if args.json:
        args.json.write_text(json.dumps(numbers, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
