"""``besselnav export-c``: the controller as C99 for a robot's computer (see docs/embedded.md).

Every value is checked before anything is written: a bad basis, number of terms, precision or a
scenario the export cannot represent is one line on stderr and exit 2, with nothing written.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any


def add_parser(commands: Any, common: Callable[[argparse.ArgumentParser, str], None]) -> None:
    """Register ``export-c`` with the sub-command parsers ``commands``."""
    export = commands.add_parser(
        "export-c",
        help="the controller as C99 (header, source, example loop, Makefile) for a robot",
        description="Write besselnav_ctrl.h, besselnav_ctrl.c, example_main.c and a Makefile (and "
        "besselnav_schedule.h with --timing time-optimal): "
        "Bessel's controller in C99 with the values of SCENARIO (or the defaults) compiled in, "
        "in the goal's frame. The options override the scenario's values.",
    )
    export.add_argument(
        "scenario",
        type=Path,
        nargs="?",
        metavar="SCENARIO",
        help="a scenario file or an example's name (default: the controller's defaults)",
    )
    # Checked by the export itself (not argparse's choices), so that a bad value is one line.
    export.add_argument("--basis", help="bessel, polynomial or small-angle (the scenario's)")
    export.add_argument("--terms", type=int, help="number of coefficients N, >= 3 (the scenario's)")
    export.add_argument("--a", type=float, help="heading gain, 1/s, < 0 (the scenario's)")
    export.add_argument("--beta", type=float, help="speed factor at a switch, < 0 (the scenario's)")
    export.add_argument("--precision", default="double", help="float or double (double)")
    export.add_argument(
        "--timing",
        default="exponential",
        help="exponential (the paper's u2 = a theta) or time-optimal: the first segment's "
        "time-optimal schedule under the scenario's [robot.limits] and drive, as a table "
        "(exponential)",
    )
    export.add_argument(
        "--intervals",
        type=int,
        help="the time-optimal table's intervals M (M + 1 knots; 2000)",
    )
    common(export, "besselnav-c")
    export.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """``besselnav export-c``: write the controller as C99 (header, source, example loop,
    Makefile) into ``--out``.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from ..embedded.export_c import export_spec, write_export
    from ..io.scenario_file import load_scenario

    scenario = load_scenario(args.scenario) if args.scenario is not None else None
    spec = export_spec(
        scenario,
        basis=args.basis,
        terms=args.terms,
        a=args.a,
        beta=args.beta,
        precision=args.precision,
        timing=args.timing,
        intervals=args.intervals,
    )
    out = args.out if args.out is not None else Path("besselnav-c")
    written = write_export(spec, out, args.force)
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
