"""Issue #14's kick target: a 0.1 m kick at mid-run on the paper's robot, open loop and re-fit.

Runs ``examples/paper-diffdrive.toml`` (sampled engine, 50 Hz) undisturbed, with a 0.1 m kick
(along the goal's x axis) at half the undisturbed run's time, and with the kick, a position
sensor (``--noise``, read at ``--reading-rate``) and ``feedback = "refit"`` at ``--tolerance``,
for seeds ``0 .. --seeds - 1``.  Prints one JSON object: the open-loop final distances and, for
the re-fit, every seed's final distance and re-fit count, their median and maximum.

Usage::

    python benchmarks/kick_target.py [--tolerance 0.08] [--reading-rate 1] [--noise 0.01]
        [--seeds 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
from pathlib import Path

from besselnav import load_scenario, simulate
from besselnav.core.disturbances import Disturbances, Kick
from besselnav.core.feedback import Feedback
from besselnav.core.sensors import PositionSensor, Sensors

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper-diffdrive.toml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tolerance", type=float, default=0.08, help="refit_tolerance, m")
    parser.add_argument("--reading-rate", type=float, default=1.0, help="position sensor, Hz")
    parser.add_argument("--noise", type=float, default=0.01, help="position noise, m")
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args(argv)

    base = load_scenario(EXAMPLE)
    free = simulate(base)
    kick = Kick(0.5 * free.final_t, 0.1)
    kicked = dataclasses.replace(base, disturbances=Disturbances(kicks=[kick]))
    open_loop = simulate(kicked)
    sensor = PositionSensor(args.noise, args.reading_rate)
    closed = dataclasses.replace(
        kicked,
        sensors=Sensors(base.sensors.distance, base.sensors.heading, sensor),
        feedback=Feedback("refit", args.tolerance),
    )
    finals, refits = [], []
    for seed in range(args.seeds):
        result = simulate(closed.replace_settings(seed=seed))
        finals.append(result.final_distance)
        refits.append(result.refits)
    report = {
        "scenario": EXAMPLE.name,
        "kick": kick.to_dict(),
        "open_loop_final_distance_undisturbed_m": free.final_distance,
        "open_loop_final_distance_kicked_m": open_loop.final_distance,
        "refit_tolerance_m": args.tolerance,
        "reading_rate_hz": args.reading_rate,
        "position_noise_m": args.noise,
        "refit_final_distance_m": finals,
        "refits": refits,
        "refit_median_m": statistics.median(finals),
        "refit_max_m": max(finals),
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
