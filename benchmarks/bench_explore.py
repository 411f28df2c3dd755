"""Round trip of ``besselnav explore``'s ``/api/simulate`` for paper-sized scenes, against the run.

For each scene (the paper's example, two circles, a polygon and a wall: the examples' scenes,
analytic engine, 1000 samples), the script starts the explorer's server in this process and
measures, over ``--repeats`` requests on one kept-alive connection:

* the round trip as the page sees it: the scene encoded as JSON, posted, answered, the answer's
  JSON decoded (what a drag waits for before the page draws);
* the same scene run directly, ``besselnav.simulate`` on the parsed scenario, in this process: the
  baseline, so that ``ratio`` = round trip / run is the server's overhead (parsing, the answer's
  JSON, HTTP) as a factor.

Medians are reported, with the answer's size.  The target (issue #29): a median round trip within
100 ms for a paper-sized scene; ``--check`` exits with status 1 when a scene misses it.  The
browser's own drawing is not included (the page shows its round trip, fetch to parsed answer, on
every edit).

Usage::

    python benchmarks/bench_explore.py [--repeats 30] [--check]

Prints one JSON object.  Wall-clock times: on a loaded machine the medians move; read them with
the baseline's beside them.
"""

from __future__ import annotations

import argparse
import http.client
import json
import platform
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import besselnav
from besselnav.explore import ExploreServer
from besselnav.explore.scene import parse_scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENES = ("paper", "two-circles", "polygon-and-wall")
TARGET_MS = 100.0


def measure(name: str, repeats: int) -> dict[str, Any]:
    tables = besselnav.load_scenario(EXAMPLES / f"{name}.toml").to_dict()
    server = ExploreServer(parse_scene(tables))
    thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=120)
    round_trips, computes, runs, size = [], [], [], 0
    try:
        for edit in range(repeats + 1):  # the first, warming caches, is not counted
            start = time.perf_counter()
            body = json.dumps(tables).encode()
            connection.request(
                "POST",
                "/api/simulate",
                body,
                {"Content-Type": "application/json", "X-Explore-Edit": str(edit)},
            )
            response = connection.getresponse()
            raw = response.read()
            answer = json.loads(raw)
            elapsed = time.perf_counter() - start
            if response.status != 200:
                raise RuntimeError(f"{name}: HTTP {response.status}: {answer}")
            start = time.perf_counter()
            besselnav.simulate(parse_scene(tables))
            direct = time.perf_counter() - start
            if edit:
                round_trips.append(1e3 * elapsed)
                computes.append(answer["compute_ms"])
                runs.append(1e3 * direct)
                size = len(raw)
    finally:
        connection.close()
        server.shutdown()
        server.server_close()
    round_trip, run = statistics.median(round_trips), statistics.median(runs)
    return {
        "scene": name,
        "regions": len(tables["obstacles"]),
        "samples": len(answer["samples"]["x"]),
        "switches": answer["summary"]["switches"],
        "round_trip_ms": {"median": round_trip, "max": max(round_trips)},
        "server_compute_ms_median": statistics.median(computes),
        "direct_run_ms_median": run,
        "ratio_round_trip_to_run": round_trip / run,
        "answer_bytes": size,
        "within_target": round_trip <= TARGET_MS,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    args = parser.parse_args()
    results = [measure(name, args.repeats) for name in SCENES]
    report = {
        "benchmark": "explore round trip",
        "target_ms": TARGET_MS,
        "repeats": args.repeats,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "scenes": results,
    }
    print(json.dumps(report, indent=2))
    return 1 if args.check and not all(r["within_target"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
