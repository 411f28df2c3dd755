"""Time per control step of ``mppi`` at nav2's batch size and horizon (issue 26's target: median
<= 20 ms on one core), against ``dwa``'s time per step measured in this same process on the same
cases.

    python benchmarks/bench_mppi.py [--controller mppi] [--suite random-circles] [--cases 4]
                                    [--seed 1]

Runs the controller (nav2_bringup's batch of 2000 sequences of 56 steps, one iteration) and
``dwa`` through the benchmark's loop on cases ``0 .. cases - 1`` of the suite under the default
limits, in one process pinned to one core with one BLAS thread, timing every call to the
controller (``time.perf_counter_ns``, as the loop does), and prints the medians over every step
of every case and their ratio (a loaded machine slows both alike).  The compiled kernels are
built and loaded before the timed runs.
"""

from __future__ import annotations

import os

# One core: numpy's BLAS (the update's matrix products) would otherwise use every core.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

from besselnav.bench import suites  # noqa: E402
from besselnav.bench.controllers import make_controller  # noqa: E402
from besselnav.bench.loop import run_case  # noqa: E402
from besselnav.bench.world import Limits  # noqa: E402


class Timed:
    """A controller whose every call is timed (ns), as the loop times it."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.name, self.sensors, self.map_given = inner.name, inner.sensors, inner.map_given
        self.calls: list[int] = []

    @property
    def ending(self) -> str | None:
        return self.inner.ending  # type: ignore[no-any-return]

    def reset(self, task: Any) -> None:
        self.inner.reset(task)

    def compute_command(self, readings: Any) -> tuple[float, float]:
        started = time.perf_counter_ns()
        out = self.inner.compute_command(readings)
        self.calls.append(time.perf_counter_ns() - started)
        return out  # type: ignore[no-any-return]

    def counters(self) -> dict[str, int]:
        return self.inner.counters()  # type: ignore[no-any-return]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="mppi", choices=("mppi", "mppi-planned"))
    parser.add_argument("--suite", default="random-circles")
    parser.add_argument("--cases", type=int, default=4)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    limits = Limits()
    build = {"random-circles": suites.random_circles, "cylinder-course": suites.cylinder_course}
    cases = [build[args.suite](i, args.seed, limits) for i in range(args.cases)]
    warm = Limits(time_limit=0.5)
    run_case(make_controller(args.controller), cases[0], warm)  # compile, load (not counted)
    run_case(make_controller("dwa"), cases[0], warm)
    mppi: list[int] = []
    dwa: list[int] = []
    for case in cases:
        timed = Timed(make_controller(args.controller))
        record = run_case(timed, case, limits)
        mppi += timed.calls
        baseline = Timed(make_controller("dwa"))
        run_case(baseline, case, limits)
        dwa += baseline.calls
        print(f"case {case.index}: {record.status}, {len(timed.calls)} steps")
    settings = timed.inner.settings
    mppi_ms = 1e-6 * statistics.median(mppi)
    dwa_ms = 1e-6 * statistics.median(dwa)
    print(
        f"{args.controller}: batch {settings.batch_size}, {settings.time_steps} steps, "
        f"{settings.iteration_count} iteration(s); {args.suite}, {args.cases} cases, seed "
        f"{args.seed}; one core (pid {os.getpid()})"
    )
    print("| measure | median |")
    print("| --- | ---: |")
    print(f"| {args.controller}, time per control step ({len(mppi)} steps) | {mppi_ms:.2f} ms |")
    print(f"| dwa, time per control step ({len(dwa)} steps) | {dwa_ms:.2f} ms |")
    print(f"| ratio | {mppi_ms / dwa_ms:.1f} |")


if __name__ == "__main__":
    main()
