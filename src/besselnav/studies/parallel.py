"""Independent runs spread over local worker processes, results in completion order.

The studies and the benchmark run many cases that share nothing; :func:`run_in_processes` maps a
function over them with a pool of ``workers`` processes (in this process for ``workers <= 1``),
yielding each item's index with its result as it completes, so that a caller can show progress
and put the results back in order.

Worker processes start from ``forkserver`` (``spawn`` where it is missing), not ``fork``: the
caller may run threads (progress bars, numba's), and a forked child can inherit a lock one of them
held.  The server imports the mapped function's module before it forks any worker, so that the
workers share that import.  Workers ignore SIGINT, so a Ctrl-C reaches the caller alone, and the
pool is terminated (its workers killed, queued items dropped) as soon as the caller stops reading:
on an exception, an interrupt or an early exit, nothing keeps computing in the background, and
nothing prints a worker's traceback after the caller has gone.  A caller that shows progress can
also follow the items being run: each worker reports its item's fraction done in shared memory,
which the caller reads while it waits.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from multiprocessing.context import BaseContext
from typing import Any, TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")


def _nothing() -> None:
    pass


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _indexed(function: Callable[[Item], Result], numbered: tuple[int, Item]) -> tuple[int, Result]:
    index, item = numbered
    return index, function(item)


#: In a worker of a pool that reports progress: the shared slots and this worker's slot.
_SLOTS: tuple[Any, int] | None = None
#: How often the caller looks at the workers' progress while it waits for a result, s.
POLL_INTERVAL = 0.5


def _start_reporting(slots: Any, claimed: Any) -> None:
    """A worker's start: ignore Ctrl-C, and claim a slot to report its item's progress in."""
    global _SLOTS
    _ignore_interrupts()
    with claimed.get_lock():
        slot = claimed.value
        claimed.value += 1
    _SLOTS = (slots, slot)


def _indexed_reporting(
    function: Callable[[Item, Callable[[float], None]], Result], numbered: tuple[int, Item]
) -> tuple[int, Result]:
    index, item = numbered
    assert _SLOTS is not None
    slots, slot = _SLOTS

    def report(fraction: float) -> None:
        with slots.get_lock():
            slots[2 * slot], slots[2 * slot + 1] = float(index), fraction

    report(0.0)
    result = function(item, report)
    with slots.get_lock():
        slots[2 * slot + 1] = -1.0  # idle
    return index, result


def run_in_processes(
    function: Callable[..., Result],
    items: Sequence[Item],
    workers: int = 1,
    running: Callable[[dict[int, float]], None] | None = None,
) -> Iterator[tuple[int, Result]]:
    """``(index, function(items[index]))`` for every item, in the order they complete.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled to the workers), or a ``functools.partial`` of one;
        with ``running``, called as ``function(item, progress)``, ``progress`` taking the
        fraction of the item done.
    items : sequence
        Its arguments, each picklable.
    workers : int
        Local processes; 1 (or less) runs every item here, in order.
    running : callable, optional
        Called with ``{index: fraction done}`` of the items being run: in this process at each
        report, from a pool about every :data:`POLL_INTERVAL` seconds while the caller waits (a
        long item moves a progress bar before it ends).

    An exception in ``function`` is raised here, in the caller, when its item's result is reached.
    """
    if workers <= 1 or len(items) <= 1:
        for index, item in enumerate(items):
            if running is None:
                yield index, function(item)
            else:
                yield index, function(item, partial(_one_running, running, index))
        return
    context: BaseContext
    if "forkserver" in multiprocessing.get_all_start_methods():
        server = context = multiprocessing.get_context("forkserver")
        # The server imports the function's module once and forks the workers from it, rather
        # than each worker importing it (numpy, scipy, the package: seconds) on its own.
        server.set_forkserver_preload([getattr(function, "func", function).__module__])
        # Wait for the server (and its import) with a process that carries nothing.  Interrupted
        # here, it just runs later; a pool's worker started by a server still importing would
        # run after this process had gone, and fail loudly on its vanished queues.
        ready = server.Process(target=_nothing)
        ready.start()
        ready.join()
    else:
        context = multiprocessing.get_context("spawn")
    processes = min(workers, len(items))
    if running is None:
        # Pool's exit terminates the workers: an interrupt or an error stops every run at once.
        with context.Pool(processes, initializer=_ignore_interrupts) as pool:
            yield from pool.imap_unordered(partial(_indexed, function), enumerate(items))
        return
    # Each worker reports (item index, fraction; -1 when idle) in its own pair of shared slots.
    slots = context.Array("d", [0.0, -1.0] * processes)
    claimed = context.Value("i", 0)
    with context.Pool(processes, initializer=_start_reporting, initargs=(slots, claimed)) as pool:
        results = pool.imap_unordered(partial(_indexed_reporting, function), enumerate(items))
        finished: set[int] = set()
        while len(finished) < len(items):
            try:
                index, result = results.next(timeout=POLL_INTERVAL)
            except multiprocessing.TimeoutError:
                with slots.get_lock():
                    pairs = [(int(slots[2 * k]), slots[2 * k + 1]) for k in range(processes)]
                running({i: f for i, f in pairs if f >= 0.0 and i not in finished})
                continue
            finished.add(index)
            yield index, result


def _one_running(running: Callable[[dict[int, float]], None], index: int, fraction: float) -> None:
    running({index: fraction})
