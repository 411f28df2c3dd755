"""The benchmark's shortest free paths (the path ratio's denominator): the tangent visibility
graph of :mod:`besselnav.planning.visibility`, which the planned mode also steers by.

A benchmark ``World`` is such a map (its regions, packed circles and clearance).
"""

from __future__ import annotations

from ..planning.visibility import (
    ARC_SAMPLING,
    TOLERANCE,
    ShortestPath,
    segment_clearance,
    segments_free,
    shortest_path,
)

__all__ = [
    "ARC_SAMPLING",
    "TOLERANCE",
    "ShortestPath",
    "segment_clearance",
    "segments_free",
    "shortest_path",
]
