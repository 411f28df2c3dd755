"""Whether a polygon's vertices make a simple polygon: the checks a
:class:`besselnav.core.polygon.Polygon` is refused by (exact orientation tests on the given
floats; tests/test_reference_regions.py holds them to sympy's rational geometry)."""

from __future__ import annotations

import numpy as np

from .basis import FloatArray

__all__ = ["crosses_itself", "segments_meet", "signed_area"]


def crosses_itself(vertices: FloatArray) -> bool:
    """True if two edges meet anywhere but at the vertex that neighbouring edges share."""
    n = len(vertices)
    edges = [(vertices[k], vertices[(k + 1) % n]) for k in range(n)]
    if any(np.array_equal(a, b) for a, b in edges):
        return True
    for i in range(n):
        for j in range(i + 1, n):
            neighbours = j == i + 1 or (i == 0 and j == n - 1)
            if segments_meet(*edges[i], *edges[j], allow_shared_end=neighbours):
                return True
    return abs(signed_area(vertices)) == 0.0


def signed_area(vertices: FloatArray) -> float:
    """The shoelace area of a closed polygon, m^2: positive counter-clockwise."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def segments_meet(
    p1: FloatArray, p2: FloatArray, q1: FloatArray, q2: FloatArray, allow_shared_end: bool
) -> bool:
    """Whether the segments ``p1 p2`` and ``q1 q2`` meet (touching counts); for neighbouring
    edges (``allow_shared_end``), whether they fold back over each other."""

    def cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
    d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
    if allow_shared_end:
        # Neighbouring edges share one vertex; they only fail if they fold back over each other.
        return d1 == d2 == d3 == d4 == 0.0 and float(np.dot(p2 - p1, q2 - q1)) < 0.0
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0.0 not in (d1, d2, d3, d4):
        return True

    def on_segment(a: FloatArray, b: FloatArray, c: FloatArray) -> bool:
        return bool(
            min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
        )

    return (
        (d1 == 0 and on_segment(q1, q2, p1))
        or (d2 == 0 and on_segment(q1, q2, p2))
        or (d3 == 0 and on_segment(p1, p2, q1))
        or (d4 == 0 and on_segment(p1, p2, q2))
    )
