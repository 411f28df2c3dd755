"""The laser scanner and the odometry on the physics plant (``--sensing lidar --plant mujoco``):
the scan's exact ranges are MuJoCo's rays against the plant's geometry, the odometry's wheels its
encoders, under the same noises as on the kinematic plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from besselnav.bench.loop import lidar_sensors, make_plant  # noqa: E402
from besselnav.bench.runner import BenchSettings, Task, run_task  # noqa: E402
from besselnav.bench.sensing import SensingSettings  # noqa: E402
from besselnav.bench.suites import random_circles  # noqa: E402
from besselnav.bench.world import Limits  # noqa: E402
from besselnav.core.lidar import LaserScanner  # noqa: E402
from besselnav.core.obstacles import Circle, RegionSet  # noqa: E402
from besselnav.loop import MotionLimits  # noqa: E402
from besselnav.loop.onboard import LidarReader, OdometryReader  # noqa: E402
from besselnav.loop.sensors import Readings, Sample  # noqa: E402
from besselnav.physics.laser import scanner_rays  # noqa: E402
from besselnav.physics.plant import MujocoPlant  # noqa: E402
from besselnav.physics.sensors import WheelIncrements, WheelOdometry  # noqa: E402

PERIOD = 0.05


def test_the_scanner_s_rays_on_the_physics_plant_are_its_exact_ranges() -> None:
    """A 270-degree scanner mounted off-centre and turned (0.12, -0.05) m, 10 degrees: MuJoCo's
    ranges against the plant's cylinders equal the scanner's own exact casting against the same
    circles (tested against hand-derived intersections in tests/test_lidar.py) to 1e-9 m, beam
    for beam, the beams without a return included."""
    circles = (Circle(2.0, 0.5, 0.4), Circle(-1.0, 1.5, 0.3), Circle(0.5, -2.0, 0.25))
    plant = MujocoPlant(MotionLimits(), "jackal", list(circles))
    pose = (0.3, -0.2, 0.4)
    plant.reset(pose)
    scanner = LaserScanner(beams=720, max_range=6.0, offset=(0.12, -0.05), yaw=10.0, noise=0.0)
    got = scanner_rays(plant, scanner)(*pose)
    expected = scanner.true_ranges(RegionSet(circles), *pose)
    assert np.isfinite(expected).sum() > 50 and np.isinf(expected).sum() > 200
    np.testing.assert_array_equal(np.isinf(got), np.isinf(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(got[finite], expected[finite], atol=1e-9)


@pytest.mark.parametrize("no_return", ["inf", "range"])
def test_the_scanner_reads_the_physics_rays_with_its_noise(no_return: str) -> None:
    """The lidar reader on the physics rays: its noise and dropout drawn as on the kinematic
    plant (the same seed and sample give the same draws), added to MuJoCo's ranges; a beam
    without a return reads as the scanner says (``inf`` or its maximum range)."""
    circles = (Circle(2.0, 0.5, 0.4),)
    plant = MujocoPlant(MotionLimits(), "turtlebot3", list(circles))
    pose = (0.0, 0.0, 0.0)
    plant.reset(pose)
    scanner = LaserScanner(beams=90, max_range=6.0, noise=0.01, dropout=0.1, no_return=no_return)
    physics = LidarReader(scanner, seed=3, rays=scanner_rays(plant, scanner))
    kinematic = LidarReader(scanner, seed=3, world=RegionSet(circles))
    scans = []
    for reader in (physics, kinematic):
        readings = Readings(0, 0.0, PERIOD, (0.0, 0.0))
        reader.read(Sample(0, 0.0, *pose, math.inf, None, None), readings)  # type: ignore[arg-type]
        scans.append(readings.scan.ranges)
    np.testing.assert_array_equal(np.isinf(scans[0]), np.isinf(scans[1]))
    assert np.isinf(scans[0]).any() == (no_return == "inf")
    finite = np.isfinite(scans[1])
    assert finite.sum() > 5 and (scans[1][finite] == 6.0).any() == (no_return == "range")
    np.testing.assert_allclose(scans[0][finite], scans[1][finite], atol=1e-9)


def _drive(plant: MujocoPlant, readers: list, command: tuple[float, float], steps: int) -> list:
    start = (plant.x, plant.y, plant.theta)
    for reader in readers:
        reader.reset(start)
    out = []
    for k in range(steps + 1):
        readings = Readings(k, k * PERIOD, PERIOD, plant.held)
        sample = Sample(k, k * PERIOD, plant.x, plant.y, plant.theta, math.inf, plant.sent, None)  # type: ignore[arg-type]
        for reader in readers:
            reader.read(sample, readings)
            out.append(readings.odometry)
        plant.move(plant.actuate(k, command, PERIOD), PERIOD)
    return out[-len(readers) :]


def test_the_odometry_on_the_physics_plant_counts_what_the_wheels_turned() -> None:
    """With the encoders as its wheels and no noise, the odometry is the encoders' own
    (WheelOdometry's, tested against the true pose in tests/test_physics.py) to rounding; a
    skid-steer turning in place slips, so it is not the integral of what was sent."""
    plant = MujocoPlant(MotionLimits(), "jackal")
    plant.reset((1.0, 2.0, 0.5))
    encoders = OdometryReader(wheels=WheelIncrements(plant))
    [estimate, reference] = _drive(plant, [encoders, WheelOdometry(plant)], (0.0, 1.5), 40)
    np.testing.assert_allclose(estimate, reference, atol=1e-12)
    plant.reset((1.0, 2.0, 0.5))
    [sent] = _drive(plant, [OdometryReader()], (0.0, 1.5), 40)
    assert abs(sent[2] - estimate[2]) > 0.05  # the sent turn, 3 rad, against the wheels'
    assert abs(sent[2] - 0.5 - 40 * PERIOD * 1.5) < 1e-9


def test_the_benchmark_runs_lidar_sensing_on_the_physics_plant_and_the_same_run_twice() -> None:
    limits = Limits(time_limit=3.0)
    settings = BenchSettings(
        ("random-circles",),
        ("bessel-lidar", "dwa"),
        cases=1,
        seed=1,
        limits=limits,
        plant="mujoco",
        robot="turtlebot3",
        sensing=SensingSettings(mode="lidar"),
    )
    first = run_task(Task("random-circles", 0), settings)
    again = run_task(Task("random-circles", 0), settings)
    keep = ("status", "time", "path_length", "min_clearance", "steps", "path")
    assert [{k: r.get(k) for k in keep} for r in first["runs"]] == [
        {k: r.get(k) for k in keep} for r in again["runs"]
    ]
    assert all(r["steps"] > 10 for r in first["runs"])
    case = random_circles(0, 1, limits)
    plant = make_plant("mujoco", "turtlebot3", case, limits)
    sensors = lidar_sensors(SensingSettings(mode="lidar"), limits, case, plant)
    assert sensors[0].wheels is not None and sensors[1].rays is not None
