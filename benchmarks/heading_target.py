"""Issue #14's heading-noise target: the paper's robot with 2 mrad of heading noise, filtered
or not.

Runs ``examples/paper-diffdrive.toml`` (sampled engine, 50 Hz) with heading noise ``--noise``
(rad), for seeds ``0 .. --seeds - 1``, once with ``filter = "none"`` (the paper's controller, which
commands and switches at the reading) and once with ``filter = "kalman"`` (at the estimate,
``--process-noise`` rad per square root of second), the two runs of a seed one after the other.
Prints one JSON object: every seed's final distances, their medians and the ratio, the worst
per-seed ratio filtered / unfiltered, whether the target holds (median at most a fifth, no seed
worse by more than 10 %), and each configuration's median steps per second (the same process,
runs interleaved), with the noise-free run's (``"ideal"``) as the baseline.

Usage::

    python benchmarks/heading_target.py [--noise 0.002] [--process-noise 0] [--seeds 20]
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
from besselnav.core.sensors import HeadingSensor, Sensors
from besselnav.scenario import Scenario

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper-diffdrive.toml"
#: The issue's target: the filtered median at most this fraction of the unfiltered one ...
MEDIAN_RATIO = 0.2
#: ... and no seed's filtered error above this multiple of its unfiltered one.
SEED_RATIO = 1.1


def with_heading(base: Scenario, heading: HeadingSensor, seed: int) -> Scenario:
    sensors = Sensors(base.sensors.distance, heading, base.sensors.position)
    return dataclasses.replace(base, sensors=sensors).replace_settings(seed=seed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--noise", type=float, default=0.002, help="heading noise, rad")
    parser.add_argument("--process-noise", type=float, default=0.0, help="the filter's, rad/s^0.5")
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args(argv)

    base = load_scenario(EXAMPLE)
    sensors = {
        "ideal": HeadingSensor(),
        "none": HeadingSensor(args.noise),
        "kalman": HeadingSensor(args.noise, filter="kalman", process_noise=args.process_noise),
    }
    finals: dict[str, list[float]] = {name: [] for name in sensors}
    speeds: dict[str, list[float]] = {name: [] for name in sensors}
    statuses: dict[str, list[str]] = {name: [] for name in sensors}
    switch_errors: dict[str, list[float]] = {name: [] for name in sensors}
    for seed in range(args.seeds):
        for name, heading in sensors.items():
            scenario = with_heading(base, heading, seed)
            start = time.perf_counter()
            result = simulate(scenario)
            elapsed = time.perf_counter() - start
            finals[name].append(result.final_distance)
            speeds[name].append((result.steps or 0) / elapsed)
            statuses[name].append(result.status)
            # The heading the controller switched at less the true one: the reading's error, or
            # the estimate's (in the row of the switch's sample).
            if result.events:
                t = result.events[0].t
                if result.heading_estimate is None:
                    error = _reading_error(scenario, t)
                else:
                    row = int((result.t == t).nonzero()[0][0])
                    error = float(result.heading_estimate[row] - result.theta[row])
                switch_errors[name].append(error)
    ratios = [f / u for f, u in zip(finals["kalman"], finals["none"], strict=True)]
    median = {name: statistics.median(values) for name, values in finals.items()}
    ideal = {"final_distance_m": finals.pop("ideal")[0], "status": statuses.pop("ideal")[0]}
    switch_errors.pop("ideal")
    report = {
        "scenario": EXAMPLE.name,
        "heading_noise_rad": args.noise,
        "process_noise_rad_per_sqrt_s": args.process_noise,
        "seeds": args.seeds,
        "noise_free": ideal,
        "final_distance_m": finals,
        "status": statuses,
        "heading_error_at_switch_rad": switch_errors,
        "median_final_distance_m": median,
        "median_ratio": median["kalman"] / median["none"],
        "worst_seed_ratio": max(ratios),
        "worst_seed": ratios.index(max(ratios)),
        "target_met": median["kalman"] <= MEDIAN_RATIO * median["none"]
        and max(ratios) <= SEED_RATIO,
        "median_steps_per_second": {
            name: statistics.median(values) for name, values in speeds.items()
        },
    }
    print(json.dumps(report, indent=2))
    return 0


def _reading_error(scenario: Scenario, t: float) -> float:
    """The heading sensor's error at time ``t`` (its noise draw there plus its bias)."""
    from besselnav.core.sensors import HEADING_STREAM, SampleNoise

    heading, settings = scenario.sensors.heading, scenario.settings
    k = round(t * settings.rate)
    draw = float(SampleNoise(settings.seed, HEADING_STREAM).draws(k, 1)[0])
    return heading.bias + heading.noise * draw


if __name__ == "__main__":
    sys.exit(main())
