"""Cost of an exact run against the number of regions: the paper's example among n circles.

The paper's obstacle plus ``n - 1`` random circles kept at least 0.5 m away from the ideal
path (so every run follows the same path, with the same single switch), timed with the analytic
engine; medians of repeated runs, and the ratio of each against the 10-circle run measured in the
same process.  Target (issue 13): 1,000 circles at most 3 times 10.

    python benchmarks/bench_regions.py [--repeats 7] [--counts 1 10 100 1000]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import besselnav as bn


def scenario(count: int, seed: int = 0) -> bn.Scenario:
    paper = bn.Circle(0.3, -1.2, 0.3)
    ideal = bn.simulate(
        bn.Scenario(
            start=bn.Pose(1.5, -5.0, 2.0),
            controller=bn.BesselController(a=-0.0001, beta=-5.0),
            regions=(paper,),
        )
    )
    path = np.stack([ideal.x, ideal.y], axis=1)
    rng = np.random.default_rng(seed)
    regions = [paper]
    while len(regions) < count:
        x, y = rng.uniform(-15.0, 15.0, 2)
        radius = float(rng.uniform(0.05, 0.3))
        if np.min(np.hypot(path[:, 0] - x, path[:, 1] - y)) - radius > 0.5:
            regions.append(bn.Circle(float(x), float(y), radius))
    return bn.Scenario(
        start=bn.Pose(1.5, -5.0, 2.0),
        controller=bn.BesselController(a=-0.0001, beta=-5.0),
        regions=tuple(regions),
    )


def median_time(s: bn.Scenario, repeats: int) -> tuple[float, bn.SimulationResult]:
    result = bn.simulate(s)  # warm-up
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        result = bn.simulate(s)
        times.append(time.perf_counter() - began)
    return statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 10, 100, 1000])
    args = parser.parse_args()
    rows = []
    for count in args.counts:
        seconds, result = median_time(scenario(count), args.repeats)
        rows.append((count, seconds, result))
    base = next((s for c, s, _ in rows if c == 10), rows[0][1])
    print("| circles | exact run (median) | / 10 circles | switches | final distance [m] |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for count, seconds, result in rows:
        print(
            f"| {count} | {1e3 * seconds:.2f} ms | {seconds / base:.2f} x "
            f"| {result.switches} | {result.final_distance:.2e} |"
        )


if __name__ == "__main__":
    main()
