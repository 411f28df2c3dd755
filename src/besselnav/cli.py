"""The ``besselnav`` command: parses arguments, calls the library, writes files, maps errors.

Exit codes: 0 success, 2 bad input or an unwritable output (one line on stderr, no traceback, no
output left behind), 1 a failure of the computation itself, 130 / 143 interrupted by SIGINT /
SIGTERM (one line, nothing left behind).  Every command checks its output directory before it
computes, and files are staged and renamed into place only once all of them exist
(:mod:`besselnav.output`).
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any, TextIO

from tqdm import tqdm

from ._version import __version__
from .engines import simulate
from .obstacles import Circle, Polygon, Region, Wall
from .output import OutputSet, output_directory
from .paper import PAPER_RUNS, paper_scenario
from .result import SimulationResult
from .scenario import Scenario, goal_warnings
from .scenario_file import load_scenario

FIGURE_FORMATS = ("png", "svg", "pdf")


class Progress:
    """What a command is doing, on stderr: stage lines and bars (tqdm).

    Shown on a terminal, or anywhere with ``--progress``; never with ``--quiet``.  A bar takes
    fractions done (0 to 1), so that the library's ``progress`` callbacks feed it directly.
    """

    def __init__(self, enabled: bool, stream: TextIO | None = None) -> None:
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr

    @classmethod
    def from_args(cls, args: argparse.Namespace, stream: TextIO | None = None) -> Progress:
        stream = stream if stream is not None else sys.stderr
        return cls(not args.quiet and (args.progress or stream.isatty()), stream)

    def note(self, text: str) -> None:
        """One line saying what comes next (a stage without a bar)."""
        if self.enabled:
            tqdm.write(text, file=self.stream)

    @contextmanager
    def bar(self, label: str) -> Iterator[Bar]:
        """A bar for one stage; it closes (and stops ticking) when the block ends."""
        bar = Bar(label, self.stream if self.enabled else None)
        try:
            yield bar
        finally:
            bar.close()


class Bar:
    """One progress bar, fed fractions done; its clock ticks between updates (a run's progress
    can come minutes apart, and a frozen bar looks like a hung program)."""

    _STEPS = 1000

    def __init__(self, label: str, stream: TextIO | None) -> None:
        self._bar: Any = None
        if stream is None:
            return
        self._bar = tqdm(
            total=self._STEPS,
            desc=label,
            file=stream,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            dynamic_ncols=True,
        )
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, daemon=True)
        self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self._bar.refresh()

    def __call__(self, fraction: float) -> None:
        if self._bar is None:
            return
        steps = int(self._STEPS * min(max(fraction, 0.0), 1.0))
        if steps > self._bar.n:
            self._bar.update(steps - self._bar.n)

    def describe(self, label: str) -> None:
        """Say which part of the stage runs now."""
        if self._bar is not None:
            self._bar.set_description_str(label)

    def close(self) -> None:
        if self._bar is not None:
            self._stop.set()
            self._ticker.join()
            self._bar.close()
            self._bar = None


def _common(command: argparse.ArgumentParser, default_out: str | None) -> None:
    """The options every command that writes files has: where, whether to overwrite, progress."""
    command.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"output directory (default: ./{default_out})",
    )
    command.add_argument(
        "--force",
        action="store_true",
        help="write into an --out directory that holds files besselnav did not write "
        "(they are kept)",
    )
    shown = command.add_mutually_exclusive_group()
    shown.add_argument("--quiet", action="store_true", help="no progress bars")
    shown.add_argument(
        "--progress",
        action="store_true",
        help="progress bars on stderr even when it is not a terminal",
    )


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
    _common(paper, "paper-output")
    paper.set_defaults(handler=_run_paper)

    run = commands.add_parser(
        "run",
        help="simulate a scenario file and write summary, trajectory, figures (and animation)",
        description="Simulate SCENARIO (a TOML file, see docs/scenarios.md) and write "
        "summary.json, trajectory.csv, trajectory.FORMAT, timeseries.FORMAT and, with "
        "--animate, trajectory.gif.",
    )
    run.add_argument("scenario", type=Path, metavar="SCENARIO")
    _common(run, "<scenario name>-run")
    run.add_argument("--animate", action="store_true", help="also write trajectory.gif")
    run.add_argument(
        "--format",
        choices=FIGURE_FORMATS,
        default="png",
        help="format of the figures (default: png)",
    )
    run.set_defaults(handler=_run_scenario)

    compare = commands.add_parser(
        "compare",
        help="compare the bessel, small-angle and polynomial controllers over start headings",
        description="Run the bessel, small-angle and polynomial controllers over a grid of start "
        "headings (0.1 to 3 rad) and distances, with and without a region in the way, and write "
        "compare.json, compare.md (the table) and compare.png.",
    )
    _common(compare, "compare-output")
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
    _common(sweep, "<scenario name>-sweep")
    sweep.set_defaults(handler=_run_sweep)

    check = commands.add_parser(
        "check",
        help="validate a scenario file and describe it",
        description="Read SCENARIO as `run` would, without simulating: whatever `check` "
        "accepts, `run` does not refuse for its input. Warns when the goal lies inside a region "
        "or within reach of one.",
    )
    check.add_argument("scenario", type=Path, metavar="SCENARIO")
    check.add_argument(
        "--verbose",
        action="store_true",
        help=f"list every region (default: a summary above {REGIONS_LISTED} regions)",
    )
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
    _common(study, "<scenario name>-rate-study")
    study.add_argument(
        "--format", choices=FIGURE_FORMATS, default="png", help="format of the figure"
    )
    study.set_defaults(handler=_study_rate)

    from .cli_bench import add_parser as add_bench

    add_bench(commands, _common)

    from .cli_export import add_parser as add_export

    add_export(commands, _common)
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


def _timed(scenario: Scenario, bar: Callable[[float], None]) -> tuple[SimulationResult, float]:
    began = time.perf_counter()
    result = simulate(scenario, progress=bar)
    return result, time.perf_counter() - began


def _out(args: argparse.Namespace, default: str) -> Path:
    return args.out if args.out is not None else Path(default)


FigureMaker = Callable[[], Any]


def _write_figures(
    outputs: OutputSet, progress: Progress, figures: Sequence[tuple[str, FigureMaker]]
) -> None:
    """Draw and save ``(file name, figure maker)`` pairs under one bar: drawing can take longer
    than the numbers did."""
    with progress.bar("drawing figures") as bar:
        for number, (name, make) in enumerate(figures):
            bar.describe(f"drawing {name}")
            outputs.add(name, partial(_save_figure, make))
            bar((number + 1) / len(figures))


def _save_figure(make: FigureMaker, path: Path) -> None:
    make().savefig(path)


def _run_paper(args: argparse.Namespace) -> int:
    progress = Progress.from_args(args)
    with output_directory(_out(args, "paper-output"), "paper", args.force) as outputs:
        rows = []
        with progress.bar("paper's example") as bar:
            for number, (key, _, basis, engine, _) in enumerate(PAPER_RUNS):
                bar.describe(f"simulating {key}")
                part = _part(bar, number, len(PAPER_RUNS))
                rows.append((key, *_timed(paper_scenario(basis, engine), part)))
                part(1.0)

        from . import plotting  # matplotlib loads only when figures are asked for

        figures = [
            (f"{figure_name}.png", partial(plotting.run_figure, result, title))
            for (_, figure_name, _, _, title), (_, result, _) in zip(PAPER_RUNS, rows, strict=True)
        ]
        _write_figures(outputs, progress, figures)
        outputs.add_json("summary.json", {key: result.to_dict() for key, result, _ in rows})
    print(_table(rows))
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def _part(bar: Callable[[float], None], number: int, count: int) -> Callable[[float], None]:
    """Progress of part ``number`` of ``count`` equal parts, as a fraction of the whole."""
    return lambda fraction: bar((number + fraction) / count)


def _run_compare(args: argparse.Namespace) -> int:
    from .comparison import compare_controllers, comparison_table

    progress = Progress.from_args(args)
    with output_directory(_out(args, "compare-output"), "compare", args.force) as outputs:
        with progress.bar("comparing controllers") as bar:
            result = compare_controllers(progress=bar)

        from .comparison_plots import comparison_figure  # matplotlib only for figures

        table = comparison_table(result, markdown=True)
        outputs.add_json("compare.json", result.to_dict())
        outputs.add_text("compare.md", table + "\n")
        _write_figures(outputs, progress, [("compare.png", partial(comparison_figure, result))])
    print(comparison_table(result, markdown=False))
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0


def _run_scenario(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-run")
    with output_directory(out, "run", args.force) as outputs:
        with progress.bar(f"{scenario.settings.engine} run") as bar:
            result, seconds = _timed(scenario, bar)

        from . import plotting  # matplotlib loads only when figures are asked for

        outputs.add_json("summary.json", {**result.to_dict(), "scenario": scenario.to_dict()})
        outputs.add_csv("trajectory.csv", result)
        _write_figures(
            outputs,
            progress,
            [
                (f"trajectory.{args.format}", partial(plotting.trajectory_figure, result)),
                (f"timeseries.{args.format}", partial(plotting.timeseries_figure, result)),
            ],
        )
        if args.animate:
            from .animation import write_gif

            with progress.bar("animation") as bar:
                outputs.add("trajectory.gif", partial(write_gif, result, progress=bar))
    print(_table([(scenario.name, result, seconds)]))
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    from .sweep import kernel_cached, run_sweep

    scenario = load_scenario(args.scenario)
    grid = tuple(args.grid) if args.grid is not None else None
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-sweep")
    with output_directory(out, "sweep", args.force) as outputs:
        cached = kernel_cached()
        # With numba's cache unreadable (None) the message comes only if loading is slow.
        compiling = threading.Timer(0.0 if cached is False else 2.0, progress.note, [COMPILING])
        if cached is not True:
            compiling.start()
        try:
            with progress.bar("loading the batch kernel") as bar:

                def warmed() -> None:
                    compiling.cancel()
                    bar.describe("sweep")

                sweep = run_sweep(
                    scenario,
                    grid=grid,
                    theta=args.theta,
                    random=args.random,
                    seed=args.seed,
                    progress=bar,
                    warmed=warmed,
                )
        finally:
            compiling.cancel()

        from .sweep_plots import sweep_figure  # matplotlib loads only when figures are asked for

        summary = sweep.to_dict()
        outputs.add_json("sweep.json", summary)
        outputs.add("sweep.npz", lambda path: _save_npz(path, sweep.result.arrays()))
        _write_figures(outputs, progress, [("sweep.png", partial(sweep_figure, sweep))])
    counts = ", ".join(f"{name} {n}" for name, n in summary["counts"].items() if n)
    print(
        f"{summary['cases']} cases in {sweep.seconds:.2f} s "
        f"({summary['cases_per_second']:.0f} cases/s): {counts}"
    )
    print(f"wrote {out / 'sweep.json'}, {out / 'sweep.npz'}, {out / 'sweep.png'}")
    return 0


COMPILING = "compiling the batch kernel: first use only, about a minute; cached afterwards"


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


#: Above this many regions, ``check`` summarises them (``--verbose`` lists them all).
REGIONS_LISTED = 20


def _describe_regions(regions: Sequence[Region], verbose: bool) -> list[str]:
    if verbose or len(regions) <= REGIONS_LISTED:
        return [f"    [{k}] {_describe_region(r)}" for k, r in enumerate(regions)]
    kinds = Counter(type(r).__name__.lower() for r in regions)
    lines = ["    " + ", ".join(f"{n} {kind}{'s' if n > 1 else ''}" for kind, n in kinds.items())]
    lines += [f"    [{k}] {_describe_region(r)}" for k, r in enumerate(regions[:3])]
    lines.append(f"    ... {len(regions) - 3} more (--verbose lists them all)")
    return lines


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
    lines += _describe_regions(scenario.regions, args.verbose)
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
    for warning in goal_warnings(scenario):
        print(f"besselnav: warning: {args.scenario}: {warning}", file=sys.stderr)
    return 0


def _study_rate(args: argparse.Namespace) -> int:
    from .rate_study import DEFAULT_RATES, study_rate

    scenario = load_scenario(args.scenario)
    rates = DEFAULT_RATES if args.rates is None else tuple(args.rates)
    progress = Progress.from_args(args)
    out = _out(args, f"{scenario.name}-rate-study")
    with output_directory(out, "study-rate", args.force) as outputs:
        began = time.perf_counter()
        with progress.bar("rate study") as bar:
            study = study_rate(scenario, rates, progress=bar, stage=bar.describe)
        seconds = time.perf_counter() - began

        from .hardware_plots import rate_study_figure  # matplotlib loads only for figures

        def write_csv(path: Path) -> None:
            with path.open("w", newline="", encoding="utf-8") as stream:
                csv.writer(stream).writerows(study.csv_rows())

        outputs.add_json("rate-study.json", {**study.to_dict(), "scenario": scenario.to_dict()})
        outputs.add("rate-study.csv", write_csv)
        _write_figures(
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
    print(
        f"ideal ({study.reference.engine}): final dist {study.reference.final_distance:.3e} m; "
        f"{sum(p.steps for p in study.points)} sampled steps in {seconds:.1f} s"
    )
    print(f"wrote {len(outputs.written)} files to {out}")
    return 0


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanup runs as for Ctrl-C."""


def _terminate(_signum: int, _frame: Any) -> None:
    raise _Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``besselnav`` console script.

    Exit codes: 0 success; 2 bad input or an output that cannot be written (one line on stderr);
    1 a failure of the computation itself; 130 interrupted (SIGINT), 143 terminated (SIGTERM).
    """
    args = _parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return int(args.handler(args))
    except BrokenPipeError:
        # stdout closed early (`besselnav check big.toml | head`): not an error to report; stdout
        # goes to /dev/null so that Python's flush at exit does not complain either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a program ended by a closed pipe
    except (ValueError, OSError) as error:
        # ValueError: bad input (scenario files, parameters, output directories, ...);
        # OSError: anything the output layer did not already name (stdout closed, ...).
        print(f"besselnav: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except RuntimeError as error:
        print(f"besselnav: failed: {_one_line(error)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("besselnav: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print("besselnav: interrupted (terminated)", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)


def _one_line(error: Exception) -> str:
    text = str(error) if str(error) else type(error).__name__
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
