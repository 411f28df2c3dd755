"""``besselnav bench``: the navigation benchmark on the command line (see docs/benchmark.md).

Parses, builds :class:`besselnav.bench.runner.BenchSettings` (which refuses bad input in one
line), runs the cases, and writes ``bench.json``, ``bench.csv``, ``bench.md`` and the figures.  The
finished cases stay in ``OUT/chunks`` even when the command is interrupted, so that ``--resume``
runs only what is missing.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..loop import Latency
    from ..loop.footprint import Rectangle


def _controllers(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("name at least one controller")
    return names


def add_parser(commands: Any, common: Callable[[argparse.ArgumentParser, str], None]) -> None:
    """Register ``bench`` with the sub-command parsers ``commands``."""
    from ..bench.names import CONTROLLER_NAMES, SUITE_NAMES, VARIANT_NAMES
    from .record import add_bench_option as add_record_option

    bench = commands.add_parser(
        "bench",
        help="benchmark controllers on suites of worlds "
        "(Bessel's against DWA, polar, polar-cbf, MPPI, RPP)",
        description="Run every controller on every case of every SUITE through one sampled loop "
        f"and write bench.json, bench.csv, bench.md and figures. Suites: {', '.join(SUITE_NAMES)}, "
        "or a Gazebo SDF world file or directory (with --start and --goal). Controllers: "
        f"{', '.join(CONTROLLER_NAMES)} (and, only when named, {', '.join(VARIANT_NAMES)}: "
        "the Bessel controllers on the paper's exponential timing). Cost: about 5 s of a core per "
        "case for each of mppi and mppi-planned, up to 1.3 s for each of the others "
        "(random-circles' 20 cases with all ten: 2 min 28 s on 2 cores; with the six before "
        "mppi, rpp and dwa-planned: 79 s).",
    )
    bench.add_argument("suites", nargs="+", metavar="SUITE")
    bench.add_argument(
        "--controllers",
        type=_controllers,
        default=CONTROLLER_NAMES,
        metavar="NAME[,NAME...]",
        help=f"comma-separated (default: {','.join(CONTROLLER_NAMES)})",
    )
    bench.add_argument("--cases", type=int, default=20, help="cases per random suite (20)")
    bench.add_argument("--seed", type=int, default=0, help="seed of the suites (0)")
    numbers: list[tuple[str, float, str]] = [
        ("max-speed", 2.0, "m/s"),
        ("max-turn-rate", 3.0, "rad/s"),
        ("rate", 20.0, "control rate, Hz"),
        ("goal-tolerance", 0.25, "m"),
        ("time-limit", 100.0, "s"),
    ]
    bench.add_argument(
        "--robot-radius",
        type=float,
        default=None,
        help="m, by which every region is grown (0.2; a physics robot's footprint radius)",
    )
    for name, default, unit in numbers:
        bench.add_argument(f"--{name}", type=float, default=default, help=f"{unit} ({default})")
    bench.add_argument(
        "--sensing",
        default="oracle",
        metavar="oracle|lidar",
        help="what the controllers sense: the oracle (the true pose; the regions within 5 m, or "
        "the exact distance), or a laser scan and the odometry's estimate (default: oracle)",
    )
    bench.add_argument(
        "--odometry",
        default="fused",
        metavar="fused|wheels|exact",
        help="--sensing lidar: wheel odometry with a gyro's heading, the wheels alone, or exact "
        "(default: fused)",
    )
    lidar_numbers: list[tuple[str, float, str]] = [
        ("lidar-fov", 270.0, "field of view, degrees"),
        ("lidar-range", 30.0, "range, m"),
        ("lidar-noise", 0.01, "range noise, m"),
    ]
    for name, default, unit in lidar_numbers:
        bench.add_argument(f"--{name}", type=float, default=default, help=f"{unit} ({default})")
    bench.add_argument("--lidar-beams", type=int, default=720, help="beams of a scan (720)")
    bench.add_argument(
        "--noise",
        default="none",
        metavar="KEY=VALUE[,...]",
        help="oracle sensing: noisy readings, keys distance (the distance reading's Gaussian "
        "error, sigma in m), odometry (the odometry's drift, sigma as a fraction of the distance "
        "from the start, along and across it; the pose-based controllers then see the regions "
        "placed by the pose they believe) and heading (the heading reading's Gaussian error, "
        "white per sample, sigma in rad), e.g. distance=0.02,odometry=0.01,heading=0.01; keys "
        "left out are zero (default: none, every reading exact; docs/benchmark.md)",
    )
    bench.add_argument(
        "--plant",
        choices=("kinematic", "mujoco"),
        default="kinematic",
        help="what moves the robot: the exact unicycle (kinematic) or MuJoCo's physics (mujoco, "
        "the physics extra; see docs/physics.md)",
    )
    bench.add_argument(
        "--robot",
        choices=("point", "jackal", "turtlebot3"),
        default=None,
        help="the robot: point (kinematic plant) or jackal, turtlebot3 (mujoco plant; default "
        "jackal); a physics robot's footprint radius is the default --robot-radius",
    )
    bench.add_argument(
        "--footprint",
        default="disc",
        metavar="disc|rectangle[:LxW]",
        help="the robot's body the collisions are judged by: the disc of --robot-radius, or a "
        "rectangle L x W m about the robot's centre, its length along the heading (rectangle: a "
        "Jackal's 0.508 x 0.430); with a rectangle --robot-radius defaults to its half-diagonal, "
        "the disc that holds it (default: disc)",
    )
    bench.add_argument(
        "--latency",
        default="none",
        metavar="measured|none|SECONDS",
        help="when each command acts: at once (none, the default), or from the first sample at "
        "or after its measured compute time (measured) or a fixed time in s (SECONDS), the "
        "previous command held until then",
    )
    bench.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "THETA"))
    bench.add_argument(
        "--goal", type=float, nargs="+", metavar="X Y [THETA]", help="goal position (and heading)"
    )
    bench.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local processes (one per core)"
    )
    bench.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler")
    bench.add_argument(
        "--resume", action="store_true", help="run only the cases --out has no results for"
    )
    bench.add_argument(
        "--examples-dir",
        default=None,
        metavar="DIR",
        help="scenario files of the examples suite (default: the examples that ship with "
        "besselnav, as `besselnav examples` lists them)",
    )
    common(bench, "bench-output")
    add_record_option(bench)
    bench.set_defaults(handler=run, options=OPTIONS)


#: The options of ``bench``, by the name of the parameter the library's errors carry.
OPTIONS = {
    "controllers": "--controllers",
    "controller": "--controllers",
    "cases": "--cases",
    "seed": "--seed",
    "robot_radius": "--robot-radius",
    "max_speed": "--max-speed",
    "max_turn_rate": "--max-turn-rate",
    "rate": "--rate",
    "goal_tolerance": "--goal-tolerance",
    "time_limit": "--time-limit",
    "start": "--start",
    "goal": "--goal",
    "resume": "--resume",
    "sensing": "--sensing",
    "odometry": "--odometry",
    "lidar.field_of_view": "--lidar-fov",
    "lidar.beams": "--lidar-beams",
    "lidar.max_range": "--lidar-range",
    "lidar.noise": "--lidar-noise",
    "plant": "--plant",
    "robot": "--robot",
    "latency": "--latency",
    "footprint": "--footprint",
    "footprint.length": "--footprint",
    "footprint.width": "--footprint",
    "noise": "--noise",
    "noise.distance": "--noise distance",
    "noise.odometry": "--noise odometry",
    "noise.heading": "--noise heading",
}

#: How the optional part of the benchmark is installed, from an index and from a checkout.
BENCH_EXTRA = "pip install 'besselnav[bench]' (from a checkout: pip install '.[bench]')"


def check_dependencies(args: argparse.Namespace) -> None:
    """Refuse, in one line naming the install, a run whose libraries are missing: Dask for
    ``--scheduler`` (the ``bench`` extra), Clarabel for ``polar-cbf`` (a dependency of
    besselnav, so missing only from a broken or an older install)."""
    from .. import _validation as check

    if args.scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise check.ParameterError(
                "--scheduler", f"running on a Dask cluster needs Dask: {BENCH_EXTRA}"
            ) from None
    if args.plant == "mujoco":
        from ..physics import require

        require()  # the physics extra, in one line
    if "polar-cbf" in args.controllers:
        try:
            import clarabel  # noqa: F401
        except ImportError:
            raise check.ParameterError(
                "--controllers",
                "polar-cbf needs the Clarabel QP solver, which besselnav's install brings: "
                "pip install clarabel (or install besselnav again: pip install besselnav, from a "
                "checkout pip install .)",
            ) from None


def latency_option(text: str) -> Latency:
    """``--latency``'s value: None for ``none``, ``"measured"``, else a number of seconds >= 0
    (a :class:`besselnav._validation.ParameterError` naming ``--latency`` if it is none of
    these)."""
    from .. import _validation as check
    from ..loop import check_latency

    if text in ("none", "measured"):
        return None if text == "none" else "measured"
    try:
        seconds = float(text)
    except ValueError:
        raise check.ParameterError(
            "--latency", f"must be measured, none or a time in seconds, got {text!r}"
        ) from None
    return check_latency(seconds)


def _robot(args: argparse.Namespace, footprint: Rectangle | None) -> tuple[str, float]:
    """The robot of ``--plant`` and ``--robot`` and the robot radius: ``--robot-radius`` if
    given, else a physics robot's footprint radius or a rectangular footprint's half-diagonal
    (rounded up to the centimetre), else 0.2 m."""
    import math

    robot = args.robot or ("point" if args.plant == "kinematic" else "jackal")
    if args.robot_radius is not None:
        return robot, args.robot_radius
    if robot == "point":
        if footprint is not None:
            return robot, math.ceil(footprint.reach * 100.0) / 100.0
        return robot, 0.2
    from ..physics import ROBOTS

    return robot, math.ceil(ROBOTS[robot].footprint_radius * 100.0) / 100.0


def run(args: argparse.Namespace) -> int:
    """``besselnav bench``: run the suites and write ``bench.json``, ``bench.csv``, ``bench.md``
    and the figures.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    from .. import _validation as check
    from ..bench.noise import NoiseSettings
    from ..bench.report import bench_csv, bench_json, bench_md
    from ..bench.runner import BenchSettings, check_worlds, run_bench
    from ..bench.sensing import SensingSettings
    from ..bench.world import Limits
    from ..core.lidar import LaserScanner
    from ..io.output import output_directory
    from ..loop.footprint import Rectangle
    from .commands import STATUSES_POINTER
    from .examples import examples_directory
    from .figures import write_drawings
    from .progress import Progress
    from .record import bench_bags

    if args.workers < 1:
        raise check.ParameterError("--workers", f"must be at least 1, got {args.workers}")
    check_dependencies(args)
    footprint = Rectangle.parse(args.footprint)
    robot, robot_radius = _robot(args, footprint)
    limits = Limits(
        robot_radius=robot_radius,
        max_speed=args.max_speed,
        max_turn_rate=args.max_turn_rate,
        rate=args.rate,
        goal_tolerance=args.goal_tolerance,
        time_limit=args.time_limit,
    )
    sensing = SensingSettings(
        args.sensing,
        LaserScanner(
            field_of_view=args.lidar_fov,
            beams=args.lidar_beams,
            max_range=args.lidar_range,
            noise=args.lidar_noise,
        ),
        args.odometry,
        NoiseSettings.parse(args.noise),
    )
    settings = BenchSettings(
        sensing=sensing,
        suites=tuple(args.suites),
        controllers=args.controllers,
        cases=args.cases,
        seed=args.seed,
        limits=limits,
        start=tuple(args.start) if args.start else None,
        goal=tuple(args.goal) if args.goal else None,
        examples_dir=args.examples_dir or str(examples_directory()),
        plant=args.plant,
        robot=robot,
        latency=latency_option(args.latency),
        footprint=footprint,
    )
    check_worlds(settings)  # a start or goal inside a region, a broken SDF file: before computing
    progress = Progress.from_args(args)
    out = args.out if args.out is not None else Path("bench-output")
    # Printed by main() on Ctrl-C or SIGTERM: the finished cases stay in OUT/chunks.
    args.resumable = f"the finished cases are kept in {out / 'chunks'}: --resume continues"
    bags = bench_bags(args, out)  # --record: its directory checked before computing
    with output_directory(out, "bench", args.force, state="chunks") as outputs, bags as record:
        with progress.bar("benchmark") as bar:
            results = run_bench(
                settings,
                out,
                workers=args.workers,
                scheduler=args.scheduler,
                resume=args.resume,
                progress=lambda done, total: bar(done / max(1, total)),
            )
        if record is not None:
            record.record(settings, progress)
        from ..plots import bench as bench_plots  # matplotlib only for the figures

        outputs.add_text("bench.json", bench_json(results))
        outputs.add_text("bench.csv", bench_csv(results))
        table = bench_md(results) + f"\n{STATUSES_POINTER}\n"
        outputs.add_text("bench.md", table)
        drawings = [
            (name, partial(draw, results))
            for name, draw in bench_plots.FIGURES
            if bench_plots.applies(name, results)
        ]
        write_drawings(outputs, progress, drawings)
    print(table.split("\n\n")[0])
    print(f"other: a controller's own ending; {STATUSES_POINTER}")
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0
