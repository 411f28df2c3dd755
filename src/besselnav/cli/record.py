"""``--record``: a run written as a ROS 2 bag (``run --record FILE.mcap``, ``bench --record DIR``).

Both are checked before anything is computed (the ``ros`` extra installed, the path writable) and
written whole or not at all: ``run``'s bag is staged beside its final name and renamed once the
command's other files are in place; ``bench``'s bags go to a directory of their own, managed as
every output directory is (:func:`besselnav.io.output.output_directory`).  See docs/ros2.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .._validation import ParameterError


def add_run_option(parser: argparse.ArgumentParser) -> None:
    """``run --record FILE.mcap``."""
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE.mcap",
        help="also write the run as a ROS 2 bag (MCAP; needs the ros extra; docs/ros2.md)",
    )


def add_bench_option(parser: argparse.ArgumentParser) -> None:
    """``bench --record DIR``."""
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write every run as a ROS 2 bag (MCAP) in DIR, one per case and controller; "
        "each run is made again with its every sample kept, which doubles the cost (needs the "
        "ros extra; docs/ros2.md)",
    )


class BagFile:
    """``run``'s bag: written to a temporary name beside ``path``, renamed by :meth:`commit`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.temporary = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
        self.written = False

    def write(self, recording: Any) -> None:
        """Write ``recording`` (:func:`besselnav.ros.bag.write_bag`) to the temporary name.

        Raises
        ------
        ParameterError
            Naming ``--record`` when the file cannot be written.
        """
        from ..ros.bag import write_bag

        try:
            write_bag(recording, self.temporary)
        except OSError as error:
            raise ParameterError(
                "--record", f"cannot write {self.path}: {error.strerror}"
            ) from None
        self.written = True

    def commit(self) -> None:
        """Rename the temporary bag to ``path``, if one was written."""
        if self.written:
            os.replace(self.temporary, self.path)

    def discard(self) -> None:
        """Remove the temporary bag, if there is one (errors ignored)."""
        with contextlib.suppress(OSError):
            self.temporary.unlink(missing_ok=True)


def _check_file(path: Path) -> None:
    from ..ros.extra import typestore

    if path.suffix != ".mcap":
        raise ParameterError("--record", f"name a file ending in .mcap, got {path}")
    if path.is_dir():
        raise ParameterError("--record", f"{path} is a directory")
    parent = path.parent if str(path.parent) else Path()
    if not parent.is_dir():
        raise ParameterError("--record", f"no directory {parent}")
    probe = parent / f".besselnav-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ParameterError("--record", f"cannot write to {parent}: {error.strerror}") from None
    typestore("--record")  # the extra installed: refused now, not after the run


@contextmanager
def bag_file(path: Path | None) -> Iterator[BagFile | None]:
    """``run``'s bag at ``path`` (None: no bag), checked now; it appears only if the block
    completes (and is renamed after every file the block's inner contexts commit)."""
    if path is None:
        yield None
        return
    _check_file(path)
    bag = BagFile(path)
    try:
        yield bag
        bag.commit()
    except BaseException:
        bag.discard()
        raise


class BenchBags:
    """``bench``'s bags, in their own output directory (``outputs``)."""

    def __init__(self, outputs: Any, workers: int) -> None:
        self.outputs = outputs
        self.workers = workers

    def record(self, settings: Any, progress: Any) -> dict[str, str]:
        """Record every run of ``settings`` (:func:`besselnav.ros.bench_record.record_bench`)."""
        import tempfile

        from ..ros.bench_record import record_bench

        directory: Path = self.outputs.directory
        # A scratch directory the workers write into, named as the output layer's temporaries.
        with tempfile.TemporaryDirectory(
            prefix=".bags.", suffix=f".{os.getpid()}.partial", dir=directory
        ) as scratch:

            def keep(name: str, written: Path) -> None:
                self.outputs.add(name, lambda final: os.replace(written, final))

            with progress.bar("recording ROS 2 bags") as bar:
                tick: Callable[[int, int], None] = lambda done, total: bar(done / max(1, total))  # noqa: E731
                return record_bench(settings, Path(scratch), keep, self.workers, tick)


@contextmanager
def bench_bags(args: argparse.Namespace, out: Path) -> Iterator[BenchBags | None]:
    """``bench``'s bag directory (``args.record``; None: no bags), checked now."""
    if args.record is None:
        yield None
        return
    from ..io.output import OutputError, output_directory
    from ..ros.extra import typestore

    typestore("--record")
    if args.record.absolute() == out.absolute():
        raise ParameterError("--record", "give a directory other than --out")
    stack = contextlib.ExitStack()
    try:
        outputs = stack.enter_context(output_directory(args.record, "bench-record", args.force))
    except OutputError as error:  # the output layer names --out: here it is --record
        raise OutputError(str(error).replace("--out:", "--record:", 1)) from None
    with stack:
        yield BenchBags(outputs, args.workers)


__all__ = ["BagFile", "BenchBags", "add_bench_option", "add_run_option", "bag_file", "bench_bags"]
