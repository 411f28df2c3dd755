"""Avoidance regions: signed distances against brute force, and the engines on random regions."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from matplotlib.path import Path as MplPath

from besselnav import BesselController, Circle, Goal, Polygon, Pose, Scenario, Wall, simulate
from helpers import examples, nearest_sample_distance

L_SHAPE = [[0.1, -1.6], [0.7, -1.6], [0.7, -1.3], [0.4, -1.3], [0.4, -0.9], [0.1, -0.9]]


def dense_boundary(vertices: np.ndarray, per_edge: int = 4000) -> np.ndarray:
    closed = np.vstack([vertices, vertices[:1]])
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(closed)])


def brute_force_polygon_clearance(vertices, margin, points):
    """Distance to dense boundary samples, signed by matplotlib's point-in-polygon test."""
    boundary = dense_boundary(np.asarray(vertices, float))
    distance = nearest_sample_distance(points, boundary)
    inside = MplPath(np.asarray(vertices, float)).contains_points(points)
    return np.where(inside, -distance, distance) - margin


@pytest.mark.parametrize(
    "vertices",
    [
        L_SHAPE,
        [[0, 0], [1, 0], [1, 1], [0, 1]],
        [[0, 0], [0, 1], [1, 1], [1, 0]],  # clockwise
        [[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]],  # a deep notch
        [[0, 0], [3, 0], [0.2, 0.2], [0, 3]],  # a thin spike
    ],
)
@pytest.mark.parametrize("margin", [0.0, 0.07])
def test_polygon_clearance_against_brute_force(vertices, margin) -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.0, 3.5, size=(400, 2))
    polygon = Polygon(vertices, margin)
    expected = brute_force_polygon_clearance(vertices, margin, points)
    spacing = 3.0 / 4000  # the brute force is only as fine as its boundary samples
    np.testing.assert_allclose(polygon.clearance(points), expected, atol=spacing)


def test_circle_clearance_against_brute_force() -> None:
    circle = Circle(0.3, -1.2, 0.4)
    angles = np.linspace(0, 2 * math.pi, 100_000, endpoint=False)
    boundary = np.c_[0.3 + 0.4 * np.cos(angles), -1.2 + 0.4 * np.sin(angles)]
    points = np.random.default_rng(4).uniform(-2, 2, size=(300, 2))
    distance = nearest_sample_distance(points, boundary)
    inside = np.hypot(points[:, 0] - 0.3, points[:, 1] + 1.2) < 0.4
    np.testing.assert_allclose(
        circle.clearance(points), np.where(inside, -distance, distance), atol=1e-4
    )


def test_wall_clearance_against_brute_force() -> None:
    wall = Wall((0.5, 1.0), (1.0, 2.0), margin=0.1)
    direction = np.array([-2.0, 1.0]) / math.sqrt(5)
    line = np.array([0.5, 1.0]) + np.linspace(-50, 50, 200_001)[:, None] * direction
    points = np.random.default_rng(5).uniform(-3, 3, size=(200, 2))
    distance = nearest_sample_distance(points, line)
    in_front = (points - [0.5, 1.0]) @ np.array([1.0, 2.0]) > 0
    np.testing.assert_allclose(
        wall.clearance(points), np.where(in_front, distance, -distance) - 0.1, atol=1e-3
    )


@pytest.mark.parametrize(
    "region", [Circle(1, 2, 0.5), Polygon(L_SHAPE, 0.05), Wall((0.5, 1.0), (1.0, 2.0), 0.1)]
)
def test_regions_keep_their_clearance_in_the_goal_frame(region) -> None:
    goal = Goal(1.0, -2.0, 0.9)
    points = np.random.default_rng(6).uniform(-3, 3, size=(50, 2))
    np.testing.assert_allclose(
        region.in_goal_frame(goal).clearance(goal.to_goal_frame(points)),
        region.clearance(points),
        atol=1e-12,
    )


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        ([[0, 0], [1, 1]], "at least 3 vertices"),
        ([[0, 0], [2, 2], [2, 0], [0, 2]], "crosses itself"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "crosses itself"),
        ([[0, 0], [1, 0], [2, 0]], "crosses itself"),
        ([[0, 0], [1, float("nan")], [0, 1]], "finite"),
    ],
)
def test_bad_polygons(vertices, message) -> None:
    with pytest.raises(ValueError, match=f"obstacle.vertices: .*{message}"):
        Polygon(vertices)


def test_bad_walls_and_margins() -> None:
    with pytest.raises(ValueError, match=r"obstacle.normal: must be a non-zero vector"):
        Wall((0, 0), (0, 0))
    with pytest.raises(ValueError, match=r"obstacle.margin: must be >= 0"):
        Wall((0, 0), (1, 0), margin=-0.1)
    with pytest.raises(ValueError, match=r"obstacle.margin: must be >= 0"):
        Polygon(L_SHAPE, margin=-1.0)


def dense_segment_clearance(result, regions, points_per_segment=40_000, stride=100):
    """The lowest clearance over the closed form of every segment, re-evaluated at
    ``points_per_segment`` points from its coefficients.

    Exactly the minimum over all those points, found without computing most of them: the
    clearance is 1-Lipschitz, so between every ``stride``-th point, ``i`` and ``j``, no point
    lies below ``min(d_i, d_j) - L`` (``L`` the dense polyline's length from ``i`` to ``j``);
    only the stretches whose bound falls below the lowest value seen are evaluated point by
    point.
    """
    controller = result.scenario.controller
    worst = math.inf

    def clearance(points):
        return np.min([r.clearance(points) for r in regions], axis=0)

    for k, coefficients in enumerate(result.coefficients):
        theta = result.theta[result.segment == k]
        dense = np.geomspace(theta[0], theta[-1], points_per_segment)
        positions = controller.position(dense, coefficients)
        steps = np.r_[0.0, np.cumsum(np.hypot(*np.diff(positions, axis=0).T))]
        coarse = np.r_[np.arange(0, points_per_segment, stride), points_per_segment - 1]
        d = clearance(positions[coarse])
        worst = min(worst, float(d.min()))
        bound = np.minimum(d[:-1], d[1:]) - np.diff(steps[coarse])
        for i in np.flatnonzero(bound < worst):
            inside = positions[coarse[i] : coarse[i + 1] + 1]
            worst = min(worst, float(clearance(inside).min()))
    return worst


@st.composite
def random_region(draw):
    if draw(st.booleans()):
        return Circle(draw(st.floats(-3, 3)), draw(st.floats(-3, 3)), draw(st.floats(0.05, 1.0)))
    # A random star-shaped polygon: jittered angles with every gap below pi, so it is simple.
    count = draw(st.integers(3, 7))
    jitter = draw(st.lists(st.floats(0.0, 0.4), min_size=count, max_size=count))
    angles = 2 * math.pi * (np.arange(count) + np.array(jitter)) / count
    radii = draw(st.lists(st.floats(0.1, 1.0), min_size=count, max_size=count))
    cx, cy = draw(st.floats(-3, 3)), draw(st.floats(-3, 3))
    vertices = np.c_[cx + np.array(radii) * np.cos(angles), cy + np.array(radii) * np.sin(angles)]
    return Polygon(vertices, draw(st.floats(0.0, 0.2)))


# Time is bounded by an explicit generous limit, not hypothesis's deadline: on a shared machine a
# deadline turns a slow moment into a flaky failure.
@settings(max_examples=examples(30), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    x=st.floats(-5, 5),
    y=st.floats(-5, 5),
    theta=st.floats(-3.0, 3.0).filter(lambda t: abs(t) > 0.05),
    regions=st.lists(random_region(), min_size=1, max_size=3),
)
def test_no_missed_hits_no_nan_on_random_scenarios(x, y, theta, regions) -> None:
    start = Pose(x, y, theta)
    if any(float(r.clearance(start.position)) <= 1e-6 for r in regions):
        return  # the start must lie outside every region; such draws say nothing
    scenario = Scenario(
        start=start, controller=BesselController(a=-0.01, terms=3), regions=tuple(regions)
    )
    began = time.perf_counter()
    result = simulate(scenario.replace_settings(max_switches=20))
    assert time.perf_counter() - began < 60.0
    assert all(np.all(np.isfinite(getattr(result, k))) for k in ("t", "x", "y", "theta", "u1"))
    assert result.status in ("converged", "stopped", "max_switches", "precision_lost")
    assert result.min_clearance > -1e-9
    assert dense_segment_clearance(result, regions) > -1e-9
    for event in result.events:
        on_boundary = min(abs(float(r.clearance([event.x, event.y]))) for r in regions)
        assert on_boundary < 1e-9
        assert event.u1_after / event.u1_before == pytest.approx(-5.0, rel=1e-8)
