"""The examples under each avoidance mode, as the table of ``docs/avoidance.md`` ("In the engines").

Usage (from the repository root)::

    python tools/avoidance_table.py [--engines analytic,ode]

One run per example, mode and engine: status, switches, final distance (m), path length (m) and
lowest clearance (m); for ``planned`` also the segments planned and the median and largest
planning time per segment (ms; the first plan of a process loads the planner's compiled kernel
and builds the route).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import besselnav as bn
from besselnav.io.scenario_file import load_scenario

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ("zeno-trap", "two-circles", "planned-clutter")
MODES = ("paper", "guarded", "planned")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engines", default="analytic,ode")
    args = parser.parse_args()
    print(
        "| example | engine | mode | status | switches | final distance [m] | path [m] "
        "| lowest clearance [m] | segments | planning per segment, median / largest [ms] |"
    )
    print("| --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in EXAMPLES:
        scenario = load_scenario(ROOT / "examples" / f"{name}.toml")
        for engine in args.engines.split(","):
            for mode in MODES:
                run = dataclasses.replace(scenario, avoidance=mode).replace_settings(engine=engine)
                result = bn.simulate(run)
                planned = result.planned
                plans = "" if planned is None else str(len(planned["segments"]))
                ms = None if planned is None else planned["planning_ms"]
                times = "" if ms is None else f"{ms['median']:.1f} / {ms['max']:.0f}"
                print(
                    f"| `{name}` | {engine} | `{mode}` | `{result.status}` | {result.switches} "
                    f"| {result.final_distance:.2g} | {result.path_length:.3f} "
                    f"| {result.min_clearance:.3g} | {plans} | {times} |"
                )


if __name__ == "__main__":
    main()
