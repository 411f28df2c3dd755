"""Cost of one laser scan (issue 25's target: 720 beams among 300 circles, median <= 1 ms on one
core), against a baseline measured in this same process on the same scans.

    python benchmarks/bench_lidar.py [--circles 300] [--beams 720] [--scans 200] [--seed 1]
                                     [--check] [--json PATH]

The worlds: ``--circles`` circles of radius 0.1 to 0.5 m (the benchmark's cylinders are 0.075 to
0.5 m) scattered over a 20 m square around the scanner, none within 1 m of it; the scanner at the
centre with the default field of view (270 degrees) and range (30 m), its heading changed from
scan to scan.  Per scan, interleaved:

* ``cast``: :func:`besselnav.core.lidar.cast` (the compiled kernel, which solves for each circle
  only the beams within its angular width);
* ``brute force``: every beam against every circle in one numpy expression (``beams x circles``
  quadratics), the obvious vectorised way;
* ``scan``: :meth:`LaserScanner.true_ranges` then :meth:`LaserScanner.read` with its noise draws,
  the whole reading the loop's scanner makes.

It prints the medians (ms) and the ratio of each to the brute force, the scans per second of
``scan``, and with ``--json`` writes them.  ``--check`` exits with status 1 when the ``scan``
median exceeds 1 ms.  numba's kernel is compiled (or loaded from its cache) first, not counted.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from besselnav.core.lidar import LaserScanner, cast
from besselnav.core.obstacles import Circle, RegionSet

TARGET_MS = 1.0


def world(circles: int, seed: int) -> RegionSet:
    rng = np.random.default_rng(seed)
    centres: list[np.ndarray] = []
    while len(centres) < circles:
        c = rng.uniform(-10.0, 10.0, 2)
        if math.hypot(*c) > 1.5:
            centres.append(c)
    radii = rng.uniform(0.1, 0.5, circles)
    return RegionSet(tuple(Circle(*c, r) for c, r in zip(centres, radii, strict=True)))


def brute_force(regions: RegionSet, first: float, step: float, beams: int) -> np.ndarray:
    a = first + step * np.arange(beams)
    b = np.cos(a)[:, None] * regions.centres[:, 0] + np.sin(a)[:, None] * regions.centres[:, 1]
    c = np.sum(regions.centres**2, axis=1) - regions.radii**2
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t = np.where((disc >= 0.0) & (b > 0.0), b - np.sqrt(disc), np.inf)
    return np.asarray(t.min(axis=1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--circles", type=int, default=300)
    parser.add_argument("--beams", type=int, default=720)
    parser.add_argument("--scans", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--check", action="store_true")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)

    regions = world(args.circles, args.seed)
    scanner = LaserScanner(beams=args.beams)
    step, beams = scanner.step, scanner.beams
    cast(regions, 0.0, 0.0, scanner.first, step, beams, scanner.max_range)  # compile or load
    times: dict[str, list[float]] = {"cast": [], "brute force": [], "scan": []}
    worst = 0.0
    for k in range(args.scans):
        theta = 2.0 * math.pi * k / args.scans
        first = theta + scanner.first
        start = time.perf_counter()
        exact = cast(regions, 0.0, 0.0, first, step, beams, scanner.max_range)
        times["cast"].append(time.perf_counter() - start)
        start = time.perf_counter()
        reference = brute_force(regions, first, step, beams)
        times["brute force"].append(time.perf_counter() - start)
        start = time.perf_counter()
        scanner.read(scanner.true_ranges(regions, 0.0, 0.0, theta), *scanner.draws(0, k))
        times["scan"].append(time.perf_counter() - start)
        reference[reference > scanner.max_range] = np.inf
        finite = np.isfinite(reference)
        if not np.array_equal(finite, np.isfinite(exact)):
            raise SystemExit(f"scan {k}: cast and the brute force disagree on which beams hit")
        worst = max(worst, float(np.max(np.abs(exact[finite] - reference[finite]), initial=0)))

    medians = {name: 1e3 * statistics.median(values) for name, values in times.items()}
    base = medians["brute force"]
    print(
        f"{args.beams} beams among {args.circles} circles, {args.scans} scans, "
        f"{platform.python_version()} on {platform.machine()}"
    )
    print("| | median (ms) | ratio to brute force |\n|---|---:|---:|")
    for name, value in medians.items():
        print(f"| {name} | {value:.3f} | {value / base:.3f} |")
    print(f"scans per second (scan): {1e3 / medians['scan']:.0f}; largest difference from the "
          f"brute force: {worst:.2e} m")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps({"medians_ms": medians, "largest_difference": worst}))
    if args.check and medians["scan"] > TARGET_MS:
        print(f"scan median {medians['scan']:.3f} ms > {TARGET_MS} ms", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
