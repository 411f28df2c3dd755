"""The hit search under speed bounds too large for floating point: the documented
``ResolutionError``, not an ``OverflowError`` from ``math.ceil(inf)`` (issue #32, item 7)."""

from __future__ import annotations

import numpy as np
import pytest

from besselnav.core.hits import ResolutionError, first_hit


def _clearance(p: np.ndarray) -> np.ndarray:
    # A line X(p) = (p, 0.5) past the unit circle: it enters at p = -sqrt(0.75).
    return np.hypot(p, 0.5) - 1.0


@pytest.mark.parametrize("bound", [np.inf, 1e308, np.nan])
def test_a_speed_bound_beyond_floating_point_is_a_resolution_error(bound: float) -> None:
    # 1e308 m per unit of the parameter times an interval of 20 overflows to inf; inf and nan
    # are what an overflowed C gives.  The search closes in on the start first, where the bound
    # sets how many points it takes (math.ceil(log2(inf)) raised OverflowError there).
    def speed_bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.full(np.shape(lo), bound)

    with pytest.raises(ResolutionError, match="speed bound"):
        first_hit(_clearance, speed_bound, np.array([-10.0, 10.0]), 1e-9)


@pytest.mark.parametrize("bound", [np.inf, np.nan])
def test_a_speed_bound_that_overflows_later_on_the_path_is_a_resolution_error(bound: float) -> None:
    # Finite (1) over the grid's first stretch, which the search certifies on its own, and not
    # beyond it (the line enters at -0.866, in the second stretch): there the bound is read only
    # by each interval's certificate, which an infinite slack never grants.
    grid = np.linspace(-10.0, 10.0, 80)

    def speed_bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.where(np.maximum(lo, hi) <= grid[16], 1.0, bound)

    with pytest.raises(ResolutionError, match="speed bound"):
        first_hit(_clearance, speed_bound, grid, 1e-9)


def test_a_large_but_representable_bound_still_finds_the_hit() -> None:
    # The guard is on what floating point cannot hold, not on large numbers: a bound of 1e6
    # (a million times the line's speed) costs bisections but finds the entry.
    hit = first_hit(
        _clearance, lambda lo, hi: np.full(np.shape(lo), 1e6), np.array([-10.0, 10.0]), 1e-9
    )
    assert hit is not None
    assert hit.parameter == pytest.approx(-np.sqrt(0.75), abs=1e-9)
