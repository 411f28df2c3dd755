"""The loop's own cost per sample: the benchmark's run of a controller that commands a constant.

``besselnav.loop.run`` (through ``besselnav.bench.loop.run_case``) takes every sample of the
benchmark: sensors, the controller's call (timed), the plant's limits and arc, the row, the
collision check.  Here the controller returns a constant and reads nothing, so what is timed is
the loop: the wall time of whole runs (2,000 samples each: a straight line at 0.1 m/s for 100 s)
over their samples, the median of ``--repeats`` runs, in

* an empty world (no clearance to compute), and
* the first world of ``random-circles`` at seed 1 (some 60 circles: one clearance per sample,
  and the arcs' collision bound), the line laid where it stays clear of them;

each against a baseline in the same process: the bare per-sample arithmetic of the same run (the
arc and the limits in plain floats, the clearance where there are regions), so that the ratio is
the loop's own share.  Target (issue #23): the loop's overhead per sample with a controller
that returns a constant at most 10 us, median; ``met`` holds the whole time per sample to it
(the overhead above the bare arithmetic, ``loop_overhead_us``, is smaller: the stricter test).

    python benchmarks/bench_loop.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from besselnav.bench.loop import run_case
from besselnav.bench.suites import random_circles
from besselnav.bench.world import Case, Limits, World
from besselnav.loop.sensors import arc

#: Samples per run: 100 s at 20 Hz.
SAMPLES = 2000
TARGET_US = 10.0


class Constant:
    """A controller that reads nothing and commands ``(v, omega)``."""

    name = "constant"
    sensors: tuple[str, ...] = ()
    map_given = False

    def __init__(self, v: float = 0.1, omega: float = 0.0) -> None:
        self.command, self.ending = (v, omega), None

    def reset(self, task: object) -> None:
        self.ending = None

    def compute_command(self, readings: object) -> tuple[float, float]:
        return self.command

    def counters(self) -> dict[str, int]:
        return {}


def cases() -> dict[str, Case]:
    limits = Limits()
    empty = World((), (-1.0, 30.0, -5.0, 5.0))
    start = (0.0, 0.0, 0.0)
    world = random_circles(0, 1, limits).world
    # A line through the circles' world that keeps clear of them (the run must not collide).
    clearance = world.clearance
    for y in np.linspace(world.bounds[2] + 0.5, world.bounds[3] - 0.5, 200):
        line = np.column_stack([np.linspace(0.0, 10.5, 400), np.full(400, y)])
        if float(np.min(clearance(line))) > 0.05:
            break
    else:
        raise RuntimeError("no clear line found in the world")
    far = (1e3, 0.0)  # never reached: the run ends at its time limit
    return {
        "empty": Case("loop", 0, empty, start, far),
        "circles": Case("loop", 1, world, (0.0, float(y), 0.0), (1e3, float(y))),
    }


def loop_steps(case: Case, limits: Limits) -> int:
    """One run through the loop; its samples."""
    record = run_case(Constant(), case, limits)
    assert record.status == "timeout", record.status
    return record.steps


def bare_seconds(case: Case, limits: Limits) -> float:
    """The same run's arithmetic in a plain loop: limits, arc, clearance."""
    motion = limits.motion
    x, y, theta = case.start
    applied = (0.0, 0.0)
    has_regions = bool(case.world.regions)
    began = time.perf_counter()
    for _ in range(SAMPLES):
        v, omega = motion.body((0.1, 0.0), applied, limits.period)
        x, y, theta = arc(x, y, theta, v, omega, limits.period)
        if has_regions:
            case.world.packed.clearance_at(x, y)
        applied = (v, omega)
    return time.perf_counter() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    limits = Limits(time_limit=SAMPLES / 20.0, stuck_time=1e9)
    report: dict[str, dict[str, float]] = {}
    for name, case in cases().items():
        run_case(Constant(), case, limits)  # warm-up (numba's clearance loads on first use)
        loop, bare = [], []
        for _ in range(args.repeats):
            began = time.perf_counter()
            steps = loop_steps(case, limits)
            loop.append((time.perf_counter() - began) / steps)
            bare.append(bare_seconds(case, limits) / SAMPLES)
        per_step, baseline = statistics.median(loop), statistics.median(bare)
        report[name] = {
            "regions": len(case.world.regions),
            "us_per_sample": 1e6 * per_step,
            "bare_us_per_sample": 1e6 * baseline,
            "ratio_to_bare": per_step / baseline,
            "loop_overhead_us": 1e6 * (per_step - baseline),
            "target_us": TARGET_US,
            "met": 1e6 * per_step <= TARGET_US,
        }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
