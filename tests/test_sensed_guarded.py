"""The benchmark's ``bessel-guarded``: its map from distance readings (avoidance/sensed_map.py)
held to the true circles and walls, and the controller held to what a distance-only robot
senses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from besselnav.avoidance.sensed_map import (
    CircleEstimate,
    SensedMap,
    WallEstimate,
    fit_circle,
    fit_wall,
)
from besselnav.bench.controllers import BesselGuarded, make_controller
from besselnav.bench.loop import RunRecord, run_case
from besselnav.bench.sensing import Readings
from besselnav.bench.suites import random_circles
from besselnav.bench.world import Case, Limits, World
from besselnav.core.drive import unicycle_arc
from besselnav.core.obstacles import Circle, Wall
from besselnav.loop import Task


def _arc_points(n: int, v: float, omega: float, start: tuple[float, float, float]) -> np.ndarray:
    """Positions of a unicycle driven at constant ``(v, omega)`` for ``n`` periods of 0.05 s."""
    x, y, theta = start
    out = [(x, y)]
    for _ in range(n - 1):
        x, y, theta = (float(c) for c in unicycle_arc(x, y, theta, v, omega, 0.05))
        out.append((x, y))
    return np.array(out)


def _clearance(points: np.ndarray, x: float, y: float, radius: float) -> np.ndarray:
    return np.hypot(points[:, 0] - x, points[:, 1] - y) - radius


# -- the fits ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("x", "y", "radius", "omega"),
    [(1.0, 0.8, 0.4, 0.6), (-0.5, 2.0, 0.2375, -1.0), (3.0, -1.5, 0.55, 0.3)],
)
def test_fit_circle_recovers_the_true_circle_from_exact_readings(
    x: float, y: float, radius: float, omega: float
) -> None:
    points = _arc_points(8, 1.5, omega, (0.0, 0.0, 0.3))
    readings = _clearance(points, x, y, radius)
    estimate = fit_circle(points, readings)
    assert estimate is not None
    assert math.hypot(estimate.x - x, estimate.y - y) < 1e-9
    assert abs(estimate.radius - radius) < 1e-9
    assert estimate.rms < 1e-12


def test_fit_circle_spread_predicts_the_scatter_of_noisy_readings() -> None:
    # The bench's readings are exact; with a noise of sigma the linearised covariance the fit
    # reports (spread) must match the scatter of the estimates over many noisy draws.
    sigma = 1e-3
    points = _arc_points(20, 1.0, 1.2, (0.0, 0.0, 0.0))
    exact = _clearance(points, 0.9, 1.1, 0.35)
    rng = np.random.default_rng(7)
    errors = []
    spread = math.nan
    for _ in range(400):
        estimate = fit_circle(points, exact + rng.normal(0.0, sigma, len(exact)), noise=sigma)
        assert estimate is not None
        spread = estimate.spread
        errors.append((estimate.x - 0.9, estimate.y - 1.1, estimate.radius - 0.35))
    worst = float(np.max(np.std(np.array(errors), axis=0)))
    assert 0.7 * spread < worst < 1.4 * spread


def test_fit_wall_recovers_a_wall_and_refuses_a_circle() -> None:
    points = _arc_points(10, 1.0, 0.8, (0.0, 0.0, 1.0))
    wall = Wall((2.0, -1.0), (-0.6, 0.8), 0.2)
    readings = np.asarray(wall.clearance(points))
    estimate = fit_wall(points, readings)
    assert isinstance(estimate, WallEstimate) and estimate.rms < 1e-12
    assert np.allclose(estimate.normal, (-0.6, 0.8), atol=1e-12)
    # Its zero line is the grown wall's boundary: the clearance agrees everywhere.
    probe = np.array([[5.0, 3.0], [-4.0, 1.0], [0.0, -7.0]])
    assert np.allclose(estimate.clearance(probe), wall.clearance(probe), atol=1e-10)
    circle = fit_wall(points, _clearance(points, 1.0, 1.5, 0.3))
    assert circle is None or circle.rms > 1e-4


def test_a_window_across_two_circles_is_explained_by_neither() -> None:
    # The reading is the nearer of two circles; the window where the nearest changes is refused
    # and every estimate the map keeps is one of the two circles.
    circles = [(1.0, 0.9, 0.3), (2.2, -0.8, 0.4)]
    points = _arc_points(60, 1.0, 0.2, (0.0, 0.0, 0.0))
    readings = np.min([_clearance(points, *c) for c in circles], axis=0)
    sensed = SensedMap()
    for point, reading in zip(points, readings, strict=True):
        sensed.record((float(point[0]), float(point[1])), float(reading))
        sensed.estimate()
    assert sensed.estimates
    for estimate in sensed.estimates:
        assert isinstance(estimate, CircleEstimate)
        assert any(
            math.hypot(estimate.x - x, estimate.y - y) < 1e-7 and abs(estimate.radius - r) < 1e-7
            for x, y, r in circles
        )


# -- the controller ---------------------------------------------------------------------------


def _single_circle_case() -> Case:
    world = World((Circle(4.0, 0.1, 0.8),), (-1.0, 9.0, -4.0, 4.0))
    return Case("t", 0, world, (0.0, 0.0, 0.0), (8.0, 0.0), goal_theta=-1.5)


def test_bessel_guarded_goes_round_a_circle_that_bessel_does_not() -> None:
    limits = Limits()
    case = _single_circle_case()
    paper = run_case(make_controller("bessel"), case, limits)
    guarded = run_case(make_controller("bessel-guarded"), case, limits)
    assert paper.status != "success"
    assert guarded.status == "success"
    assert guarded.min_clearance > 0.0
    assert guarded.counters["over_speed"] == 0
    # It went round: the path passes the circle's centre (x = 4) beside it, never through it.
    passing = np.abs(guarded.x - 4.0) < 0.05
    assert passing.any()
    assert np.all(np.abs(guarded.y[passing] - 0.1) > 0.8)


class _Recording(BesselGuarded):
    """``bessel-guarded`` that keeps what it was given and its odometry, sample by sample."""

    def reset(self, task: Task) -> None:
        self.task = task
        self.given: list[Readings] = []
        self.odometry: list[tuple[float, float]] = []
        super().reset(task)

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        self.given.append(readings)
        out = super().compute_command(readings)
        self.odometry.append(self.position)
        return out


def _same_run(a: RunRecord, b: RunRecord) -> bool:
    return (
        a.status == b.status
        and a.steps == b.steps
        and np.array_equal(a.x, b.x)
        and np.array_equal(a.y, b.y)
        and np.array_equal(a.v, b.v)
    )


def test_bessel_guarded_never_reads_the_world() -> None:
    # It is given no map, and its readings hold neither its position nor the regions: the loop
    # gives a controller the readings of the sensors it names, and nothing else.
    limits = Limits()
    case = random_circles(1, 1, limits)
    honest = _Recording()
    record = run_case(honest, case, limits)
    assert len(honest.sensed.estimates) > 0  # it sensed something to plan round
    assert honest.task.regions is None
    for readings in honest.given:
        assert readings.pose is None and readings.position is None
        assert readings.surroundings is None
        assert readings.heading is not None and readings.odometry is not None

    # And a controller that did read the world would be caught: the same controller, given the
    # map and planning over it from its first plan on, drives another run; given an empty map
    # instead, yet another.
    cheat = _ReadsTheMap()
    cheating = run_case(cheat, case, limits)
    assert not _same_run(cheating, record)
    swapped = _ReadsTheMap()
    reset_cheat = swapped.reset
    swapped.reset = lambda task: reset_cheat(dataclasses.replace(task, regions=()))  # type: ignore[method-assign]
    assert not _same_run(run_case(swapped, case, limits), cheating)


class _ReadsTheMap(BesselGuarded):
    """``bessel-guarded`` that is given the map and also plans over the world's true regions: what
    the test above must catch."""

    map_given = True

    def reset(self, task: Task) -> None:
        self.world_regions = task.regions
        super().reset(task)

    def _plan(self, pose, progress, taking_up=None):  # type: ignore[no-untyped-def]
        if self.planner is not None and self.world_regions:
            self.planner.add_regions(tuple(self.world_regions))
            self.world_regions = ()
        return super()._plan(pose, progress, taking_up)


def test_bessel_guarded_odometry_is_the_true_position() -> None:
    limits = Limits()
    case = random_circles(4, 1, limits)
    controller = _Recording()
    record = run_case(controller, case, limits)
    odometry = np.array(controller.odometry)
    n = len(odometry)
    assert n > 20
    true = np.column_stack([record.x[:n], record.y[:n]])
    assert float(np.max(np.hypot(*(odometry - true).T))) < 1e-9


def test_bessel_guarded_estimates_are_the_worlds_circles() -> None:
    # Every region in its map is one of the world's circles, to the fit's precision.
    limits = Limits()
    case = random_circles(9, 1, limits)
    controller = _Recording()
    run_case(controller, case, limits)
    centres, radii = case.world.circles
    assert len(controller.sensed.estimates) >= 3
    for estimate in controller.sensed.estimates:
        assert isinstance(estimate, CircleEstimate)
        error = np.hypot(centres[:, 0] - estimate.x, centres[:, 1] - estimate.y) + np.abs(
            radii - estimate.radius
        )
        assert float(error.min()) < 1e-6


def test_bessel_guarded_same_seed_same_run() -> None:
    limits = Limits()
    case = random_circles(3, 1, limits)
    first = run_case(make_controller("bessel-guarded"), case, limits)
    again = run_case(make_controller("bessel-guarded"), random_circles(3, 1, limits), limits)
    assert _same_run(first, again)
    assert first.counters == again.counters
