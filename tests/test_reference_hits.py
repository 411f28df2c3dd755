"""The first-hit search and the lowest clearance on straight paths past circles, whose entries
and closest approaches are known in closed form (independently of the search)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import besselnav as bn
from besselnav.core.hits import ResolutionError, _polish, first_hit, lowest_clearance

Circles = list[tuple[float, float, float]]  # (centre x, centre y, radius)


def line_past(circles: Circles, speed: float = 1.0):
    """``X(p) = (speed p, 0)`` past circles; clearance and a true speed bound ``|dX/dp|``."""

    def clearance(p: np.ndarray) -> np.ndarray:
        x = speed * np.asarray(p, dtype=float)
        return np.min([np.hypot(x - cx, cy) - r for cx, cy, r in circles], axis=0)

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.full_like(lo, abs(speed))

    return clearance, bound


def entry(cx: float, cy: float, r: float, forward: bool = True) -> float:
    """Where ``(p, 0)`` enters the circle, travelling towards +p (or -p)."""
    half = math.sqrt(r * r - cy * cy)
    return cx - half if forward else cx + half


@pytest.mark.parametrize("forward", [True, False])
@pytest.mark.parametrize("where", [3.3, 11.6, 57.05])  # in the first stretch or after it
def test_first_entry_on_long_grids(forward, where) -> None:
    """Grids longer than the first stretch that the search takes on its own (16 points)."""
    circles = [(where, 0.4, 0.5), (where + 20.0, 0.0, 2.0)]  # the second is deeper, later
    if not forward:
        circles = [(-cx, cy, r) for cx, cy, r in circles]
    clearance, bound = line_past(circles)
    grid = np.linspace(0.0, 100.0, 101) * (1 if forward else -1)
    hit = first_hit(clearance, bound, grid, depth=1e-9)
    assert hit is not None
    cx, cy, r = circles[0]
    assert hit.parameter == pytest.approx(entry(cx, cy, r, forward), abs=1e-12)
    assert clearance(np.array([hit.parameter]))[0] <= 0.0  # on the inner side, as documented


@pytest.mark.parametrize("samples", [2, 40, 101])
def test_no_entry_on_long_grids(samples) -> None:
    clearance, bound = line_past([(30.0, 0.5 + 1e-7, 0.5), (70.0, -2.0, 1.9)])
    assert first_hit(clearance, bound, np.linspace(0.0, 100.0, samples), depth=1e-9) is None


@pytest.mark.parametrize("speed", [1.0, 7.5])
def test_a_path_leaving_a_boundary_finds_the_next_entry(speed) -> None:
    """After a switch the path starts on a boundary and leaves it: that start is no hit, the
    next entry is (the unit circle at 0, left at x = 1; a circle at 5 entered at x = 4)."""
    clearance, bound = line_past([(0.0, 0.0, 1.0), (5.0, 0.0, 1.0)], speed)
    start = 1.0 / speed
    for grid in (np.array([start, 10.0]), np.linspace(start, 10.0, 50)):
        hit = first_hit(clearance, bound, grid, depth=1e-9)
        assert hit is not None
        assert hit.parameter == pytest.approx(4.0 / speed, abs=1e-12)


def test_a_graze_within_the_depth_tolerance_may_pass_but_not_one_beyond() -> None:
    depth = 1e-6
    deep, bound = line_past([(5.0, 1.0 - 2 * depth, 1.0)])
    shallow, _ = line_past([(5.0, 1.0 + depth / 4, 1.0)])  # never enters at all
    grid = np.array([0.0, 10.0])
    assert first_hit(deep, bound, grid, depth=depth) is not None
    assert first_hit(shallow, bound, grid, depth=depth) is None


def test_the_root_is_polished_to_the_requested_tolerance() -> None:
    clearance, _ = line_past([(2.0, 0.3, 1.0)])
    exact = entry(2.0, 0.3, 1.0)
    for tolerance in (1e-6, 1e-10, 1e-15):
        root, value = _polish(clearance, 0.0, 2.0, tolerance)
        assert value <= 0.0 and value == clearance(np.array([root]))[0]
        # Brent's tolerance, plus the documented nudge of a few tolerances to the inner side.
        assert exact <= root + 1e-15 and root - exact <= 64 * max(tolerance, 1e-15)
    # Travelling the other way, from x = 4 towards the circle's far side.
    root, value = _polish(clearance, 4.0, 2.0, 1e-15)
    assert value <= 0.0 and root == pytest.approx(entry(2.0, 0.3, 1.0, False), abs=1e-13)


def test_polish_returns_an_end_that_is_already_on_the_other_side() -> None:
    clearance, _ = line_past([(2.0, 0.0, 1.0)])
    assert _polish(clearance, 1.5, 3.0, 1e-15) == (1.5, -0.5)  # starts inside: that end
    assert _polish(clearance, 5.0, 4.0, 1e-15) == (4.0, 0.0)  # ends outside: that end, d = 0


@pytest.mark.parametrize("samples", [3, 7, 50])
@pytest.mark.parametrize("offset", [0.2, 1.5])
def test_lowest_clearance_is_the_closest_approach(samples, offset) -> None:
    """Past a unit circle at x = 3.1 at height ``offset``: the lowest clearance is
    ``offset - 1`` (reached between samples), to Brent's precision on a smooth minimum."""
    clearance, _ = line_past([(3.1, offset, 1.0)])
    grid = np.linspace(0.0, 8.0, samples)
    assert lowest_clearance(clearance, grid) == pytest.approx(offset - 1.0, abs=1e-10)
    assert lowest_clearance(clearance, grid[::-1]) == pytest.approx(offset - 1.0, abs=1e-10)


def test_lowest_clearance_with_a_tie_around_the_minimum() -> None:
    # Samples symmetric about the closest approach at x = 4: no strict bracket, still found.
    clearance, _ = line_past([(4.0, 0.5, 1.0)])
    grid = np.array([0.0, 2.0, 3.0, 5.0, 6.0, 8.0])
    assert lowest_clearance(clearance, grid) == pytest.approx(-0.5, abs=1e-10)


def test_lowest_clearance_at_an_end_of_the_grid() -> None:
    clearance, _ = line_past([(-1.0, 0.0, 0.5)])  # moving away: the lowest value is the first
    grid = np.linspace(0.0, 5.0, 9)
    assert lowest_clearance(clearance, grid) == pytest.approx(0.5, abs=1e-15)
    assert lowest_clearance(clearance, grid[::-1]) == pytest.approx(0.5, abs=1e-15)


def test_a_start_sinking_into_a_boundary_is_a_resolution_error_on_long_grids() -> None:
    clearance, bound = line_past([(0.0, 0.0, 1.0)])
    with pytest.raises(ResolutionError):
        first_hit(clearance, bound, np.linspace(-1.0, 0.0, 60), 1e-9)


@pytest.mark.parametrize("samples", [2, 40])
def test_a_start_on_a_boundary_dipping_in_and_out_is_a_resolution_error(samples) -> None:
    """Starting on the unit circle at height 0.5 and moving inwards, the path is inside until
    x = sqrt(0.75) and outside after: it sank in at once, which a switch never allows."""
    clearance, bound = line_past([(0.0, 0.5, 1.0)])
    with pytest.raises(ResolutionError):
        first_hit(clearance, bound, np.linspace(-math.sqrt(0.75), 5.0, samples), 1e-9)


@pytest.mark.parametrize(("start", "end", "behind"), [(10.0, 20.0, 25.0), (-10.0, -20.0, -25.0)])
def test_the_search_looks_only_inside_the_grid(start, end, behind) -> None:
    """A circle beyond the grid's far end (where the path does not go) is no hit, however the
    search closes in on the start."""
    clearance, bound = line_past([(behind, 0.0, 2.0)])
    assert first_hit(clearance, bound, np.array([start, end]), depth=1e-9) is None
    assert first_hit(clearance, bound, np.linspace(start, end, 40), depth=1e-9) is None


def test_lowest_clearance_with_a_tie_next_to_the_last_sample() -> None:
    clearance, _ = line_past([(4.0, 0.5, 1.0)])  # equal values at 3 and 5, the last sample
    assert lowest_clearance(clearance, np.array([0.0, 3.0, 5.0])) == pytest.approx(-0.5, abs=1e-10)


def test_lowest_clearance_is_the_deeper_of_two_local_minima() -> None:
    """Past two circles the clearance has two local minima, -0.2 at x = 0.5 and -0.8 at
    x = 6.3: the polish must search around the lowest sample, not anywhere."""
    clearance, _ = line_past([(0.5, 0.8, 1.0), (6.3, 0.2, 1.0)])
    grid = np.linspace(0.0, 8.0, 9)
    assert lowest_clearance(clearance, grid) == pytest.approx(-0.8, abs=1e-10)


def test_polished_roots_close_their_bracket_for_many_entries() -> None:
    # Brent's method ends on either side of a root; the polish must always return the inner.
    exact_errors = []
    for offset in np.linspace(0.0, 0.95, 60):
        clearance, _ = line_past([(2.0, float(offset), 1.0)])
        root, value = _polish(clearance, 0.0, 2.0, 1e-15)
        assert value <= 0.0 and value == clearance(np.array([root]))[0]
        exact_errors.append(root - entry(2.0, float(offset), 1.0))
    # Within a few tolerances (and rounding of the root's size) of the exact entry.
    assert max(abs(e) for e in exact_errors) <= 64e-15


# A long grid (more than twice the first stretch of 16 points): the search takes grid[:17] with
# the close-in on the start, then grid[16:] as it is.  Here grid[16:] is 16, 17, 25, 40, 41, ...
_LONG_GRID = np.concatenate([np.arange(0.0, 18.0), [25.0, 40.0], np.arange(41.0, 61.0)])
# A shallow dip between the samples 16 and 17: a unit circle at (16.5, 0.95), entered at
# x = 16.5 - sqrt(1 - 0.95^2), its clearance 0.0735 at both samples.
_DIP = (16.5, 0.95, 1.0)


@pytest.mark.parametrize(
    "later",
    [
        # Entered at x = 39 from x = 25, far from both circles: clearance 7.55 at the bracket's
        # start, where the approach to the later root begins.
        (41.0, 0.0, 2.0),
        # Entered at x = 25.2, just after the sample 25: the approach intervals are short.
        (40.0, 0.0, 14.8),
    ],
)
def test_a_dip_between_samples_before_a_later_crossing_is_the_first_hit(later) -> None:
    """The dip's interval is not the first one that brackets a crossing (the later circle's
    is), so the approach to the later root is spliced in behind the dip's interval: its bound
    (ends 0.0735, speed 1, width 1) must still be the dip's own, or the dip is missed."""
    clearance, bound = line_past([_DIP, later])
    hit = first_hit(clearance, bound, _LONG_GRID, depth=1e-9)
    assert hit is not None
    assert hit.parameter == pytest.approx(entry(*_DIP), abs=1e-12)


@pytest.mark.parametrize("below", [0.0, -1e-17])
def test_a_path_that_never_left_the_boundary_and_sinks_in_is_a_resolution_error(below) -> None:
    """From its start the path lies on a wall (clearance exactly 0, or rounding below it) up to
    p = 1, then goes in at unit speed: every sample before is on the boundary, so it never left
    it, which a segment starting at a switch must (the documented ResolutionError), whether the
    samples are exactly 0 or a rounding below."""

    def clearance(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return np.where(p <= 1.0, below, 1.0 - p)

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.ones_like(lo)

    for grid in (np.array([0.0, 1.0, 3.0]), np.linspace(0.0, 3.0, 40)):
        with pytest.raises(ResolutionError):
            first_hit(clearance, bound, grid, depth=0.1)


@pytest.mark.parametrize("below", [0.0, -1e-17])
def test_a_path_that_runs_along_a_boundary_and_leaves_has_no_hit(below) -> None:
    """From its start the path lies on a wall (clearance exactly 0, or rounding below it) up to
    p = 1, then leaves at unit speed: its clearance never falls below -depth, so there is no hit
    (None, as documented), however the samples on the wall round."""

    def clearance(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return np.where(p <= 1.0, below, p - 1.0)

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.ones_like(lo)

    for grid in (np.array([0.0, 1.0, 3.0]), np.linspace(0.0, 3.0, 40)):
        assert first_hit(clearance, bound, grid, depth=0.1) is None


@pytest.mark.parametrize("tolerance", [1e-3, 1e-6, 1e-10])
def test_polished_roots_at_coarse_tolerances_are_inner_and_within_three_steps(tolerance) -> None:
    """At a coarse tolerance Brent's method often stops on the outer side of the root; the
    polish must still return a point inside (clearance <= 0) and no farther past the exact entry
    than the nudges allow: scipy stops with its other bracket end (inside) within
    ``xtol + rtol |x|``, 1.5 nudge steps ``max(xtol, 8 eps |x|)``, and the nudges go 1, then 3
    steps."""
    outer = 0
    for offset in np.linspace(0.0, 0.95, 40):
        clearance, _ = line_past([(2.0, float(offset), 1.0)])
        exact = entry(2.0, float(offset), 1.0)
        for a, b, exact_root in ((0.0, 2.0, exact), (4.0, 2.0, 4.0 - exact)):
            root, value = _polish(clearance, a, b, tolerance)
            step = max(tolerance, 8 * 2.2e-16 * abs(root))
            assert value <= 0.0 and value == clearance(np.array([root]))[0]
            past = (root - exact_root) if b > a else (exact_root - root)
            assert -1e-15 <= past <= 3 * step
            outer += past > 1e-15
    assert outer > 0  # some roots were nudged inside: the case this test is for


@pytest.mark.parametrize("grid", [[0.0, 3.0, 5.0, 8.0], [0.0, 2.0, 3.0, 5.0, 6.0, 8.0]])
def test_lowest_clearance_of_a_close_pass_with_a_tie(grid) -> None:
    """Passing 1e-4 m from the centre of a circle of radius 5e-5 m (curvature of the clearance
    1e4 /m), with samples symmetric about the closest approach at x = 4 (no strict bracket):
    the lowest clearance is 5e-5, to the minimiser's tolerance (an error dx in the place of the
    minimum costs 5e3 dx^2)."""
    clearance, _ = line_past([(4.0, 1e-4, 5e-5)])
    assert lowest_clearance(clearance, np.array(grid)) == pytest.approx(5e-5, abs=1e-11)


def piecewise_linear(knots: list[tuple[float, float]]):
    """A clearance given by its values at knots ``(p, d)`` (increasing ``p``), linear between
    them, with a true speed bound per interval (the steepest slope of the pieces it overlaps);
    a stand-in for a path whose clearance is known exactly."""
    ps, ds = np.array(knots).T
    slopes = np.abs(np.diff(ds) / np.diff(ps))

    def clearance(p: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(p, dtype=float), ps, ds)

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        left, right = np.minimum(lo, hi)[:, None], np.maximum(lo, hi)[:, None]
        overlaps = (ps[:-1] < right) & (ps[1:] > left)
        return np.max(np.where(overlaps, slopes, 0.0), axis=1)

    return clearance, bound


@pytest.mark.parametrize("forward", [True, False])
def test_two_dips_in_the_bracket_bisection_finds_before_a_later_crossing(forward) -> None:
    """Clear at every integer of a 41-point grid, crossing in [30, 31]; between 20 and 21 two
    dips 0.5 deep: the first entered at 20.1, the second at 20.3 + 0.2/3.5.  Bisection of
    [20, 21] finds 20.5, in the second dip, after the later crossing was polished: the bracket
    [20, 20.5] holds both dips, and Brent's method on it converges to the second dip's entry;
    the approach to that root then finds the first dip, whose bracket is polished in turn.
    Elsewhere the clearance is flat, so nothing else needs bisecting.  The first hit is 20.1
    (by hand: 1 - 10 u = 0)."""
    knots = [(0.0, 1.0), (20.0, 1.0), (20.15, -0.5), (20.3, 0.2), (20.5, -0.5), (20.7, -0.5),
             (20.9, 1.0), (30.0, 1.0), (31.0, -1.0), (40.0, -1.0)]  # fmt: skip
    if not forward:
        knots = [(-p, d) for p, d in reversed(knots)]
    clearance, bound = piecewise_linear(knots)
    grid = np.arange(41.0) * (1 if forward else -1)
    hit = first_hit(clearance, bound, grid, depth=1e-3)
    assert hit is not None
    assert hit.parameter == pytest.approx(20.1 if forward else -20.1, abs=1e-9)


def test_a_path_at_rest_outside_every_region_has_no_hit() -> None:
    """A path that does not move (speed bound 0, as for a robot at rest) keeps its clearance:
    no hit, whatever the grid."""
    clearance, bound = piecewise_linear([(0.0, 0.5), (10.0, 0.5)])
    for grid in (np.array([0.0, 1.0]), np.linspace(0.0, 10.0, 40)):
        assert first_hit(clearance, bound, grid, depth=1e-9) is None


def test_a_two_point_grid_is_searched_over_its_whole_span() -> None:
    """The search closes in on the start with points between the two grid points; the span
    beyond them, to the second point, is still searched: an entry at 7.5 of [0, 10]."""
    clearance, bound = line_past([(8.0, 0.0, 0.5)])
    hit = first_hit(clearance, bound, np.array([0.0, 10.0]), depth=1e-9)
    assert hit is not None
    assert hit.parameter == pytest.approx(7.5, abs=1e-12)


def rounding_apart(offset: float, root: float, slope: float = 1.0):
    """``d(p) = slope (root - p)``, but ``offset`` higher when evaluated in an array of more than
    one point: a stand-in for the vectorised and scalar special functions, which differ in the
    last bits (core/hits.py keeps the scalar polish's value for that reason)."""

    def clearance(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return slope * (root - p) + (offset if p.size > 1 else 0.0)

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.full_like(lo, abs(slope))

    return clearance, bound


def test_the_polished_root_closes_its_bracket_when_an_array_evaluation_rounds_outside() -> None:
    """Entering at 5.3; evaluated among other points, the polished root (within a few 1e-15 of
    5.3, on the inner side alone) reads 1e-13 outside.  The bracket keeps the scalar value, so
    the hit is found (an evaluation's last bits must not lose a hit)."""
    clearance, bound = rounding_apart(1e-13, 5.3)
    hit = first_hit(clearance, bound, np.linspace(0.0, 10.0, 11), depth=1e-9)
    assert hit is not None
    assert 5.3 <= hit.parameter <= 5.3 + 1e-13
    assert clearance(np.array([hit.parameter]))[0] <= 0.0


def test_a_start_on_a_boundary_that_reads_outside_in_an_array_and_sinks_is_an_error() -> None:
    """A segment starts on a boundary (clearance 0 alone, 1e-13 in an array) and sinks in at
    once: rounding noise, not motion (core/hits.py), so a ResolutionError, not a hit at the
    start."""
    clearance, bound = rounding_apart(1e-13, 0.0)
    with pytest.raises(ResolutionError):
        first_hit(clearance, bound, np.array([0.0, 1.0]), depth=1e-9)


def test_a_path_too_fast_for_its_parameter_at_one_place_is_a_resolution_error() -> None:
    """A speed bound of 1e290 around p = 1 and p = 0 (elsewhere 1), clearance 1 everywhere:
    near 1 the intervals reach one floating-point step (2.2e-16) long before a bound could
    certify them, so the search raises ResolutionError there, though the intervals around 0
    (where floating point is finer) could still be split."""

    def clearance(p: np.ndarray) -> np.ndarray:
        return np.ones_like(np.asarray(p, dtype=float))

    def bound(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        fast = ((lo <= 1.0) & (1.0 <= hi)) | ((lo <= 0.0) & (0.0 <= hi))
        return np.where(fast, 1e290, 1.0)

    with pytest.raises(ResolutionError):
        first_hit(clearance, bound, np.array([-0.75, 1.5]), depth=1e-9)


@pytest.mark.parametrize("where", [2.5, 2.9])
def test_lowest_clearance_with_a_tie_after_the_lowest_sample_and_the_minimum_before_it(
    where,
) -> None:
    """Samples 0 at 3 and 4 (a tie: no bracket), the true minimum -1 between samples 2 and 3
    (a V, by hand): the search around the lowest sample covers both of its neighbours'
    intervals."""
    clearance, _ = piecewise_linear(
        [(0.0, 1.0), (2.0, 1.0), (where, -1.0), (3.0, 0.0), (4.0, 0.0), (5.0, 1.0), (6.0, 1.0)]
    )
    assert lowest_clearance(clearance, np.arange(7.0)) == pytest.approx(-1.0, abs=1e-6)


def test_an_entry_at_the_point_where_a_long_grid_is_split_is_a_hit_there() -> None:
    """A long grid is searched in a first stretch and the rest, from the stretch's last point
    (16).  Entering exactly there, where an array evaluation reads 1e-13 outside and the scalar
    one 0: the first stretch is clear, and the rest's bracket [16, 17] polishes to its start,
    which is the hit (the rest does not start a path, so its start is no resolution error)."""
    clearance, bound = rounding_apart(1e-13, 16.0)
    hit = first_hit(clearance, bound, np.arange(41.0), depth=1e-9)
    assert hit is not None and hit.parameter == 16.0


def test_a_narrow_dip_found_by_repeated_bisection_among_flat_intervals() -> None:
    """Flat clearance 1 (certified at once) but for a dip 0.2 m deep between 20.1 and 20.2:
    each bisection must keep each interval's own speed bound, or the half holding the dip could
    pass as certified with a flat neighbour's.  Entered at 20.1 + 1/24 (by hand: 1 - 24 u = 0)."""
    clearance, bound = piecewise_linear(
        [(0.0, 1.0), (20.1, 1.0), (20.15, -0.2), (20.2, 1.0), (40.0, 1.0)]
    )
    hit = first_hit(clearance, bound, np.arange(41.0), depth=1e-3)
    assert hit is not None
    assert hit.parameter == pytest.approx(20.1 + 1.0 / 24.0, abs=1e-9)


def brute_force_minimum(clearance, lo: float, hi: float, points: int = 200_001) -> float:
    """The clearance's minimum over ``[lo, hi]`` by dense evaluation, refined by golden-section
    search between the neighbours of the densest sample's lowest point (independent of the
    code under test and of scipy)."""
    p = np.linspace(lo, hi, points)
    d = clearance(p)
    k = int(np.argmin(d))
    a, b = p[max(k - 1, 0)], p[min(k + 1, points - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        x1, x2 = b - ratio * (b - a), a + ratio * (b - a)
        if clearance(np.array([x1]))[0] < clearance(np.array([x2]))[0]:
            b = x2
        else:
            a = x1
    return float(min(d[k], clearance(np.array([0.5 * (a + b)]))[0]))


# Piecewise-linear clearances on the grid 0, 1, ..., 6 whose minimum lies between samples and is
# known by hand (the lowest knot); the lowest *sample* is elsewhere in each.
DIPS_AWAY_FROM_THE_LOWEST_SAMPLE = {
    # The lowest sample is the first (0.1); a V to -0.5 between samples 3 and 4.
    "start lowest, dip inside": [(0, 0.1), (2, 1), (3, 0.3), (3.5, -0.5), (4, 0.4), (6, 1)],
    # The same with the lowest sample the last.
    "end lowest, dip inside": [(0, 1), (2, 0.3), (2.4, -0.5), (3, 0.4), (5, 1), (6, 0.1)],
    # The lowest sample is the first (0.2) and the dip (-0.3) is in the first interval.
    "dip next to the start": [(0, 0.2), (0.5, -0.3), (1, 0.4), (6, 1)],
    # The same at the last interval.
    "dip next to the end": [(0, 1), (5, 0.4), (5.5, -0.3), (6, 0.2)],
    # A dip (-0.3) just after the start, its interval's middle (0.72) above the start (0.2): a
    # steep path there (one of the paper's starts moves 1.5 m within 0.01 of s).
    "dip just after the start": [(0, 0.2), (0.1, -0.3), (1, 2), (6, 3)],
    # Three valleys whose bottoms sample at 0.2, 0.3 and 0.25; the deepest (-0.6) is the middle.
    "three valleys": [
        (0, 1), (1, 0.2), (1.5, 0.1), (2, 1), (2.7, -0.6), (3, 0.3), (4, 1), (4.5, 0.25),
        (5, 0.25), (6, 1),
    ],
    # A steep side down to a flat bottom (samples 4 and 5), the dip (-0.3) on the steep side
    # near the bottom; the lowest sample (0.1) is the first.
    "steep side before a flat bottom": [
        (0, 0.1), (1, 0.4), (2, 1), (3, 1.6), (3.75, -0.3), (4, 0.4), (5, 0.4), (6, 1),
    ],
    # A flat bottom (samples 2 and 3 equal, no strict bracket), dip to -0.2 between them; the
    # lowest sample (0.1) is the last.
    "flat bottom": [(0, 1), (1, 1), (2, 0.5), (2.5, -0.2), (3, 0.5), (4, 1), (6, 0.1)],
}  # fmt: skip


@pytest.mark.parametrize("name", DIPS_AWAY_FROM_THE_LOWEST_SAMPLE)
@pytest.mark.parametrize(("bounded", "offset"), [(False, 0.0), (True, 0.0), (True, -2.0)])
def test_lowest_clearance_finds_a_dip_between_samples_away_from_the_lowest(
    name, bounded, offset
) -> None:
    """Every sampled valley is polished, not only the lowest sample's: the minimum (the lowest
    knot, by hand) is found in both travel directions, with or without a (true) speed bound,
    to Brent's tolerance on a V (the slope times 1.5e-8 relative); also 2 m lower (inside a
    region: nothing assumes a positive clearance)."""
    knots = DIPS_AWAY_FROM_THE_LOWEST_SAMPLE[name]
    clearance, bound = piecewise_linear([(float(p), float(d) + offset) for p, d in knots])
    grid = np.arange(7.0)
    expected = min(d for _, d in knots) + offset
    assert min(clearance(grid)) > expected + 0.3  # the minimum is between samples
    speed = bound if bounded else None
    assert lowest_clearance(clearance, grid, speed) == pytest.approx(expected, abs=1e-6)
    assert lowest_clearance(clearance, grid[::-1], speed) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("samples", range(8, 16))
def test_lowest_clearance_past_several_circles_is_the_brute_force_minimum(samples) -> None:
    """A straight path past three circles, three valleys of the clearance (0.1, 0.1 and 0.05 at
    their bottoms, between samples of a coarse grid, each wide enough to be seen in the
    samples): the lowest clearance is the dense brute-force minimum (200,001 points and a
    golden-section refinement), with and without the speed bound, to 1e-9."""
    circles = [(1.7, 0.5, 0.4), (4.9, 0.3, 0.2), (8.3, 0.4, 0.35)]
    clearance, bound = line_past(circles)
    grid = np.linspace(0.0, 10.0, samples)
    expected = brute_force_minimum(clearance, 0.0, 10.0)
    assert expected == pytest.approx(0.05, abs=1e-12)  # by hand: 0.4 - 0.35
    for speed in (None, bound):
        assert lowest_clearance(clearance, grid, speed) == pytest.approx(expected, abs=1e-9)
        assert lowest_clearance(clearance, grid[::-1], speed) == pytest.approx(expected, abs=1e-9)


def test_lowest_clearance_within_the_tolerance_of_a_floor_is_within_it_of_the_minimum() -> None:
    """A floor the clearance stays above (-1e-9 here, as the hit search certifies) and a
    tolerance: the result is within the tolerance above the true minimum (by hand, -5e-10
    between samples; the lowest sample, the end, 0), polished or not; with a floor far below,
    the dip between samples (-0.5) is found."""
    clearance, _ = piecewise_linear([(0, 1.0), (2, 0.5), (2.5, -5e-10), (3, 0.5), (6, 0.0)])
    grid = np.arange(7.0)
    found = lowest_clearance(clearance, grid, floor=-1e-9, tolerance=1e-9)
    assert -5e-10 <= found <= -5e-10 + 1e-9
    deep, _ = piecewise_linear([(0, 1.0), (2, 0.5), (2.5, -0.5), (3, 0.5), (6, 0.0)])
    assert lowest_clearance(deep, grid, floor=-1.0, tolerance=1e-9) == pytest.approx(-0.5, abs=1e-6)


def test_lowest_clearance_of_a_single_point_and_of_a_two_point_grid() -> None:
    """One point: its value.  Two points, the clearance dipping between them (a V to -0.4 at
    0.3, by hand): the dip is found from either end."""
    clearance, bound = piecewise_linear([(0.0, 0.5), (0.3, -0.4), (1.0, 0.6)])
    assert lowest_clearance(clearance, np.array([0.3])) == pytest.approx(-0.4, abs=1e-15)
    for grid in (np.array([0.0, 1.0]), np.array([1.0, 0.0])):
        assert lowest_clearance(clearance, grid) == pytest.approx(-0.4, abs=1e-6)
        assert lowest_clearance(clearance, grid, bound) == pytest.approx(-0.4, abs=1e-6)


# Starts of the paper's scenario whose closest approach the lowest grid sample's polish alone
# missed (the lowest sample was an end of the grid; the valley's bottom sampled higher).
MISSED_BEFORE = [
    (-0.960731707125352, -4.309370586944374, 0.9202879308657437),
    (1.8143296960049575, -2.386232243193881, -0.3691523294025236),
    (0.8256926773660966, -2.3562169657061536, -0.17573662806890988),
]


@pytest.mark.parametrize("engine", ["analytic", "ode"])
def test_an_engines_lowest_clearance_is_no_higher_than_any_sample_of_its_path(engine) -> None:
    """The reported lowest clearance cannot exceed the clearance at any point of the path: the
    run's own output samples (1,000, at times unrelated to the hit search's grid) bound it
    from above, on 40 random starts of the paper's scenario and on three where it once did."""
    rng = np.random.default_rng(11)
    count = 40 if engine == "analytic" else 4
    starts = [
        *MISSED_BEFORE,
        *zip(
            rng.uniform(-2.5, 4.0, count),
            rng.uniform(-5.8, 0.7, count),
            rng.uniform(-3.0, 3.0, count),
            strict=True,
        ),
    ]
    base = bn.paper_scenario().replace_settings(engine=engine)
    checked = 0
    for x, y, theta in starts:
        try:
            scenario = dataclasses.replace(base, start=bn.Pose(float(x), float(y), float(theta)))
        except ValueError:  # a start inside the region
            continue
        result = bn.simulate(scenario)
        assert result.min_clearance <= float(np.min(result.clearance)) + 1e-12, (x, y, theta)
        checked += 1
    assert checked >= len(MISSED_BEFORE) + count // 2


@pytest.mark.parametrize("reverse", [False, True])
@pytest.mark.parametrize("bounded", [False, True])
def test_lowest_clearance_at_a_flat_bottom_with_the_dip_past_its_far_end(reverse, bounded) -> None:
    """Samples 0.4 at -1.5 and -0.5 (a flat bottom), the dip (-0.5, by hand) between -0.5 and
    the next sample, 0.5, across p = 0; the lowest sample is the first (0.1).  The flat
    bottom's far end must be polished too, with the interval after it, whose bound is what
    lets a dip fit (the interval before it is flat)."""
    knots = [(-5.5, 0.1), (-2.5, 1.0), (-1.5, 0.4), (-0.5, 0.4), (0.0, -0.5), (0.5, 0.6)]
    clearance, bound = piecewise_linear(knots)
    grid = np.arange(7.0) - 5.5
    grid = grid[::-1] if reverse else grid
    found = lowest_clearance(clearance, grid, bound if bounded else None)
    assert found == pytest.approx(-0.5, abs=1e-6)
