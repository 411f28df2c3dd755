"""Planning time per segment of ``bessel-planned`` (issue 15's target: median <= 50 ms), against
``dwa``'s time per control step measured in this same process on the same cases.

    python benchmarks/bench_planned.py [--suite random-circles] [--cases 10] [--seed 1]
                                       [--figure PATH --figure-case I] [--example FILE.toml]

Runs ``bessel-planned`` and ``dwa`` on cases ``0 .. cases - 1`` of the suite (the benchmark's
default limits), one process, and prints the medians: planning time per segment (every plan,
the first, which also builds the route, included), dwa's median time per step, and their ratio
(a loaded machine slows both alike).  ``--figure`` draws the planned run of case
``--figure-case`` (:func:`besselnav.plots.planned.planned_run`), or of the scenario file
``--example`` as the benchmark's ``examples`` suite runs it (regions inflated by the robot's
radius, start and goal pose from the file).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from besselnav.bench import suites
from besselnav.bench.controllers import BesselPlanned, make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.world import Limits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="random-circles")
    parser.add_argument("--cases", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--figure", type=Path)
    parser.add_argument("--figure-case", type=int, default=0)
    parser.add_argument("--example", type=Path)
    args = parser.parse_args()
    limits = Limits()
    build = {"random-circles": suites.random_circles, "cylinder-course": suites.cylinder_course}
    if args.example is not None and args.figure is not None:
        from besselnav.plots.planned import planned_run

        case = suites.example_case(args.example, 0, limits)
        planned = BesselPlanned()
        record = run_case(planned, case, limits)
        title = (
            f"bessel-planned, {args.example.name}: {record.status}, path ratio "
            f"{record.path_length / (case.shortest - limits.goal_tolerance):.2f}, "
            f"{len(planned.segments)} segments"
        )
        planned_run(case, record, planned, args.figure, title)
        print(f"wrote {args.figure}")
        return
    cases = [build[args.suite](i, args.seed, limits) for i in range(args.cases)]
    run_case(BesselPlanned(), cases[0], limits)  # compile the kernels first (not counted)
    plans: list[float] = []
    dwa: list[float] = []
    for case in cases:
        planned = BesselPlanned()
        record = run_case(planned, case, limits)
        plans += planned.plan_seconds
        dwa.append(run_case(make_controller("dwa"), case, limits).compute_us_median)
        print(f"case {case.index}: {record.status}, {len(planned.plan_seconds)} plans")
    plan_ms = 1e3 * statistics.median(plans)
    dwa_ms = 1e-3 * statistics.median(dwa)
    print("| measure | median |")
    print("| --- | ---: |")
    print(f"| planning time per segment ({len(plans)} plans) | {plan_ms:.1f} ms |")
    print(f"| dwa, time per control step | {dwa_ms:.2f} ms |")
    print(f"| ratio | {plan_ms / dwa_ms:.1f} |")
    if args.figure is not None:
        from besselnav.plots.planned import planned_run

        case = cases[args.figure_case]
        planned = BesselPlanned()
        record = run_case(planned, case, limits)
        title = (
            f"bessel-planned, {args.suite} case {case.index} (seed {args.seed}): {record.status}, "
            f"path ratio {record.path_length / (case.shortest - limits.goal_tolerance):.2f}, "
            f"{len(planned.segments)} segments"
        )
        planned_run(case, record, planned, args.figure, title)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
