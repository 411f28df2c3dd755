"""Cost of the time-optimal timing of one segment (issue 24's target: median <= 2 ms), against
baselines measured in this same process on the same segments.

    python benchmarks/bench_timing.py [--cases 20] [--seed 1] [--repeats 15] [--intervals 2000]
                                      [--toppra-repeats 3] [--check] [--json PATH]

The segments: the paper's example (``X(0) = [1.5, -5]``, ``theta(0) = 2``, N = 3, to the goal
at rest) and the first segment the planner gives on cases ``0 .. cases - 1`` of the benchmark's
``random-circles`` suite (``--seed``; N = 4, the planner's defaults; each to its hand-over
heading with a free end, or to the goal at rest), all under the benchmark's limits (2 m/s,
3 rad/s, 4 m/s^2, 8 rad/s^2).  Per segment, interleaved, ``--repeats`` timings of each of:

* ``time_optimal``: :func:`besselnav.core.timing.segment_schedule` (or ``time_optimal``);
* ``exponential``: :func:`besselnav.core.timing.exponential_gain`, the paper's timing's one
  ``a`` for the same limits (what the benchmark's controllers compute per segment today);
* ``toppra``: toppra's TOPP-RA (seidel solver) on the same knots and limits, ``--toppra-repeats``
  timings (it takes about a hundred times longer).

``--convergence`` prints instead, per segment, the travel time's excess over its limit for a
fine grid (Richardson's extrapolation of 16,000 and 32,000 intervals, the error being first order
in the spacing) for 500, 1,000, 2,000 and 4,000 intervals: what ``DEFAULT_INTERVALS`` costs.

It prints one markdown table (the median over segments of each segment's median, and their
ratios), the time-optimal and exponential travel times, and with ``--json`` writes the numbers.
``--check`` exits with status 1 when the time-optimal median exceeds 2 ms.  numba's kernel is
compiled (or loaded from its cache) by a first call, not counted.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from besselnav.core.controller import BesselController
from besselnav.core.timing import (
    DEFAULT_INTERVALS,
    Schedule,
    TimingLimits,
    exponential_gain,
    exponential_time,
    segment_schedule,
    time_optimal,
)

TARGET_MS = 2.0
LIMITS = TimingLimits(2.0, 3.0, 4.0, 8.0)  # besselnav.bench.world.Limits' defaults


@dataclass
class Segment:
    """One segment to time: ``C`` and its heading run (the exponential law's end for a free
    end is its hand-over heading; for the goal, the benchmark's ``theta_stop`` = 1e-4 rad)."""

    name: str
    coefficients: np.ndarray
    theta_start: float
    theta_end: float
    final: bool
    build: Callable[[], Schedule]


def segments(cases: int, seed: int, intervals: int) -> list[Segment]:
    from besselnav.bench import suites
    from besselnav.bench.world import Limits
    from besselnav.planning.planner import Planner, PlannerSettings

    c = BesselController(a=-1.0, terms=3).fit(1.5, -5.0, 2.0)
    out = [
        Segment(
            "paper",
            c,
            2.0,
            0.0,
            True,
            lambda: time_optimal("bessel", 3, c, 2.0, 0.0, LIMITS, intervals=intervals),
        )
    ]
    for index in range(cases):
        case = suites.random_circles(index, seed, Limits())
        planner = Planner(
            case.world.regions, case.goal, case.goal_theta, terms=4, settings=PlannerSettings()
        )
        planned = planner.plan(case.start, 0.0)
        if planned is None:
            continue
        end = 0.0 if planned.final else math.copysign(planned.handover, planned.theta0)

        def build(segment: Any = planned) -> Schedule:
            return segment_schedule(segment, LIMITS, intervals=intervals)

        out.append(
            Segment(
                f"random-circles {index}",
                planned.coefficients,
                planned.theta0,
                end,
                planned.final,
                build,
            )
        )
    return out


def toppra_solver(segment: Segment, schedule: Schedule) -> Callable[[], float]:
    """toppra on the schedule's knots (joints: the distance along the path and the heading)."""
    import toppra
    from toppra import algorithm, constraint
    from toppra.interpolator import AbstractGeometricPath

    logging.getLogger("toppra").setLevel(logging.ERROR)
    sign = math.copysign(1.0, segment.theta_start)
    grid = np.abs(segment.theta_start) - np.abs(schedule.thetas)
    series = schedule.path_length  # S(theta): its derivatives give f and f'

    class Path(AbstractGeometricPath):  # type: ignore[misc]
        dof = 2
        path_interval = np.array([0.0, grid[-1]])

        def __call__(self, p: Any, order: int = 0) -> np.ndarray:
            p = np.atleast_1d(np.asarray(p, dtype=np.float64))
            theta = sign * (abs(segment.theta_start) - p)
            if order == 0:
                return np.stack([series(theta), theta], axis=-1)
            if order == 1:
                return np.stack([-sign * series.deriv()(theta), np.full_like(p, -sign)], -1)
            return np.stack([series.deriv(2)(theta), np.zeros_like(p)], axis=-1)

    del toppra
    end_rate = abs(float(schedule.rates[-1]))

    def solve() -> float:
        instance = algorithm.TOPPRA(
            [
                constraint.JointVelocityConstraint(np.array([2.0, 3.0])),
                constraint.JointAccelerationConstraint(np.array([4.0, 8.0])),
            ],
            Path(),
            gridpoints=grid,
            solver_wrapper="seidel",
        )
        _, rate, _ = instance.compute_parameterization(0.0, end_rate)
        return float(np.sum(2.0 * np.diff(grid) / (rate[:-1] + rate[1:])))

    return solve


def convergence(chosen: list[Segment]) -> None:
    """The grid's share of each segment's travel time (see the module docstring)."""
    grids = (500, 1000, 2000, 4000)
    print("| segment | " + " | ".join(f"{m} intervals" for m in grids) + " |")
    print("| --- |" + " ---: |" * len(grids))
    worst = dict.fromkeys(grids, 0.0)
    for segment in chosen:
        c = segment.coefficients

        def total(intervals: int, segment: Segment = segment, c: np.ndarray = c) -> float:
            end_rate = 0.0 if segment.final else None
            return time_optimal(
                "bessel",
                c.size,
                c,
                segment.theta_start,
                segment.theta_end,
                LIMITS,
                end_rate=end_rate,
                intervals=intervals,
            ).total_time

        limit = 2.0 * total(32_000) - total(16_000)
        excess = {m: total(m) / limit - 1.0 for m in grids}
        for m in grids:
            worst[m] = max(worst[m], excess[m])
        print(f"| {segment.name} | " + " | ".join(f"{excess[m]:.1e}" for m in grids) + " |")
    print("| largest | " + " | ".join(f"{worst[m]:.1e}" for m in grids) + " |")


def timed(run: Callable[[], object]) -> float:
    began = time.perf_counter()
    run()
    return time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--intervals", type=int, default=DEFAULT_INTERVALS)
    parser.add_argument("--toppra-repeats", type=int, default=3)
    parser.add_argument("--check", action="store_true")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--convergence", action="store_true")
    args = parser.parse_args()

    if args.convergence:
        convergence(segments(args.cases, args.seed, args.intervals))
        return
    chosen = segments(args.cases, args.seed, args.intervals)
    rows: list[dict[str, Any]] = []
    for segment in chosen:
        schedule = segment.build()  # compiles (or loads) the kernel on the first segment

        def gain(segment: Segment = segment) -> float:
            c = segment.coefficients
            return exponential_gain(
                "bessel", c.size, c, segment.theta_start, segment.theta_end, LIMITS
            )

        optimal, exponential = [], []
        for _ in range(args.repeats):  # interleaved: a change of the machine's load hits both
            optimal.append(timed(segment.build))
            exponential.append(timed(gain))
        solve = toppra_solver(segment, schedule)
        toppra_time = solve()
        toppra_seconds = [timed(solve) for _ in range(args.toppra_repeats)]
        a = gain()
        stop = segment.theta_end if segment.theta_end != 0.0 else math.copysign(1e-4, a)
        rows.append(
            {
                "segment": segment.name,
                "final": segment.final,
                "time_optimal_ms": 1e3 * statistics.median(optimal),
                "exponential_ms": 1e3 * statistics.median(exponential),
                "toppra_ms": 1e3 * statistics.median(toppra_seconds),
                "travel_time_optimal_s": schedule.total_time,
                "travel_time_toppra_s": toppra_time,
                "a": a,
                "travel_time_exponential_s": exponential_time(
                    a, segment.theta_start, math.copysign(abs(stop), segment.theta_start)
                ),
                "knots": schedule.knot_count,
                "table_bytes": int(schedule.table().nbytes),
                "margin": schedule.margin,
            }
        )

    def median(key: str) -> float:
        return statistics.median(row[key] for row in rows)

    optimal_ms, exponential_ms, toppra_ms = (
        median("time_optimal_ms"),
        median("exponential_ms"),
        median("toppra_ms"),
    )
    differences = [row["travel_time_optimal_s"] / row["travel_time_toppra_s"] - 1 for row in rows]
    speedup = statistics.median(
        row["travel_time_exponential_s"] / row["travel_time_optimal_s"] for row in rows
    )
    paper = rows[0]
    print(f"{len(rows)} segments (the paper's example and {len(rows) - 1} planned), ", end="")
    print(f"{rows[0]['knots'] - 1} intervals, {platform.python_version()}, {platform.machine()}")
    print()
    print("| measure | median |")
    print("| --- | ---: |")
    print(f"| time-optimal timing, per segment | {optimal_ms:.3f} ms |")
    print(f"| exponential gain (baseline), per segment | {exponential_ms:.3f} ms |")
    print(f"| ratio time-optimal / exponential | {optimal_ms / exponential_ms:.2f} |")
    print(f"| toppra on the same knots, per segment | {toppra_ms:.1f} ms |")
    print(f"| ratio time-optimal / toppra | {optimal_ms / toppra_ms:.4f} |")
    print(
        f"| travel time / toppra's - 1, median (least, largest) | "
        f"{statistics.median(differences):.1e} ({min(differences):.1e}, {max(differences):.1e}) |"
    )
    print(f"| exponential travel time / time-optimal | {speedup:.1f} |")
    print()
    print(
        f"paper's example: time-optimal {paper['travel_time_optimal_s']:.3f} s to the goal "
        f"at rest; exponential (a = {paper['a']:.5f} 1/s) {paper['travel_time_exponential_s']:.1f}"
        f" s to theta = 1e-4 rad; table {paper['table_bytes']} bytes"
    )
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    if args.check and optimal_ms > TARGET_MS:
        print(f"time-optimal median {optimal_ms:.3f} ms exceeds {TARGET_MS} ms", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
