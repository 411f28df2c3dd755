"""The traced engines' pieces: a :class:`Segment` of constant coefficients as the hybrid loop
traces it, and a :class:`Piece`, a segment in its frame.  Apart from their assembly
(:mod:`.traced_result`) so that the timing of pieces (:mod:`.timed_pieces`), which the assembly
calls, can read them without importing it back."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..core.basis import FloatArray
from ..core.frames import Goal


@dataclass(frozen=True, slots=True)
class Segment:
    """One trajectory piece with constant coefficients, from a start (or switch) to its end.

    ``evaluate(t)`` gives goal-frame positions ``(n, 2)`` and headings ``(n,)`` at times in
    ``[t_start, t_end]``; ``commands(theta)``, if given, the commands ``(u1, u2)`` (m/s, rad/s)
    at those headings (a time-optimal timing's, :mod:`.timed_pieces`), else eq. (3) at the
    controller's ``a``.
    """

    coefficients: FloatArray
    t_start: float
    t_end: float
    end_position: FloatArray
    end_theta: float
    hit: bool
    path_length: float
    min_clearance: float
    evaluate: Callable[[FloatArray], tuple[FloatArray, FloatArray]]
    commands: Callable[[FloatArray], tuple[FloatArray, FloatArray]] | None = None


@dataclass(frozen=True, slots=True)
class Piece:
    """One traced piece: a segment's path in the frame ``frame`` (its coefficients' frame);
    ``plan`` the index of the planned segment it belongs to (-1: none, the hybrid loop's)."""

    traced: Segment
    frame: Goal
    plan: int = -1


__all__ = ["Piece", "Segment"]
