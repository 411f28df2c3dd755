"""The planner's choices (planning/planner.py), which mutation testing showed untested: the
``theta0`` values it tries, the circles it screens and which certified candidate it takes, each
against the module docstring's rule written out by hand or a brute-force enumeration of every
candidate, judged by the certificate's own functions (tested in ``tests/test_certificate.py`` and
``tests/test_reference_planning.py``)."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import pytest

from besselnav import _validation as check
from besselnav.core.basis import BESSEL
from besselnav.core.obstacles import Circle
from besselnav.planning.planner import Planner, PlannerSettings, Segment
from besselnav.planning.segment import (
    SCREEN_SPAN,
    Lattice,
    PackedMap,
    certify,
    evaluate,
    evaluate_numpy,
)

TERMS = 4
SMALLEST = 0.05  # PlannerSettings.smallest_theta0's default (rad)
LATTICE = Lattice.build(BESSEL, TERMS, SMALLEST, 64)  # the planner's: 64 magnitudes a sign
FAR_AWAY = (Circle(10.0, 10.0, 0.5),)


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


def _values(theta0: list[float]) -> list[float]:
    """The distinct values of ``theta0`` (to 1e-12 rad), sorted: what the planner makes of the
    list (a set of lattice values)."""
    return sorted({round(t, 12) for t in theta0})


def _documented_theta0(
    heading: float, start: np.ndarray, target: np.ndarray, settings: PlannerSettings
) -> list[float]:
    """The module docstring's ``theta0`` values for one target, written out: four times the
    bearing offset times each direct factor (at least ``smallest_theta0`` in size, at most pi),
    the first of them negated too when the offset is below the smallest, then each grid value
    with both signs."""
    bearing = math.atan2(target[1] - start[1], target[0] - start[0])
    offset = _wrap(heading - bearing)
    values = []
    for factor in settings.direct_factors:
        value = 4.0 * offset * factor
        if abs(value) < settings.smallest_theta0:
            value = settings.smallest_theta0 if offset >= 0.0 else -settings.smallest_theta0
        if abs(value) <= math.pi:
            values.append(value)
    if abs(offset) < settings.smallest_theta0:
        values.append(-values[0])
    return values + [sign * t for t in settings.theta0_grid for sign in (1.0, -1.0)]


@dataclass(frozen=True, eq=False)
class Candidate:
    """One candidate of the brute force: its target's index (farthest first), lattice index,
    ``z``, ``C``, via-pose and what the screening and the cost make of it."""

    target: int
    grid: int
    z: tuple[float, ...]
    coefficients: np.ndarray
    via: tuple[float, float, float]
    cost: float
    lowest: float
    bound: float
    extent: float
    longest: float


def _candidates(planner: Planner, pose: tuple[float, float, float]) -> list[Candidate]:
    """Every candidate of the module docstring, in its fixed order (targets farthest first, then
    lattice index, then ``z`` in the grid's order), each screened alone against every circle
    (no culling) by the screening (:func:`evaluate`)."""
    s = planner.settings
    start = np.array(pose[:2])
    route = planner.plan_route((pose[0], pose[1]))
    assert route is not None
    ahead = np.flatnonzero((route.along > 0.0) & (route.along <= s.lookahead))
    assert ahead.size <= s.targets  # the scenarios take every sample within the lookahead
    packed = PackedMap.of(planner.known_map)
    margin = min(s.margin, 0.5 * float(planner.known_map.clearance(start)))
    out = []
    for j, i in enumerate(ahead[::-1]):
        q = route.points[i]
        rel = start - q
        distance = math.hypot(*rel)
        grids = sorted({LATTICE.nearest(t) for t in _documented_theta0(pose[2], start, q, s)})
        for g, z in itertools.product(grids, itertools.product(s.null_grid, repeat=TERMS - 2)):
            psi = pose[2] - float(LATTICE.values[g])
            c, sn = math.cos(psi), math.sin(psi)
            local = np.array([c * rel[0] + sn * rel[1], -sn * rel[0] + c * rel[1]])
            coefficients = LATTICE.fit[g] @ local + distance * LATTICE.null[g] @ np.array(z)
            lowest, bound, length, _, extent, _ = evaluate(
                LATTICE, coefficients[None], np.array([g]), np.array([psi]), q[None],
                np.array([0]), start, packed, np.ones((1, len(packed.radii)), dtype=bool),
                margin, np.array([0]), np.array([np.inf]),
            )  # fmt: skip
            remaining = route.length - route.along[i]
            via = (float(q[0]), float(q[1]), psi)
            cost = float(length[0]) + (1.0 + s.hop_cost / s.lookahead) * remaining
            screened = (float(lowest[0]), float(bound[0]), float(extent[0]))
            longest = s.detour * distance + s.handover
            out.append(Candidate(j, g, z, coefficients, via, cost, *screened, longest))
    return out


def _expected(planner: Planner, pose: tuple[float, float, float]) -> Candidate:
    """The module docstring's choice by brute force: in cost order (ties to the earlier), the
    first whose screening bound keeps the margin within its detour; if none, the first of the
    first ``refine`` whose samples keep it within the detour that ``certify`` accepts."""
    s = planner.settings
    margin = min(s.margin, 0.5 * float(planner.known_map.clearance(np.array(pose[:2]))))
    ranked = sorted(_candidates(planner, pose), key=lambda c: c.cost)  # stable
    within = [c for c in ranked if c.extent <= c.longest]
    screened = [c for c in within if c.bound >= margin]
    if screened:
        return screened[0]
    kept = [c for c in within if c.lowest >= margin and np.isfinite(c.cost)][: s.refine]
    for c in kept:
        theta0 = float(LATTICE.values[c.grid])
        if certify(BESSEL, TERMS, theta0, c.coefficients, c.via, planner.known_map, margin):
            return c
    raise AssertionError("the scenario has no certified candidate")


def _assert_is(segment: Segment | None, expected: Candidate) -> None:
    assert segment is not None
    assert segment.theta0 == LATTICE.values[expected.grid]
    assert segment.null == expected.z
    assert segment.via == pytest.approx(expected.via, abs=1e-12)


def _path(segment: Segment, headings: int = 20_001) -> np.ndarray:
    """The segment's path, world ``(headings + 1, 2)``: dense in ``s = log(theta0 / theta)``
    out to ``e^-12`` of ``theta0``, then the via point."""
    theta = segment.theta0 * np.exp(-np.linspace(0.0, 12.0, headings))
    local = BESSEL.position_matrix(theta, TERMS) @ segment.coefficients
    qx, qy, psi = segment.via
    c, s = math.cos(psi), math.sin(psi)
    world = np.stack(
        [qx + c * local[:, 0] - s * local[:, 1], qy + s * local[:, 0] + c * local[:, 1]]
    )
    return np.vstack([world.T, [[qx, qy]]])


# -- the theta0 values tried ---------------------------------------------------------------------


def test_the_theta0_tried_are_four_times_the_bearing_offset_by_each_factor_then_the_grid() -> None:
    # The module docstring's relation with the defaults it gives (direct factors 1, 0.7, 1.4,
    # 0.45 and 2; the grid 0.3, 0.7, 1.2, 1.8 and 2.6 rad, each sign), written out by hand: the
    # target 2 m ahead along a bearing of 0.3 rad, the robot heading offset from it by ``off``.
    planner = Planner(FAR_AWAY, (5.0, 5.0))
    grid = [0.3, -0.3, 0.7, -0.7, 1.2, -1.2, 1.8, -1.8, 2.6, -2.6]
    expected = {
        0.1: [0.4, 0.28, 0.56, 0.18, 0.8],
        -0.1: [-0.4, -0.28, -0.56, -0.18, -0.8],
        0.7: [2.8, 1.96, 1.26],  # 3.92 and 5.6 are beyond pi
        # Below smallest_theta0 (0.05 rad) the values keep their sign and that size, and the
        # first one's opposite is tried too: the robot heads at the target and may turn either way.
        0.02: [0.08, 0.056, 0.112, 0.05, 0.16, -0.08],
        -0.02: [-0.08, -0.056, -0.112, -0.05, -0.16, 0.08],
    }
    bearing = 0.3
    rel = -2.0 * np.array([math.cos(bearing), math.sin(bearing)])  # start less target
    for off, direct in expected.items():
        tried = planner._offsets(bearing + off, rel, final=False)
        assert _values(tried) == pytest.approx(_values(direct + grid), abs=1e-12), off
    # Exactly at the target's bearing (0 here, so that the offset is 0 to the bit): +0.05 and,
    # its opposite, -0.05.
    tried = planner._offsets(0.0, np.array([-2.0, 0.0]), final=False)
    assert _values(tried) == pytest.approx(_values([0.05, -0.05, *grid]), abs=1e-12)
    # Another relation's factors, not their own reciprocals: 4 off f, not 4 off / f.
    settings = PlannerSettings(direct_factors=(0.5, 3.0), theta0_grid=(1.0,))
    tried = Planner(FAR_AWAY, (5.0, 5.0), settings=settings)._offsets(bearing + 0.1, rel, False)
    assert _values(tried) == pytest.approx([-1.0, 0.2, 1.0, 1.2], abs=1e-12)


def test_the_search_s_other_documented_defaults() -> None:
    settings = PlannerSettings()
    assert settings.null_grid == (-0.5, 0.0, 0.5) and settings.refine == 24


def test_the_last_segment_to_a_goal_with_a_heading_is_on_the_lattice_at_that_heading() -> None:
    # A goal with a heading fixes psi for the last segment (module docstring): theta0 is the
    # heading less the goal's, snapped to the lattice (exact_goal_heading off, the default), and
    # no other value is tried.
    planner = Planner(FAR_AWAY, (2.0, 0.5), goal_theta=0.6)
    segment = planner.plan((0.0, 0.0, 0.0))
    assert segment is not None and segment.final
    assert segment.theta0 == LATTICE.values[LATTICE.nearest(-0.6)]
    assert segment.via == (2.0, 0.5, 0.0 - segment.theta0)
    assert abs(segment.theta0 + 0.6) <= 0.034 * 0.6  # the lattice's spacing, 3.4 % of theta0


# -- which candidate is taken --------------------------------------------------------------------


def test_a_near_target_is_taken_when_it_is_the_cheapest() -> None:
    # A free map, the robot heading 0.8 rad off the goal 2.5 m ahead: ten route samples within
    # the lookahead, each a target; the cheapest certified candidate goes to the nearest.
    planner = Planner(FAR_AWAY, (2.5, 0.0), settings=PlannerSettings(targets=10, null_grid=(0.0,)))
    expected = _expected(planner, (0.0, 0.0, 0.8))
    assert expected.via[:2] == (0.25, 0.0)
    _assert_is(planner.plan((0.0, 0.0, 0.8)), expected)


def test_the_cheapest_candidate_the_screening_certifies_is_taken_however_it_is_numbered() -> None:
    # The candidate screened first in the fixed order (the farthest target, the least positive
    # theta0, the first z) is the cheapest the screening certifies; three cheaper ones pass the
    # circle closer than its bound can certify, and the certified search would accept them, but
    # the screening's choice stands (module docstring: the search is only for when it certifies
    # none).
    settings = PlannerSettings(
        lookahead=1.0, spacing=0.5, route_margin=0.0, null_grid=(0.0, 0.5), theta0_grid=(1.2,),
        direct_factors=(1.0, 0.7),
    )  # fmt: skip
    planner = Planner((Circle(0.68, 0.3, 0.124),), (1.0, 0.0), settings=settings)
    pose = (0.0, 0.0, 0.52)
    candidates = _candidates(planner, pose)
    expected = _expected(planner, pose)
    first = candidates[0]
    assert (expected.target, expected.grid, expected.z) == (first.target, first.grid, first.z)
    cheaper = [c for c in candidates if c.cost < expected.cost and c.lowest >= settings.margin]
    assert cheaper and all(c.bound < settings.margin for c in cheaper)
    theta0 = float(LATTICE.values[cheaper[0].grid])
    via, regions = cheaper[0].via, planner.known_map
    assert certify(BESSEL, TERMS, theta0, cheaper[0].coefficients, via, regions, settings.margin)
    _assert_is(planner.plan(pose), expected)


def test_a_candidate_beyond_its_detour_is_not_given_to_the_certified_search() -> None:
    # The circle 0.05 m above the start leaves every grid bound short (the certified search's
    # case); with a detour of 1.4 (the ellipse sum at most 1.4 x 1.5 + 0.3 = 2.4 m) the two
    # cheapest candidates whose samples keep the margin reach beyond it and are not taken.
    settings = PlannerSettings(lookahead=1.5, spacing=1.5, route_margin=0.0, detour=1.4)
    planner = Planner((Circle(0.1, 0.35, 0.3),), (1.5, 0.0), settings=settings)
    pose = (0.0, 0.0, 0.02)
    margin = 0.5 * (math.hypot(0.1, 0.35) - 0.3)
    candidates = sorted(_candidates(planner, pose), key=lambda c: c.cost)
    assert not any(c.bound >= margin for c in candidates)
    kept = [c for c in candidates if c.lowest >= margin]
    assert kept[0].extent > 2.4 and kept[0].longest == pytest.approx(2.4, abs=1e-12)
    expected = _expected(planner, pose)
    assert expected.extent <= 2.4 and expected.cost > kept[0].cost
    _assert_is(planner.plan(pose), expected)


def test_a_candidate_the_certified_search_refuses_is_not_taken() -> None:
    # As above, with a circle of 2 cm beside the path the search would take otherwise, between
    # two of its screening samples: those keep the margin, the path does not.  The plan skips it
    # for the next one the search accepts, and its whole path keeps the margin.
    settings = PlannerSettings(lookahead=1.5, spacing=1.5, route_margin=0.0, detour=1.4)
    regions = (Circle(0.1, 0.35, 0.3), Circle(0.627, 0.0545, 0.02))
    planner = Planner(regions, (1.5, 0.0), settings=settings)
    pose = (0.0, 0.0, 0.02)
    margin = 0.5 * (math.hypot(0.1, 0.35) - 0.3)
    ranked = sorted(_candidates(planner, pose), key=lambda c: c.cost)
    first = next(c for c in ranked if c.lowest >= margin and c.extent <= c.longest)
    theta0 = float(LATTICE.values[first.grid])
    regions = planner.known_map
    assert not certify(BESSEL, TERMS, theta0, first.coefficients, first.via, regions, margin)
    segment = planner.plan(pose)
    _assert_is(segment, _expected(planner, pose))
    assert segment is not None
    assert float(np.min(planner.known_map.clearance(_path(segment)))) >= margin - 1e-9


def test_a_tie_in_cost_goes_to_the_earlier_candidate() -> None:
    # The previous world with the robot heading straight at its target: the path turning up by
    # theta0 and its mirror image turning down cost the same to the bit (the cost reads no
    # clearance), and the certified search accepts both; the plan is the earlier in the fixed
    # order, the positive theta0 (module docstring: the same inputs give the same plan).
    settings = PlannerSettings(lookahead=1.5, spacing=1.5, route_margin=0.0, detour=1.4)
    planner = Planner((Circle(0.1, 0.35, 0.3),), (1.5, 0.0), settings=settings)
    pose = (0.0, 0.0, 0.0)
    expected = _expected(planner, pose)
    mirror = [
        c
        for c in _candidates(planner, pose)
        if LATTICE.values[c.grid] == -LATTICE.values[expected.grid]
        and c.z == tuple(-v for v in expected.z)
    ]
    assert len(mirror) == 1 and mirror[0].cost == expected.cost
    assert LATTICE.values[expected.grid] > 0.0
    _assert_is(planner.plan(pose), expected)


# -- the circles screened ------------------------------------------------------------------------


def test_a_target_s_circles_are_those_within_its_detour_ellipse_grown_by_twice_the_margin() -> None:
    # Start (0, 0), the goal 1 m ahead, the only target: its ellipse sum at most 1.6 x 1 + 0.3
    # = 1.9 m (PlannerSettings.detour, handover), grown by twice the margin (0.04 m): 1.98 m.  A
    # circle of 0.1 m centred at (-a, 0) has |c - start| + |c - q| - 2 r = 0.8 + 2 a: screened
    # at a = 0.585 (1.97 m), left out at a = 0.595 (1.99 m).  The plan is the same; its bound is
    # the screening's against that circle, or inf (no region screened).
    settings = PlannerSettings(spacing=1.0, route_margin=0.0)
    pose = (0.0, 0.0, 0.0)
    near = Planner((Circle(-0.585, 0.0, 0.1),), (1.0, 0.0), settings=settings).plan(pose)
    far = Planner((Circle(-0.595, 0.0, 0.1),), (1.0, 0.0), settings=settings).plan(pose)
    assert near is not None and far is not None
    assert (near.theta0, near.null, near.via) == (far.theta0, far.null, far.via)
    assert far.bound == math.inf
    grid = LATTICE.grids[int(np.flatnonzero(LATTICE.values == near.theta0)[0])]
    twin = evaluate_numpy(
        grid, near.coefficients[None], np.array([near.via[:2]]), near.via[2],
        Planner((Circle(-0.585, 0.0, 0.1),), (1.0, 0.0)).known_map,
    )  # fmt: skip
    assert near.bound == pytest.approx(float(twin.bound[0]), abs=1e-9)


# -- when it plans at all, and from which route ---------------------------------------------------


def test_a_start_on_a_region_s_boundary_gets_no_segment() -> None:
    # The margin is at most half the start's clearance: 0 here (the circle through the start),
    # and no segment keeps a positive margin from a start that keeps none.
    planner = Planner((Circle(1.0, 0.0, 1.0),), (-2.0, 0.0))
    assert float(planner.known_map.clearance(np.zeros(2))) == 0.0
    for heading in (math.pi, 0.9 * math.pi, -0.9 * math.pi):
        assert planner.plan((0.0, 0.0, heading)) is None


def test_a_robot_off_its_route_is_routed_again_from_where_it_is() -> None:
    # A barrier of circles across x = 1; the route was planned from (0, 2.5), round its top.  The
    # robot is now at (0, -0.3), behind the barrier, 0.5 m along by the progress it claims: no
    # target of that route (0.5 to 1.5 m along it, near its start) gives a certified segment.
    # The plan is then the one from a route planned afresh from its pose (progress 0), as a new
    # planner's (x, y and heading all different, so that the route starts at its x and y).
    barrier = tuple(Circle(1.0, y, 0.25) for y in (-1.2, -0.8, -0.4, 0.0, 0.4, 0.8, 1.2))
    settings = PlannerSettings(lookahead=1.0)
    planner = Planner(barrier, (2.5, 0.0), settings=settings)
    assert planner.plan_route((0.0, 2.5)) is not None
    pose = (0.0, -0.3, 0.2)
    segment = planner.plan(pose, progress=0.5)
    fresh = Planner(barrier, (2.5, 0.0), settings=settings).plan(pose)
    assert segment is not None and fresh is not None
    assert planner.route is not None and tuple(planner.route.points[0]) == (0.0, -0.3)
    assert (segment.via, segment.theta0, segment.null) == (fresh.via, fresh.theta0, fresh.null)
    assert segment.progress == fresh.progress < 0.5  # of the new route, not beyond 0.5 m


def test_one_target_a_plan_is_the_farthest_within_the_lookahead() -> None:
    # PlannerSettings.targets: spread over the lookahead, the farthest included; with one, the
    # farthest alone (the goal when in reach), not the nearest sample.
    settings = PlannerSettings(targets=1)
    segment = Planner(FAR_AWAY, (2.5, 0.0), settings=settings).plan((0.0, 0.0, 0.3))
    assert segment is not None and segment.via[:2] == (2.5, 0.0) and segment.final
    # The goal 5 m away: the route's sample 3 m along (the lookahead) is the target.
    segment = Planner(FAR_AWAY, (5.0, 0.0), settings=settings).plan((0.0, 0.0, 0.3))
    assert segment is not None and segment.via[:2] == (3.0, 0.0) and not segment.final
    assert segment.progress == 3.0
    # Two: the nearest and the farthest (every other sample left out), so either may be chosen.
    planner = Planner(FAR_AWAY, (2.5, 0.0), settings=PlannerSettings(targets=2))
    segment = planner.plan((0.0, 0.0, 0.8))
    assert segment is not None and segment.via[:2] in ((0.25, 0.0), (2.5, 0.0))


def test_planner_settings_refuse_a_direct_factor_not_above_zero() -> None:
    for factors in ((1.0, 0.0), (-0.5,)):
        with pytest.raises(check.ParameterError, match="direct_factors"):
            PlannerSettings(direct_factors=factors)


def test_heading_at_the_target_with_no_direct_value_tries_the_grid_alone() -> None:
    # No direct factor, or one whose value is beyond pi (4 x 0.01 x 100 = 4 rad): the robot
    # heading at the target (offset 0.01 rad, below smallest_theta0) tries the grid alone, and
    # plans (the opposite of a first direct value that does not exist was asked for before).
    rel = np.array([-2.0, 0.0])
    for factors in ((), (100.0,)):
        settings = PlannerSettings(direct_factors=factors, theta0_grid=(0.7, 1.2))
        planner = Planner(FAR_AWAY, (2.0, 0.0), settings=settings)
        assert _values(planner._offsets(0.01, rel, final=False)) == [-1.2, -0.7, 0.7, 1.2]
        assert planner.plan((0.0, 0.0, 0.01)) is not None


def test_a_robot_past_its_route_s_last_sample_goes_to_the_goal() -> None:
    # No sample beyond the progress: the target is the route's last, the goal.
    planner = Planner(FAR_AWAY, (2.0, 0.0))
    route = planner.plan_route((0.0, 0.0))
    assert route is not None
    segment = planner.plan((1.8, 0.1, 0.0), progress=route.length)
    assert segment is not None and segment.final and segment.via[:2] == (2.0, 0.0)


def test_a_plan_at_progress_0_that_finds_nothing_keeps_its_route() -> None:
    # Routing again is for a robot that has covered some of its route (progress > 0): at the
    # route's start the route stays what it was.
    planner = Planner((Circle(1.0, 0.0, 1.0),), (-2.0, 0.0))
    route = planner.plan_route((0.0, 2.5))
    assert planner.plan((0.0, 0.0, math.pi)) is None  # on the circle: no segment
    assert planner.route is route


# -- what a plan reports ---------------------------------------------------------------------------


def test_planner_settings_refuse_no_target() -> None:
    with pytest.raises(check.ParameterError, match="targets"):
        PlannerSettings(targets=0)


def test_a_plan_s_seconds_are_its_own_time() -> None:
    planner = Planner(FAR_AWAY, (2.0, 0.5))
    started = time.perf_counter()
    segment = planner.plan((0.0, 0.0, 0.0))
    elapsed = time.perf_counter() - started
    assert segment is not None and 0.0 < segment.seconds <= elapsed


def test_progress_counts_a_sample_exactly_at_the_floor() -> None:
    # "among those at or beyond floor": the floor is the progress already made, a sample's own
    # route length, and the robot still at that sample is that far along.
    planner = Planner(FAR_AWAY, (3.0, 0.0))
    route = planner.plan_route((0.0, 0.0))
    assert route is not None and route.along[4] == 1.0
    assert planner.progress_at((1.0, 0.0), 1.0) == 1.0
    assert planner.progress_at((1.0, 0.0), 1.0 + 1e-12) == 1.25


def test_a_hand_over_shorter_than_any_step_is_at_the_grid_s_last_heading() -> None:
    # Hand-over once the predicted path left is ``handover``: for 1e-12 m, no grid heading but
    # the last, |theta0| e^-S (the prediction's end, nothing left beyond it), has so little left.
    settings = PlannerSettings(handover=1e-12)
    segment = Planner(FAR_AWAY, (5.0, 0.0), settings=settings).plan((0.0, 0.0, 0.3))
    assert segment is not None and not segment.final
    assert segment.handover == pytest.approx(abs(segment.theta0) * math.exp(-SCREEN_SPAN))


def test_a_target_where_the_robot_already_is_is_not_planned_to() -> None:
    # The robot on the route's first sample (0.25 m along, one of its targets at progress 0): a
    # segment to it would be no segment at all (C = 0, length 0) and make no progress.
    planner = Planner(FAR_AWAY, (3.0, 0.0))
    route = planner.plan_route((0.0, 0.0))
    assert route is not None and tuple(route.points[1]) == (0.25, 0.0)
    for heading in (0.0, 1.0, math.pi):
        segment = planner.plan((0.25, 0.0, heading))
        assert segment is not None and segment.via[:2] != (0.25, 0.0) and segment.length > 0.1
