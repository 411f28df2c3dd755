"""Running the benchmark: cases spread over processes or a Dask cluster, chunks, resume, summary.

The unit of work is one case of one suite: a worker builds the case from the seed (its world, its
start and goal, its shortest path) and runs every controller on it.  Each finished case is written
at once as a chunk (``chunks/SUITE-INDEX.json``, atomically), so a benchmark that is killed and
started again with ``resume`` runs only the cases that have no chunk; the results and the summary
are always computed from the chunks, in the order of the suites and cases, so they do not depend on
how many workers ran them, or where.  Only the compute-time fields (``compute_us_*``,
``deadline_misses``) are measured on the machine and differ between runs, and with
``latency="measured"`` the runs themselves.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validation as check
from ..loop import Latency, check_latency
from ..loop.footprint import Rectangle
from ..studies.parallel import run_in_processes
from . import metrics
from .controllers import CONTROLLERS, make_controller
from .loop import RunRecord, check_plant, run_case
from .sdf import SdfError, load_sdf
from .sensing import SensingSettings
from .shortest import shortest_path
from .suites import BUILT_IN, SuiteError, cylinder_course, example_case, random_circles
from .world import Case, Limits, World, inflate

#: Paths kept (downsampled to this many points) for the gallery, for the first cases of a suite.
GALLERY_CASES = 3
#: Points each gallery path is downsampled to.
GALLERY_POINTS = 400
#: How long (simulated) each controller first runs in a process before its measured runs.
WARM_UP_SECONDS = 2.0
#: Fields that are measured (time on this machine), not computed: they differ between runs.
MEASURED = ("compute_us_median", "compute_us_p99", "compute_us_max", "deadline_misses")
#: The summary's measured fields (per controller and suite).
SUMMARY_MEASURED = ("compute_us_median", "compute_us_max", "deadline_misses", "runs_missing")


@dataclass(frozen=True)
class BenchSettings:
    """What to run.

    Parameters
    ----------
    suites : sequence of str
        Built-in suite names (``random-circles``, ``cylinder-course``, ``examples``) or paths to a
        Gazebo SDF world file or a directory of them.
    controllers : sequence of str
        Names from :data:`besselnav.bench.controllers.CONTROLLERS`.
    cases : int
        Cases per built-in random suite (``examples`` and SDF suites have their own count).
    seed : int
    limits : Limits
    start, goal : tuple or None
        For SDF worlds: the start pose ``(x, y, theta)`` and the goal ``(x, y)`` or
        ``(x, y, theta)``.
    examples_dir : str
        Where the ``examples`` suite reads its scenario files.
    sensing : SensingSettings
        What the controllers sense (:mod:`.sensing`): the oracle (default; exact, or noisy as
        its ``noise`` says, :mod:`.noise`) or a laser scanner and odometry.
    plant : str
        The plant every run moves (:data:`besselnav.loop.PLANTS`): ``"kinematic"`` (the exact
        unicycle) or ``"mujoco"`` (:mod:`besselnav.physics`).
    robot : str
        ``"point"`` (the kinematic plant's robot), or a physics robot's name
        (:data:`besselnav.physics.ROBOTS`).
    latency : None, "measured" or float
        When each command acts (:class:`besselnav.loop.LoopSettings`): None (the default), at
        once; ``"measured"``, after the call's measured time; a float, after that many seconds.
    footprint : Rectangle, optional
        The robot's body the collisions are judged by (:mod:`besselnav.loop.footprint`): None
        (the default), the disc of ``limits.robot_radius``; a rectangle on the kinematic plant
        only (a physics robot's body is its own).
    """

    suites: tuple[str, ...]
    controllers: tuple[str, ...]
    cases: int = 20
    seed: int = 0
    limits: Limits = field(default_factory=Limits)
    start: tuple[float, float, float] | None = None
    goal: tuple[float, ...] | None = None
    examples_dir: str = "examples"
    sensing: SensingSettings = field(default_factory=SensingSettings)
    plant: str = "kinematic"
    robot: str = "point"
    latency: Latency = None
    footprint: Rectangle | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "latency", check_latency(self.latency))
        check_plant(self.plant, self.robot)
        if self.footprint is not None and self.plant != "kinematic":
            raise check.ParameterError(
                "footprint",
                f"the {self.plant} plant's robot touches the obstacles with its own body; a "
                "footprint is judged on the kinematic plant",
            )
        if not self.suites:
            raise check.ParameterError("suites", "name at least one suite")
        for name in self.controllers:
            make_controller(name)  # unknown names: a did-you-mean error
        if not self.controllers:
            raise check.ParameterError("controllers", "name at least one controller")
        check.integer_at_least("cases", self.cases, 1)
        check.integer_at_least("seed", self.seed, 0)
        paths = [s for s in self.suites if s not in BUILT_IN]
        for name in paths:
            if not Path(name).exists():
                import difflib

                close = difflib.get_close_matches(name, BUILT_IN, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise check.ParameterError(
                    "suite",
                    f"unknown suite {name!r}{hint}: not one of {', '.join(BUILT_IN)}, "
                    "nor an SDF file or directory",
                )
        if paths and (self.start is None or self.goal is None):
            raise check.ParameterError(
                "start", "an SDF world needs --start X Y THETA and --goal X Y"
            )
        if (self.start is not None or self.goal is not None) and not paths:
            raise check.ParameterError("start", "--start and --goal apply to SDF worlds only")
        if self.goal is not None and len(self.goal) not in (2, 3):
            raise check.ParameterError("goal", "give X Y or X Y THETA")

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dictionary (what :meth:`fingerprint` hashes and the run
        writes beside its chunks): every field, except the oracle's exact sensing and the
        kinematic plant's point robot, which are left out so that the fingerprints of runs made
        before those options existed are unchanged."""
        data = asdict(self)
        data["suites"], data["controllers"] = list(self.suites), list(self.controllers)
        # The oracle's settings are written as before lidar sensing existed: their fingerprint,
        # and so --resume into an older run's chunks, is unchanged.  Its noise, where there is
        # one, is written (and so fingerprinted): chunks of another noise are never resumed.
        if self.sensing.mode == "oracle" and self.sensing.noise.zero:
            del data["sensing"]
        elif self.sensing.mode == "oracle":
            data["sensing"] = {
                "mode": "oracle",
                "noise": self.sensing.noise.to_dict(),
                "description": self.sensing.describe(),
            }
        else:
            data["sensing"] = {
                "mode": self.sensing.mode,
                "odometry": self.sensing.odometry,
                "scanner": self.sensing.scanner.to_dict(),
                "description": self.sensing.describe(),
            }
        # The kinematic plant's point robot is left out: the settings (and the fingerprint that
        # resumes chunks) of every run before the physics plant stay what they were.
        if self.plant == "kinematic" and self.robot == "point":
            del data["plant"], data["robot"]
        # Likewise commands that act at once (no latency): the settings of every run before it.
        if self.latency is None:
            del data["latency"]
        # And the disc of the robot's radius (no footprint): the settings of every run before it.
        if self.footprint is None:
            del data["footprint"]
        else:
            data["footprint"] = self.footprint.to_dict()
        return data

    def fingerprint(self) -> str:
        """A hash of the settings: chunks are resumed only into the same settings."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Task:
    """One case to build and run: its suite and index (and, for files, the file)."""

    suite: str
    index: int
    source: str = ""

    @property
    def key(self) -> str:
        """The case's name, ``SUITE-INDEX`` with a five-digit index (for a file suite, the last part
        of its path), e.g. ``random-circles-00042``."""
        return f"{Path(self.suite).name if self.source else self.suite}-{self.index:05d}"


def tasks(settings: BenchSettings) -> list[Task]:
    """Every case of the benchmark, in the order of the results."""
    out: list[Task] = []
    for suite in settings.suites:
        if suite in ("random-circles", "cylinder-course"):
            out += [Task(suite, i) for i in range(settings.cases)]
        elif suite == "examples":
            files = sorted(Path(settings.examples_dir).glob("*.toml"))
            if not files:
                raise SuiteError(f"examples: no scenario files in {settings.examples_dir}")
            out += [Task(suite, i, str(f)) for i, f in enumerate(files)]
        else:
            path = Path(suite)
            files = sorted(path.glob("*.sdf")) + sorted(path.glob("*.world"))
            files = [path] if path.is_file() else files
            if not files:
                raise SuiteError(f"{suite}: no .sdf or .world files")
            out += [Task(suite, i, str(f)) for i, f in enumerate(files)]
    return out


def build_case(task: Task, settings: BenchSettings) -> Case:
    """The case of ``task``, from the seed (or its file)."""
    limits = settings.limits
    if task.suite == "random-circles":
        return random_circles(task.index, settings.seed, limits)
    if task.suite == "cylinder-course":
        return cylinder_course(task.index, settings.seed, limits)
    if task.suite == "examples":
        return example_case(Path(task.source), task.index, limits)
    return sdf_case(task, settings)


def sdf_case_world(task: Task, settings: BenchSettings) -> World:
    """The inflated world of an SDF task, with its start and goal checked to be free."""
    loaded = load_sdf(task.source)
    assert settings.start is not None and settings.goal is not None
    regions = tuple(inflate(r, settings.limits.robot_radius) for r in loaded.regions)
    start, goal = settings.start, settings.goal
    points = np.array([start[:2], goal[:2]])
    world = World(regions, _bounds(regions, points), name=Path(task.source).stem)
    for name, point in (("start", start[:2]), ("goal", goal[:2])):
        if float(world.clearance(np.asarray(point, dtype=float))) < 0.0:
            raise SuiteError(
                f"{task.source}: the {name} {tuple(point)} lies inside a region "
                f"(grown by the robot radius {settings.limits.robot_radius} m)"
            )
    return world


def sdf_case(task: Task, settings: BenchSettings) -> Case:
    """The case of an SDF task: its inflated world, the start and goal of ``settings`` (m, m, rad;
    checked free) and the exact shortest path's length (m) for the ratios.
    """
    world = sdf_case_world(task, settings)
    assert settings.start is not None and settings.goal is not None
    start, goal = settings.start, settings.goal
    path = shortest_path(world, start[:2], (goal[0], goal[1]))
    goal_theta = goal[2] if len(goal) == 3 else None
    return Case(
        task.suite, task.index, world, start, (goal[0], goal[1]), goal_theta, shortest=path.length
    )


def _bounds(regions: Sequence[Any], points: np.ndarray) -> tuple[float, float, float, float]:
    xs, ys = list(points[:, 0]), list(points[:, 1])
    for r in regions:
        if hasattr(r, "radius"):
            xs += [r.x - r.radius, r.x + r.radius]
            ys += [r.y - r.radius, r.y + r.radius]
        elif hasattr(r, "vertices"):
            xs += list(r.vertices[:, 0])
            ys += list(r.vertices[:, 1])
    return (min(xs) - 0.5, max(xs) + 0.5, min(ys) - 0.5, max(ys) + 0.5)


def check_worlds(settings: BenchSettings) -> None:
    """Refuse, before anything is computed, SDF worlds that cannot be read and a start or goal
    that lies inside one of their regions (one line naming the file)."""
    for task in tasks(settings):
        if task.suite not in BUILT_IN:
            sdf_case_world(task, settings)


def run_task(task: Task, settings: BenchSettings) -> dict[str, Any]:
    """Build the case of ``task`` and run every controller on it: the chunk (JSON-ready)."""
    try:
        case = build_case(task, settings)
    except (SuiteError, SdfError, ValueError) as error:
        return {"task": asdict(task), "skipped": str(error), "runs": []}
    runs = []
    keep_path = task.index < GALLERY_CASES
    for name in settings.controllers:
        _warm_up(name, case, settings)
        record = _run(name, case, settings, settings.limits)
        run = record.to_dict()
        # A success ends anywhere within the goal tolerance, so the shortest path it could have
        # taken is at least the shortest path to the goal less the tolerance (triangle inequality),
        # and exactly that when the last stretch is straight: the denominator of the ratio.
        reach = case.shortest - settings.limits.goal_tolerance
        ratio = record.path_length / reach if reach > 0 else math.nan
        speed = settings.limits.max_speed
        taken = metrics.time_ratio(record.time, case.shortest, speed)
        scored = metrics.score(record.success, record.time, case.shortest, speed)
        run.update(
            {
                "suite": task.suite,
                "case": task.index,
                "world": case.world.name,
                "density": None if math.isnan(case.density) else case.density,
                "shortest": case.shortest if math.isfinite(case.shortest) else None,
                "path_ratio": ratio if record.success and math.isfinite(ratio) else None,
                "time_ratio": taken if record.success and math.isfinite(taken) else None,
                "score": scored if math.isfinite(scored) else None,
            }
        )
        if keep_path:
            step = max(1, len(record.x) // GALLERY_POINTS)
            # The heading too: the gallery turns a rectangular footprint with it.
            run["path"] = [
                record.x[::step].tolist(),
                record.y[::step].tolist(),
                record.theta[::step].tolist(),
            ]
        runs.append(run)
    chunk: dict[str, Any] = {"task": asdict(task), "runs": runs}
    if keep_path:
        chunk["world"] = describe_world(case)
    return chunk


#: What :func:`_warm_up` has run in this process: controller, plant, robot, sensing.
_WARMED: set[tuple[str, str, str, str]] = set()


def _warm_up(name: str, case: Case, settings: BenchSettings) -> None:
    """Run controller ``name`` once on ``case`` for :data:`WARM_UP_SECONDS`, unmeasured, if this
    process has not run it yet.

    Its first steps in a fresh process compile its numba kernels (tens of seconds for mppi's
    rollouts when the on-disk cache is cold). Timed as a control step, that compile would be the
    run's longest step and a string of deadline misses, and under ``--latency`` a command held
    back by it. The warm-up compiles what its first 2 s reach (the first plan, the rollouts, the
    scan's casting and costmap); a kernel first needed later in a run (a re-route, a contact)
    still compiles inside it. The warm-up's record is dropped: the measured run is made afresh,
    with a new controller, as if it were the first.
    """
    key = (name, settings.plant, settings.robot, settings.sensing.mode)
    if key in _WARMED:
        return
    _run(name, case, settings, replace(settings.limits, time_limit=WARM_UP_SECONDS))
    _WARMED.add(key)


def _run(name: str, case: Case, settings: BenchSettings, limits: Limits) -> RunRecord:
    """A new controller ``name`` run on ``case`` under ``limits`` and the rest of ``settings``."""
    return run_case(
        make_controller(name),
        case,
        limits,
        settings.plant,
        settings.robot,
        sensing=settings.sensing,
        latency=settings.latency,
        footprint=settings.footprint,
    )


def describe_world(case: Case) -> dict[str, Any]:
    """The case's world for the gallery: regions (as scenario-file dicts), start, goal, bounds."""
    return {
        "name": case.world.name,
        "bounds": list(case.world.bounds),
        "regions": [r.to_dict() for r in case.world.regions],
        "start": list(case.start),
        "goal": list(case.goal),
    }


def _write_json(path: Path, data: Any) -> None:
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(json.dumps(data, allow_nan=False))
    os.replace(partial, path)


def run_bench(
    settings: BenchSettings,
    out: Path,
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run ``settings`` into ``out/chunks`` and return the results (see :func:`collect`).

    Parameters
    ----------
    settings : BenchSettings
        Suites, controllers, cases, seed and limits.
    out : Path
        The output directory; chunks are written to ``out/chunks`` as they complete.
    workers : int
        Local processes (1: in this process).
    scheduler : str, optional
        The address of a Dask scheduler to run the cases on instead.
    resume : bool
        Cases that already have a chunk for the same settings are not run again.
    progress : callable, optional
        Called with ``(done, total)`` cases.

    Returns
    -------
    dict
        ``{"settings", "runs", "summary", ...}``, as ``bench.json`` holds it.
    """
    chunks = out / "chunks"
    chunks.mkdir(parents=True, exist_ok=True)
    stamp = chunks / "settings.json"
    fingerprint = settings.fingerprint()
    if resume and stamp.exists():
        if json.loads(stamp.read_text()).get("fingerprint") != fingerprint:
            raise check.ParameterError(
                "resume", f"{out} holds a benchmark with other settings; run without --resume"
            )
    else:
        for old in chunks.glob("*.json"):
            old.unlink()
    _write_json(stamp, {"fingerprint": fingerprint, "settings": settings.to_dict()})
    todo = [t for t in tasks(settings) if not (resume and (chunks / f"{t.key}.json").exists())]
    total, done = len(tasks(settings)), len(tasks(settings)) - len(todo)
    if progress:
        progress(done, total)
    for task, chunk in _execute(todo, settings, workers, scheduler):
        _write_json(chunks / f"{task.key}.json", chunk)
        done += 1
        if progress:
            progress(done, total)
    return collect(settings, out)


def _execute(
    todo: list[Task], settings: BenchSettings, workers: int, scheduler: str | None
) -> Iterator[tuple[Task, dict[str, Any]]]:
    if scheduler is not None:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        with Client(scheduler) as client:  # type: ignore[no-untyped-call]
            futures = {client.submit(run_task, t, settings, pure=False): t for t in todo}
            for future in dask_completed(futures):  # type: ignore[no-untyped-call]
                yield futures[future], future.result()
    else:
        run = partial(run_task, settings=settings)
        for index, chunk in run_in_processes(run, todo, workers):
            yield todo[index], chunk


def collect(settings: BenchSettings, out: Path) -> dict[str, Any]:
    """The results from the chunks in ``out/chunks``: settings, runs in order, summary."""
    runs: list[dict[str, Any]] = []
    skipped: list[str] = []
    worlds: list[dict[str, Any]] = []
    for task in tasks(settings):
        path = out / "chunks" / f"{task.key}.json"
        if not path.exists():
            continue
        chunk = json.loads(path.read_text())
        if "skipped" in chunk:
            skipped.append(chunk["skipped"])
        runs += chunk["runs"]
        if "world" in chunk:
            worlds.append({"suite": task.suite, "case": task.index, **chunk["world"]})
    return {
        "settings": {**settings.to_dict(), "skipped": skipped},
        "runs": [{k: v for k, v in r.items() if k != "path"} for r in runs],
        "summary": summarise(runs, settings),
        "paired": metrics.paired(runs, settings.controllers, settings.seed),
        "_gallery": {"worlds": worlds, "paths": [r for r in runs if "path" in r]},
    }


def summarise(runs: list[dict[str, Any]], settings: BenchSettings) -> dict[str, Any]:
    """``{controller: {suite: {success, collision, timeout, stuck, other, time_median,
    path_ratio_median, time_ratio_median, score_mean, clearance_median, effort_median,
    jerk_median, compute_us_median, compute_us_max, deadline_misses, runs_missing, runs, success_ci,
    path_ratio_ci, time_ratio_ci}}}``, shares
    as fractions; the medians over successes (``jerk_median`` is the runs' mean ``|dv/dt|``), the
    score's mean over every run that has one, 95 % intervals (Wilson's for the success rate, the
    bootstrap's for the medians; :mod:`.metrics`); the deadline misses summed over every run,
    the runs with at least one, and the longest call of any run (µs)."""
    summary: dict[str, Any] = {}
    for controller in settings.controllers:
        summary[controller] = {}
        for suite in dict.fromkeys(r["suite"] for r in runs):
            mine = [r for r in runs if r["controller"] == controller and r["suite"] == suite]
            if not mine:
                continue
            count = len(mine)
            shares = {
                status: sum(r["status"] == status for r in mine) / count
                for status in ("success", "collision", "timeout", "stuck")
            }
            shares["other"] = 1.0 - sum(shares.values())
            successes = [r for r in mine if r["status"] == "success"]
            summary[controller][suite] = {
                **shares,
                "time_median": metrics.median([r["time"] for r in successes]),
                "path_ratio_median": metrics.median([r["path_ratio"] for r in successes]),
                "time_ratio_median": metrics.median([r.get("time_ratio") for r in successes]),
                "score_mean": metrics.mean([r.get("score") for r in mine]),
                "clearance_median": metrics.median([r["min_clearance"] for r in successes]),
                "effort_median": metrics.median([r["effort"] for r in successes]),
                "jerk_median": metrics.median([r["mean_abs_dv"] for r in successes]),
                "success_ci": metrics.success_interval(len(successes), count),
                "path_ratio_ci": metrics.median_interval(
                    [r["path_ratio"] for r in successes], settings.seed
                ),
                "time_ratio_ci": metrics.median_interval(
                    [r.get("time_ratio") for r in successes], settings.seed
                ),
                "compute_us_median": metrics.median([r["compute_us_median"] for r in mine]),
                "compute_us_max": max(
                    (r["compute_us_max"] for r in mine if r.get("compute_us_max") is not None),
                    default=None,
                ),
                # None where no run recorded them (chunks written before they were measured).
                "deadline_misses": (
                    sum(r.get("deadline_misses", 0) for r in mine)
                    if any("deadline_misses" in r for r in mine)
                    else None
                ),
                "runs_missing": sum(r.get("deadline_misses", 0) > 0 for r in mine),
                "runs": count,
            }
    return summary


def controller_names() -> list[str]:
    """The names ``--controllers`` takes, in the benchmark's order."""
    return list(CONTROLLERS)
