"""The polygon region: a simple polygon, convex or not, grown by a margin.

Its geometry is the one of the package's shapes with more to it than a formula: the vertices
checked once (finite, at least three, not crossing themselves: :mod:`.polygon_checks`), the
edges each walked from their lesser end so that the clearance is the same to the bit for every
writing of the polygon, the nearest edge and the even-odd rule for the sign.  Apart from the
circle and the wall (:mod:`besselnav.core.obstacles`, which registers all three shapes in one
place and gives :class:`Polygon` from there as ever) so that this geometry reads as one piece.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from .basis import FloatArray
from .frames import Goal
from .polygon_checks import crosses_itself
from .region_protocol import Bounds, ParameterKind, Shape


@dataclass(frozen=True, slots=True, init=False)
class Polygon(Shape):
    """A simple polygon (convex or not) grown by ``margin`` (m).

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        At least 3 vertices, m, in either orientation; edges must not cross or touch except at
        shared vertices of neighbouring edges.
    margin : float
        How far beyond the polygon the avoidance region extends, m, ``>= 0``.
    """

    SHAPE: ClassVar[str] = "polygon"
    PARAMETERS: ClassVar[Mapping[str, ParameterKind]] = {"vertices": "points", "margin": "number"}

    vertices: FloatArray
    margin: float
    _edges: FloatArray = field(repr=False, compare=False)

    def __init__(self, vertices: ArrayLike, margin: float = 0.0) -> None:
        self._set(_vertex_array(vertices), margin)

    def _set(self, array: FloatArray, margin: float) -> None:
        array.flags.writeable = False
        object.__setattr__(self, "vertices", array)
        object.__setattr__(self, "margin", check.non_negative("obstacle.margin", margin))
        # Each edge walked from its lexicographically lesser end: the clearance is then the same
        # to the bit for every writing of the polygon (either orientation, any first vertex).
        ends = np.stack([array, np.roll(array, -1, 0)], 1)
        forward = (ends[:, 0, 0] < ends[:, 1, 0]) | (
            (ends[:, 0, 0] == ends[:, 1, 0]) & (ends[:, 0, 1] < ends[:, 1, 1])
        )
        object.__setattr__(self, "_edges", np.where(forward[:, None, None], ends, ends[:, ::-1]))

    def __eq__(self, other: object) -> bool:
        # The dataclass's own would compare the vertex arrays with ``==``: an array of booleans
        # (ValueError in a test of truth), or a broadcasting error for another vertex count.
        if not isinstance(other, Polygon):
            return NotImplemented
        return self.margin == other.margin and np.array_equal(self.vertices, other.vertices)

    def __hash__(self) -> int:
        return hash((self.vertices.shape, self.vertices.tobytes(), self.margin))

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Signed distance (m) from points ``(..., 2)`` (m) to the polygon's edges, less
        ``margin``, shape ``(...)``: negative inside by the even-odd rule, the same to the bit
        for either orientation and any first vertex."""
        pts = np.asarray(points, dtype=np.float64)
        start, end = self._edges[:, 0], self._edges[:, 1]  # (E, 2) each
        edge = end - start
        offset = pts[..., None, :] - start  # (..., E, 2)
        # An edge that rounding shrank to a point (a sliver moved into another frame) has its
        # end as its nearest point, not 0 / 0.
        length2 = np.einsum("ek,ek->e", edge, edge)
        along = np.clip(
            np.einsum("...ek,ek->...e", offset, edge) / np.where(length2 > 0.0, length2, 1.0), 0, 1
        )
        nearest = offset - along[..., None] * edge
        distance = np.sqrt(np.min(np.einsum("...ek,...ek->...e", nearest, nearest), axis=-1))
        # Even-odd rule: count edges crossed by a ray towards +x.
        y = pts[..., None, 1]
        straddles = (start[:, 1] > y) != (end[:, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = start[:, 0] + (y - start[:, 1]) * edge[:, 0] / edge[:, 1]
        inside = np.count_nonzero(straddles & (pts[..., None, 0] < x_cross), axis=-1) % 2 == 1
        return np.asarray(np.where(inside, -distance, distance) - self.margin)

    def in_goal_frame(self, goal: Goal) -> Polygon:
        # A rigid motion keeps a simple polygon simple; only its rounding could make a sliver
        # (a valid polygon of almost no area) fail the crossing test again, mid-run.
        """The same polygon with its vertices in ``goal``'s frame (not checked for simplicity
        again: a rigid motion keeps it simple)."""
        moved = object.__new__(Polygon)
        moved._set(np.array(goal.to_goal_frame(self.vertices), dtype=np.float64), self.margin)
        return moved

    def grown(self, by: float) -> Polygon:
        """The same vertices with ``margin + by`` (``by`` m).

        Raises
        ------
        ParameterError
            If ``by`` is negative or not finite.
        """
        return Polygon(self.vertices, self.margin + check.non_negative("by", by))

    def bounds(self) -> Bounds:
        """``(xmin, xmax, ymin, ymax)`` of the vertices widened by ``margin``, m."""
        low = self.vertices.min(axis=0) - self.margin
        high = self.vertices.max(axis=0) + self.margin
        return (float(low[0]), float(high[0]), float(low[1]), float(high[1]))

    def outline(self, reach: float) -> FloatArray:
        """The vertices, shape ``(n + 1, 2)``, the first repeated last (the margin is not drawn;
        ``reach`` is not used)."""
        return np.vstack([self.vertices, self.vertices[:1]])

    def describe(self) -> str:
        """One line for people: the vertex count and the margin."""
        return f"polygon of {len(self.vertices)} vertices, margin {self.margin:g} m"


def _vertex_array(vertices: ArrayLike) -> FloatArray:
    try:
        array = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise check.ParameterError("obstacle.vertices", "must be a list of [x, y] pairs") from None
    if array.ndim != 2 or array.shape[1] != 2:
        raise check.ParameterError("obstacle.vertices", "must be a list of [x, y] pairs")
    if len(array) < 3:
        raise check.ParameterError(
            "obstacle.vertices", f"a polygon needs at least 3 vertices, got {len(array)}"
        )
    if not np.all(np.isfinite(array)):
        raise check.ParameterError("obstacle.vertices", "must all be finite numbers")
    if crosses_itself(array):
        raise check.ParameterError(
            "obstacle.vertices", "the polygon crosses itself (or repeats a vertex)"
        )
    return array
