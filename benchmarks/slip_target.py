"""Issue #14's slip target: 5 % wheel-slip noise on the paper's robot, open loop and re-fit.

Runs ``examples/paper-diffdrive.toml`` (sampled engine, 50 Hz, about 5 million samples) with
wheel slip of standard deviation ``--slip`` per wheel and sample (Gaussian, no bias), for seeds
``0 .. --seeds - 1``: open loop, and with a position sensor (``--noise``, read at
``--reading-rate``) and ``feedback = "refit"`` at ``--sigmas`` times the sensor's noise.  Prints
one JSON object: every seed's final distance for both, their medians, the ratio of the medians
(the target: at most 0.1), and the re-fit counts.

The rule for the re-fit's settings is the kick target's (``benchmarks/kick_target.py``,
docs/hardware.md): a reading once a second, and a tolerance of 8 sigma, at which a noise-only
residual (the difference of two readings' errors, ``sigma sqrt(2)`` per coordinate) exceeds it
with probability ``exp(-8^2 / 4) = 1.1e-7`` per reading: about 0.01 spurious re-fits in the
99,000 readings of a run.

Usage::

    python benchmarks/slip_target.py [--slip 0.05] [--noise 0.01] [--reading-rate 1]
        [--sigmas 8] [--seeds 20] [--no-regions]

``--no-regions`` runs the same without the example's obstacle: the slip alone, no switches.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

from besselnav import load_scenario, simulate
from besselnav.core.disturbances import Disturbances, Slip
from besselnav.core.feedback import Feedback
from besselnav.core.sensors import PositionSensor, Sensors

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper-diffdrive.toml"
TARGET_RATIO = 0.1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--slip", type=float, default=0.05, help="slip noise (std), per wheel")
    parser.add_argument("--noise", type=float, default=0.01, help="position noise, m")
    parser.add_argument("--reading-rate", type=float, default=1.0, help="position sensor, Hz")
    parser.add_argument("--sigmas", type=float, default=8.0, help="refit_tolerance / noise")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--no-regions", action="store_true", help="without the example's obstacle")
    args = parser.parse_args(argv)

    base = load_scenario(EXAMPLE)
    if args.no_regions:
        base = dataclasses.replace(base, regions=())
    slipping = dataclasses.replace(base, disturbances=Disturbances(slip=Slip(noise=args.slip)))
    tolerance = args.sigmas * args.noise
    closed = dataclasses.replace(
        slipping,
        sensors=Sensors(
            base.sensors.distance,
            base.sensors.heading,
            PositionSensor(args.noise, args.reading_rate),
        ),
        feedback=Feedback("refit", tolerance),
    )
    began = time.perf_counter()
    runs: dict[str, list[dict[str, object]]] = {"open_loop": [], "refit": []}
    for seed in range(args.seeds):
        for name, scenario in (("open_loop", slipping), ("refit", closed)):
            result = simulate(scenario.replace_settings(seed=seed))
            runs[name].append(
                {
                    "seed": seed,
                    "status": result.status,
                    "final_distance_m": result.final_distance,
                    "switches": result.switches,
                    "refits": result.refits,
                    "steps": result.steps,
                }
            )
    medians = {
        name: statistics.median(float(str(r["final_distance_m"])) for r in rows)
        for name, rows in runs.items()
    }
    ratio = medians["refit"] / medians["open_loop"]
    report = {
        "scenario": EXAMPLE.name,
        "regions": len(base.regions),
        "rate_hz": base.settings.rate,
        "slip_noise": args.slip,
        "position_noise_m": args.noise,
        "reading_rate_hz": args.reading_rate,
        "refit_tolerance_m": tolerance,
        "open_loop_median_m": medians["open_loop"],
        "refit_median_m": medians["refit"],
        "ratio": ratio,
        "target_ratio": TARGET_RATIO,
        "meets_target": ratio <= TARGET_RATIO,
        "refit_counts": [r["refits"] for r in runs["refit"]],
        "seconds": time.perf_counter() - began,
        "runs": runs,
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
