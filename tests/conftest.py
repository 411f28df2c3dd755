import os

from hypothesis import settings

# Figures are rendered off-screen; set before anything imports matplotlib.
os.environ.setdefault("MPLBACKEND", "Agg")

# Property tests are deterministic in CI: the same examples on every run, so that a submission is
# never rejected, nor a defect let through, by luck. `--hypothesis-profile explore` draws fresh
# random examples, 2,000 per property test (see docs/testing.md); a failure it finds is added to
# the test as an explicit @example and fixed.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile(
    "explore", derandomize=False, max_examples=2000, deadline=None, print_blob=True
)
settings.load_profile("ci")


def _one_worker_compiles_at_a_time() -> None:
    """Under pytest-xdist every worker compiles for itself a kernel missing from numba's on-disk
    cache, and on a cold cache two workers needing one kernel compile it at once (the batch
    kernel: a minute of one core).  An exclusive lock on this file, held while numba's compiler
    lock is, makes the second wait and then load what the first compiled (numba saves to the
    cache before it releases its lock): the time is the same, the work is done once."""
    try:
        import fcntl
    except ImportError:  # not POSIX: each worker compiles on its own, as without the lock
        return
    import threading

    from numba.core import event

    class CompileLock(event.Listener):
        def __init__(self) -> None:
            self.depth = 0  # nested and other threads' acquisitions of numba's compiler lock
            self.guard = threading.Lock()
            self.file = open(__file__, "rb")  # for the worker's lifetime

        def on_start(self, _event: event.Event) -> None:
            with self.guard:
                self.depth += 1
                if self.depth == 1:
                    fcntl.flock(self.file, fcntl.LOCK_EX)

        def on_end(self, _event: event.Event) -> None:
            with self.guard:
                self.depth -= 1
                if self.depth == 0:
                    fcntl.flock(self.file, fcntl.LOCK_UN)

    event.register("numba:compiler_lock", CompileLock())


if os.environ.get("PYTEST_XDIST_WORKER"):
    _one_worker_compiles_at_a_time()
