"""bessel-planned on a robot that slides sideways (the MuJoCo Jackal): the drift it re-plans on
is the corrected path's distance from the certified one (docs/physics.md, "bessel-planned on a
robot that slides")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav.controllers.planned import SLIDE_DETECTED, PlannedBessel, path_offset, slid
from besselnav.core.basis import get_basis
from besselnav.loop import KinematicPlant, MotionLimits
from helpers import examples


def test_slid_is_the_chord_across_the_middle_heading():
    # A pure sideways step of 3 mm at heading pi/3: all of it across.
    theta = math.pi / 3
    side = (-math.sin(theta), math.cos(theta))
    assert slid((1.0, 2.0, theta), (1.0 + 0.003 * side[0], 2.0 + 0.003 * side[1], theta)) == (
        pytest.approx(0.003, rel=1e-12)
    )
    # A step along the heading: none of it.
    ahead = (1.0 + 0.05 * math.cos(theta), 2.0 + 0.05 * math.sin(theta), theta)
    assert slid((1.0, 2.0, theta), ahead) == pytest.approx(0.0, abs=1e-15)
    # Turning by 0.4 rad on a circle of radius 0.5 m (centre to the left): the chord lies along
    # the middle heading, theta + 0.2.
    centre = (1.0 - 0.5 * math.sin(theta), 2.0 + 0.5 * math.cos(theta))
    after = (
        centre[0] + 0.5 * math.sin(theta + 0.4),
        centre[1] - 0.5 * math.cos(theta + 0.4),
        theta + 0.4,
    )
    assert slid((1.0, 2.0, theta), after) == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=examples(20), deadline=None)
@given(
    st.lists(st.tuples(st.floats(-2.0, 2.0), st.floats(-3.0, 3.0)), min_size=20, max_size=20),
    st.floats(-50.0, 50.0),
    st.floats(-20.0, 20.0),
)
def test_the_kinematic_plant_never_slides(commands, x0, theta0):
    """The exact unicycle's motion over a period is never taken for a slide: the rule leaves
    every run of the kinematic plant as it was (tools/loop_fixtures.py)."""
    plant = KinematicPlant(MotionLimits(max_acceleration=4.0, max_turn_acceleration=8.0))
    plant.reset((x0, -x0, theta0))
    for k, command in enumerate(commands):
        before = (plant.x, plant.y, plant.theta)
        plant.move(plant.actuate(k, command, 0.05), 0.05)
        assert slid(before, (plant.x, plant.y, plant.theta)) < 1e-3 * SLIDE_DETECTED


def test_path_offset_is_the_largest_distance_to_the_certified_path():
    """Against GEOS's point-to-line distances (shapely) on the same two polylines, and 0 for the
    certified path itself."""
    shapely = pytest.importorskip("shapely")
    basis = get_basis("bessel")
    certified = np.array([0.8, -0.3, 0.2, 0.05])
    corrected = certified + np.array([0.01, 0.02, -0.015, 0.004])
    theta0, theta = -1.6, -1.1
    ahead = basis.position_matrix(np.linspace(theta, 0.0, 64), 4) @ corrected
    headings = np.linspace(theta0, 0.0, 128)
    curve = basis.position_matrix(headings, 4) @ certified
    line = shapely.LineString(curve)
    expected = max(line.distance(shapely.Point(p)) for p in ahead)
    assert expected > 1e-3  # a real offset
    assert path_offset(basis, 4, corrected, certified, theta, theta0) == pytest.approx(
        expected, rel=1e-9
    )
    # The certified path itself, from any heading on, strays from its polyline by no more than
    # the polyline's chords do from the curve (their sagitta, at the chords' middle headings).
    middles = basis.position_matrix(0.5 * (headings[1:] + headings[:-1]), 4) @ certified
    sagitta = max(line.distance(shapely.Point(p)) for p in middles)
    assert sagitta < 1e-4  # 128 headings: micrometres against the planner's 0.02 m margin
    for start in (theta0, theta):
        assert path_offset(basis, 4, certified, certified, start, theta0) <= sagitta + 1e-12


def _first_seconds(plant: str, seconds: float) -> PlannedBessel:
    from besselnav.bench.loop import run_case
    from besselnav.bench.runner import BenchSettings, Task, build_case
    from besselnav.bench.world import Limits

    robot = "jackal" if plant == "mujoco" else "point"
    limits = Limits(robot_radius=0.31, time_limit=seconds)
    bench = BenchSettings(
        suites=("random-circles",),
        controllers=("bessel-planned",),
        seed=1,
        limits=limits,
        plant=plant,
        robot=robot,
    )
    case = build_case(Task("random-circles", 1), bench)
    controller = PlannedBessel()
    run_case(controller, case, limits, plant, robot)
    return controller


def test_the_jackal_slides_and_keeps_its_segments():
    """random-circles case 1 (seed 1), the first 3 s on the Jackal.  Its pose point slides
    sideways in every turn (docs/physics.md); with the sum of the per-sample corrections as the
    drift, the controller re-planned every 2.2 samples (27 segments in 60 samples, and 1.23 m
    driven), which takes up each new segment off the robot's motion.  With the corrected path's
    distance from the certified one, a segment lasts at least 3 samples on average (13 segments,
    1.74 m)."""
    pytest.importorskip("mujoco")
    controller = _first_seconds("mujoco", 3.0)
    assert controller.slides
    assert len(controller.segments) <= 60 / 3


def test_the_point_robot_does_not_slide():
    controller = _first_seconds("kinematic", 1.0)
    assert not controller.slides and controller.segments
