"""The ``besselnav`` command: parses arguments, calls the library, writes files, maps errors.

Exit codes: 0 success, 2 bad input (one line on stderr, no traceback, no output left behind),
1 a failure of the computation itself.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._version import __version__
from .engines import simulate
from .output import staged_outputs
from .paper import PAPER_RUNS, paper_scenario
from .result import SimulationResult


class UsageError(Exception):
    """Bad input found by the CLI itself."""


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


def _run_paper(args: argparse.Namespace) -> int:
    rows: list[tuple[str, SimulationResult, float]] = []
    for key, _, basis, engine in PAPER_RUNS:
        began = time.perf_counter()
        result = simulate(paper_scenario(basis, engine))
        rows.append((key, result, time.perf_counter() - began))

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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``besselnav`` console script."""
    args = _parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (ValueError, UsageError) as error:
        print(f"besselnav: error: {error}", file=sys.stderr)
        return 2
    except RuntimeError as error:
        print(f"besselnav: failed: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
