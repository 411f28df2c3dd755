"""Record, or check, what the per-sample loop's users see: the runs a redesign must not change.

The one-loop redesign (issue #23) may move code but must not change a run.  This script records,
from the code as it stands, the runs of

* ``besselnav paper`` (its three runs),
* the sampled engine on every example file (``examples/*.toml``, engine set to ``sampled``; a
  file the sampled engine refuses is recorded with its refusal), and
* ``besselnav bench random-circles cylinder-course --cases 20 --seed 1`` (the controllers
  registered when it was recorded, :data:`BENCH_CONTROLLERS`), and
* every probe file (``tests/fixtures/loop-probes/*.toml``, run as written): scenarios made to
  reach what the examples do not (position fixes at rates that do not divide the control rate,
  filters with wheel limits and slip, kicks with noisy distance and dropout, re-fits that lose
  precision, controllers at 0.5 to 3 Hz),

and later compares the code as it stands with that record.  Each run is kept as its summary
(every field but the measured compute times) and, for every array of samples, its SHA-256 (the
bits) and 17 samples spread over it (what moved, for the report).  The runs are deterministic, so
a check asks for the same bits; the summary's numbers must be equal to 1e-12 (relative, absolute
below 1).  ``tests/test_loop_fixtures.py`` holds part of the record in CI; this script checks the
whole of it::

    python tools/loop_fixtures.py record tests/fixtures/loop-runs.json   # before a change
    python tools/loop_fixtures.py check tests/fixtures/loop-runs.json    # after it

``record --only PREFIX`` records the runs with keys starting with ``PREFIX`` into the record,
keeping the others (run it with the code before a change on the path to add runs the record
lacks).

A record is the code's own output: it shows that a change kept the runs, not that they are right
(the rest of the suite says that).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from collections.abc import Callable, Iterable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

#: Samples of each array kept in the record as numbers.
KEPT_SAMPLES = 17
#: The bench of the record: suites, cases per suite, seed.
BENCH_SUITES = ("random-circles", "cylinder-course")
BENCH_CASES = 20
BENCH_SEED = 1
#: The controllers of the record (those registered when it was made; later ones are not in it).
BENCH_CONTROLLERS = ("bessel", "bessel-guarded", "bessel-planned", "polar", "polar-cbf", "dwa")
#: Counters that are measured times, not computed: left out of the record.
MEASURED_COUNTERS = ("plan_us_median", "plan_us_max")
#: Relative tolerance of a number that is not bit-for-bit the recorded one.
TOLERANCE = 1e-12


def array_record(values: Any) -> dict[str, Any]:
    """The bits (SHA-256 of the float64 or int64 bytes) and a few samples of an array."""
    array = np.ascontiguousarray(np.asarray(values))
    kind = np.int64 if array.dtype.kind in "iub" else np.float64
    array = array.astype(kind)
    picks = np.unique(np.linspace(0, max(len(array) - 1, 0), KEPT_SAMPLES).round().astype(int))
    samples = [] if array.size == 0 else [_number(v) for v in array[picks].tolist()]
    return {
        "sha256": hashlib.sha256(array.tobytes()).hexdigest(),
        "length": int(array.size),
        "samples": samples,
    }


def _number(value: Any) -> Any:
    """JSON has no inf or nan: they are kept as strings."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def _plain(data: Any) -> Any:
    if isinstance(data, dict):
        return {str(k): _plain(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_plain(v) for v in data]
    if isinstance(data, np.generic):
        return _plain(data.item())
    return _number(data)


SIMULATION_ARRAYS = ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment")


def simulation_record(result: Any) -> dict[str, Any]:
    """A :class:`besselnav.SimulationResult`: its JSON summary and its arrays."""
    summary = result.to_dict()
    planned = summary.get("planned")
    if isinstance(planned, dict):
        # Planning times are measured on the machine.
        planned = {k: v for k, v in planned.items() if "ms" not in k}
        segments = planned.get("segments")
        if isinstance(segments, list):
            planned["segments"] = [{k: v for k, v in s.items() if "ms" not in k} for s in segments]
        summary["planned"] = planned
    record: dict[str, Any] = {"summary": _plain(summary), "status": result.status}
    arrays = {name: array_record(getattr(result, name)) for name in SIMULATION_ARRAYS}
    for optional in ("wheel_left", "wheel_right", "heading_reading", "heading_estimate"):
        values = getattr(result, optional)
        if values is not None:
            arrays[optional] = array_record(values)
    record["arrays"] = arrays
    return record


BENCH_FIELDS = (
    "status",
    "time",
    "path_length",
    "min_clearance",
    "near_share",
    "effort",
    "mean_abs_dv",
    "steps",
    "final_distance",
    "switches",
    "qp_solves",
    "qp_infeasible",
)


def bench_record(record: Any) -> dict[str, Any]:
    """A benchmark run (:class:`besselnav.bench.loop.RunRecord`): metrics, counters, path."""
    data = {name: _number(getattr(record, name)) for name in BENCH_FIELDS}
    data["counters"] = {
        k: v for k, v in sorted(record.counters.items()) if k not in MEASURED_COUNTERS
    }
    data["arrays"] = {
        name: array_record(getattr(record, name)) for name in ("x", "y", "theta", "v", "omega")
    }
    return data


def paper_runs() -> Iterable[tuple[str, Callable[[], dict[str, Any]]]]:
    from besselnav import simulate
    from besselnav.studies.paper import PAPER_RUNS, paper_scenario

    def run(basis: str, engine: str) -> dict[str, Any]:
        return simulation_record(simulate(paper_scenario(basis, engine)))

    for key, _figure, basis, engine, _title in PAPER_RUNS:
        yield f"paper/{key}", partial(run, basis, engine)


def example_runs(examples: Path) -> Iterable[tuple[str, Callable[[], dict[str, Any]]]]:
    from besselnav import load_scenario, simulate

    def run(path: Path) -> dict[str, Any]:
        scenario = load_scenario(path)
        try:
            # The engine and the mode are checked at construction or, since the redesign, by
            # simulate (besselnav.engines.check).
            return simulation_record(simulate(scenario.replace_settings(engine="sampled")))
        except ValueError as error:
            return {"refused": str(error)}

    for path in sorted(examples.glob("*.toml")):
        yield f"sampled/{path.stem}", partial(run, path)


def bench_runs(
    cases: int = BENCH_CASES, controllers: Iterable[str] | None = None
) -> Iterable[tuple[str, Callable[[], dict[str, Any]]]]:
    from besselnav.bench.controllers import make_controller
    from besselnav.bench.loop import run_case
    from besselnav.bench.runner import BenchSettings, build_case, tasks

    names = BENCH_CONTROLLERS if controllers is None else tuple(controllers)
    settings = BenchSettings(BENCH_SUITES, names, cases=cases, seed=BENCH_SEED)
    built: dict[Any, Any] = {}  # each case once, for all its controllers

    def run(task: Any, name: str) -> dict[str, Any]:
        if task not in built:
            built.clear()
            built[task] = build_case(task, settings)
        return bench_record(run_case(make_controller(name), built[task], settings.limits))

    for task in tasks(settings):
        for name in names:
            yield f"bench/{task.suite}/{task.index}/{name}", partial(run, task, name)


def probe_runs(probes: Path) -> Iterable[tuple[str, Callable[[], dict[str, Any]]]]:
    from besselnav import load_scenario, simulate

    def run(path: Path) -> dict[str, Any]:
        return simulation_record(simulate(load_scenario(path)))

    for path in sorted(probes.glob("*.toml")):
        yield f"probe/{path.stem}", partial(run, path)


def all_runs(examples: Path, probes: Path) -> Iterable[tuple[str, Callable[[], dict[str, Any]]]]:
    yield from paper_runs()
    yield from example_runs(examples)
    yield from bench_runs()
    yield from probe_runs(probes)


# -- comparison -----------------------------------------------------------------------------------


def differences(recorded: Any, now: Any, where: str = "") -> list[str]:
    """Where ``now`` differs from ``recorded``: arrays must have the same bits, numbers of the
    summary be within :data:`TOLERANCE` (relative, absolute below 1)."""
    if isinstance(recorded, dict) and isinstance(now, dict):
        if "sha256" in recorded and "sha256" in now:
            if recorded["sha256"] == now["sha256"]:
                return []
            if recorded["length"] != now["length"]:
                return [f"{where}: {now['length']} samples, recorded {recorded['length']}"]
            moved = differences(recorded["samples"], now["samples"], where + "[samples]")
            return [f"{where}: other bits", *moved[:2]]
        out = []
        for key in sorted(set(recorded) | set(now)):
            if key not in now:
                out.append(f"{where}.{key}: missing")
            elif key not in recorded:
                out.append(f"{where}.{key}: not recorded")
            else:
                out += differences(recorded[key], now[key], f"{where}.{key}")
        return out
    if isinstance(recorded, list) and isinstance(now, list):
        if len(recorded) != len(now):
            return [f"{where}: {len(now)} items, recorded {len(recorded)}"]
        out = []
        for index, (a, b) in enumerate(zip(recorded, now, strict=True)):
            out += differences(a, b, f"{where}[{index}]")
        return out
    if isinstance(recorded, bool) or isinstance(now, bool):
        return [] if recorded == now else [f"{where}: {now!r}, recorded {recorded!r}"]
    if isinstance(recorded, int | float) and isinstance(now, int | float):
        if recorded == now or abs(now - recorded) <= TOLERANCE * max(1.0, abs(recorded)):
            return []
        return [f"{where}: {now!r}, recorded {recorded!r}"]
    return [] if recorded == now else [f"{where}: {now!r}, recorded {recorded!r}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("action", choices=("record", "check"))
    parser.add_argument("path", type=Path)
    parser.add_argument("--examples", type=Path, default=Path("examples"))
    parser.add_argument("--probes", type=Path, default=Path("tests/fixtures/loop-probes"))
    parser.add_argument("--only", default="", help="run only the keys starting with this")
    args = parser.parse_args(argv)
    merging = args.action == "record" and args.only and args.path.exists()
    recorded = json.loads(args.path.read_text()) if args.action == "check" or merging else {}
    runs: dict[str, Any] = {}
    failed = 0
    for key, run in all_runs(args.examples, args.probes):
        if not key.startswith(args.only):
            continue
        runs[key] = _plain(run())
        if args.action == "check":
            found = differences(recorded.get(key), runs[key], key)
            if found:
                failed += 1
                print(f"DIFFERS {key}:", *found[:8], sep="\n  ")
            else:
                print(f"same    {key}")
            sys.stdout.flush()
    if args.action == "record":
        if merging:
            runs = {**recorded, **runs}
        args.path.parent.mkdir(parents=True, exist_ok=True)
        # One run a line: a change shows as the lines of the runs it changed.
        lines = (f"{json.dumps(k)}: {json.dumps(v, allow_nan=False)}" for k, v in runs.items())
        args.path.write_text("{\n" + ",\n".join(lines) + "\n}\n")
        print(f"recorded {len(runs)} runs into {args.path}")
        return 0
    print(f"{len(runs) - failed} of {len(runs)} runs as recorded")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
