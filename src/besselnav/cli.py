"""The ``besselnav`` command: parses arguments, calls the library, writes files, maps errors.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback, no output left behind),
1 a failure of the computation itself.  Everything is computed before any output is written, and
files are staged and renamed into place only once all of them exist (:mod:`besselnav.output`).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TextIO

from ._version import __version__
from .engines import simulate
from .obstacles import Circle, Polygon, Wall
from .output import staged_outputs
from .paper import PAPER_RUNS, paper_scenario
from .result import SimulationResult
from .scenario import Scenario
from .scenario_file import load_scenario

FIGURE_FORMATS = ("png", "svg", "pdf")


class Progress:
    """A one-line progress bar on a terminal; silent when quiet or not on a terminal."""

    def __init__(self, stream: TextIO, quiet: bool) -> None:
        self.stream = stream
        self.enabled = not quiet and stream.isatty()
        self.label = ""
        self.finished = True

    def start(self, label: str) -> Progress:
        self.label, self.finished = label, False
        self(0.0)
        return self

    def __call__(self, fraction: float) -> None:
        if not self.enabled or self.finished:
            return
        fraction = min(max(fraction, 0.0), 1.0)
        filled = int(30 * fraction)
        bar = "#" * filled + "-" * (30 - filled)
        self.stream.write(f"\r{self.label:<12} [{bar}] {100 * fraction:5.1f}%")
        if fraction >= 1.0:
            self.stream.write("\n")
            self.finished = True
        self.stream.flush()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="besselnav",
        description="Bessel's controller for unicycle robots with obstacle avoidance.",
    )
    parser.add_argument("--version", action="version", version=f"besselnav {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    paper = commands.add_parser(
        "paper",
        help="run the paper's example (Figs. 4 and 5) and write figures and a summary",
        description="Run the paper's example three times: exact (Bessel basis, analytic engine, "
        "Fig. 5), approx (small-angle basis, ode engine, Fig. 4) and polynomial (Corollary 2's "
        "speed with its exact position model, analytic engine).",
    )
    paper.add_argument(
        "--out",
        type=Path,
        default=Path("paper-output"),
        help="output directory (default: ./paper-output)",
    )
    paper.set_defaults(handler=_run_paper)

    run = commands.add_parser(
        "run",
        help="simulate a scenario file and write summary, trajectory, figures (and animation)",
        description="Simulate SCENARIO (a TOML file, see docs/scenarios.md) and write "
        "summary.json, trajectory.csv, trajectory.FORMAT, timeseries.FORMAT and, with "
        "--animate, trajectory.gif.",
    )
    run.add_argument("scenario", type=Path, metavar="SCENARIO")
    run.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: ./<scenario name>-output)",
    )
    run.add_argument("--animate", action="store_true", help="also write trajectory.gif")
    run.add_argument(
        "--format",
        choices=FIGURE_FORMATS,
        default="png",
        help="format of the figures (default: png)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=_run_scenario)

    compare = commands.add_parser(
        "compare",
        help="compare the bessel, small-angle and polynomial controllers over start headings",
        description="Run the bessel, small-angle and polynomial controllers over a grid of start "
        "headings (0.1 to 3 rad) and distances, with and without a region in the way, and write "
        "compare.json, compare.md (the table) and compare.png.",
    )
    compare.add_argument(
        "--out",
        type=Path,
        default=Path("compare-output"),
        help="output directory (default: ./compare-output)",
    )
    compare.set_defaults(handler=_run_compare)

    sweep = commands.add_parser(
        "sweep",
        help="run a scenario from many start poses with the batch engine",
        description="Run SCENARIO from start positions on a grid over its plot window (with one "
        "heading) or from random poses, with the compiled batch engine, and write sweep.json "
        "(settings, counts per status, wall time), sweep.npz (the arrays) and sweep.png. The "
        "first sweep after installation compiles the engine's kernel (about a minute); later "
        "ones load it from numba's cache.",
    )
    sweep.add_argument("scenario", type=Path, metavar="SCENARIO")
    sweep.add_argument(
        "--grid", type=int, nargs=2, metavar=("NX", "NY"), help="start positions on an NX x NY grid"
    )
    sweep.add_argument(
        "--theta",
        type=float,
        default=None,
        help="start heading on the grid, rad (default: the scenario's)",
    )
    sweep.add_argument(
        "--random",
        type=int,
        default=None,
        metavar="N",
        help="N random start poses instead of a grid",
    )
    sweep.add_argument("--seed", type=int, default=0, help="seed of the random poses")
    sweep.add_argument(
        "--out", type=Path, default=None, help="output directory (default: ./<scenario name>-sweep)"
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_run_sweep)

    check = commands.add_parser("check", help="validate a scenario file and describe it")
    check.add_argument("scenario", type=Path, metavar="SCENARIO")
    check.set_defaults(handler=_check_scenario)

    study = commands.add_parser(
        "study-rate",
        help="penetration and final error of the sampled engine against the sample rate",
        description="Run SCENARIO with the sampled engine at each rate (its drive and sensors "
        "apply) and once with the ideal controller, and write rate-study.json, rate-study.csv "
        "and rate-study.FORMAT (penetration depth and final error against the rate).",
    )
    study.add_argument("scenario", type=Path, metavar="SCENARIO")
    study.add_argument(
        "--rates",
        type=float,
        nargs="+",
        default=None,
        metavar="HZ",
        help="controller rates, Hz (default: 1 2 5 10 20 50 100 200 500 1000)",
    )
    study.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: ./<scenario name>-rate-study)",
    )
    study.add_argument(
        "--format", choices=FIGURE_FORMATS, default="png", help="format of the figure"
    )
    study.add_argument("--quiet", action="store_true", help="no progress bar")
    study.set_defaults(handler=_study_rate)
    return parser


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


def _timed(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> tuple[SimulationResult, float]:
    began = time.perf_counter()
    result = simulate(scenario, progress=progress)
    return result, time.perf_counter() - began


def _run_paper(args: argparse.Namespace) -> int:
    rows = [(run[0], *_timed(paper_scenario(run[2], run[3]))) for run in PAPER_RUNS]

    from .plotting import run_figure  # matplotlib loads only when figures are asked for

    summary: dict[str, Any] = {key: result.to_dict() for key, result, _ in rows}
    with staged_outputs(args.out) as outputs:
        for (_, figure_name, _, _, title), (_, result, _) in zip(PAPER_RUNS, rows, strict=True):
            outputs.add(f"{figure_name}.png", run_figure(result, title).savefig)
        outputs.add_json("summary.json", summary)
    print(_table(rows))
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def _run_compare(args: argparse.Namespace) -> int:
    from .comparison import compare_controllers, comparison_table

    result = compare_controllers()

    from .comparison_plots import comparison_figure  # matplotlib only when figures are asked for

    table = comparison_table(result, markdown=True)
    with staged_outputs(args.out) as outputs:
        outputs.add_json("compare.json", result.to_dict())
        outputs.add_text("compare.md", table + "\n")
        outputs.add("compare.png", comparison_figure(result).savefig)
    print(comparison_table(result, markdown=False))
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def _run_scenario(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    progress = Progress(sys.stderr, args.quiet)
    result, seconds = _timed(scenario, progress.start(f"{scenario.settings.engine} run"))
    out: Path = args.out if args.out is not None else Path(f"{scenario.name}-output")

    from . import plotting  # matplotlib loads only when figures are asked for

    summary = {**result.to_dict(), "scenario": scenario.to_dict()}
    with staged_outputs(out) as outputs:
        outputs.add_json("summary.json", summary)
        outputs.add_csv("trajectory.csv", result)
        outputs.add(f"trajectory.{args.format}", plotting.trajectory_figure(result).savefig)
        outputs.add(f"timeseries.{args.format}", plotting.timeseries_figure(result).savefig)
        if args.animate:
            from .animation import write_gif

            bar = progress.start("animation")
            outputs.add("trajectory.gif", lambda path: write_gif(result, path, progress=bar))
    print(_table([(scenario.name, result, seconds)]))
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep

    scenario = load_scenario(args.scenario)
    grid = tuple(args.grid) if args.grid is not None else None
    progress = Progress(sys.stderr, args.quiet).start("sweep")
    sweep = run_sweep(
        scenario, grid=grid, theta=args.theta, random=args.random, seed=args.seed, progress=progress
    )
    out: Path = args.out if args.out is not None else Path(f"{scenario.name}-sweep")

    from .sweep_plots import sweep_figure  # matplotlib loads only when figures are asked for

    summary = sweep.to_dict()
    with staged_outputs(out) as outputs:
        outputs.add_json("sweep.json", summary)
        outputs.add("sweep.npz", lambda path: _save_npz(path, sweep.result.arrays()))
        outputs.add("sweep.png", sweep_figure(sweep).savefig)
    counts = ", ".join(f"{name} {n}" for name, n in summary["counts"].items() if n)
    print(
        f"{summary['cases']} cases in {sweep.seconds:.2f} s "
        f"({summary['cases_per_second']:.0f} cases/s): {counts}"
    )
    print(f"wrote {out / 'sweep.json'}, {out / 'sweep.npz'}, {out / 'sweep.png'}")
    return 0


def _save_npz(path: Path, arrays: dict[str, Any]) -> None:
    import numpy as np

    with path.open("wb") as stream:  # a stream: numpy would append .npz to a temporary name
        np.savez(stream, **arrays)


def _describe_region(region: object) -> str:
    if isinstance(region, Circle):
        return f"circle centre ({region.x:g}, {region.y:g}) radius {region.radius:g} m"
    if isinstance(region, Polygon):
        return f"polygon of {len(region.vertices)} vertices, margin {region.margin:g} m"
    if isinstance(region, Wall):
        return (
            f"wall through ({region.point[0]:g}, {region.point[1]:g}) facing "
            f"({region.normal[0]:.3g}, {region.normal[1]:.3g}), margin {region.margin:g} m"
        )
    return repr(region)


def _check_scenario(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    c, g, s, start = scenario.controller, scenario.goal, scenario.settings, scenario.start
    lines = [
        f"{args.scenario}: valid scenario {scenario.name!r}",
        f"  robot       start ({start.x:g}, {start.y:g}), heading {start.theta:g} rad",
        f"  goal        ({g.x:g}, {g.y:g}), heading {g.theta:g} rad, tolerance {g.tolerance:g} m",
        f"  controller  basis {c.basis.name}, a = {c.a:g} 1/s, beta = {c.beta:g}, N = {c.terms}",
        f"  simulation  engine {s.engine}, theta_stop {s.theta_stop:g} rad, "
        f"max_switches {s.max_switches}, samples {s.samples}",
        f"  obstacles   {len(scenario.regions)}",
    ]
    lines += [f"    [{k}] {_describe_region(r)}" for k, r in enumerate(scenario.regions)]
    if s.engine == "sampled":
        lines.append(f"  sampling    {s.rate:g} Hz, seed {s.seed}")
    if scenario.drive is not None:
        d = scenario.drive
        lines.append(
            f"  drive       wheel diameter {d.wheel_diameter:g} m, track {d.track_width:g} m, "
            f"max wheel speed {d.max_wheel_speed:g} rad/s, "
            f"max wheel acceleration {d.max_wheel_acceleration:g} rad/s^2"
        )
    distance, heading = scenario.sensors.distance, scenario.sensors.heading
    lines.append(
        f"  sensors     distance: noise {distance.noise:g} m, bias {distance.bias:g} m, range "
        f"{distance.max_range:g} m, dropout {distance.dropout:g}; heading: noise "
        f"{heading.noise:g} rad, bias {heading.bias:g} rad"
    )
    print("\n".join(lines))
    return 0


def _study_rate(args: argparse.Namespace) -> int:
    from .rate_study import DEFAULT_RATES, study_rate

    scenario = load_scenario(args.scenario)
    rates = DEFAULT_RATES if args.rates is None else tuple(args.rates)
    progress = Progress(sys.stderr, args.quiet)
    began = time.perf_counter()
    study = study_rate(scenario, rates, progress=progress.start("rate study"))
    seconds = time.perf_counter() - began
    out: Path = args.out if args.out is not None else Path(f"{scenario.name}-rate-study")

    from .hardware_plots import rate_study_figure  # matplotlib loads only for figures

    def write_csv(path: Path) -> None:
        with path.open("w", newline="") as stream:
            csv.writer(stream).writerows(study.csv_rows())

    summary = {**study.to_dict(), "scenario": scenario.to_dict()}
    with staged_outputs(out) as outputs:
        outputs.add_json("rate-study.json", summary)
        outputs.add("rate-study.csv", write_csv)
        outputs.add(f"rate-study.{args.format}", rate_study_figure(study).savefig)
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
    print(
        f"ideal ({study.reference.engine}): final dist {study.reference.final_distance:.3e} m; "
        f"{sum(p.steps for p in study.points)} sampled steps in {seconds:.1f} s"
    )
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``besselnav`` console script."""
    args = _parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except ValueError as error:
        print(f"besselnav: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except RuntimeError as error:
        print(f"besselnav: failed: {_one_line(error)}", file=sys.stderr)
        return 1


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
