"""How long the figures take, against what the commands compute: issue #11's drawing targets.

    python benchmarks/bench_figures.py [--repeats 3] [--cases 202000] [--circles 10000] [--json F]
                                       [--only paper|sweep|run]

Three measures, each a median over ``--repeats`` runs and each set against a baseline measured in
this same process (a loaded machine slows both sides alike):

* ``besselnav paper`` in a fresh process, against a fresh process that only imports what the
  command needs (numpy, scipy's special functions, integrators and root finders, and
  matplotlib.pyplot).  Target: at most the imports plus 1 s.  besselnav's byte code is compiled
  first, as ``pip install .`` compiles it (numpy's, scipy's and matplotlib's came with their
  install): an editable checkout run with ``PYTHONDONTWRITEBYTECODE`` set would otherwise compile
  every module of the package from source at every start, some 0.1 to 0.2 s that no installed
  copy pays.
* The figure of a sweep of ``--cases`` random starts over the paper's example
  (``sweep_figure(...).savefig``), against the batch kernel's time for those cases.  Target: the
  figure within the kernel's time.
* The two figures of ``besselnav run`` (trajectory and time series, built and saved) on the
  paper's example with ``--circles`` small circles scattered around its path, against the same
  figures with the paper's one circle.  Target: within 2 s.

Prints a markdown table (the rows of the README's performance table) and, with ``--json``,
writes the numbers.  The sweep's kernel is compiled on its first use after an install (about a
minute, not counted: a small sweep runs first).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: The three measures (module docstring), by name.
MEASURES = ("paper", "sweep", "run")

#: What ``besselnav paper`` imports besides itself: the baseline of the cold-start target.
IMPORTS = "import numpy, scipy.special, scipy.integrate, scipy.optimize, matplotlib.pyplot"


def fresh_process(arguments: list[str]) -> float:
    """Wall time (s) of ``python ARGUMENTS`` in a new process, off-screen backend."""
    environment = {**os.environ, "MPLBACKEND": "Agg"}
    began = time.perf_counter()
    subprocess.run([sys.executable, *arguments], check=True, capture_output=True, env=environment)
    return time.perf_counter() - began


def paper_cold(repeats: int) -> dict[str, float]:
    """``besselnav paper`` and the bare imports, alternated so that both see the same load."""
    import compileall

    import besselnav

    # As an install has it (module docstring); writes only where byte code is missing or stale.
    compileall.compile_dir(Path(besselnav.__file__).parent, quiet=1)
    command, imports = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            command.append(fresh_process(["-m", "besselnav", "paper", "--out", out]))
        imports.append(fresh_process(["-c", IMPORTS]))
    paper_s, imports_s = statistics.median(command), statistics.median(imports)
    return {"paper_s": paper_s, "imports_s": imports_s, "excess_s": paper_s - imports_s}


def median_seconds(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        run()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def sweep_figure_time(cases: int, repeats: int) -> dict[str, float]:
    """The sweep figure of ``cases`` random starts against the kernel's time for them."""
    from besselnav.plots.sweep import sweep_figure
    from besselnav.studies.paper import paper_scenario
    from besselnav.studies.sweep import run_sweep

    scenario = paper_scenario("bessel", "analytic")
    run_sweep(scenario, random=100, seed=1)  # compiles or loads the kernel: not timed
    kernel: list[float] = []
    sweep = None
    for _ in range(max(1, repeats - 1)):
        sweep = run_sweep(scenario, random=cases, seed=0)
        kernel.append(sweep.seconds)
    assert sweep is not None
    with tempfile.TemporaryDirectory() as out:
        path = Path(out) / "sweep.png"
        figure_s = median_seconds(lambda: sweep_figure(sweep).savefig(path), repeats)
    kernel_s = statistics.median(kernel)
    return {
        "cases": cases,
        "kernel_s": kernel_s,
        "figure_s": figure_s,
        "ratio": figure_s / kernel_s,
    }


def scattered_circles(count: int, seed: int = 1) -> tuple[Any, ...]:
    """``count`` circles of 2 to 6 cm scattered over 20 m x 20 m around the paper's example,
    none over its start or goal."""
    from besselnav import Circle

    rng = np.random.default_rng(seed)
    centres = rng.uniform([-9.0, -12.0], [11.0, 8.0], size=(4 * count, 2))
    clear = (np.hypot(*(centres - [1.5, -5.0]).T) > 0.5) & (np.hypot(*centres.T) > 0.5)
    centres = centres[clear][:count]
    radii = rng.uniform(0.02, 0.06, size=count)
    return tuple(
        Circle(float(x), float(y), float(r)) for (x, y), r in zip(centres, radii, strict=True)
    )


def run_figures_time(circles: int, repeats: int) -> dict[str, float]:
    """Trajectory and time-series figures, built and saved, with ``circles`` circles and with
    the paper's one."""
    import dataclasses

    from besselnav import simulate
    from besselnav.plots.trajectory import timeseries_figure, trajectory_figure
    from besselnav.studies.paper import paper_scenario

    one = paper_scenario("bessel", "analytic")
    many = dataclasses.replace(one, regions=one.regions + scattered_circles(circles))
    began = time.perf_counter()
    crowded = simulate(many)
    simulate_s = time.perf_counter() - began
    plain = simulate(one)

    def figures(result: Any, out: Path) -> None:
        trajectory_figure(result).savefig(out / "trajectory.png")
        timeseries_figure(result).savefig(out / "timeseries.png")

    with tempfile.TemporaryDirectory() as out:
        figures(plain, Path(out))  # fonts and caches: not timed
        many_s = median_seconds(lambda: figures(crowded, Path(out)), repeats)
        one_s = median_seconds(lambda: figures(plain, Path(out)), repeats)
    return {
        "circles": circles,
        "simulate_s": simulate_s,
        "figures_s": many_s,
        "figures_one_circle_s": one_s,
        "ratio": many_s / one_s,
    }


def table(results: dict[str, Any]) -> str:
    paper, sweep, run = results["paper"], results["sweep"], results["run"]
    rows = [
        ("measure", "median", "target"),
        ("---", "---", "---"),
        (
            "`besselnav paper`, cold (figures included)",
            f"{paper['paper_s']:.2f} s",
            "<= imports + 1 s",
        ),
        ("its imports alone (numpy, scipy, matplotlib.pyplot)", f"{paper['imports_s']:.2f} s", ""),
        ("`besselnav paper` minus its imports", f"{paper['excess_s']:.2f} s", "<= 1 s"),
        (
            f"sweep figure, {sweep['cases']:,} random starts",
            f"{sweep['figure_s']:.2f} s",
            "<= kernel time",
        ),
        (f"batch kernel, the same {sweep['cases']:,} cases", f"{sweep['kernel_s']:.2f} s", ""),
        ("sweep figure / kernel", f"{sweep['ratio']:.2f} x", "<= 1 x"),
        (
            f"`run` figures, {run['circles']:,} circles",
            f"{run['figures_s']:.2f} s",
            "<= 2 s",
        ),
        ("`run` figures, 1 circle", f"{run['figures_one_circle_s']:.2f} s", ""),
        (f"`run` figures, {run['circles']:,} circles / 1 circle", f"{run['ratio']:.2f} x", ""),
    ]
    return "\n".join("| " + " | ".join(row) + " |" for row in rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cases", type=int, default=202_000)
    parser.add_argument("--circles", type=int, default=10_000)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    parser.add_argument(
        "--only", choices=MEASURES, default=None, help="take one of the three measures only"
    )
    args = parser.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    measures = {
        "paper": lambda: paper_cold(args.repeats),
        "sweep": lambda: sweep_figure_time(args.cases, args.repeats),
        "run": lambda: run_figures_time(args.circles, args.repeats),
    }
    chosen = [args.only] if args.only else list(MEASURES)
    results = {name: measures[name]() for name in chosen}
    print(table(results) if len(results) == len(MEASURES) else json.dumps(results, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
