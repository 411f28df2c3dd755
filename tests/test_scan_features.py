"""Features fitted to laser scans (besselnav.mapping.features, .fits): against worlds scanned by
the project's exact ray caster with Gaussian range noise, the truth known.

* a cylinder's fitted circle: its error against the true centre and radius, normalised by the
  fit's own covariance, is chi-square with 3 degrees of freedom (or smaller: the noise is along
  the beams, at most the residual's), so its mean and its tail over many noisy scans are bounded
  by that law's, not by anything the code printed;
* a wall gives one segment, through the true line within its stated standard deviation;
* two touching cylinders give two circles, or features whose union holds every true return's
  inflated disc;
* the covering guarantee, for any world: every return a feature explains has the disc of the
  robot's radius plus two sigma about it inside that feature, as a chain of circles continued
  by a second scan does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from besselnav import _validation as check
from besselnav.controllers.lidar import LidarBessel
from besselnav.core.lidar import LaserScanner, Scan
from besselnav.core.obstacles import Circle, Polygon, Region, RegionSet, Wall
from besselnav.mapping.features import (
    FeatureSettings,
    SegmentChains,
    clusters,
    scan_features,
    scan_points,
)
from besselnav.mapping.fits import circle_through
from helpers import examples

SCANNER = LaserScanner()  # 720 beams over 270 degrees, 1 cm of range noise
SETTINGS = FeatureSettings(noise=SCANNER.noise, robot_radius=0.2)


def scan_of(world: tuple[Region, ...], pose: tuple[float, float, float], k: int) -> Scan:
    """The scan of ``world`` from ``pose`` with the scanner's noise draws of sample ``k``."""
    exact = SCANNER.true_ranges(RegionSet(world), *pose)
    ranges = SCANNER.read(exact, *SCANNER.draws(7, k))
    return Scan(k, SCANNER.angles(), ranges, SCANNER.offset, SCANNER.max_range)


def disc_inside(regions: tuple[Region, ...], centre: np.ndarray, radius: float) -> bool:
    """Whether the disc of ``radius`` about ``centre`` (or each of ``centres (n, 2)``) lies in the
    union of ``regions``: its centre and 72 points of its boundary each inside one (sampled: the
    regions are circles and convex, so a boundary sampled this finely stands for the disc to
    well under a millimetre)."""
    angle = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    ring = np.vstack([[0.0, 0.0], radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1)])
    points = np.atleast_2d(centre)[:, None, :] + ring[None, :, :]
    return bool(np.all(RegionSet(regions).clearance(points) <= 1e-9))


def test_a_cylinders_fit_is_within_its_covariance_of_the_truth() -> None:
    # 200 noisy scans of one cylinder (0.3 m radius, 1.5 m ahead).  The fit's covariance,
    # sigma^2 (J^T J)^-1, takes each residual's noise as the range's, sigma; the residual's is
    # sigma cos(a_i), a_i the angle between beam i and the circle's normal where it hits, so the
    # true covariance is the sandwich sigma^2 (J^T J)^-1 J^T W J (J^T J)^-1, W = diag(cos^2 a_i),
    # and the Mahalanobis distance e of the error under the fit's covariance has mean
    # trace(M) and variance 2 trace(M^2), M = (J^T J)^-1 J^T W J (derived here from the true
    # circle and the beams that hit it, not from the fit).  The mean of e over the scans lies
    # within 4 of its standard deviations of trace(M); and e is at most chi-square(3)'s: above
    # its 0.99 quantile at most 8 times (binomial(200, 0.01) exceeds 8 with probability 3e-4).
    cx, cy, radius = 1.5, 0.2, 0.3
    world = (Circle(cx, cy, radius),)
    exact = SCANNER.true_ranges(RegionSet(world), 0.0, 0.0, 0.0)
    hit = np.isfinite(exact)
    beam = np.stack([np.cos(SCANNER.angles()[hit]), np.sin(SCANNER.angles()[hit])], -1)
    normal = (exact[hit, None] * beam - [cx, cy]) / radius
    jacobian = np.column_stack([-normal, -np.ones(len(normal))])
    weight = np.einsum("ij,ij->i", beam, normal) ** 2
    m = np.linalg.solve(jacobian.T @ jacobian, jacobian.T @ (weight[:, None] * jacobian))
    expected, spread = float(np.trace(m)), math.sqrt(2.0 * float(np.trace(m @ m)) / 200)
    truth = np.array([cx, cy, radius])
    distances = []
    for k in range(200):
        points, ranges, beams, _ = scan_points(scan_of(world, (0.0, 0.0, 0.0), k), (0, 0, 0))
        (cluster,) = clusters(points, ranges, beams, SCANNER.step, SETTINGS)
        fit = circle_through(points[cluster], SCANNER.noise)
        assert fit is not None and len(cluster) == hit.sum()
        error = np.array([*fit.centre, fit.radius]) - truth
        distances.append(float(error @ np.linalg.solve(fit.covariance, error)))
    distances_array = np.asarray(distances)
    assert abs(distances_array.mean() - expected) <= 4.0 * spread
    assert np.count_nonzero(distances_array > stats.chi2.ppf(0.99, 3)) <= 8


def test_a_cylinders_grown_circle_holds_the_inflated_cylinder() -> None:
    # The feature's circle, grown by 3 sigma of the fit's reach, holds the true cylinder grown
    # by the robot's radius in (nearly) every scan: the reach is Gaussian with that sigma at
    # most, so it exceeds 3 sigma in a direction with probability 0.13 % (a few directions
    # matter: at most 4 of 100 allowed).
    world = (Circle(2.0, -0.3, 0.25),)
    misses = 0
    for k in range(100):
        found = scan_features(scan_of(world, (0.0, 0.0, 0.1), k), (0, 0, 0.1), SETTINGS)
        circles = [f for f in found.features if f.kind == "circle"]
        assert len(circles) == 1 and not len(found.unexplained)
        (region,) = circles[0].regions
        assert isinstance(region, Circle)
        reach = math.hypot(region.x - 2.0, region.y + 0.3) + 0.25 + SETTINGS.robot_radius
        misses += reach > region.radius
    assert misses <= 4


def test_a_wall_is_one_segment_through_the_true_line() -> None:
    # The wall y = 1.2 (a half-plane beyond it), seen from below: one segment, whose line is
    # within 4 of its standard deviations of the truth at the centroid, and its direction too.
    world = (Wall((0.0, 1.2), (0.0, -1.0)),)
    found = scan_features(scan_of(world, (0.0, 0.0, 1.3), 3), (0, 0, 1.3), SETTINGS, within=4.0)
    segments = [f for f in found.features if f.kind == "segment"]
    assert len(segments) == 1 and len(found.features) == 1
    fit = segments[0].fit
    assert fit is not None and hasattr(fit, "across_sd")
    assert abs(fit.centroid[1] - 1.2) <= 4.0 * fit.offset_sd
    assert abs(math.asin(fit.direction[1])) <= 4.0 * fit.angle_sd
    assert len(segments[0].explains) > 0.95 * len(found.points)


def test_two_touching_cylinders_give_two_circles_or_a_safe_cover() -> None:
    world = (Circle(1.2, -0.2, 0.2), Circle(1.2, 0.2, 0.2))
    pose = (0.0, 0.0, 0.0)
    found = scan_features(scan_of(world, pose, 1), pose, SETTINGS)
    circles = [f.regions[0] for f in found.features if f.kind == "circle"]
    if len(circles) == 2:
        centres = sorted((c.y, c.x) for c in circles if isinstance(c, Circle))
        assert np.allclose(centres, [(-0.2, 1.2), (0.2, 1.2)], atol=0.03)
    # Whatever the features: the true returns (exact casting, no noise) each have the robot's
    # disc about them inside the features' union.
    exact = SCANNER.true_ranges(RegionSet(world), *pose)
    hit = np.isfinite(exact)
    angles = SCANNER.angles()[hit]
    true_points = np.stack([exact[hit] * np.cos(angles), exact[hit] * np.sin(angles)], -1)
    regions = tuple(r for f in found.features for r in f.regions)
    assert not len(found.unexplained)
    assert disc_inside(regions, true_points, SETTINGS.robot_radius)


@pytest.mark.parametrize(
    "world",
    [
        # Close and large: the fit's uncertainty (3 sigma) is below the returns' own spread, so
        # the circle's growth is set by its farthest return.
        (Circle(0.8, 0.1, 0.35),),
        # A finite wall (a 5 cm thick board): its chain's ends hold the discs about its end
        # returns, past the last circle of the grid.
        (Polygon([(0.83, 0.9), (-0.61, 1.0), (-0.61, 1.05), (0.83, 0.95)]),),
    ],
)
def test_features_of_a_near_cylinder_and_a_board_hold_their_returns(
    world: tuple[Region, ...],
) -> None:
    grow = SETTINGS.return_grow
    for k, heading in enumerate(np.linspace(0.0, 1.5, 7)):
        pose = (0.0, 0.0, float(heading))
        found = scan_features(scan_of(world, pose, k), pose, SETTINGS, within=5.0)
        chains = SegmentChains(SETTINGS)
        assert found.features
        for feature in found.features:
            regions = feature.regions
            if feature.kind == "segment":
                regions = tuple(chains.add(found.points[feature.explains], feature.fit))  # type: ignore[arg-type]
            assert disc_inside(regions, found.points[feature.explains], grow), feature.kind


def world_strategy() -> st.SearchStrategy[tuple[tuple[Region, ...], float]]:
    """Up to four cylinders (3.75 cm to 0.4 m) 0.8 to 4 m around the origin, perhaps a wall, and
    a heading."""
    cylinder = st.tuples(
        st.floats(0.8, 4.0), st.floats(-math.pi, math.pi), st.floats(0.0375, 0.4)
    ).map(lambda t: Circle(t[0] * math.cos(t[1]), t[0] * math.sin(t[1]), t[2]))
    wall = st.tuples(st.floats(0.5, 3.0), st.floats(-math.pi, math.pi)).map(
        lambda t: Wall(
            (t[0] * math.cos(t[1]), t[0] * math.sin(t[1])), (-math.cos(t[1]), -math.sin(t[1]))
        )
    )
    regions = st.tuples(st.lists(cylinder, max_size=4), st.lists(wall, max_size=1)).map(
        lambda t: (*t[0], *t[1])
    )
    return st.tuples(regions, st.floats(-math.pi, math.pi))


@given(world_strategy(), st.integers(0, 1000))
@settings(max_examples=examples(6), deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_every_feature_holds_the_inflated_disc_of_every_return_it_explains(
    world: tuple[tuple[Region, ...], float], k: int
) -> None:
    regions, heading = world
    pose = (0.0, 0.0, heading)
    found = scan_features(scan_of(regions, pose, k), pose, SETTINGS, within=5.0)
    grow = SETTINGS.return_grow
    chains = SegmentChains(SETTINGS)
    chained: list[Circle] = []
    for feature in found.features:
        assert disc_inside(feature.regions, found.points[feature.explains], grow), feature.kind
        if feature.kind == "segment":
            chained += chains.add(found.points[feature.explains], feature.fit)  # type: ignore[arg-type]
    # The chains, and a second scan from 0.3 m along continuing them: every segment's returns
    # held by the chains' circles so far.
    moved = (0.3 * math.cos(heading), 0.3 * math.sin(heading), heading)
    again = scan_features(scan_of(regions, moved, k + 1), moved, SETTINGS, within=5.0)
    for feature in (*found.features, *again.features):
        if feature.kind != "segment":
            continue
        points = (found if feature in found.features else again).points[feature.explains]
        if feature in again.features:
            chained += chains.add(points, feature.fit)  # type: ignore[arg-type]
        assert disc_inside(tuple(chained), points, grow)


def test_chains_hold_what_they_say_they_hold() -> None:
    # SegmentChains.holds (the test that spares a return its refit) never claims a disc its
    # circles do not hold: checked against the sampled union on points around a wall's chain.
    world = (Wall((0.0, 1.0), (0.0, -1.0)),)
    found = scan_features(scan_of(world, (0, 0, 1.57), 0), (0, 0, 1.57), SETTINGS, within=3.0)
    chains = SegmentChains(SETTINGS)
    circles: list[Circle] = []
    for feature in found.features:
        circles += chains.add(found.points[feature.explains], feature.fit)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    points = np.column_stack([rng.uniform(-3, 3, 400), rng.uniform(0.9, 1.1, 400)])
    held = chains.holds(points, SETTINGS.robot_radius)
    assert held.sum() > 50  # the test has something to check
    assert disc_inside(tuple(circles), points[held], SETTINGS.robot_radius)


def test_bad_settings_name_the_parameter() -> None:
    with pytest.raises(check.ParameterError, match="map_from"):
        LidarBessel(map_from="scans")
    with pytest.raises(check.ParameterError, match="break_angle"):
        FeatureSettings(break_angle=95.0)
    with pytest.raises(check.ParameterError, match="segment_shape"):
        FeatureSettings(segment_shape="lines")  # type: ignore[arg-type]
    with pytest.raises(check.ParameterError, match="min_points"):
        FeatureSettings(min_points=3)
