"""The planned controller's certificate soaked: ``bessel-planned`` on many random worlds of both
suites, every run's path checked by an independent dense evaluation (issue #32, item 4).

    python benchmarks/soak_planned.py --worlds 10000 [--seed 1] [--first 0] [--workers 2]
                                      [--log PATH.jsonl] [--samples 32]

Cases ``first .. first + worlds/2 - 1`` of ``random-circles`` and of ``cylinder-course`` at
``seed`` (:mod:`besselnav.bench.suites`, the benchmark's default limits) are run through
``besselnav.bench.loop.run_case(make_controller("bessel-planned"), case, limits)``, spread over
``workers`` processes (:func:`besselnav.studies.parallel.run_in_processes`).

For each run the driven path is rebuilt here from the record alone: its samples ``x, y, theta``
and the commands ``v, omega`` held over each period, the unicycle's exact arc between samples
(written out below with sin and cos, not the package's ``unicycle_arc``), sampled ``samples``
times per period and then, on the arcs within one sample spacing of the run's lowest value,
2,000 times.  The clearance of every point is computed by hand from the world's circles and
walls (``|p - c| - r`` and ``n . p - offset``), not by the package's ``RegionSet``.  A run
*collides* if that dense clearance goes below 0 anywhere (less half the final spacing, the most
a 1-Lipschitz clearance can dip between two samples), or if its record says so.  The script
reports the number of runs, their statuses, the collisions, the lowest dense clearance, the
largest gap between an arc's end and the next recorded sample (the arcs are the record's own
path), and the worst discrepancy between the record's ``min_clearance`` and the dense value.

``--log`` appends one JSON line per world as it completes and skips the worlds it already holds,
so a run cut short resumes where it stopped; the summary is over every world in the log.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from besselnav.bench import suites
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import RunRecord, run_case
from besselnav.bench.world import Case, Limits
from besselnav.core.obstacles import Circle, Wall
from besselnav.studies.parallel import run_in_processes

BUILDERS = {"random-circles": suites.random_circles, "cylinder-course": suites.cylinder_course}
#: Samples of the arcs nearest the run's lowest clearance.
FINE = 2000


def arc_points(
    x: np.ndarray,
    y: np.ndarray,
    theta: np.ndarray,
    v: np.ndarray,
    omega: np.ndarray,
    tau: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Points of the unicycle's arcs (eq. 2 with ``v, omega`` held) at times ``tau (m,)`` after
    each start ``(x, y, theta) (k,)``: ``(k, m)`` arrays.  ``X + (v / omega) [sin(theta + omega
    t) - sin theta, cos theta - cos(theta + omega t)]`` where ``|omega t| > 1e-3``, else the
    Taylor series of the same in ``omega t`` to its fourth power (the line at ``omega = 0``):
    another way of writing the arc than the loop's chord formula, so that the two agree to
    rounding only if both are right."""
    t = tau[None, :]
    w = omega[:, None] * np.ones_like(t)
    turn = w * t
    heading = theta[:, None] + turn
    arc = np.abs(turn) > 1e-3
    radius = np.divide(v[:, None], w, out=np.zeros_like(turn), where=arc)
    far_x = radius * (np.sin(heading) - np.sin(theta)[:, None])
    far_y = radius * (np.cos(theta)[:, None] - np.cos(heading))
    # Series in u = omega t: int_0^t (cos, sin)(theta + omega s) ds, each to u^4.
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    a = 1.0 - turn**2 / 6.0 + turn**4 / 120.0  # int cos(u s') / t
    b = turn / 2.0 - turn**3 / 24.0  # int sin(u s') / t
    reach = v[:, None] * t
    near_x = reach * (a * c - b * s)
    near_y = reach * (a * s + b * c)
    return (
        x[:, None] + np.where(arc, far_x, near_x),
        y[:, None] + np.where(arc, far_y, near_y),
    )


def clearance_by_hand(case: Case, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Smallest clearance (m) of points ``(...)`` to the world's circles and walls."""
    best = np.full(px.shape, np.inf)
    for region in case.world.regions:
        if isinstance(region, Circle):
            best = np.minimum(
                best, np.sqrt((px - region.x) ** 2 + (py - region.y) ** 2) - region.radius
            )
        elif isinstance(region, Wall):
            (ox, oy), (nx, ny) = region.point, region.normal
            best = np.minimum(best, (px - ox) * nx + (py - oy) * ny - region.margin)
        else:  # pragma: no cover - the two suites hold circles and walls only
            raise TypeError(f"no hand-written clearance for {type(region).__name__}")
    return best


def dense_check(case: Case, record: RunRecord, period: float, samples: int) -> dict[str, Any]:
    """The record's path rebuilt and evaluated densely (see the module docstring)."""
    x, y, theta = record.x[:-1], record.y[:-1], record.theta[:-1]
    v, omega = record.v, record.omega
    at_start = float(clearance_by_hand(case, record.x[:1], record.y[:1])[0])
    if not len(v):
        return {"dense_min": at_start, "dense_bound": at_start, "end_gap": 0.0, "spacing": 0.0}
    tau = period * np.arange(samples + 1) / samples
    ax, ay = arc_points(x, y, theta, v, omega, tau)
    end_gap = float(np.max(np.hypot(ax[:, -1] - record.x[1:], ay[:, -1] - record.y[1:])))
    d = clearance_by_hand(case, ax, ay)  # (k, samples + 1)
    lowest_per_arc = d.min(axis=1)
    spacing = np.abs(v) * period / samples  # arc length between samples, per arc
    # Arcs that could hold the run's lowest clearance: within one spacing of the lowest sample.
    lowest = float(lowest_per_arc.min())
    near = np.flatnonzero(lowest_per_arc - spacing <= lowest)
    fine_tau = period * np.arange(FINE + 1) / FINE
    fx, fy = arc_points(x[near], y[near], theta[near], v[near], omega[near], fine_tau)
    fine = clearance_by_hand(case, fx, fy).min(axis=1)
    fine_spacing = np.abs(v[near]) * period / FINE
    dense_min = min(lowest, float(fine.min()), at_start)
    dense_bound = min(float(np.min(fine - 0.5 * fine_spacing)), at_start)
    return {
        "dense_min": dense_min,
        "dense_bound": dense_bound,
        "end_gap": end_gap,
        "spacing": float(fine_spacing.max()),
    }


def soak_one(task: tuple[str, int, int], samples: int) -> dict[str, Any]:
    """Run one world and check it: a JSON-ready row."""
    suite, index, seed = task
    limits = Limits()
    case = BUILDERS[suite](index, seed, limits)
    started = time.perf_counter()
    record = run_case(make_controller("bessel-planned"), case, limits)
    seconds = time.perf_counter() - started
    dense = dense_check(case, record, limits.period, samples)
    return {
        "suite": suite,
        "index": index,
        "seed": seed,
        "status": record.status,
        "steps": record.steps,
        "min_clearance": record.min_clearance,
        **dense,
        "discrepancy": record.min_clearance - dense["dense_min"],
        "collision": record.status == "collision" or dense["dense_bound"] < 0.0,
        "seconds": seconds,
    }


def summarise(rows: list[dict[str, Any]]) -> str:
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    by_suite = {s: sum(r["suite"] == s for r in rows) for s in BUILDERS}
    collisions = [r for r in rows if r["collision"]]
    lowest = min(rows, key=lambda r: r["dense_min"])
    # The record's min_clearance is the loop's lowest on the exact arcs: at most the dense
    # minimum (a sample's value), at least the dense bound (less the loop's own tolerance).
    above = max(rows, key=lambda r: r["discrepancy"])
    below = min(rows, key=lambda r: r["min_clearance"] - r["dense_bound"])
    lines = [
        f"worlds: {len(rows)} ({', '.join(f'{s} {n}' for s, n in by_suite.items())})",
        "statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
        f"collisions (dense clearance below 0, or the record's status): {len(collisions)}",
        f"lowest dense clearance: {lowest['dense_min']:.6f} m "
        f"({lowest['suite']} {lowest['index']}, record {lowest['min_clearance']:.6f} m)",
        f"record's min_clearance above the dense minimum by at most {above['discrepancy']:.3g} m "
        f"({above['suite']} {above['index']})",
        f"record's min_clearance below the dense lower bound by at most "
        f"{max(0.0, below['dense_bound'] - below['min_clearance']):.3g} m "
        f"({below['suite']} {below['index']})",
        f"largest gap between an arc's end and the next sample: "
        f"{max(r['end_gap'] for r in rows):.3g} m",
        f"finest spacing of the dense check, worst run: {max(r['spacing'] for r in rows):.3g} m",
        f"median run time: {float(np.median([r['seconds'] for r in rows])):.2f} s",
    ]
    for row in collisions:
        lines.append(f"  COLLISION {row['suite']} {row['index']} seed {row['seed']}: {row}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=200, help="in all, half per suite")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--first", type=int, default=0, help="first case index of each suite")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--samples", type=int, default=32, help="samples per period")
    parser.add_argument("--log", type=Path, help="JSON lines, appended; worlds in it are skipped")
    args = parser.parse_args()
    per_suite = args.worlds // 2
    tasks = [
        (suite, index, args.seed)
        for index in range(args.first, args.first + per_suite)
        for suite in BUILDERS
    ]
    rows: list[dict[str, Any]] = []
    if args.log is not None and args.log.exists():
        done = [json.loads(line) for line in args.log.read_text().splitlines() if line.strip()]
        rows = [r for r in done if (r["suite"], r["index"], r["seed"]) in set(tasks)]
        have = {(r["suite"], r["index"], r["seed"]) for r in rows}
        tasks = [t for t in tasks if t not in have]
    started = time.perf_counter()
    log = args.log.open("a") if args.log is not None else None
    try:
        for count, (_, row) in enumerate(
            run_in_processes(partial(soak_one, samples=args.samples), tasks, args.workers), 1
        ):
            rows.append(row)
            if log is not None:
                log.write(json.dumps(row) + "\n")
                log.flush()
            if row["collision"]:
                print(f"COLLISION: {row}", file=sys.stderr, flush=True)
            if count % 100 == 0:
                elapsed = time.perf_counter() - started
                print(f"{count}/{len(tasks)} in {elapsed:.0f} s", file=sys.stderr, flush=True)
    finally:
        if log is not None:
            log.close()
    print(
        f"seed {args.seed}, case indices {args.first}..{args.first + per_suite - 1} of each suite"
    )
    print(summarise(rows))


if __name__ == "__main__":
    main()
