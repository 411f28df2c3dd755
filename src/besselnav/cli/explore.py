"""``besselnav explore``: the local page where the start, the goal and the regions are dragged
and the run is recomputed on every edit (:mod:`besselnav.explore`, docs/explore.md).

The server binds ``127.0.0.1`` only; it runs until Ctrl-C, which ends it cleanly with exit code
130 (``besselnav.cli.main``).  A scenario that cannot be read is one line and exit 2, as for every
command, before anything is bound.
"""

from __future__ import annotations

import argparse
import webbrowser
from pathlib import Path
from typing import Any


def add_parser(commands: Any) -> None:
    """Register ``explore`` with the sub-command parsers ``commands``."""
    explore = commands.add_parser(
        "explore",
        help="a local page: drag the start, the goal and the regions, see the path recomputed",
        description="Serve a page on 127.0.0.1 where the start and goal poses and the regions "
        "of SCENARIO (default: the paper's example) are dragged, and the path, the switches, "
        "the planned segments, the status and the time series are recomputed on every edit; "
        "the scene is saved as a scenario file and the figures downloaded as PNG or SVG. "
        "Runs until Ctrl-C.",
    )
    explore.add_argument(
        "scenario",
        type=Path,
        nargs="?",
        default=None,
        metavar="SCENARIO",
        help="a scenario file or an example's name (default: paper)",
    )
    explore.add_argument(
        "--port",
        type=_port,
        default=0,
        help="TCP port on 127.0.0.1 (default: a free one)",
    )
    explore.add_argument(
        "--no-browser", action="store_true", help="print the address, do not open a browser"
    )
    explore.add_argument("--log", action="store_true", help="one line per request on stderr")
    explore.set_defaults(handler=run)


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"must be in 0 .. 65535, got {port}")
    return port


def run(args: argparse.Namespace) -> int:
    """``besselnav explore``: serve the page on 127.0.0.1 until Ctrl-C (exit 130)."""
    from ..explore.server import ExploreServer
    from ..io.scenario_file import load_scenario
    from .examples import scenario_path

    # main() has made SCENARIO a file's path already (an example's name found).
    scenario = load_scenario(
        args.scenario if args.scenario is not None else scenario_path(Path("paper"))
    )
    try:
        server = ExploreServer(scenario, args.port, log=args.log)
    except OSError as error:
        raise OSError(f"--port {args.port}: cannot listen on 127.0.0.1: {error.strerror}") from None
    try:
        print(f"besselnav explore: {server.url} (Ctrl-C stops)", flush=True)
        if not args.no_browser:
            webbrowser.open(server.url)
        server.serve_forever()
    finally:
        server.server_close()
    return 0  # pragma: no cover - serve_forever returns only when interrupted
