"""Speed of the sampled engine: controller steps per second on the paper's example.

Runs ``examples/paper-diffdrive.toml`` with the sampled engine (50 Hz by default: about 5 million
controller steps for the paper's 99,000 s) several times and reports the median rate in steps per
second, against a baseline measured in the same process: a plain per-step Python loop of the same
model (measured heading, ``u1 = H(theta) C`` from scipy's Bessel functions, the region's clearance,
the wheel limits, one exact arc per step), run over the first ``--baseline-steps`` samples.  The
baseline's end state is checked against the engine's at the same sample, so the two compute the
same thing.

Usage::

    python benchmarks/bench_sampled.py [--rate 50] [--repeats 5] [--baseline-steps 20000] [--check]

``--check`` exits with status 1 when the median is below the target of 2 million steps per
second.  The result is printed as one JSON object.

``--closed-loop`` adds the cases of issue #14 (``closed_loop`` in the report), each the median of
``--repeats`` runs of the paper's example, with its ratio to the undisturbed run's median measured
above in the same process: a position sensor (1 mm noise) read at every sample with feedback
"none" and with the feedback re-fit (tolerance 5 cm) that never triggers, the same read at 1 Hz,
the re-fit at 1 Hz with a 0.1 m kick at mid-run (one re-fit); 5 % wheel slip noise (every sample a
step, by the compiled loop of ``engines/stepwise.py``), alone, with a reading at every sample and
a re-fit that never triggers (tolerance 1 km: the prediction at every sample), with a 1 cm
position sensor at 1 Hz and the re-fit at 8 cm (the slip target's setting, re-fits triggered), and
with a 2 mrad heading sensor and its Kalman filter (``process_noise = 1e-3``).  For that last case
it also measures the first ``--baseline-steps`` samples taken by the compiled loop and by the
Python steps alone (``SampledRun.compiled = False``, as every filtered slip run was before the
loop ran the filter), interleaved, their ratio as ``compiled_over_python_steps``.
The compiled loop is compiled (or loaded from numba's cache) by a short run first.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import besselnav
from besselnav import Scenario, load_scenario, simulate
from besselnav.core.controller import BesselController
from besselnav.core.disturbances import Disturbances, Kick, Slip
from besselnav.core.feedback import Feedback
from besselnav.core.sensors import HeadingSensor, PositionSensor, Sensors
from besselnav.engines.hybrid import LocalProblem

TARGET = 2_000_000.0
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper-diffdrive.toml"


def baseline_loop(scenario: Scenario, steps: int) -> tuple[float, float, float]:
    """A plain per-step loop of the sampled model over ``steps`` samples (ideal sensors, no
    contact within them); returns the goal-frame state ``(x, y, theta)`` reached."""
    problem = LocalProblem.from_scenario(scenario)
    controller, drive = scenario.controller, scenario.drive
    period = 1.0 / scenario.settings.rate
    x, y = (float(c) for c in problem.start_position)
    theta = problem.start_theta
    coefficients = controller.fit(x, y, theta)
    wheels = (0.0, 0.0)
    for _ in range(steps):
        if float(problem.clearance(np.array([x, y]))) <= 0.0:
            raise RuntimeError("baseline: a contact within the measured steps; use fewer steps")
        u1, omega = controller.command(theta, coefficients)  # eq. (3)
        if drive is not None:
            # The drive's own limits (DifferentialDrive.saturation_scale, which this loop called,
            # no longer exists: deliver is the one method the engine applies a drive through).
            wheels, (u1, omega), _ = drive.deliver(u1, omega, wheels, period)
        half = 0.5 * omega * period
        chord = u1 * period * (math.sin(half) / half if half else 1.0)
        x += chord * math.cos(theta + half)
        y += chord * math.sin(theta + half)
        theta += omega * period
    return x, y, theta


def _median_rate(scenario: Scenario, repeats: int, open_loop: float) -> dict[str, float]:
    rates, refits = [], 0
    for _ in range(repeats):
        began = time.perf_counter()
        result = simulate(scenario)
        rates.append(int(result.steps or 0) / (time.perf_counter() - began))
        refits = result.refits
    median = statistics.median(rates)
    return {
        "median_steps_per_second": median,
        "ratio_to_open_loop": median / open_loop,
        "steps": int(result.steps or 0),
        "refits": refits,
    }


def _first_samples_rates(scenario: Scenario, steps: int, repeats: int) -> dict[str, float]:
    """Steps per second over a run's first ``steps`` samples (cut there by its time limit), by
    the compiled loop and by the Python steps alone, interleaved; the medians."""
    from besselnav.engines import sampled

    rates: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(repeats):
        for compiled in (True, False):
            run = sampled.SampledRun(scenario, None)
            run.step_limit, run.compiled = min(run.step_limit, steps), compiled
            began = time.perf_counter()
            taken = int(run.run().steps or 0)
            rates[compiled].append(taken / (time.perf_counter() - began))
    fast, slow = statistics.median(rates[True]), statistics.median(rates[False])
    return {
        "first_samples": steps,
        "compiled_steps_per_second": fast,
        "python_steps_per_second": slow,
        "compiled_over_python_steps": fast / slow,
    }


def closed_loop_cases(
    scenario: Scenario, repeats: int, open_loop: float, first_samples: int
) -> dict[str, dict[str, float]]:
    """Steps per second with issue #14's disturbances, position sensor and re-fit, and their
    ratio to ``open_loop`` (the undisturbed run's median, steps per second)."""

    def sensed(
        base: Scenario, rate: float | None, feedback: str = "refit", tolerance: float = 0.05,
        noise: float = 1e-3,
    ) -> Scenario:  # fmt: skip
        sensors = Sensors(base.sensors.distance, base.sensors.heading, PositionSensor(noise, rate))
        return dataclasses.replace(base, sensors=sensors, feedback=Feedback(feedback, tolerance))

    middle = 0.5 * simulate(scenario).final_t
    kicked = dataclasses.replace(scenario, disturbances=Disturbances(kicks=[Kick(middle, 0.1)]))
    slipping = dataclasses.replace(scenario, disturbances=Disturbances(slip=Slip(noise=0.05)))
    heading = HeadingSensor(2e-3, filter="kalman", process_noise=1e-3)
    filtered = dataclasses.replace(
        slipping, sensors=dataclasses.replace(slipping.sensors, heading=heading)
    )
    # The compiled loop: compiled, or loaded from numba's cache, outside the measurements.
    fast = dataclasses.replace(slipping, controller=BesselController(a=-0.1, beta=-5.0, terms=3))
    simulate(sensed(fast, None, tolerance=1e3))
    cases = {
        "position_every_sample_feedback_none": sensed(scenario, None, "none"),
        "refit_no_trigger_every_sample": sensed(scenario, None),
        "refit_no_trigger_1hz": sensed(scenario, 1.0),
        "refit_kick_mid_run_1hz": sensed(kicked, 1.0),
        "slip_5pct": slipping,
        "slip_5pct_refit_no_trigger_every_sample": sensed(slipping, None, tolerance=1e3),
        "slip_5pct_refit_1hz_8cm": sensed(slipping, 1.0, tolerance=0.08, noise=0.01),
        "slip_5pct_kalman": filtered,
    }
    report = {name: _median_rate(case, repeats, open_loop) for name, case in cases.items()}
    report["slip_5pct_kalman"] |= _first_samples_rates(filtered, first_samples, repeats)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=EXAMPLE)
    parser.add_argument("--rate", type=float, default=50.0, help="controller rate, Hz")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline-steps", type=int, default=20_000)
    parser.add_argument("--check", action="store_true", help="exit 1 below the target")
    parser.add_argument("--closed-loop", action="store_true", help="add issue #14's cases")
    args = parser.parse_args(argv)

    scenario = load_scenario(args.scenario).replace_settings(engine="sampled", rate=args.rate)
    rates, seconds = [], []
    steps = 0
    for _ in range(args.repeats):
        began = time.perf_counter()
        result = simulate(scenario)
        elapsed = time.perf_counter() - began
        steps = int(result.steps or 0)
        seconds.append(elapsed)
        rates.append(steps / elapsed)

    began = time.perf_counter()
    end = baseline_loop(scenario, args.baseline_steps)
    baseline = args.baseline_steps / (time.perf_counter() - began)

    # The same model: the engine's state at the baseline's last sample, from a run cut there.
    short = scenario.replace_settings(samples=2)
    from besselnav.engines import sampled

    run = sampled.SampledRun(short, None)
    while run.loop.k < args.baseline_steps:
        _, reason = run.stretches.chunk(args.baseline_steps - run.loop.k)
        if reason is not None and run.loop.k < args.baseline_steps:
            run.loop.step()
    difference = math.hypot(run.plant.x - end[0], run.plant.y - end[1])

    median = statistics.median(rates)
    report = {
        "besselnav": besselnav.__version__,
        "scenario": str(args.scenario),
        "rate_hz": args.rate,
        "steps_per_run": steps,
        "repeats": args.repeats,
        "seconds": seconds,
        "median_steps_per_second": median,
        "baseline_steps_per_second": baseline,
        "ratio": median / baseline,
        "baseline_steps": args.baseline_steps,
        "baseline_position_difference_m": difference,
        "target_steps_per_second": TARGET,
        "meets_target": median >= TARGET,
    }
    if args.closed_loop:
        report["closed_loop"] = closed_loop_cases(
            scenario, args.repeats, median, args.baseline_steps
        )
    print(json.dumps(report, indent=2))
    if difference > 1e-9:
        print("bench_sampled: the baseline and the engine disagree", file=sys.stderr)
        return 1
    return 1 if args.check and median < TARGET else 0


if __name__ == "__main__":
    sys.exit(main())
