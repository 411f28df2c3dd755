"""The certified first-hit search on paths whose entries are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav.core.hits import ResolutionError, first_hit
from helpers import examples


def line_past_circle(offset: float, radius: float = 1.0):
    """A unit-speed line ``X(p) = (p, offset)`` past a circle at the origin.

    It enters at ``p = -sqrt(r^2 - offset^2)`` when ``|offset| < r``, to depth ``r - |offset|``.
    """

    def clearance(p: np.ndarray) -> np.ndarray:
        return np.hypot(p, offset) - radius

    def speed_bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.ones_like(lo)

    return clearance, speed_bound


@pytest.mark.parametrize("depth", [0.5, 1e-3, 1e-6, 1e-8])
def test_dip_between_two_grid_points_is_found(depth) -> None:
    clearance, bound = line_past_circle(1.0 - depth)
    grid = np.array([-10.0, 10.0])  # the whole chord lies between the only two samples
    hit = first_hit(clearance, bound, grid, depth=1e-9)
    assert hit is not None
    assert hit.parameter == pytest.approx(-math.sqrt(1.0 - (1.0 - depth) ** 2), abs=1e-12)


def test_a_miss_is_reported_as_none() -> None:
    clearance, bound = line_past_circle(1.0 + 1e-6)
    assert first_hit(clearance, bound, np.linspace(-10, 10, 7), depth=1e-9) is None


def test_decreasing_grids_find_the_first_entry_in_travel_order() -> None:
    clearance, bound = line_past_circle(0.5)
    hit = first_hit(clearance, bound, np.linspace(10.0, -10.0, 3), depth=1e-9)
    assert hit is not None
    assert hit.parameter == pytest.approx(math.sqrt(0.75), abs=1e-12)


def test_the_earlier_of_two_regions_wins() -> None:
    def clearance(p: np.ndarray) -> np.ndarray:
        # Two circles of radius 1 on the x axis at 0 and 5 (the second deeper), passed at y = 0.9.
        return np.minimum(np.hypot(p, 0.9) - 1.0, np.hypot(p - 5.0, 0.0) - 1.0)

    hit = first_hit(clearance, lambda lo, hi: np.ones_like(lo), np.array([-10.0, 10.0]), 1e-9)
    assert hit is not None
    assert hit.parameter == pytest.approx(-math.sqrt(1 - 0.81), abs=1e-12)


@settings(max_examples=examples(300), deadline=None)
@given(
    offset=st.floats(0.0, 1.2),
    start=st.floats(-30.0, -1.5),
    samples=st.integers(2, 40),
)
def test_no_hit_deeper_than_the_tolerance_is_missed(offset, start, samples) -> None:
    depth = 1e-9
    clearance, bound = line_past_circle(offset)
    hit = first_hit(clearance, bound, np.linspace(start, 30.0, samples), depth=depth)
    true_depth = 1.0 - offset
    if true_depth > depth:
        assert hit is not None
        assert hit.parameter == pytest.approx(-math.sqrt(1.0 - offset**2), abs=1e-9)
    elif true_depth < 0:
        assert hit is None


def test_a_path_that_reenters_at_once_is_a_resolution_error() -> None:
    # Starts on the boundary moving inwards: what rounding noise after a switch looks like.
    def clearance(p: np.ndarray) -> np.ndarray:
        return np.hypot(p, 0.0) - 1.0

    with pytest.raises(ResolutionError):
        first_hit(clearance, lambda lo, hi: np.ones_like(lo), np.array([-1.0, 0.0]), 1e-9)
