"""Compiled twin of :mod:`besselnav.engines.hybrid` for the batch engine: whole cases, many at
once (numba, one thread per core).

Each case is run as :func:`besselnav.engines.hybrid.run_hybrid` runs it: the start fit (eq. 1),
segments (:func:`.analytic.trace_segment`), the switch of eq. (6)
(:mod:`besselnav.engines.batch.switching`) and the statuses, written as scalar loops that numba
compiles, so that a case costs microseconds instead of the hundreds of numpy calls a vectorised
search makes.  It is an independent implementation of the same rules, not a copy of the same calls:
``tests/test_batch.py`` holds the two to 1e-9 on thousands of cases, ``tests/test_kernel_parity.py``
each kernel file to its twin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from ...core import rules
from ...core.basis import FloatArray
from ...core.rules import (
    KERNEL_REGULAR,
    KERNEL_SINGULAR,
    MAX_LEVELS,
    REJECTED,
    SINGULAR,
    STOPPED,
    SWITCH,
)
from .analytic import trace_segment
from .basis import evaluate
from .hits import CLEAR, FALLBACK
from .layout import Geometry, SharedGrid, Solver, Workspace
from .obstacles import clearance
from .switching import fit_start, switch_law

_BLOCK = 16  # cases per allocation of scratch arrays in trace_cases

# The rules of rules.py, compiled from the same source as the hybrid loop uses.
end_status = njit(inline="always")(rules.end_status)
hit_rounding = njit(inline="always")(rules.hit_rounding)
position_rounding = njit(inline="always")(rules.position_rounding)
before_switch = njit(inline="always")(rules.before_switch)
after_switch = njit(inline="always")(rules.after_switch)


@njit(cache=True)
def trace_case(
    x0: float,
    y0: float,
    relative: float,
    shared: SharedGrid,
    geometry: Geometry,
    has_regions: bool,
    limits: tuple[float, float, float, int],
    work: Workspace,
    solver: Solver,
    result: FloatArray,
) -> tuple[int, int, bool]:
    """One case, as :func:`besselnav.engines.hybrid.run_hybrid` runs it: (status, switches,
    fallback); ``result`` gets the final distance, lowest clearance, path length and the
    first switch's goal-frame position."""
    theta_stop, beta, tolerance, max_switches = limits
    depth = shared[7]
    j = work[6]
    system, _, vectors, _, _ = solver
    terms = system.shape[1]
    c, after = vectors[0, :terms], vectors[1, :terms]
    if abs(relative) <= theta_stop or not clearance(x0, y0, geometry) > 0.0:
        return REJECTED, 0, False
    mirror = -1.0 if relative < 0.0 else 1.0
    s = math.log(abs(relative))
    # Fit in the mirrored problem: G(|theta0|) C = diag(sign, 1) X0 (eq. 1).
    if not fit_start(abs(relative), mirror * x0, y0, j, solver, c) < KERNEL_REGULAR:
        return STOPPED, 0, True
    px, py = x0, y0
    switches, lowest, length = 0, math.inf, 0.0
    while True:
        outcome, s_end, piece, low = trace_segment(
            s, c, mirror, px, py, shared, geometry, has_regions, work
        )
        if outcome == FALLBACK:
            return STOPPED, switches, True
        length += piece
        lowest = min(lowest, low)
        ex, ey, w_end = evaluate(s_end, c, mirror, j)
        result[0], result[1], result[2] = math.hypot(ex, ey), lowest, length
        if outcome == CLEAR:
            return end_status(result[0], tolerance), switches, False
        # What happens at the hit: engines/boundary.py's BoundaryRule, compiled from the same
        # two rules (before the switch: switches left, the root's place resolved; after it: the
        # closed form with the new C resolved).
        ending = before_switch(switches, max_switches, hit_rounding(w_end, beta, s_end), depth)
        if ending != SWITCH:
            return ending, switches, False
        condition = switch_law(math.exp(s_end), beta, c, j, solver, after)  # eq. (6)
        if not condition < KERNEL_REGULAR:
            if condition < KERNEL_SINGULAR:
                return STOPPED, switches, True
            return SINGULAR, switches, False
        # Rounding to expect in X = G C where the next segment starts
        # (boundary.closed_form_rounding).
        magnitude = 0.0
        for r in range(2):
            total = 0.0
            for i in range(terms):
                total += abs(system[r, i]) * abs(after[i])
            magnitude = max(magnitude, total)
        ending = after_switch(position_rounding(magnitude), depth)
        if ending != SWITCH:
            return ending, switches, False
        if switches == 0:
            result[3], result[4] = ex, ey
        switches += 1
        c[:] = after
        s, px, py = s_end, ex, ey


@njit(parallel=True, cache=True)
def trace_cases(
    start: FloatArray,
    relative: FloatArray,
    shared: SharedGrid,
    geometry: Geometry,
    has_regions: bool,
    limits: tuple[float, float, float, int],
    terms: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_], FloatArray]:
    """Every case from goal-frame ``start[k]`` with relative heading ``relative[k]``.

    ``limits`` is ``(theta_stop, beta, goal tolerance, max_switches)``.  Returns status,
    switches, fallback (the case must be run by the case-by-case engine) and ``(K, 5)`` rows of
    final distance, lowest clearance, path length and the first switch's goal-frame x, y (NaN
    where there is none).  Cases run in parallel, independent of each other.
    """
    count = start.shape[0]
    points = shared[0].shape[0]
    status = np.empty(count, dtype=np.int64)
    switches = np.empty(count, dtype=np.int64)
    fallback = np.zeros(count, dtype=np.bool_)
    results = np.full((count, 5), np.nan)
    blocks = (count + _BLOCK - 1) // _BLOCK
    for block in prange(blocks):  # scratch allocated once per block of cases, not per case
        work = (
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(points),
            np.empty(terms + 2),
            np.empty((MAX_LEVELS + 2, 6)),
            np.empty(4),
        )
        solver = (
            np.empty((3, terms)),
            np.empty((terms, 3)),
            np.empty((3, terms + 3)),
            np.empty((2, terms + 3)),
            np.empty((3, 3)),
        )
        for k in range(block * _BLOCK, min(count, (block + 1) * _BLOCK)):
            status[k], switches[k], fallback[k] = trace_case(
                start[k, 0],
                start[k, 1],
                relative[k],
                shared,
                geometry,
                has_regions,
                limits,
                work,
                solver,
                results[k],
            )
    return status, switches, fallback, results
