"""The commands that compute and write files: ``paper``, ``run``, ``compare``, ``sweep``,
``study-rate`` and ``study-disturbance``.

Each handler checks its output directory before it computes (:func:`output_directory`), shows its
stages on :class:`~.progress.Progress`, and stages every file before any is renamed into place.
The studies and the figure modules are imported inside the handlers: matplotlib loads only when a
figure is drawn, and a command pays only for what it runs.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._moved import moved
from ..engines import simulate
from ..io.output import output_directory
from ..io.scenario_file import load_scenario
from ..result import SimulationResult
from ..scenario import Scenario, goal_warnings
from ..studies.paper import OBSTACLE_NOTE, PAPER_RUNS, paper_scenario
from .figures import SideBySide, figure_writer, write_figures
from .progress import Progress
from .record import bag_file

#: The formats ``--format`` writes the figures in.
FIGURE_FORMATS = ("png", "svg", "pdf")
#: Under every table or line that prints a status: where the statuses are explained.
STATUSES_POINTER = "statuses: docs/statuses.md"


def _table(rows: list[tuple[str, SimulationResult, float]]) -> str:
    header = (
        "run",
        "basis",
        "engine",
        "status",
        "switches",
        "final dist [m]",
        "min clearance [m]",
        "path [m]",
        "time [s]",
    )
    lines = [header] + [
        (
            name,
            r.basis,
            r.engine,
            r.status,
            str(r.switches),
            f"{r.final_distance:.3e}",
            f"{r.min_clearance:.3e}",
            f"{r.path_length:.4f}",
            f"{seconds:.3f}",
        )
        for name, r, seconds in rows
    ]
    widths = [max(len(line[k]) for line in lines) for k in range(len(header))]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)) for line in lines
    )


def warn_of_the_goal(path: Path, scenario: Scenario) -> None:
    """The goal's warnings (inside a region, or within reach of one), on stderr before the run,
    as ``check`` prints them."""
    for warning in goal_warnings(scenario):
        print(f"besselnav: warning: {path}: {warning}", file=sys.stderr)


def _timed(scenario: Scenario, bar: Callable[[float], None]) -> tuple[SimulationResult, float]:
    began = time.perf_counter()
    result = simulate(scenario, progress=bar)
    return result, time.perf_counter() - began


def _out(args: argparse.Namespace, default: str) -> Path:
    return args.out if args.out is not None else Path(default)


def run_paper(args: argparse.Namespace) -> int:
    """``besselnav paper``: the paper's example three times (Figs. 4 and 5, and the polynomial
    basis), its figures and ``summary.json``.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    progress = Progress.from_args(args)
    with output_directory(_out(args, "paper-output"), "paper", args.force) as outputs:
        from ..plots import trajectory as plotting  # matplotlib: before the children fork

        rows = []
        # Each run's figure is drawn by a forked child while the next run is computed; the last
        # one by the command itself, while its children finish.  A bar per run, closed before
        # the fork: a bar's clock is a thread, and no thread may run when the process forks.
        with SideBySide(outputs, progress) as figures:
            for number, (key, figure_name, basis, engine, title) in enumerate(PAPER_RUNS):
                with progress.bar(f"simulating {key}") as bar:
                    rows.append((key, *_timed(paper_scenario(basis, engine), bar)))
                    bar(1.0)
                figure = (
                    f"{figure_name}.png",
                    figure_writer(
                        partial(plotting.run_figure, rows[-1][1], title, note=OBSTACLE_NOTE)
                    ),
                )
                if number < len(PAPER_RUNS) - 1:
                    figures.fork(*figure)
            figures.finish(*figure)
        outputs.add_json("summary.json", {key: result.to_dict() for key, result, _ in rows})
    print(_table(rows))
    print(STATUSES_POINTER)
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def run_compare(args: argparse.Namespace) -> int:
    """``besselnav compare``: the three controllers over start headings, ``compare.md``,
    ``compare.json`` and ``compare.png``.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from ..studies.comparison import compare_controllers, comparison_table

    progress = Progress.from_args(args)
    with output_directory(_out(args, "compare-output"), "compare", args.force) as outputs:
        with progress.bar("comparing controllers") as bar:
            result = compare_controllers(progress=bar)

        from ..plots.comparison import comparison_figure  # matplotlib only for figures

        table = comparison_table(result, markdown=True)
        outputs.add_json("compare.json", result.to_dict())
        outputs.add_text("compare.md", table + "\n")
        write_figures(outputs, progress, [("compare.png", partial(comparison_figure, result))])
    print(comparison_table(result, markdown=False))
    print(f"* precision_lost; {STATUSES_POINTER}")
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def run_scenario(args: argparse.Namespace) -> int:
    """``besselnav run``: one run of a scenario file, its summary, trajectory, figures and, with
    ``--animate``, the GIF.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    scenario = load_scenario(args.scenario)
    warn_of_the_goal(args.scenario, scenario)
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-run")
    # The bag (--record) is checked now and renamed into place after the directory's files.
    with bag_file(args.record) as bag, output_directory(out, "run", args.force) as outputs:
        if scenario.settings.engine == "sampled" and scenario.disturbances.slip.active:
            from ..engines.stepwise import kernel_cached  # numba loads only for this loop

            if kernel_cached() is False:
                progress.note(COMPILING_STEPWISE)
        with progress.bar(f"{scenario.settings.engine} run") as bar:
            result, seconds = _timed(scenario, bar)

        from ..plots import (
            trajectory as plotting,  # matplotlib loads only when figures are asked for
        )

        outputs.add_json("summary.json", {**result.to_dict(), "scenario": scenario.to_dict()})
        outputs.add_csv("trajectory.csv", result)
        write_figures(
            outputs,
            progress,
            [
                (f"trajectory.{args.format}", partial(plotting.trajectory_figure, result)),
                (f"timeseries.{args.format}", partial(plotting.timeseries_figure, result)),
            ],
        )
        if args.animate:
            from ..plots.animation import write_gif

            with progress.bar("animation") as bar:
                outputs.add("trajectory.gif", partial(write_gif, result, progress=bar))
        if bag is not None:
            from ..ros import from_simulation

            with progress.bar("ROS 2 bag") as bar:
                bag.write(from_simulation(result))
                bar(1.0)
    print(_table([(scenario.name, result, seconds)]))
    print(STATUSES_POINTER)
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


def run_sweep_command(args: argparse.Namespace) -> int:
    """``besselnav sweep``: a scenario from a grid or a random set of start poses, by the batch
    engine; ``sweep.json``, ``sweep.npz`` and ``sweep.png``.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from ..studies import sweep as sweeps

    scenario = load_scenario(args.scenario)
    warn_of_the_goal(args.scenario, scenario)
    grid = tuple(args.grid) if args.grid is not None else None
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-sweep")
    with output_directory(out, "sweep", args.force) as outputs:
        starts = sweeps.sweep_starts(  # bad counts refused before a minute of compiling
            scenario, grid=grid, theta=args.theta, random=args.random, seed=args.seed
        )
        # A stage of its own, with its time: on a cold cache the compilation takes a minute.
        kernel = KERNEL_STAGES[sweeps.kernel_cached()]
        with progress.bar(kernel) as bar:
            kernel_seconds = sweeps.load_kernel(scenario)
            bar(1.0)
        with progress.bar("sweep") as bar:
            sweep = sweeps.sweep_from(scenario, starts, progress=bar, kernel_seconds=kernel_seconds)

        from ..plots.sweep import sweep_figure  # matplotlib loads only when figures are asked for

        summary = sweep.to_dict()
        outputs.add_json("sweep.json", summary)
        outputs.add("sweep.npz", lambda path: _save_npz(path, sweep.result.arrays()))
        write_figures(outputs, progress, [("sweep.png", partial(sweep_figure, sweep))])
    counts = ", ".join(f"{name} {n}" for name, n in summary["counts"].items() if n)
    print(
        f"{summary['cases']} cases in {sweep.seconds:.2f} s "
        f"({summary['cases_per_second']:.0f} cases/s), after {kernel_seconds:.1f} s "
        f"{KERNEL_DONE[kernel]}: {counts} ({STATUSES_POINTER})"
    )
    print(f"wrote {out / 'sweep.json'}, {out / 'sweep.npz'}, {out / 'sweep.png'}")
    return 0


#: The stage before a sweep's cases, by whether numba's cache holds the kernel (None: unknown).
KERNEL_STAGES = {
    False: "compiling the batch kernel (first use only, about a minute; cached afterwards)",
    True: "loading the batch kernel",
    None: "loading the batch kernel (compiling it, about a minute, if it is not cached)",
}
#: How the result line names that stage.
KERNEL_DONE = {
    KERNEL_STAGES[False]: "compiling the batch kernel (first use; cached now)",
    KERNEL_STAGES[True]: "loading the batch kernel",
    KERNEL_STAGES[None]: "loading or compiling the batch kernel",
}
#: The stage shown while the per-sample loop of the slip runs compiles.
COMPILING_STEPWISE = (
    "compiling the sampled engine's per-sample loop (wheel slip): first use only, "
    "about half a minute; cached afterwards"
)


def _save_npz(path: Path, arrays: dict[str, Any]) -> None:
    import numpy as np

    with path.open("wb") as stream:  # a stream: numpy would append .npz to a temporary name
        np.savez(stream, **arrays)


def run_study_rate(args: argparse.Namespace) -> int:
    """``besselnav study-rate``: the sampled engine at each rate against the ideal controller;
    ``study.md``, ``study.json`` and the figure.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from ..studies.rate_study import DEFAULT_RATES, study_rate

    scenario = load_scenario(args.scenario)
    warn_of_the_goal(args.scenario, scenario)
    rates = DEFAULT_RATES if args.rates is None else tuple(args.rates)
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-rate-study")
    with output_directory(out, "study-rate", args.force) as outputs:
        began = time.perf_counter()
        with progress.bar("rate study") as bar:
            study = study_rate(scenario, rates, progress=bar, stage=bar.describe)
        seconds = time.perf_counter() - began

        from ..plots.hardware import rate_study_figure  # matplotlib loads only for figures

        def write_csv(path: Path) -> None:
            with path.open("w", newline="", encoding="utf-8") as stream:
                csv.writer(stream).writerows(study.csv_rows())

        outputs.add_json("rate-study.json", {**study.to_dict(), "scenario": scenario.to_dict()})
        outputs.add("rate-study.csv", write_csv)
        write_figures(
            outputs, progress, [(f"rate-study.{args.format}", partial(rate_study_figure, study))]
        )
    header = ("rate [Hz]", "status", "steps", "switches", "penetration [m]", "final dist [m]")
    lines = [header] + [
        (
            f"{p.rate:g}",
            p.status,
            str(p.steps),
            str(p.switches),
            f"{p.penetration:.3e}",
            f"{p.final_distance:.3e}",
        )
        for p in study.points
    ]
    widths = [max(len(line[k]) for line in lines) for k in range(len(header))]
    for line in lines:
        print("  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)))
    print(STATUSES_POINTER)
    print(
        f"ideal ({study.reference.engine}): final dist {study.reference.final_distance:.3e} m; "
        f"{sum(p.steps for p in study.points)} sampled steps in {seconds:.1f} s"
    )
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


#: Options of study-disturbance, by the parameter name the study's errors carry.
STUDY_OPTIONS = {
    "kinds": "--kinds",
    "sizes.slip": "--slip",
    "sizes.kick": "--kick",
    "sizes.drift": "--drift",
    "sizes.heading": "--heading",
    "seeds": "--seeds",
    "workers": "--workers",
    "refit_tolerance": "--refit-tolerance",
}


def run_study_disturbance(args: argparse.Namespace) -> int:
    """``besselnav study-disturbance``: the final error against each disturbance's size, open
    loop and re-fit; ``study.md``, ``study.json`` and the figure.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from ..studies.disturbance import study_disturbance

    scenario = load_scenario(args.scenario)
    warn_of_the_goal(args.scenario, scenario)
    sizes = {
        kind: values
        for kind in ("slip", "kick", "drift", "heading")
        if (values := getattr(args, kind)) is not None
    }
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-disturbance-study")
    with output_directory(out, "study-disturbance", args.force) as outputs:
        began = time.perf_counter()
        with progress.bar("disturbance study") as bar:
            # A ParameterError names the library's parameter; main() names the option typed.
            study = study_disturbance(
                scenario,
                kinds=args.kinds,
                sizes=sizes,
                seeds=args.seeds,
                tolerance=args.refit_tolerance,
                workers=args.workers,
                progress=bar,
                stage=bar.describe,
            )
        seconds = time.perf_counter() - began

        from ..plots.disturbance import disturbance_figure  # matplotlib loads only for figures

        astray = study.astray_note()
        table = study.table() + f"\n\n{STATUSES_POINTER}"
        if astray is not None:
            table += f"\n\nNote: {astray}"
        outputs.add_json("study.json", {**study.to_dict(), "scenario": scenario.to_dict()})
        outputs.add_text("study.md", table + "\n")
        write_figures(outputs, progress, [("study.png", partial(disturbance_figure, study))])
    runs = len(study.runs) + len(study.undisturbed)
    print(table)
    if astray is not None:
        print(f"besselnav: warning: {astray}", file=sys.stderr)
    print(f"{runs} runs in {seconds:.1f} s; wrote {len(outputs.written)} files to {out}")
    return 0


if not TYPE_CHECKING:  # COMPILING is gone: besselnav._moved.GONE says what replaced it
    __getattr__ = moved(__name__, {})
