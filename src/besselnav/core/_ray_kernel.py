"""The compiled part of :func:`besselnav.core.lidar.cast`: the first hit of evenly spaced beams on
circles, visiting for each circle only the beams that can meet it.

A module of its own so that numba is imported only when a scan is cast among circles.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .basis import FloatArray

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def first_circle_hits(
    ox: float,
    oy: float,
    first: float,
    step: float,
    cos_beam: FloatArray,
    sin_beam: FloatArray,
    centres: FloatArray,
    radii: FloatArray,
    reach: float,
    out: FloatArray,
) -> bool:
    """Lower ``out[i]`` to the distance (m) from ``(ox, oy)`` along beam ``i`` (direction
    ``(cos_beam[i], sin_beam[i])``, angle ``first + i step``) to its first circle, for every
    circle whose clearance from the origin is at most ``reach`` (m).

    A circle at distance ``d > r`` from the origin subtends the bearings within ``asin(r / d)``
    of the bearing to its centre: only the beams in that window (and one on each side, against
    rounding) are solved, exactly, by ``t = c / (b + sqrt(b^2 - c))`` with ``b`` the centre's
    projection on the beam and ``c = d^2 - r^2``: the smaller root of ``t^2 - 2 b t + c``, written
    so that it does not cancel.  Returns True, with ``out`` untouched, when the origin is inside or
    on a circle (the caller reads 0 on every beam).
    """
    count = len(out)
    span = step * count
    for j in range(len(radii)):
        dx, dy = centres[j, 0] - ox, centres[j, 1] - oy
        r = radii[j]
        d2 = dx * dx + dy * dy
        c = d2 - r * r
        if c <= 0.0:
            return True
        d = math.sqrt(d2)
        if d - r > reach:
            continue
        half = math.asin(min(1.0, r / d))
        low = math.atan2(dy, dx) - half - first
        low -= _TWO_PI * math.floor(low / _TWO_PI)  # in [0, 2 pi)
        # The window [low, low + 2 half], and its copy one turn down when it wraps past 2 pi.
        for shift in (0.0, -_TWO_PI):
            start = low + shift
            if start + 2.0 * half < -step or start > span:
                continue
            i0 = max(0, math.floor(start / step) - 1)
            i1 = min(count - 1, math.ceil((start + 2.0 * half) / step) + 1)
            for i in range(i0, i1 + 1):
                b = cos_beam[i] * dx + sin_beam[i] * dy
                disc = b * b - c
                if b <= 0.0 or disc < 0.0:
                    continue
                t = c / (b + math.sqrt(disc))
                if t < out[i]:
                    out[i] = t
    return False


def warm() -> None:
    """Compile (or load from numba's cache) the kernel on a one-beam scan."""
    out = np.full(1, np.inf)
    one = np.ones(1)
    first_circle_hits(0.0, 0.0, 0.0, 1.0, one, 0.0 * one, np.array([[2.0, 0.0]]), one, 5.0, out)
