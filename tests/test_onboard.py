"""The sensors a robot carries (besselnav.loop.onboard, besselnav.core.odometry): the odometry's
drift against the statistics its model states (the variances of a random walk in the distance
driven, derived by hand), the gyro's bias and noise, the scanner's rate and its scans in a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav._validation import ParameterError
from besselnav.core.lidar import LaserScanner, cast
from besselnav.core.obstacles import Circle, RegionSet, Wall
from besselnav.core.odometry import Gyro, OdometryNoise
from besselnav.loop import Delivery, LidarReader, Readings, Sample
from besselnav.loop.onboard import OdometryReader, due

EMPTY = RegionSet(())
PERIOD = 0.05
#: |z| below this for a false-alarm rate of 1e-6 per check.
Z = 4.9


def drive(
    reader: OdometryReader, v: float, omega: float, samples: int, turn_factor: float = 1.0
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Drive ``samples`` periods at ``(v, omega)`` sent (the robot truly turning ``turn_factor``
    times that: slip) from the origin; the odometry's final pose and the true one."""
    reader.reset((0.0, 0.0, 0.0))
    x = y = theta = 0.0
    sent = Delivery(0.0, 0.0)
    for k in range(samples + 1):
        readings = Readings(k, k * PERIOD, PERIOD, (sent.v, sent.omega))
        reader.read(Sample(k, k * PERIOD, x, y, theta, math.inf, sent, EMPTY), readings)
        if k == samples:
            break
        sent = Delivery(v, omega)
        half = 0.5 * turn_factor * omega * PERIOD
        chord = v * PERIOD * (math.sin(half) / half if half else 1.0)
        x, y = x + chord * math.cos(theta + half), y + chord * math.sin(theta + half)
        theta += 2 * half
    return reader.pose, (x, y, theta)


def within(sample: np.ndarray, mean: float, variance: float) -> None:
    """The sample's mean and variance agree with ``mean`` and ``variance`` at |z| < Z (the
    variance's standard error for a normal sample: ``variance sqrt(2 / n)``)."""
    n = len(sample)
    assert abs(sample.mean() - mean) < Z * math.sqrt(variance / n)
    assert abs(sample.var(ddof=1) - variance) < Z * variance * math.sqrt(2.0 / n)


def test_exact_odometry_follows_the_robot_that_does_not_slip() -> None:
    pose, truth = drive(OdometryReader(), 1.0, 0.5, 100)
    np.testing.assert_allclose(pose, truth, atol=1e-12)


def test_the_drift_grows_with_the_distance_as_a_random_walk() -> None:
    # 10 m straight at 1 m/s, 400 robots: the distance's error has variance translation^2 * 10,
    # the heading's rotation^2 * 10 and the sideways error rotation^2 * 10^3 / 3 (the heading's
    # walk theta(s) = rotation W(s), integrated: Var int_0^D W = D^3 / 3).
    noise = OdometryNoise(translation=0.02, rotation=0.01, turn=0.0)
    finals = np.array([drive(OdometryReader(noise, seed=s), 1.0, 0.0, 200)[0] for s in range(400)])
    within(finals[:, 0] - 10.0, 0.0, 0.02**2 * 10.0)
    within(finals[:, 2], 0.0, 0.01**2 * 10.0)
    # y = int sin(theta) ds; theta stays below 0.2 rad, where sin(theta) = theta to 1 %.
    within(finals[:, 1], 0.0, 0.01**2 * 1000.0 / 3.0)


def test_the_defaults_drift_about_two_percent_sideways_over_ten_metres() -> None:
    finals = np.array([drive(OdometryReader(OdometryNoise(), seed=s), 1.0, 0.0, 200)[0]
                       for s in range(400)])  # fmt: skip
    assert np.std(finals[:, 1]) == pytest.approx(0.18, rel=0.25)


def test_turning_in_place_drifts_with_the_angle_turned() -> None:
    noise = OdometryNoise(translation=0.0, rotation=0.0, turn=0.05)
    finals = np.array([drive(OdometryReader(noise, seed=s), 0.0, 1.0, 100)[0] for s in range(400)])
    within(finals[:, 2] - 5.0, 0.0, 0.05**2 * 5.0)
    assert np.all(finals[:, :2] == 0.0)


def test_a_scale_error_stretches_the_distance() -> None:
    pose, _ = drive(OdometryReader(OdometryNoise(0.0, 0.0, 0.0, scale=0.03)), 1.0, 0.0, 200)
    assert pose[0] == pytest.approx(10.3, abs=1e-9)


def test_the_gyro_sees_the_slip_the_wheels_miss() -> None:
    # Sent 1 rad/s for 5 s but the robot turned at 0.8 of it: the wheels say 5 rad, the gyro
    # 4 rad plus its bias (2e-3 rad/s * 5 s) and its random walk (variance noise^2 * 5 s).
    wheels, truth = drive(OdometryReader(), 0.0, 1.0, 100, turn_factor=0.8)
    assert wheels[2] == pytest.approx(5.0, abs=1e-12)
    assert truth[2] == pytest.approx(4.0, abs=1e-12)
    gyro = Gyro(noise=0.01, bias=2e-3)
    finals = np.array(
        [drive(OdometryReader(gyro=gyro, seed=s), 0.0, 1.0, 100, 0.8)[0][2] for s in range(400)]
    )
    within(finals - 4.0, 2e-3 * 5.0, 0.01**2 * 5.0)


def test_odometry_as_the_pose_and_by_seed() -> None:
    reader = OdometryReader(OdometryNoise(), seed=3, as_pose=True)
    a, _ = drive(reader, 1.0, 0.2, 50)
    b, _ = drive(OdometryReader(OdometryNoise(), seed=3), 1.0, 0.2, 50)
    c, _ = drive(OdometryReader(OdometryNoise(), seed=4), 1.0, 0.2, 50)
    assert a == b and a != c
    readings = Readings(1, PERIOD, PERIOD, (0.0, 0.0))
    reader.read(Sample(1, PERIOD, 0.0, 0.0, 0.0, math.inf, Delivery(0.0, 0.0), EMPTY), readings)
    assert readings.pose == readings.odometry == reader.pose


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"translation": -0.1}, "odometry.translation"),
        ({"rotation": math.nan}, "odometry.rotation"),
        ({"turn": -1.0}, "odometry.turn"),
        ({"scale": -1.0}, "odometry.scale"),
    ],
)
def test_bad_odometry_names_the_parameter(options: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        OdometryNoise(**options)


def test_bad_gyro_names_the_parameter() -> None:
    with pytest.raises(ParameterError, match=r"gyro\.noise"):
        Gyro(noise=-1.0)


def test_a_slower_scanner_scans_when_its_clock_steps_up() -> None:
    assert [k for k in range(12) if due(k, 0.25)] == [0, 4, 8]
    assert [k for k in range(5) if due(k, 1.0)] == [0, 1, 2, 3, 4]
    assert [k for k in range(7) if due(k, 0.4)] == [0, 3, 5]


def test_the_scans_in_a_run_are_the_world_from_the_true_pose() -> None:
    world = RegionSet((Circle(3.0, 0.5, 0.4), Wall((0.0, -2.0), (0.0, 1.0))))
    scanner = LaserScanner(beams=90, noise=0.0, rate=5.0, offset=(0.1, 0.0))
    reader = LidarReader(scanner, seed=1, rate=20.0)
    reader.reset((0.0, 0.0, 0.0))
    seen = []
    for k in range(9):
        x, theta = 0.1 * k, 0.05 * k
        readings = Readings(k, k / 20, 0.05, (0.0, 0.0))
        reader.read(Sample(k, k / 20, x, 0.0, theta, 1.0, Delivery(0.0, 0.0), world), readings)
        assert readings.scan is not None
        seen.append(readings.scan.k)
        if readings.scan.k == k:
            ox, oy = x + 0.1 * math.cos(theta), 0.1 * math.sin(theta)
            expected = cast(world, ox, oy, theta + scanner.first, scanner.step, 90, 30.0)
            expected[~np.isfinite(expected)] = np.inf
            np.testing.assert_array_equal(readings.scan.ranges, expected)
    assert seen == [0, 0, 0, 0, 4, 4, 4, 4, 8]
