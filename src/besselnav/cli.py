"""The ``besselnav`` command: parses arguments, calls the library, writes files, maps errors.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback, no output left behind),
1 a failure of the computation itself.  Everything is computed before any output is written, and
files are staged and renamed into place only once all of them exist (:mod:`besselnav.output`).
"""

from __future__ import annotations

import argparse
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
        description="Run the paper's example twice: exact (Bessel basis, analytic engine, Fig. 5) "
        "and approx (small-angle basis, ode engine, Fig. 4).",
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

    check = commands.add_parser("check", help="validate a scenario file and describe it")
    check.add_argument("scenario", type=Path, metavar="SCENARIO")
    check.set_defaults(handler=_check_scenario)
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
    rows = [(key, *_timed(paper_scenario(basis, engine))) for key, _, basis, engine in PAPER_RUNS]

    from .plotting import run_figure  # matplotlib loads only when figures are asked for

    summary: dict[str, Any] = {key: result.to_dict() for key, result, _ in rows}
    with staged_outputs(args.out) as outputs:
        for (key, figure_name, _, _), (_, result, _) in zip(PAPER_RUNS, rows, strict=True):
            title = "Fig. 5 (exact)" if key == "exact" else "Fig. 4 (approx)"
            outputs.add(f"{figure_name}.png", run_figure(result, title).savefig)
        outputs.add_json("summary.json", summary)
    print(_table(rows))
    print(
        f"wrote {args.out / 'fig5_exact.png'}, {args.out / 'fig4_approx.png'}, "
        f"{args.out / 'summary.json'}"
    )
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
    print("\n".join(lines))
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
