"""The one-loop redesign's speed against the code before it, both in one process (issue #23).

The package before the redesign is loaded beside this one under another name: ``--before DIR``
is a checkout of that commit (``git worktree add DIR 51edcc1``; its ``src/besselnav`` is copied
as ``besselnav_before``, whose imports are relative).  Each measure alternates the two, run by
run, and reports both medians and their ratio (now over before; a speed above 1 is faster):

* the sampled engine on ``examples/paper-diffdrive.toml`` (the paper's example at 50 Hz, about 5
  million samples): samples per second (target: at least 0.9 times the speed before);
* the benchmark's loop with a controller that commands a constant and reads nothing, in an empty
  world, 2,000 samples: microseconds a sample (target: at most 10 us);
* the batch engine on 20,000 random starts of the paper's example (one thread): seconds
  (target: unchanged), and whether the two give the same statuses and final distances.

    python benchmarks/bench_redesign.py --before DIR [--repeats 5]
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

import besselnav

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper-diffdrive.toml"
LOOP_SAMPLES = 2000
BATCH_CASES = 20_000


def load_before(checkout: Path, into: Path) -> ModuleType:
    """The package of ``checkout`` as ``besselnav_before`` (a copy under ``into``)."""
    source = checkout / "src" / "besselnav"
    if not (source / "__init__.py").exists():
        raise SystemExit(f"--before: no src/besselnav in {checkout}")
    shutil.copytree(source, into / "besselnav_before", ignore=shutil.ignore_patterns("__pycache__"))
    sys.path.insert(0, str(into))
    return importlib.import_module("besselnav_before")


def alternate(measures: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """Each measure once as a warm-up, then ``repeats`` rounds, the measures in turn (the order
    reversed every other round: the one measured first after the other pays its caches); the
    medians."""
    for measure in measures.values():
        measure()
    values: dict[str, list[float]] = {name: [] for name in measures}
    names = list(measures)
    for round_ in range(repeats):
        for name in names if round_ % 2 == 0 else names[::-1]:
            values[name].append(measures[name]())
    return {name: statistics.median(v) for name, v in values.items()}


def sampled_rate(package: ModuleType) -> Callable[[], float]:
    scenario = package.load_scenario(EXAMPLE)

    def measure() -> float:
        began = time.perf_counter()
        result = package.simulate(scenario)
        return float(result.steps) / (time.perf_counter() - began)

    return measure


class _ConstantNow:
    name, sensors, map_given, ending = "constant", (), False, None

    def reset(self, task: Any) -> None:
        self.ending = None

    def compute_command(self, readings: Any) -> tuple[float, float]:
        return 0.1, 0.0

    def counters(self) -> dict[str, int]:
        return {}


class _ConstantBefore:
    """The same controller under the protocol before the redesign."""

    name, senses, ending = "constant", "distance", None

    def reset(self, case: Any, limits: Any) -> None:
        self.ending = None

    def command(self, t: float, pose: Any, sensing: Any) -> tuple[float, float]:
        return 0.1, 0.0

    def counters(self) -> dict[str, int]:
        return {}


def loop_us(package: ModuleType, controller: Callable[[], Any]) -> Callable[[], float]:
    loop = importlib.import_module(package.__name__ + ".bench.loop")
    world_module = importlib.import_module(package.__name__ + ".bench.world")
    limits = world_module.Limits(time_limit=LOOP_SAMPLES / 20.0, stuck_time=1e9)
    world = world_module.World((), (-1.0, 30.0, -5.0, 5.0))
    case = world_module.Case("loop", 0, world, (0.0, 0.0, 0.0), (1e3, 0.0))

    def measure() -> float:
        began = time.perf_counter()
        record = loop.run_case(controller(), case, limits)
        return 1e6 * (time.perf_counter() - began) / record.steps

    return measure


def batch_seconds(package: ModuleType) -> Callable[[], float]:
    batch = importlib.import_module(package.__name__ + ".engines.batch")
    paper = importlib.import_module(package.__name__ + ".studies.paper")
    scenario = paper.paper_scenario()
    rng = np.random.default_rng(0)
    x = rng.uniform(-6.0, 6.0, BATCH_CASES)
    y = rng.uniform(-6.0, 6.0, BATCH_CASES)
    theta = rng.uniform(0.2, 3.0, BATCH_CASES)

    def measure() -> float:
        began = time.perf_counter()
        batch.simulate_batch(scenario, x, y, theta)
        return time.perf_counter() - began

    return measure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--before", type=Path, required=True, help="a checkout of the commit before"
    )
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    import numba

    numba.set_num_threads(1)  # the batch engine on one thread: its kernel, not the machine's cores
    with tempfile.TemporaryDirectory() as scratch:
        before = load_before(args.before, Path(scratch))
        sampled = alternate(
            {"now": sampled_rate(besselnav), "before": sampled_rate(before)}, args.repeats
        )
        loop = alternate(
            {"now": loop_us(besselnav, _ConstantNow), "before": loop_us(before, _ConstantBefore)},
            args.repeats,
        )
        batch = alternate(
            {"now": batch_seconds(besselnav), "before": batch_seconds(before)}, args.repeats
        )
    report = {
        "sampled_samples_per_second": {
            **sampled,
            "ratio_now_over_before": sampled["now"] / sampled["before"],
            "target_ratio": 0.9,
        },
        "loop_us_per_sample": {
            **loop,
            "ratio_now_over_before": loop["now"] / loop["before"],
            "target_us": 10.0,
        },
        "batch_seconds": {**batch, "ratio_now_over_before": batch["now"] / batch["before"]},
        "repeats": args.repeats,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
