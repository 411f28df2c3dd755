"""Output directories: one command's files, checked before anything is computed, left whole or not
at all.

A directory holds the output of one command.  :func:`output_directory` checks that it can be
written before the command computes anything (so that a long computation never ends in "cannot
write"), and refuses a directory holding files besselnav did not write, unless forced.  Every file
is written under a temporary name in the directory and renamed into place only when all files of
the run exist; then the files of the previous run that the new one did not write are removed, so
the directory holds exactly the new run's files, and the manifest (:data:`MANIFEST`, the record of
which files besselnav wrote) is replaced.  On any error or interrupt the temporaries are removed,
and so are the directories this module created.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import signal
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..result import SimulationResult

Writer = Callable[[Path], None]

#: The columns of ``trajectory.csv``: s, m, m, rad, m/s, rad/s, m, and the segment's index.
TRAJECTORY_COLUMNS = ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment")
#: Added (after ``segment``) when the run filtered its heading: the raw reading and the estimate.
HEADING_FILTER_COLUMNS = ("heading_reading", "heading_estimate")

#: The file naming the files besselnav wrote into a directory, and the command that wrote them.
MANIFEST = ".besselnav-output.json"
# Temporaries of a run: ``.<stem>.<pid>.partial<suffix>`` (see OutputSet.add); any left by a run
# killed outright (SIGKILL) are the package's own and removed by the next run.
_PARTIAL = re.compile(r"^\..*\.\d+\.partial(\.[^.]*)?$")
_PROBE_PREFIX = ".besselnav-probe-"


class OutputError(ValueError):
    """An output directory that cannot be used or written: one line naming the path."""


def trajectory_columns(result: SimulationResult) -> tuple[str, ...]:
    """The header of ``trajectory.csv``: the heading filter's columns only when it ran."""
    if result.heading_reading is None:
        return TRAJECTORY_COLUMNS
    return TRAJECTORY_COLUMNS + HEADING_FILTER_COLUMNS


def trajectory_rows(result: SimulationResult) -> Iterator[list[str]]:
    """Rows of ``trajectory.csv``: full precision (``repr``), ``inf`` clearance without regions,
    ``nan`` where a row has no heading reading (the last)."""
    columns = [getattr(result, name) for name in TRAJECTORY_COLUMNS]
    extra = [getattr(result, name) for name in trajectory_columns(result)[len(columns) :]]
    for row in zip(*columns, *extra, strict=True):
        cells = [repr(float(v)) for v in row]
        cells[len(columns) - 1] = str(int(row[len(columns) - 1]))
        yield cells


def _ours(name: str, previous: set[str]) -> bool:
    return (
        name == MANIFEST
        or name in previous
        or name.startswith(_PROBE_PREFIX)
        or bool(_PARTIAL.match(name))
    )


def _read_manifest(directory: Path) -> tuple[str, set[str]] | None:
    """The command of a previous besselnav run into ``directory`` and the files it wrote, or
    None without a manifest."""
    try:
        data = json.loads((directory / MANIFEST).read_text(encoding="utf-8"))
        command, files = data["command"], data["files"]
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return None  # unreadable or not ours: treated as a foreign file
    if not isinstance(files, list) or not all(isinstance(f, str) and "/" not in f for f in files):
        return None
    return str(command), set(files)


@contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while files are renamed or removed, so that an interrupt cannot
    leave half a run's files in place; a signal that arrives meanwhile is delivered after."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not on POSIX
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    before = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


class OutputSet:
    """Files staged for one run in one directory; see :func:`output_directory`."""

    def __init__(self, directory: Path, command: str, previous: set[str]) -> None:
        self.directory = directory
        self.command = command
        self._previous = previous
        self._staged: list[tuple[Path, Path]] = []

    @property
    def written(self) -> list[Path]:
        """Final paths of the files staged so far (the manifest aside)."""
        return [final for _, final in self._staged if final.name != MANIFEST]

    def add(self, name: str, write: Writer) -> Path:
        """Stage ``name``: ``write`` is called with the temporary path to fill.

        Raises
        ------
        OutputError
            When the file cannot be written (disk full, permissions, ...), naming it.
        """
        temporary, final = self.stage(name)
        try:
            write(temporary)
        except OSError as error:
            raise OutputError(f"cannot write {final}: {error.strerror or error}") from None
        return final

    def stage(self, name: str) -> tuple[Path, Path]:
        """Stage ``name`` without writing it: its temporary path (for a writer elsewhere, such as
        a forked process; it is removed with the others if the run does not complete) and its
        final path."""
        final = self.directory / name
        # Same directory (so the rename is atomic), same suffix (writers infer formats from it).
        temporary = final.with_name(f".{final.stem}.{os.getpid()}.partial{final.suffix}")
        self._staged.append((temporary, final))
        return temporary, final

    def add_text(self, name: str, text: str) -> Path:
        """Stage the text file ``name`` with ``text`` (UTF-8); its final path.

        Raises
        ------
        OutputError
            When the file cannot be written, naming it.
        """

        def write(path: Path) -> None:
            path.write_text(text, encoding="utf-8")

        return self.add(name, write)

    def add_json(self, name: str, data: Any) -> Path:
        """Stage the JSON file ``name`` with ``data`` (indented by 2, a newline at the end); its
        final path.

        Raises
        ------
        OutputError
            When the file cannot be written, naming it.
        ValueError
            Where ``data`` holds a NaN or an infinity (strict JSON has neither).
        """

        def write(path: Path) -> None:
            path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")

        return self.add(name, write)

    def add_csv(self, name: str, result: SimulationResult) -> Path:
        """The samples of a run, one row each (see :func:`trajectory_rows`)."""

        def write(path: Path) -> None:
            with path.open("w", newline="", encoding="utf-8") as stream:
                writer = csv.writer(stream)
                writer.writerow(trajectory_columns(result))
                writer.writerows(trajectory_rows(result))

        return self.add(name, write)

    def _commit(self) -> None:
        names = sorted(final.name for _, final in self._staged)
        manifest = {"command": self.command, "files": names}
        self.add_json(MANIFEST, manifest)
        try:
            for temporary, final in self._staged:
                os.replace(temporary, final)
        except OSError as error:
            raise OutputError(f"cannot write {self.directory}: {error.strerror}") from None
        # The previous run's files that this one did not rewrite: stale now.
        for stale in sorted(self._previous - set(names)):
            with contextlib.suppress(OSError):
                (self.directory / stale).unlink()

    def _discard(self) -> None:
        for temporary, _ in self._staged:
            with contextlib.suppress(OSError):
                temporary.unlink(missing_ok=True)


@contextmanager
def output_directory(
    directory: Path,
    command: str,
    force: bool = False,
    state: str | None = None,
    products: Collection[str] = (),
) -> Iterator[OutputSet]:
    """Check ``directory`` for ``command``'s output, then stage files there; they appear only if
    the block completes.

    ``state`` names a sub-directory that the command keeps across runs and interrupts (the
    benchmark's finished chunks, from which ``--resume`` continues): it counts as the package's
    own and is never removed here.  ``products`` names the files that what the command wrote
    makes (the objects and program of the Makefile ``export-c`` writes): in a directory whose
    manifest is this command's they count as its own, and a new run removes them, since they
    were built from the files it replaces.

    Enter this before computing: the directory is created (with its parents) and probed for
    writing at once, and an existing directory holding files besselnav did not write (no entry
    in its manifest) is refused unless ``force`` (those files are then kept beside the new ones).
    A previous besselnav run's files are replaced; its files the new run does not write are
    removed.  On an error or an interrupt inside the block, nothing new is left: no temporaries,
    and no directory this call created.

    Raises
    ------
    OutputError
        For a path that is not a directory, cannot be created or written, or holds foreign files.
    """
    if directory.exists() and not directory.is_dir():
        raise OutputError(f"--out: {directory} exists and is not a directory")
    created = _missing_parents(directory)
    previous: set[str] = set()
    try:
        if created:
            directory.mkdir(parents=True)
        else:
            manifest = _read_manifest(directory)
            if manifest is not None:
                previous = set(manifest[1])
                if manifest[0] == command:
                    previous |= {name for name in products if (directory / name).is_file()}
            foreign = sorted(
                p.name
                for p in directory.iterdir()
                if not _ours(p.name, previous) and not (p.name == state and p.is_dir())
            )
            if foreign and not force:
                shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
                raise OutputError(
                    f"--out: {directory} holds {len(foreign)} file(s) besselnav did not write "
                    f"({shown}); choose another directory, or --force to write there anyway"
                )
            for leftover in directory.iterdir():
                if _PARTIAL.match(leftover.name):
                    leftover.unlink()
        _probe(directory)
    except OSError as error:
        _remove_created(created)
        raise OutputError(
            f"--out: cannot write to {directory}: {error.strerror or error}"
        ) from None
    except BaseException:
        _remove_created(created)
        raise
    outputs = OutputSet(directory, command, previous)
    try:
        yield outputs
        with _signals_held():
            outputs._commit()
    except BaseException:
        with _signals_held():
            outputs._discard()
            _remove_created(created)
        raise


def _missing_parents(directory: Path) -> list[Path]:
    """``directory`` and its ancestors that do not exist yet, deepest first."""
    missing = []
    path = directory.absolute()
    while not path.exists() and path != path.parent:
        missing.append(path)
        path = path.parent
    return missing


def _remove_created(created: list[Path]) -> None:
    for path in created:  # deepest first; a directory something else wrote into is kept
        with contextlib.suppress(OSError):
            path.rmdir()


def _probe(directory: Path) -> None:
    """Create and remove a file: ``os.access`` says yes to read-only mounts and to /proc."""
    probe = directory / f"{_PROBE_PREFIX}{os.getpid()}"
    probe.write_bytes(b"")
    probe.unlink()
