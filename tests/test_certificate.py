"""The certificate behind the planned mode's "no collision" (planning/segment.py), against paths
built to break it (issue #32, item 6).

Each candidate below is one path ``X(theta) = G(theta) C`` from a start to a via-pose at the
origin (heading 0), with one circle placed where a weakened certificate would let the path
through:

- **between samples**: the circle sits beside the path halfway between two of the screening's
  grid headings, so that every sample keeps the margin while the path between them comes within
  it (or into the circle).  The screening's bound between samples, ``(d_k + d_(k+1) - L |dtheta|)
  / 2`` (1-Lipschitz clearance, ``L`` the slope bound), must then fall below the margin: with the
  slack's sign flipped it would be above every sample and certify the path.  ``certify`` must
  refuse it too, which only its certified search (``first_hit``) can see.
- **past the last grid heading**: the circle sits just beyond the via point, so that the path
  keeps the margin at every grid heading down to ``|theta_M| = |theta0| e^-7`` and loses it only
  in the last 1.4e-8 m to the via point.  Only the tail check (the path stays within ``L_M
  |theta_M|`` of ``X(theta_M)``) sees it.
- **within the margin, not in the region**: ``certify`` tests the clearance less the margin;
  without the margin, a path 0.02 m from a region would pass a certificate of 0.04 m.

Every expected value comes from a dense evaluation of the path (100,000 headings, and the via
point itself) against the circle written out by hand, never from the certificate's own numbers.
Each test was checked by planting its defect by hand (docs/testing.md, "The planner's
certificate").
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav.core.basis import BESSEL
from besselnav.core.obstacles import Circle, RegionSet
from besselnav.planning.planner import Planner
from besselnav.planning.segment import (
    REFINE_DEPTH,
    Lattice,
    PackedMap,
    certify,
    evaluate,
    evaluate_numpy,
)
from helpers import examples

TERMS = 4
MARGIN = 0.04
#: The planner's lattice (planner.LATTICE_PER_SIGN values per sign from 0.05 rad to pi).
LATTICE = Lattice.build(BESSEL, TERMS, 0.05, 64)
#: A lattice value near 1.86 rad: the path moves 0.37 m between its 6th and 7th grid headings
#: and ends 1.4e-8 m from the via point at the last one.
GRID = 55
START = np.array([-3.0, -1.0])  # in the via-pose's frame, m
#: The via-pose in the world (m, m, rad): the paths and circles below are built in its frame
#: and moved into the world, written out with cos and sin, for the certificate.
VIA = (1.3, -0.7, 0.9)


def _to_world(circle: Circle) -> Circle:
    qx, qy, psi = VIA
    c, s = math.cos(psi), math.sin(psi)
    return Circle(qx + c * circle.x - s * circle.y, qy + s * circle.x + c * circle.y, circle.radius)


def _coefficients(z: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    grid = LATTICE.grids[GRID]
    return np.asarray(grid.fit @ START + grid.null @ np.asarray(z))


def _dense_path(coefficients: np.ndarray) -> np.ndarray:
    """The path on 100,000 headings from theta0 to theta0 e^-10 (where it is within ``e^-30``
    of its size from the via point), and the via point itself: ``(n, 2)``.  Its lowest
    clearance is at least the path's own (a sample is a point of the path), so a bound above
    it is a bound above the path's."""
    theta0 = LATTICE.values[GRID]
    theta = theta0 * np.exp(-np.linspace(0.0, 10.0, 100_000))
    path = BESSEL.position_matrix(theta, TERMS) @ coefficients
    return np.vstack([path, [[0.0, 0.0]]])


def _circle_clearance(circle: Circle, points: np.ndarray) -> np.ndarray:
    return np.sqrt((points[:, 0] - circle.x) ** 2 + (points[:, 1] - circle.y) ** 2) - circle.radius


def _beside_interval(coefficients: np.ndarray, gap: float, radius: float = 0.02) -> Circle:
    """A circle ``gap`` m from the path (negative: into it) at the middle, in ``log theta``, of
    the interval between the grid headings the path moves most between, on its convex side."""
    grid = LATTICE.grids[GRID]
    samples = grid.position @ coefficients
    k = int(np.argmax(np.hypot(*np.diff(samples, axis=0).T)))
    s = 0.5 * (grid.s[k] + grid.s[k + 1])
    theta = grid.theta0 * np.exp(-np.array([s - 1e-6, s, s + 1e-6]))
    before, middle, after = BESSEL.position_matrix(theta, TERMS) @ coefficients
    tangent = (after - before) / np.hypot(*(after - before))
    normal = np.array([-tangent[1], tangent[0]])
    chord = samples[k + 1] - samples[k]
    if np.dot(middle - samples[k] - 0.5 * chord, normal) < 0:  # the side away from the chord
        normal = -normal
    centre = middle + (radius + gap) * normal
    return Circle(float(centre[0]), float(centre[1]), radius)


def _past_the_end(coefficients: np.ndarray, radius: float = 0.05) -> tuple[Circle, float]:
    """A circle just beyond the via point, on the line from the last grid sample through it: the
    via point is ``|X_M| / 2`` inside the margin, the last sample ``|X_M| / 2`` outside.  Returns
    the circle and ``|X_M|``."""
    last = LATTICE.grids[GRID].position[-1] @ coefficients
    reach = float(np.hypot(*last))
    towards = -last / reach
    centre = towards * (radius + MARGIN - 0.5 * reach)
    return Circle(float(centre[0]), float(centre[1]), radius), reach


def _screen(coefficients: np.ndarray, circle: Circle) -> dict[str, float]:
    """The compiled screening and its numpy twin on one candidate against one circle (given in
    the via-pose's frame), in the world."""
    regions = RegionSet((_to_world(circle),))
    origin, psi = np.array([VIA[:2]]), VIA[2]
    twin = evaluate_numpy(LATTICE.grids[GRID], coefficients[None, :], origin, psi, regions)
    lowest, bound, _, _, _, found = evaluate(
        LATTICE, coefficients[None, :], np.array([GRID]), np.full(1, psi), origin,
        np.zeros(1, dtype=np.int64), START, PackedMap.of(regions), np.ones((1, 1), dtype=bool),
        MARGIN, np.zeros(1, dtype=np.int64), np.full(1, np.inf),
    )  # fmt: skip
    return {
        "lowest": float(lowest[0]),
        "bound": float(bound[0]),
        "found": float(found),
        "twin_lowest": float(twin.lowest[0]),
        "twin_bound": float(twin.bound[0]),
    }


def _certified(coefficients: np.ndarray, circle: Circle, margin: float = MARGIN) -> bool:
    """``certify`` of the path against ``circle`` (given in the via-pose's frame), in the world."""
    theta0 = float(LATTICE.values[GRID])
    return certify(
        BESSEL, TERMS, theta0, coefficients, VIA, RegionSet((_to_world(circle),)), margin
    )


# -- a path that dips between two samples -------------------------------------------------------


@pytest.mark.parametrize("gap", [0.5 * MARGIN, -0.01], ids=["into-the-margin", "into-the-region"])
def test_a_dip_between_samples_is_not_certified_by_the_screening(gap: float) -> None:
    c = _coefficients()
    circle = _beside_interval(c, gap)
    dense = _circle_clearance(circle, _dense_path(c))
    samples = _circle_clearance(circle, LATTICE.grids[GRID].position @ c)
    assert samples.min() > 3 * MARGIN  # every sample keeps the margin, with room
    assert dense.min() == pytest.approx(gap, abs=2e-3)  # the path between them does not
    screened = _screen(c, circle)
    # The screening saw the samples (none below the margin) and bounded the path below them.
    assert screened["lowest"] == pytest.approx(samples.min(), abs=1e-12)
    assert screened["twin_lowest"] == pytest.approx(samples.min(), abs=1e-12)
    assert screened["bound"] <= dense.min()
    assert screened["twin_bound"] <= dense.min()
    assert screened["found"] == -1  # not certified


@pytest.mark.parametrize("gap", [0.5 * MARGIN, -0.01], ids=["into-the-margin", "into-the-region"])
def test_a_dip_between_samples_is_refused_by_the_certified_search(gap: float) -> None:
    c = _coefficients()
    assert not _certified(c, _beside_interval(c, gap))
    # The same path with the circle 3 margins away is certified: the refusal is the dip's.
    clear = _beside_interval(c, 3 * MARGIN)
    assert _circle_clearance(clear, _dense_path(c)).min() > MARGIN
    assert _certified(c, clear)


# -- a path that dips only past the last grid heading -------------------------------------------


def test_a_dip_past_the_last_grid_heading_is_refused() -> None:
    c = _coefficients()
    circle, reach = _past_the_end(c)
    assert reach > 4 * REFINE_DEPTH  # the dip (reach / 2) is deeper than the search's depth
    grid_points = LATTICE.grids[GRID].position @ c
    on_grid = _circle_clearance(circle, grid_points)
    dense = _circle_clearance(circle, _dense_path(c))
    assert on_grid.min() >= MARGIN + 0.4 * reach  # the margin holds down to the last heading
    assert dense.min() <= MARGIN - 0.4 * reach  # and is lost before the via point
    assert not _certified(c, circle)
    screened = _screen(c, circle)
    assert screened["lowest"] >= MARGIN  # its samples all kept the margin
    assert screened["bound"] <= dense.min() and screened["twin_bound"] <= dense.min()
    assert screened["found"] == -1
    # Moved away by ten reaches, the same circle keeps the margin to the via point with room for
    # the tail's bound (three reaches: the path moves like theta^3 there): certified.
    away = Circle(
        float(circle.x + 10 * reach * circle.x / math.hypot(circle.x, circle.y)),
        float(circle.y + 10 * reach * circle.y / math.hypot(circle.x, circle.y)),
        circle.radius,
    )
    assert _circle_clearance(away, _dense_path(c)).min() > MARGIN
    assert _certified(c, away)


# -- a path that comes within the margin but not into the region ---------------------------------


def test_a_path_within_the_margin_is_refused_though_it_misses_the_region() -> None:
    c = _coefficients()
    for gap in (0.25 * MARGIN, 0.75 * MARGIN):
        circle = _beside_interval(c, gap)
        dense = _circle_clearance(circle, _dense_path(c))
        assert 0.0 < dense.min() < MARGIN
        assert not _certified(c, circle)
    circle = _beside_interval(c, 1.5 * MARGIN)
    assert _circle_clearance(circle, _dense_path(c)).min() > MARGIN
    assert _certified(c, circle)


# -- any candidate, any circle near it ----------------------------------------------------------


@settings(max_examples=examples(15), deadline=None)
@given(
    z=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    where=st.floats(0.0, 1.0),
    gap=st.floats(-0.05, 0.15),
    radius=st.floats(0.005, 0.5),
)
def test_the_bounds_never_exceed_the_dense_clearance(
    z: tuple[float, float], where: float, gap: float, radius: float
) -> None:
    # A circle beside the path at a random place along it (any gap, into it or not): the
    # screening's bounds are at most the path's lowest clearance, and certify says yes only to a
    # path that keeps the margin (less the search's depth) all the way to the via point.
    c = _coefficients(z)
    path = _dense_path(c)
    k = int(where * (len(path) - 3)) + 1
    tangent = path[k + 1] - path[k - 1]
    if not np.hypot(*tangent) > 0:
        return
    normal = np.array([-tangent[1], tangent[0]]) / np.hypot(*tangent)
    centre = path[k] + (radius + gap) * normal
    circle = Circle(float(centre[0]), float(centre[1]), radius)
    dense = float(_circle_clearance(circle, path).min())
    screened = _screen(c, circle)
    if screened["lowest"] >= MARGIN:  # the kernel drops a candidate below the margin unbounded
        assert screened["bound"] <= dense + 1e-12
    assert screened["twin_bound"] <= dense + 1e-12
    if _certified(c, circle):  # the dense minimum is at least the path's
        assert dense >= MARGIN - REFINE_DEPTH - 1e-12


def test_a_path_that_starts_within_the_margin_is_not_certified_and_raises_nothing() -> None:
    # The planner never asks (it takes a margin at most half the start's clearance), but a
    # certificate asked about such a path must say no: the search's ResolutionError (a path on
    # a boundary at its start) escaped it before.
    c = _coefficients()
    start = LATTICE.grids[GRID].position[0] @ c
    for gap in (0.5 * MARGIN, 0.0, -0.01):
        circle = Circle(float(start[0]), float(start[1] - 0.3 - gap), 0.3)
        assert _circle_clearance(circle, start[None, :])[0] == pytest.approx(gap, abs=1e-12)
        assert not _certified(c, circle)


def test_a_point_like_region_on_the_path_late_in_it_is_refused() -> None:
    # Where |theta| is small the slope bound is nearly the path's speed (one term leads, and
    # |J_1(x)| <= |x| / 2 is tight), so it must be taken at the interval's larger |theta|: a
    # region of 5e-9 m on the path halfway between two of certify's headings near |theta| =
    # 0.03, with a margin of 5e-9 m, lies 1e-8 m inside the margin where the samples beside it
    # are 1.5e-6 m clear; a bound 2.4 % low (the smaller |theta|'s) would certify the interval.
    c = _coefficients()
    theta0 = float(LATTICE.values[GRID])
    grid = theta0 * np.exp(-np.linspace(0.0, 7.0, 8 * 72))  # certify's headings
    k = int(np.argmin(np.abs(np.abs(grid) - 0.03)))
    middle = theta0 * math.exp(-0.5 * (math.log(theta0 / grid[k]) + math.log(theta0 / grid[k + 1])))
    point = BESSEL.position_matrix(np.array(middle), TERMS) @ c
    ends = BESSEL.position_matrix(grid[k : k + 2], TERMS) @ c
    tiny = Circle(float(point[0]), float(point[1]), 5e-9)
    assert _circle_clearance(tiny, ends).min() > 1e-6  # the samples beside it are clear
    assert not _certified(c, tiny, margin=5e-9)
    # Moved off the path by a few of its own sizes: certified.
    away = Circle(float(point[0]), float(point[1]) + 3e-8, 5e-9)
    assert _circle_clearance(away, _dense_path(c)).min() > 1e-8
    assert _certified(c, away, margin=5e-9)


# -- the extent: which circles a certified path was screened against ----------------------------
#
# The planner screens a target's candidates against the circles that a path of extent
# (|p - start| + |p - q| along it) at most ``longest`` can meet (PackedMap.within), so a
# certified candidate's extent must bound that sum over its whole path, or the circles left out
# could be met.


def _world(local: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Points of the via-pose's frame (``(..., 2)``, m), scaled about the via point by
    ``scale``, in the world, written out with cos and sin."""
    qx, qy, psi = VIA
    c, s = math.cos(psi), math.sin(psi)
    x, y = scale * local[..., 0], scale * local[..., 1]
    return np.stack([qx + c * x - s * y, qy + s * x + c * y], axis=-1)


def _screen_one(
    coefficients: np.ndarray,
    circle: Circle,
    scale: float = 1.0,
    margin: float = -np.inf,
    longest: float = np.inf,
) -> tuple[list[float], int]:
    """The compiled screening of one candidate whose start is its path's (in the world) against
    one circle (in the world): its lowest clearance, bound, length, top speed and extent, and
    the index found."""
    start = _world(LATTICE.grids[GRID].position[0] @ coefficients, scale)
    out = evaluate(
        LATTICE, scale * coefficients[None, :], np.array([GRID]), np.full(1, VIA[2]),
        np.array([VIA[:2]]), np.zeros(1, dtype=np.int64), start,
        PackedMap.of(RegionSet((circle,))), np.ones((1, 1), dtype=bool), margin,
        np.zeros(1, dtype=np.int64), np.full(1, longest),
    )  # fmt: skip
    return [float(v[0]) for v in out[:5]], int(out[5])


FAR = Circle(40.0, 40.0, 1.0)


@pytest.mark.parametrize("z", [(0.0, 0.0), (1.2, -0.7), (-1.0, 1.4)])
def test_the_extent_bounds_the_ellipse_sum_along_the_whole_path(z: tuple[float, float]) -> None:
    c = _coefficients(z)
    grid = LATTICE.grids[GRID]
    start, q = _world(grid.position[0] @ c), np.array(VIA[:2])
    (*_, extent), found = _screen_one(c, FAR)
    assert found == 0
    dense = _world(_dense_path(c))
    ellipse = np.hypot(*(dense - start).T) + np.hypot(*(dense - q).T)
    assert extent >= ellipse.max()
    # The kernel's documented bound written out: the samples' sums, each interval's plus twice
    # its reach L_k |C| (|theta_k| - |theta_(k+1)|), the last plus twice L_M |C| |theta_M|.
    samples = _world(grid.position @ c)
    e = np.hypot(*(samples - start).T) + np.hypot(*(samples - q).T)
    top, slope = np.abs(grid.theta), grid.slope @ np.abs(c)
    reach = slope[:-1] * (top[:-1] - top[1:])
    expected = max(float(np.max(e[:-1] + 2.0 * reach)), e[-1] + 2.0 * slope[-1] * top[-1])
    assert extent == pytest.approx(expected, rel=1e-12)


def test_the_screening_scales_with_the_path() -> None:
    # Every number the screening gives is a length (or a speed in m per unit of log theta): the
    # path, its start and the circle shrunk 64 times about the via point give each of them 64
    # times smaller, the top speed and the extent below 1 (no constant can hide in them).
    small = 1.0 / 64.0
    c = _coefficients((1.2, -0.7))
    centre = np.array([-1.0, 0.9])  # beside the path, in the via-pose's frame
    full, found = _screen_one(c, Circle(*_world(centre), 0.3))
    shrunk, found_small = _screen_one(c, Circle(*_world(centre, small), 0.3 * small), small)
    assert found == found_small == 0
    for name, a, b in zip(
        ("lowest", "bound", "length", "speed", "extent"), full, shrunk, strict=True
    ):
        assert b == pytest.approx(small * a, rel=1e-9), name
    assert shrunk[3] < 1.0 and shrunk[4] < 1.0


def test_a_candidate_beyond_its_target_s_longest_extent_is_not_chosen() -> None:
    c = _coefficients()
    (*_, extent), found = _screen_one(c, FAR, margin=MARGIN)
    assert found == 0  # certified, with no limit on its extent
    assert _screen_one(c, FAR, margin=MARGIN, longest=extent)[1] == 0  # at most the longest
    assert _screen_one(c, FAR, margin=MARGIN, longest=math.nextafter(extent, 0.0))[1] == -1


# -- the planner takes the certified search's answer ---------------------------------------------


def test_a_segment_the_screening_cannot_certify_goes_by_the_certified_search() -> None:
    # A circle 0.05 m above the start (r 0.3 at (0.1, 0.35)): the planner's margin is half the
    # start's clearance, 0.032 m, and every candidate passes the circle closer than the grid
    # bound can certify, so the candidates whose samples keep the margin go, in cost order, to
    # ``certify`` (the module's docstring); the one it accepts is the plan, with the margin as
    # its bound.  Its whole path, evaluated densely against the circle written out by hand,
    # keeps that margin.
    circle = Circle(0.1, 0.35, 0.3)
    planner = Planner((circle,), (4.0, 0.0))
    segment = planner.plan((0.0, 0.0, 0.0))
    assert segment is not None
    margin = 0.5 * (math.hypot(0.1, 0.35) - 0.3)
    assert segment.bound == pytest.approx(margin, rel=1e-12)
    theta = segment.theta0 * np.exp(-np.linspace(0.0, 10.0, 100_000))
    local = BESSEL.position_matrix(theta, TERMS) @ segment.coefficients
    qx, qy, psi = segment.via
    c, s = math.cos(psi), math.sin(psi)
    path = np.stack(
        [qx + c * local[:, 0] - s * local[:, 1], qy + s * local[:, 0] + c * local[:, 1]], 1
    )
    path = np.vstack([path, [[qx, qy]]])
    assert np.hypot(*(path[0] - (0.0, 0.0))) < 1e-9  # it starts at the robot
    assert _circle_clearance(circle, path).min() >= margin - REFINE_DEPTH
