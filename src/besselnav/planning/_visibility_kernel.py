"""The compiled test of :func:`besselnav.planning.visibility.segments_free`: segments against
circles.

Its own module so that importing :mod:`besselnav.planning.visibility` (which the CLI's parser does,
through the bench's suites) does not load numba.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..core.basis import FloatArray


@numba.njit(cache=True, nogil=True)
def segments_free_of_circles(
    a: FloatArray, b: FloatArray, centres: FloatArray, radii: FloatArray, tolerance: float
) -> NDArray[np.bool_]:
    """Whether each segment ``[a_i, b_i]`` keeps out of every circle (to ``tolerance``).

    Compiled, with an early exit at the first circle a segment enters: in clutter most tangent
    segments are long and blocked by many circles, so they are decided after a few.
    """
    free = np.ones(len(a), dtype=np.bool_)
    for k in range(len(a)):
        ax, ay = a[k, 0], a[k, 1]
        dx, dy = b[k, 0] - ax, b[k, 1] - ay
        length2 = dx * dx + dy * dy
        for c in range(len(radii)):
            px, py = centres[c, 0] - ax, centres[c, 1] - ay
            t = (px * dx + py * dy) / length2 if length2 > 0.0 else 0.0
            t = min(1.0, max(0.0, t))
            ex, ey = px - t * dx, py - t * dy
            if math.sqrt(ex * ex + ey * ey) - radii[c] < -tolerance:
                free[k] = False
                break
    return free
