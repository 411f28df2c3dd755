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
nothing prints a worker's traceback after the caller has gone.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from multiprocessing.context import BaseContext
from typing import TypeVar

Item = TypeVar("Item")
Result = TypeVar("Result")


def _nothing() -> None:
    pass


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _indexed(function: Callable[[Item], Result], numbered: tuple[int, Item]) -> tuple[int, Result]:
    index, item = numbered
    return index, function(item)


def run_in_processes(
    function: Callable[[Item], Result], items: Sequence[Item], workers: int = 1
) -> Iterator[tuple[int, Result]]:
    """``(index, function(items[index]))`` for every item, in the order they complete.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled to the workers), or a ``functools.partial`` of one.
    items : sequence
        Its arguments, each picklable.
    workers : int
        Local processes; 1 (or less) runs every item here, in order.

    An exception in ``function`` is raised here, in the caller, when its item's result is reached.
    """
    if workers <= 1 or len(items) <= 1:
        for index, item in enumerate(items):
            yield index, function(item)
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
    # Pool's exit terminates the workers: an interrupt or an error stops every run at once.
    with context.Pool(min(workers, len(items)), initializer=_ignore_interrupts) as pool:
        yield from pool.imap_unordered(partial(_indexed, function), enumerate(items))
