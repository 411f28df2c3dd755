"""A benchmark's runs as ROS 2 bags: one bag per case and controller (``bench --record DIR``).

The benchmark's chunks keep a run's metrics, not its every sample, so each run is made again
here with its every sample kept: the benchmark is deterministic (its cases come from the seed,
its loop has no clock in it), so the run recorded is the run measured; only the compute times,
which no bag holds, differ.  The runs are spread over ``workers`` processes as the benchmark's
own, and each bag is written to the path the caller staged for it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from ..bench.controllers import make_controller
from ..bench.loop import run_case
from ..bench.runner import BenchSettings, Task, build_case, tasks
from ..io.output import OutputError
from ..studies.parallel import run_in_processes
from .bag import write_bag
from .recording import Listening, from_loop


@dataclass(frozen=True)
class BagJob:
    """One run to record: its case, its controller, the file to write (a staged path)."""

    task: Task
    controller: str
    path: Path

    @property
    def name(self) -> str:
        """The bag's file name: ``SUITE-CASE-CONTROLLER.mcap``."""
        return bag_name(self.task, self.controller)


def bag_name(task: Task, controller: str) -> str:
    """The file name of the bag of ``controller``'s run of ``task``."""
    return f"{task.key}-{controller}.mcap"


def jobs(settings: BenchSettings) -> Iterator[tuple[Task, str]]:
    """Every run of the benchmark, in the order of its results: ``(task, controller)``."""
    for task in tasks(settings):
        for name in settings.controllers:
            yield task, name


def record_one(job: BagJob, settings: BenchSettings) -> str:
    """Run ``job`` with every sample kept and write its bag; the run's status (``"skipped"``
    for a case that could not be built, which has no bag either)."""
    try:
        case = build_case(job.task, settings)
    except ValueError:
        return "skipped"  # the benchmark skips it too (runner.run_task)
    controller = Listening(make_controller(job.controller))
    # The benchmark's sensing where its settings have one (a laser scanner and odometry), as
    # runner.run_task runs the case.
    sensing = getattr(settings, "sensing", None)
    options = {} if sensing is None else {"sensing": sensing}
    # And its latency, so that a bag shows the run of bench.json (with --latency measured the
    # recording's own compute times decide when its commands act: it may differ).
    latency = getattr(settings, "latency", None)
    if latency is not None:
        options["latency"] = latency
    record = run_case(controller, case, settings.limits, **options)
    try:
        write_bag(from_loop(record, case, controller), job.path)
    except OSError as error:  # one line naming the bag (OutputError pickles from a worker)
        raise OutputError(f"--record: cannot write {job.name}: {error.strerror or error}") from None
    return record.status


def record_bench(
    settings: BenchSettings,
    scratch: Path,
    keep: Callable[[str, Path], None],
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, str]:
    """Record every run of ``settings``: each bag is written in the directory ``scratch`` and
    handed to ``keep(name, path)`` as its run completes (a case the benchmark skips has none);
    returns each run's bag name with its status, in the order of the benchmark's results."""
    todo = [BagJob(task, name, scratch / bag_name(task, name)) for task, name in jobs(settings)]
    statuses: dict[str, str] = {}
    run = partial(record_one, settings=settings)
    for done, (index, status) in enumerate(run_in_processes(run, todo, workers), start=1):
        job = todo[index]
        statuses[job.name] = status
        if status != "skipped":
            keep(job.name, job.path)
        if progress is not None:
            progress(done, len(todo))
    return {job.name: statuses[job.name] for job in todo}


__all__ = ["BagJob", "bag_name", "jobs", "record_bench", "record_one"]
