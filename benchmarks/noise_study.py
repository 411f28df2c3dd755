"""Safety under noise: every controller's success and collision rates against the oracle's
distance noise, odometry drift and heading noise (issue #32, item 3).

    python benchmarks/noise_study.py --out DIR [--cases 100] [--suites random-circles]
                                     [--controllers NAME,...] [--points NAME,...]
                                     [--workers 2] [--seed 1]
    python benchmarks/noise_study.py --out DIR --merge DIR [DIR ...]

The grid (:data:`POINTS`): the exact oracle, then one noise at a time, the others zero, as
``besselnav bench --noise`` sets it (:mod:`besselnav.bench.noise`, docs/benchmark.md):

* the distance reading's error, sigma 1, 2 and 5 cm;
* the odometry's drift, sigma 1, 2 and 5 % of the distance from the start (along and across it);
* the heading reading's error, white per sample, sigma 0.01, 0.02 and 0.05 rad (0.6, 1.1 and 2.9
  degrees: a good IMU's fused yaw to a magnetometer's).

Every point runs the benchmark (:func:`besselnav.bench.runner.run_bench`) on ``cases`` cases of
each suite (default 100 of ``random-circles``) with every controller (default
:data:`besselnav.bench.names.CONTROLLER_NAMES`), into ``DIR/points/NAME``, resumably: run the
command again and only the cases without a chunk run (a point whose chunks were made with other
settings is refused, naming it).  Then it writes

* ``DIR/noise-study.md``: one table, a row per controller and a column per point, each cell the
  success and the collision rate (%) over the runs of every suite;
* ``DIR/noise-study.png``: those rates against each noise, a panel per noise (success above,
  collision below), a line per controller, the exact oracle at 0 on every axis;
* ``DIR/noise-study.json``: the counts, per point, controller and suite.

Cost: more than the benchmark's ten times, as the noise makes the planning controllers re-plan:
2 cases per point with all eleven controllers took 24 minutes on 2 workers of a machine shared
with other work, so 100 cases take most of a day.  The heading points cost most: ``bessel-lidar``
keeps what it sees, and with the heading's jitter every circle seen again is a new one to plan
around (one case at 0.05 rad: 618 s, its longest plan 10 s).  ``--points`` splits the grid over
sessions, and ``--merge`` puts studies of different controllers (each its own ``--out``) into
one table and figure.  matplotlib only here, never in the package's numerical core.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from besselnav._validation import ParameterError
from besselnav.bench.names import CONTROLLER_NAMES
from besselnav.bench.noise import NoiseSettings
from besselnav.bench.runner import BenchSettings, collect, run_bench
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.suites import SuiteError


@dataclass(frozen=True)
class Point:
    """One point of the grid: its name (its directory), the noise it varies and how much."""

    name: str
    axis: str
    level: float

    @property
    def noise(self) -> NoiseSettings:
        """The oracle's noise at this point."""
        return NoiseSettings() if self.axis == "none" else NoiseSettings(**{self.axis: self.level})

    @property
    def label(self) -> str:
        """The point in a table's header."""
        if self.axis == "none":
            return "exact"
        if self.axis == "distance":
            return f"distance {100 * self.level:g} cm"
        if self.axis == "odometry":
            return f"odometry {100 * self.level:g} %"
        return f"heading {self.level:g} rad"


#: The noises of the grid, each at three levels (the module docstring).
LEVELS = {
    "distance": (0.01, 0.02, 0.05),
    "odometry": (0.01, 0.02, 0.05),
    "heading": (0.01, 0.02, 0.05),
}
#: The figure's x axis per noise: its unit and the factor from the setting's.
AXES = {
    "distance": ("distance reading's sigma, cm", 100.0),
    "odometry": ("odometry drift's sigma, % of the distance", 100.0),
    "heading": ("heading reading's sigma, rad", 1.0),
}
#: The figure's largest vertical offset of a controller's line, percentage points.
DODGE = 2.5
POINTS = (
    Point("exact", "none", 0.0),
    *(
        Point(f"{axis}-{level:g}", axis, level)
        for axis, levels in LEVELS.items()
        for level in levels
    ),
)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="the study's directory")
    parser.add_argument("--cases", type=int, default=100, help="cases per suite (100)")
    parser.add_argument(
        "--suites", default="random-circles", help="comma-separated (random-circles)"
    )
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLER_NAMES),
        help="comma-separated (every controller of the benchmark)",
    )
    parser.add_argument(
        "--points",
        default=",".join(p.name for p in POINTS),
        help="comma-separated points of the grid to run (default: all); the table and the "
        "figure also show what --out holds of the others",
    )
    parser.add_argument("--workers", type=int, default=2, help="local processes (2)")
    parser.add_argument(
        "--merge",
        type=Path,
        nargs="+",
        metavar="DIR",
        help="run nothing: write the table and the figure into --out from the studies these "
        "directories hold (each run with its own --controllers; a controller in more than one "
        "is taken from the last), with the same cases, suites and seed",
    )
    parser.add_argument(
        "--seed", type=int, default=1, help="seed of the suites (1, the reporting seed; 0 tunes)"
    )
    return parser.parse_args(argv)


def names(text: str) -> tuple[str, ...]:
    """The items of a comma-separated list."""
    return tuple(item.strip() for item in text.split(",") if item.strip())


def run_point(
    point: Point, args: argparse.Namespace, execute: bool = True
) -> dict[str, Any] | None:
    """Run (or resume) ``point``, or with ``execute`` False only read what it holds (None if it
    holds nothing of these settings); its counts: ``{controller: {suite: {runs, success,
    collision}}}``."""
    settings = BenchSettings(
        suites=names(args.suites),
        controllers=names(args.controllers),
        cases=args.cases,
        seed=args.seed,
        sensing=SensingSettings(noise=point.noise),
    )
    out = args.out / "points" / point.name
    if not execute:
        stamp = out / "chunks" / "settings.json"
        if not stamp.exists():
            return None
        if json.loads(stamp.read_text()).get("fingerprint") != settings.fingerprint():
            return None
        results = collect(settings, out)
    else:
        try:
            results = run_bench(settings, out, workers=args.workers, resume=True)
        except ParameterError as error:
            if error.parameter == "resume":
                raise ParameterError(
                    "--out",
                    f"{out} holds this point with other settings (cases, suites, controllers or "
                    "seed): give another --out, or remove that directory",
                ) from None
            raise
    counts: dict[str, Any] = {}
    for run in results["runs"]:
        mine = counts.setdefault(run["controller"], {}).setdefault(
            run["suite"], {"runs": 0, "success": 0, "collision": 0}
        )
        mine["runs"] += 1
        mine["success"] += run["status"] == "success"
        mine["collision"] += run["status"] == "collision"
    return counts


def rates(counts: dict[str, Any], controller: str) -> tuple[float, float, int]:
    """The success and collision rates (%) of ``controller`` over every suite, and its runs."""
    suites = counts.get(controller, {}).values()
    runs = sum(s["runs"] for s in suites)
    if not runs:
        return float("nan"), float("nan"), 0
    success = sum(s["success"] for s in suites)
    collision = sum(s["collision"] for s in suites)
    return 100.0 * success / runs, 100.0 * collision / runs, runs


def table(study: dict[str, Any], controllers: tuple[str, ...]) -> str:
    """The markdown table: a row per controller, a column per point, ``success / collision``."""
    points = [p for p in POINTS if p.name in study["points"]]
    runs = {rates(study["points"][p.name], c)[2] for p in points for c in controllers}
    lines = [
        f"Success / collision (%) under the oracle's noise, one noise at a time; "
        f"{study['cases']} cases of {', '.join(study['suites'])} (seed {study['seed']}), "
        f"{', '.join(str(r) for r in sorted(runs))} runs per cell (`benchmarks/noise_study.py`).",
        "",
        "| controller | " + " | ".join(p.label for p in points) + " |",
        "|---|" + "---|" * len(points),
    ]
    for controller in controllers:
        cells = []
        for p in points:
            success, collision, _ = rates(study["points"][p.name], controller)
            cells.append(f"{success:.0f} / {collision:.0f}")
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(study: dict[str, Any], controllers: tuple[str, ...], path: Path) -> None:
    """Success and collision rates against each noise: a column per noise, a line per
    controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), sharey="row", constrained_layout=True)
    tab20 = plt.get_cmap("tab20")
    colours = [tab20(i) for i in range(20)]
    markers = "osD^vP*Xhp<>"
    exact = study["points"].get("exact")
    middle = (len(controllers) - 1) / 2
    dodge = DODGE / max(1.0, middle)
    for column, (axis, (unit, factor)) in enumerate(AXES.items()):
        points = [p for p in POINTS if p.axis == axis and p.name in study["points"]]
        for i, controller in enumerate(controllers):
            xs, success, collision = [], [], []
            for p, counts in [(None, exact)] + [(p, study["points"][p.name]) for p in points]:
                if counts is None:
                    continue
                s, c, runs = rates(counts, controller)
                if runs:
                    xs.append(0.0 if p is None else factor * p.level)
                    # Offset by controller, so that lines of equal rates stay visible side by side.
                    success.append(s + dodge * (i - middle))
                    collision.append(c + dodge * (i - middle))
            style = {
                "color": colours[(2 * i) % 20 if i < 10 else (2 * i + 1) % 20],
                "marker": markers[i % len(markers)],
                "markersize": 4,
                "linewidth": 1.4,
                "label": controller,
            }
            axes[0, column].plot(xs, success, **style)
            axes[1, column].plot(xs, collision, **style)
        axes[1, column].set_xlabel(unit)
        ticks = [0.0, *(factor * p.level for p in points)]
        for row in (0, 1):
            axes[row, column].set_xticks(ticks, [f"{tick:g}" for tick in ticks])
        axes[0, column].set_title("odometry drift" if axis == "odometry" else f"{axis} noise")
        for row in (0, 1):
            axes[row, column].grid(True, alpha=0.3)
            axes[row, column].set_ylim(-5, 105)
    axes[0, 0].set_ylabel("success, % of runs")
    axes[1, 0].set_ylabel("collision, % of runs")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", frameon=False)
    suites = ", ".join(study["suites"])
    fig.suptitle(
        f"Safety under noise: {study['cases']} cases of {suites} per point, one noise at a time\n"
        f"(each controller's line offset by up to {DODGE:g} points, so that equal rates stay "
        "visible; the table has the numbers)",
        fontsize="medium",
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def merged(directories: list[Path]) -> dict[str, Any]:
    """One study of the studies in ``directories`` (their ``noise-study.json``): every point's
    counts of every controller, a controller in more than one taken from the last; the
    controllers in the benchmark's order.

    Raises
    ------
    ParameterError
        Naming ``--merge`` for a directory without a study, or studies of other cases, suites
        or seeds.
    """
    study: dict[str, Any] | None = None
    for directory in directories:
        path = directory / "noise-study.json"
        if not path.is_file():
            raise ParameterError("--merge", f"{directory} holds no noise-study.json")
        one = json.loads(path.read_text())
        if study is None:
            study = {**one, "points": {}, "controllers": []}
        same = ("cases", "suites", "seed")
        if any(one[key] != study[key] for key in same):
            raise ParameterError(
                "--merge", f"{directory} holds a study of other cases, suites or seed"
            )
        for point, counts in one["points"].items():
            study["points"].setdefault(point, {}).update(counts)
        study["controllers"] += [c for c in one["controllers"] if c not in study["controllers"]]
    assert study is not None
    order = {name: i for i, name in enumerate(CONTROLLER_NAMES)}
    study["controllers"].sort(key=lambda name: order.get(name, len(order)))
    return study


def main(argv: list[str] | None = None) -> int:
    """Run the grid into ``--out`` and write the table, the figure and the counts."""
    args = parse(argv)
    if args.merge:
        try:
            study = merged(args.merge)
        except ParameterError as error:
            print(f"noise_study.py: error: {error}", file=sys.stderr)
            return 2
        args.controllers = ",".join(study["controllers"])
        return write(study, args)
    try:
        if args.workers < 1:
            raise ParameterError("--workers", f"must be at least 1, got {args.workers}")
        study: dict[str, Any] = {
            "cases": args.cases,
            "suites": list(names(args.suites)),
            "seed": args.seed,
            "controllers": list(names(args.controllers)),
            "points": {},
            "noise": {p.name: p.noise.to_dict() for p in POINTS},
        }
        chosen = names(args.points)
        unknown = sorted(set(chosen) - {p.name for p in POINTS})
        if unknown:
            known = ", ".join(p.name for p in POINTS)
            raise ParameterError("--points", f"no point {unknown[0]!r} (known: {known})")
        for point in POINTS:
            # A point not chosen is shown with what an earlier run of it holds, if anything.
            counts = run_point(point, args, execute=point.name in chosen)
            if counts is not None:
                study["points"][point.name] = counts
            if point.name in chosen:
                print(f"{point.name}: done", file=sys.stderr, flush=True)
    except (ParameterError, SuiteError) as error:
        print(f"noise_study.py: error: {error}", file=sys.stderr)
        return 2
    return write(study, args)


def write(study: dict[str, Any], args: argparse.Namespace) -> int:
    """Write ``study``'s counts, table and figure into ``--out``."""
    controllers = names(args.controllers)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "noise-study.json").write_text(json.dumps(study, indent=1) + "\n")
    text = table(study, controllers)
    (args.out / "noise-study.md").write_text(text)
    figure(study, controllers, args.out / "noise-study.png")
    print(text)
    print(f"wrote {args.out / 'noise-study.md'}, {args.out / 'noise-study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
