"""The samples a run keeps: one row per kept sample, in columns at the end.

Rows come one at a time (a sample taken by the loop's step) or as arrays (a stretch of samples a
controller computed at once, :mod:`.run`); :class:`Rows` keeps both in order and joins them into
columns once, at the end, so that a sample costs one tuple.
"""

from __future__ import annotations

import numpy as np

from ..core.basis import FloatArray

#: The columns of every row: time (s), position (m), heading (rad), the body speeds over the
#: ground applied from the sample on (m/s, rad/s), the true clearance (m), the controller's
#: segment index, the wheel speeds sent (rad/s), the heading sensor's reading and the estimate the
#: controller used (rad; nan where there is no filter).
COLUMNS = (
    "t",
    "x",
    "y",
    "theta",
    "u1",
    "u2",
    "clearance",
    "segment",
    "left",
    "right",
    "reading",
    "estimate",
)
Row = tuple[float, float, float, float, float, float, float, float, float, float, float, float]


class Rows:
    """The rows of one run (see the module docstring)."""

    def __init__(self) -> None:
        self.pieces: list[dict[str, FloatArray]] = []
        self.pending: list[Row] = []
        self._joined = 0  # rows in pieces

    def add(self, row: Row) -> None:
        """One row, in the order of :data:`COLUMNS`."""
        self.pending.append(row)

    def add_arrays(self, **columns: FloatArray) -> None:
        """Rows as arrays of equal length, one per column of :data:`COLUMNS` given (the others
        are nan)."""
        self._flush()
        length = len(next(iter(columns.values())))
        piece = {name: columns.get(name, np.full(length, np.nan)) for name in COLUMNS}
        self.pieces.append({k: np.asarray(v, dtype=np.float64) for k, v in piece.items()})
        self._joined += length

    def _flush(self) -> None:
        if self.pending:
            block = np.array(self.pending, dtype=np.float64).reshape(-1, len(COLUMNS))
            self.pieces.append({name: block[:, c] for c, name in enumerate(COLUMNS)})
            self._joined += len(block)
            self.pending = []

    def __len__(self) -> int:
        return self._joined + len(self.pending)

    def truncate(self, length: int) -> None:
        """Keep only the first ``length`` rows."""
        self._flush()
        kept, total = [], 0
        for piece in self.pieces:
            size = len(piece["t"])
            if total + size <= length:
                kept.append(piece)
            elif total < length:
                kept.append({k: v[: length - total] for k, v in piece.items()})
            total += size
        self.pieces = kept
        self._joined = min(total, length)

    def columns(self) -> dict[str, FloatArray]:
        """Every column, joined."""
        self._flush()
        if not self.pieces:
            return {name: np.empty(0) for name in COLUMNS}
        return {
            name: np.ascontiguousarray(np.concatenate([p[name] for p in self.pieces]))
            for name in COLUMNS
        }


__all__ = ["COLUMNS", "Row", "Rows"]
