"""The physics plant's speed: how much faster than real time one robot runs on one core.

For each robot of :data:`besselnav.physics.ROBOTS`, a run of ``--samples`` control samples at
20 Hz (the benchmark's rate) through the plant's ``actuate`` and ``move``, at the physics step its
MJCF file states (the Jackal's 2 ms, the Burger's 1 ms), with the first world of
``random-circles`` at seed 1 in the model (its circles as cylinders, the contacts watched at every
step), the robot driving circles of 1 m radius beside it (``v = 0.5 m/s``, ``omega = 0.5 rad/s``
and a weave, ``+ 0.3 sin(t)``, from ``(-3, 5)``, 2 m clear of the world: a benchmark run ends at
its first contact, so the runs timed here touch nothing); timed as the
process's CPU time (MuJoCo steps on one thread; a loaded machine's waiting is left out), the
median of ``--repeats`` runs.  The real-time factor is the simulated time over that CPU time.

Baselines in the same process: ``mj_step`` alone on the same model for the same number of
physics steps (what MuJoCo costs; the ratio is the plant's own share: the command, the contact
watch, the pose), and the kinematic plant's same run (the exact arc).

Target (issue #27): one robot at least 20 times faster than real time at 20 Hz control with the
stated physics step, median.  ``met`` holds each robot to it.

    python benchmarks/bench_mujoco.py [--samples 400] [--repeats 7]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import mujoco

from besselnav.bench.suites import random_circles
from besselnav.bench.world import Limits
from besselnav.loop import KinematicPlant, MotionLimits
from besselnav.physics import ROBOTS
from besselnav.physics.plant import MujocoPlant

RATE = 20.0
TARGET_REAL_TIME_FACTOR = 20.0


def _commands(samples: int) -> list[tuple[float, float]]:
    period = 1.0 / RATE
    return [(0.5, 0.5 + 0.3 * math.sin(k * period)) for k in range(samples)]


def _cpu_median(run: object, repeats: int) -> float:
    """Median CPU time (s) of one call of ``run`` over ``repeats`` (after one to warm up)."""
    run()  # type: ignore[operator]
    times = []
    for _ in range(repeats):
        began = time.process_time()
        run()  # type: ignore[operator]
        times.append(time.process_time() - began)
    return statistics.median(times)


def measure(samples: int, repeats: int) -> dict[str, object]:
    limits = Limits()
    case = random_circles(0, 1, limits)
    start = (-3.0, 5.0, 0.0)
    period = 1.0 / RATE
    commands = _commands(samples)
    results: dict[str, object] = {"samples": samples, "rate_hz": RATE, "repeats": repeats}

    def drive(plant: KinematicPlant | MujocoPlant) -> None:
        plant.reset(start)  # type: ignore[arg-type]
        for k, command in enumerate(commands):
            plant.move(plant.actuate(k, command, period), period)

    kinematic = KinematicPlant(MotionLimits())
    kinematic_s = _cpu_median(lambda: drive(kinematic), repeats)
    robots = {}
    for name in ROBOTS:
        plant = MujocoPlant(MotionLimits(), name, case.world.regions, inflation=limits.robot_radius)
        steps = samples * plant.steps(period)
        model, data = plant.model, plant.data

        def bare(model: object = model, data: object = data, steps: int = steps) -> None:
            mujoco.mj_resetData(model, data)
            mujoco.mj_step(model, data, nstep=steps)

        plant_s = _cpu_median(lambda plant=plant: drive(plant), repeats)
        bare_s = _cpu_median(bare, repeats)
        simulated = samples * period
        factor = simulated / plant_s
        robots[name] = {
            "timestep_s": plant.timestep,
            "physics_steps": steps,
            "obstacle_geoms": int(sum(plant._owner >= 0)),
            "cpu_s_median": plant_s,
            "real_time_factor": factor,
            "us_per_sample": plant_s / samples * 1e6,
            "mj_step_only_cpu_s": bare_s,
            "plant_over_mj_step": plant_s / bare_s,
            "over_kinematic": plant_s / kinematic_s,
            "met": factor >= TARGET_REAL_TIME_FACTOR,
            "contact": plant.contact.to_dict() if plant.contact else None,
        }
    results["kinematic_cpu_s_median"] = kinematic_s
    results["robots"] = robots
    results["target_real_time_factor"] = TARGET_REAL_TIME_FACTOR
    results["met"] = all(r["met"] for r in robots.values())
    results["mujoco"] = mujoco.__version__
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    results = measure(args.samples, args.repeats)
    print(json.dumps(results, indent=2))
    for name, robot in results["robots"].items():  # type: ignore[attr-defined]
        print(
            f"{name}: {robot['real_time_factor']:.1f}x real time at {RATE:g} Hz control "
            f"({robot['timestep_s'] * 1e3:g} ms physics step), "
            f"{robot['us_per_sample']:.0f} us per sample (median CPU), "
            f"{robot['plant_over_mj_step']:.2f}x mj_step alone"
        )


if __name__ == "__main__":
    main()
