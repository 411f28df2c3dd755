"""Writing output files so that a failed run leaves nothing half-written behind.

Every file is first written under a temporary name in its destination directory and renamed into
place only when all files of the run have been written; on any error the temporaries are removed,
and a directory this module created is removed again if it is left empty.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .result import SimulationResult

Writer = Callable[[Path], None]

TRAJECTORY_COLUMNS = ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment")


def trajectory_rows(result: SimulationResult) -> Iterator[list[str]]:
    """Rows of ``trajectory.csv``: full precision (``repr``), ``inf`` clearance without regions."""
    columns = [getattr(result, name) for name in TRAJECTORY_COLUMNS]
    for row in zip(*columns, strict=True):
        yield [repr(float(v)) for v in row[:-1]] + [str(int(row[-1]))]


class OutputSet:
    """Files staged for one run; see :func:`staged_outputs`."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self._staged: list[tuple[Path, Path]] = []

    @property
    def written(self) -> list[Path]:
        """Final paths of the files staged so far."""
        return [final for _, final in self._staged]

    def add(self, name: str, write: Writer) -> Path:
        """Stage ``name``: ``write`` is called with the temporary path to fill."""
        final = self.directory / name
        # Same directory (so the rename is atomic), same suffix (writers infer formats from it).
        temporary = final.with_name(f".{final.stem}.{os.getpid()}.partial{final.suffix}")
        self._staged.append((temporary, final))
        write(temporary)
        return final

    def add_text(self, name: str, text: str) -> Path:
        def write(path: Path) -> None:
            path.write_text(text)

        return self.add(name, write)

    def add_json(self, name: str, data: Any) -> Path:
        def write(path: Path) -> None:
            path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")

        return self.add(name, write)

    def add_csv(self, name: str, result: SimulationResult) -> Path:
        """The samples of a run, one row each (see :func:`trajectory_rows`)."""

        def write(path: Path) -> None:
            with path.open("w", newline="") as stream:
                writer = csv.writer(stream)
                writer.writerow(TRAJECTORY_COLUMNS)
                writer.writerows(trajectory_rows(result))

        return self.add(name, write)

    def _commit(self) -> None:
        for temporary, final in self._staged:
            os.replace(temporary, final)

    def _discard(self) -> None:
        for temporary, _ in self._staged:
            temporary.unlink(missing_ok=True)


@contextmanager
def staged_outputs(directory: Path) -> Iterator[OutputSet]:
    """Stage files in ``directory``; they appear there only if the block completes."""
    if directory.exists() and not directory.is_dir():
        raise ValueError(f"--out: {directory} exists and is not a directory")
    created = not directory.exists()
    directory.mkdir(parents=True, exist_ok=True)
    outputs = OutputSet(directory)
    try:
        yield outputs
        outputs._commit()
    except BaseException:
        outputs._discard()
        if created and not any(directory.iterdir()):
            directory.rmdir()
        raise
