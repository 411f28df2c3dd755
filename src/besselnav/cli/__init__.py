"""The ``besselnav`` command: parses arguments, calls the library, writes files, maps errors.

Exit codes: 0 success, 2 bad input or an unwritable output (one line on stderr, no traceback, no
output left behind), 1 a failure of the computation itself, 130 / 143 interrupted by SIGINT /
SIGTERM (one line, nothing left behind).  Every command checks its output directory before it
computes, and files are staged and renamed into place only once all of them exist
(:mod:`besselnav.io.output`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._validation import ParameterError
from .._version import __version__
from .bench import add_parser as add_bench
from .check import REGIONS_LISTED, check_scenario
from .commands import (
    FIGURE_FORMATS,
    STUDY_OPTIONS,
    run_compare,
    run_paper,
    run_scenario,
    run_study_disturbance,
    run_study_rate,
    run_sweep_command,
)
from .examples import add_parser as add_examples
from .examples import scenario_path
from .explore import add_parser as add_explore
from .export import add_parser as add_export
from .record import add_run_option as add_record_option
from .replay import add_parser as add_replay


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


def _names(text: str) -> list[str]:
    """A comma-separated list of names (``kick,drift``)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("name at least one")
    return names


#: What SCENARIO may be, in every command's help.
SCENARIO_HELP = (
    "a scenario file (TOML, docs/scenarios.md), or the name of an example that ships with "
    "besselnav (paper, two-circles, ...: `besselnav examples` lists them)"
)


class _Commands:
    """The sub-command parsers, each made without abbreviations (see :func:`_parser`)."""

    def __init__(self, actions: Any) -> None:
        self.actions = actions

    def add_parser(self, name: str, **options: Any) -> argparse.ArgumentParser:
        parser: argparse.ArgumentParser = self.actions.add_parser(
            name, allow_abbrev=False, **options
        )
        return parser


def _parser() -> argparse.ArgumentParser:
    # No abbreviations anywhere (allow_abbrev=False on every parser): a prefix of one option
    # (`--robot` of `--robot-radius`) would otherwise be read as that option.
    parser = argparse.ArgumentParser(
        prog="besselnav",
        description="Bessel's controller for unicycle robots with obstacle avoidance.",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"besselnav {__version__}")
    commands = _Commands(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))

    paper = commands.add_parser(
        "paper",
        help="run the paper's example (Figs. 4 and 5) and write figures and a summary",
        description="Run the paper's example three times: exact (Bessel basis, analytic engine, "
        "Fig. 5), approx (small-angle basis, ode engine, Fig. 4) and polynomial (Corollary 2's "
        "speed with its exact position model, analytic engine).",
    )
    _common(paper, "paper-output")
    paper.set_defaults(handler=run_paper)

    run = commands.add_parser(
        "run",
        help="simulate a scenario file and write summary, trajectory, figures (and animation)",
        description="Simulate SCENARIO (a TOML file, see docs/scenarios.md) and write "
        "summary.json, trajectory.csv, trajectory.FORMAT, timeseries.FORMAT and, with "
        "--animate, trajectory.gif.",
    )
    run.add_argument("scenario", type=Path, metavar="SCENARIO", help=SCENARIO_HELP)
    _common(run, "<scenario name>-run")
    run.add_argument("--animate", action="store_true", help="also write trajectory.gif")
    run.add_argument(
        "--format",
        choices=FIGURE_FORMATS,
        default="png",
        help="format of the figures (default: png)",
    )
    add_record_option(run)
    run.set_defaults(handler=run_scenario)

    compare = commands.add_parser(
        "compare",
        help="compare the bessel, small-angle and polynomial controllers over start headings",
        description="Run the bessel, small-angle and polynomial controllers over a grid of start "
        "headings (0.1 to 3 rad) and distances, with and without a region in the way, and write "
        "compare.json, compare.md (the table) and compare.png. Cost: 198 runs, about 10 s.",
    )
    _common(compare, "compare-output")
    compare.set_defaults(handler=run_compare)

    sweep = commands.add_parser(
        "sweep",
        help="run a scenario from many start poses with the batch engine",
        description="Run SCENARIO from start positions on a grid over its plot window (with one "
        "heading) or from random poses, with the compiled batch engine, and write sweep.json "
        "(settings, counts per status, wall time), sweep.npz (the arrays) and sweep.png. The "
        "first sweep after installation compiles the engine's kernel (about a minute); later "
        "ones load it from numba's cache. Cost: about 100,000 cases a second on 2 cores.",
    )
    sweep.add_argument("scenario", type=Path, metavar="SCENARIO", help=SCENARIO_HELP)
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
    sweep.set_defaults(handler=run_sweep_command)

    check = commands.add_parser(
        "check",
        help="validate a scenario file and describe it",
        description="Read SCENARIO as `run` would, without simulating: whatever `check` "
        "accepts, `run` does not refuse for its input. Warns when the goal lies inside a region "
        "or within reach of one.",
    )
    check.add_argument("scenario", type=Path, metavar="SCENARIO", help=SCENARIO_HELP)
    check.add_argument(
        "--verbose",
        action="store_true",
        help=f"list every region (default: a summary above {REGIONS_LISTED} regions)",
    )
    check.set_defaults(handler=check_scenario)

    study = commands.add_parser(
        "study-rate",
        help="penetration and final error of the sampled engine against the sample rate",
        description="Run SCENARIO with the sampled engine at each rate (its drive and sensors "
        "apply) and once with the ideal controller, and write rate-study.json, rate-study.csv "
        "and rate-study.FORMAT (penetration depth and final error against the rate). Cost: "
        "grows with the rate; the default rates on paper-diffdrive, 94 s on 2 loaded cores.",
    )
    study.add_argument("scenario", type=Path, metavar="SCENARIO", help=SCENARIO_HELP)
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
    study.set_defaults(handler=run_study_rate, options={"rates": "--rates"})

    disturbance = commands.add_parser(
        "study-disturbance",
        help="final error against the size of each disturbance, open loop and feedback re-fit",
        description="Run SCENARIO with the sampled engine under one disturbance at a time (wheel "
        "slip noise, a position kick at mid-run, a drift speed, heading noise), each over a log "
        "grid of sizes, for feedback none and refit, several seeds per point, and write "
        "study.json (every run), study.md (median, min and max final distance per point) and "
        "study.png (error against size, log-log). The re-fit reads [sensors.position], or 1 cm "
        "noise at 1 Hz. Cost: one full sampled run per size, variant and seed (4 variants); on "
        "paper-diffdrive (5 million steps) a run takes about a second, but a re-fit at nearly "
        "every position reading (5 mrad of heading noise, no filter) 10 to 25 minutes: the "
        "default study takes most of an hour on 2 cores, --kinds kick,drift,heading --heading "
        "1e-4 1e-3 --seeds 1 under two minutes (docs/performance.md, 'What each command costs').",
    )
    disturbance.add_argument("scenario", type=Path, metavar="SCENARIO", help=SCENARIO_HELP)
    disturbance.add_argument(
        "--kinds",
        type=_names,
        default=None,
        metavar="NAME[,NAME...]",
        help="disturbances to run, of slip, kick, drift, heading (default: all; slip only with "
        "a drive)",
    )
    grids = [
        ("slip", "E", "wheel slip noise, std of e (default 0.005 0.01 0.02 0.05 0.1)"),
        ("kick", "M", "kick sizes, m, along x at mid-run (default 0.001 0.003 ... 0.3)"),
        (
            "drift",
            "MPS",
            "drift speeds, m/s, along x (default: 1 mm to 0.3 m over the undisturbed run)",
        ),
        ("heading", "RAD", "heading noise, std, rad (default 1e-4 2e-4 5e-4 1e-3 2e-3 5e-3)"),
    ]
    for name, metavar, text in grids:
        disturbance.add_argument(
            f"--{name}", type=float, nargs="+", default=None, metavar=metavar, help=text
        )
    disturbance.add_argument(
        "--seeds", type=int, default=5, help="runs per point: seeds SEED .. SEED + N - 1 (5)"
    )
    disturbance.add_argument(
        "--refit-tolerance",
        type=float,
        default=None,
        metavar="M",
        help="the re-fit's tolerance, m (default: the scenario's with feedback = refit, else 8 "
        "times the position noise)",
    )
    disturbance.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local processes (one per core)"
    )
    _common(disturbance, "<scenario name>-disturbance-study")
    disturbance.set_defaults(handler=run_study_disturbance, options=STUDY_OPTIONS)

    add_bench(commands, _common)
    add_export(commands, _common)
    add_examples(commands, _common)
    add_explore(commands)
    add_replay(commands, _common)
    return parser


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
        if getattr(args, "scenario", None) is not None:
            # A file of that path, or an example that ships with besselnav by its name.
            args.scenario = scenario_path(args.scenario)
        return int(args.handler(args))
    except BrokenPipeError:
        # stdout closed early (`besselnav check big.toml | head`): not an error to report; stdout
        # goes to /dev/null so that Python's flush at exit does not complain either.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a program ended by a closed pipe
    except (ValueError, OSError) as error:
        # ValueError: bad input (scenario files, parameters, output directories, ...);
        # OSError: anything the output layer did not already name (stdout closed, ...).
        print(f"besselnav: error: {_one_line(_as_typed(error, args))}", file=sys.stderr)
        return 2
    except RuntimeError as error:
        print(f"besselnav: failed: {_one_line(error)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"besselnav: interrupted{_continued(args)}", file=sys.stderr)
        return 130
    except _Terminated:
        print(f"besselnav: interrupted (terminated){_continued(args)}", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)


def _continued(args: argparse.Namespace) -> str:
    """What continues an interrupted command, where one can (``bench --resume``): the handler
    sets ``args.resumable`` to it."""
    how: str | None = getattr(args, "resumable", None)
    return f"; {how}" if how else ""


def _as_typed(error: Exception, args: argparse.Namespace) -> Exception:
    """A library's parameter error named by the option the user typed (``cases`` is
    ``--cases``): each command's ``options`` maps the library's names to its options; a name of
    the scenario, of a command that read a scenario file, is the file's key (``avoidance`` is
    ``FILE: controller.avoidance``)."""
    options: dict[str, str] = getattr(args, "options", {})
    if not isinstance(error, ParameterError):
        return error
    if error.parameter in options:
        return error.renamed(options[error.parameter])
    scenario = getattr(args, "scenario", None)
    if isinstance(scenario, str | Path):
        from ..io.scenario_file import file_key

        key = file_key(error.parameter)
        if key is not None:
            return error.renamed(f"{scenario}: {key}")
    return error


def _one_line(error: Exception) -> str:
    text = str(error) if str(error) else type(error).__name__
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
