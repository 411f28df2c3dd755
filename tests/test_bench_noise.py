"""Noisy oracle readings (``besselnav bench --noise``, :mod:`besselnav.bench.noise`): zero noise is
the exact oracle to the bit; the noises have the statistics they are stated to have; the regions
the pose-based controllers see are placed by the pose they believe.

The statistical tests read fixed seeds, so they pass or fail the same way every time; their
false-alarm rate is the chance that a correct implementation fails them for a random choice of
seeds: at most 1e-6 per test, split evenly among its checks (two-sided chi-square bounds on the
variances, normal bounds on the means and correlations).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from besselnav._validation import ParameterError
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case, sensors_for
from besselnav.bench.noise import (
    EstimatedOdometryReader,
    EstimatedPoseReader,
    NoiseSettings,
    PoseEstimate,
    SeenSurroundingsReader,
    noisy_oracle,
    seen_from,
)
from besselnav.bench.runner import MEASURED, BenchSettings, build_case, run_bench, tasks
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.world import Limits
from besselnav.core.obstacles import Circle, Polygon, RegionSet, Wall
from besselnav.loop import Readings
from besselnav.loop.limits import Delivery
from besselnav.loop.readings import Sample, Surroundings

#: Every test's false-alarm rate (module docstring).
FALSE_ALARM = 1e-6
EMPTY = RegionSet(())


def sample(k: int, x: float, y: float, theta: float, clearance: float = 1.0) -> Sample:
    return Sample(k, 0.05 * k, x, y, theta, clearance, Delivery(0.0, 0.0), EMPTY)


def variance_ok(values: np.ndarray, sigma: float, alpha: float) -> bool:
    """Whether the sample variance of ``values`` is within the two-sided ``alpha`` bounds of a
    normal sample of standard deviation ``sigma``."""
    n = len(values)
    statistic = (n - 1) * float(np.var(values, ddof=1)) / sigma**2
    return bool(stats.chi2.ppf(alpha / 2, n - 1) < statistic < stats.chi2.ppf(1 - alpha / 2, n - 1))


def mean_ok(values: np.ndarray, sigma: float, alpha: float) -> bool:
    """Whether the mean of ``values`` is within the two-sided ``alpha`` bound of zero."""
    return bool(
        abs(float(np.mean(values))) < stats.norm.ppf(1 - alpha / 2) * sigma / math.sqrt(len(values))
    )


def first_case(suite: str = "cylinder-course"):
    settings = BenchSettings((suite,), ("polar",), cases=1, seed=1)
    return build_case(tasks(settings)[0], settings)


def computed(record) -> dict:
    return {k: v for k, v in record.to_dict(arrays=True).items() if k not in MEASURED}


@pytest.mark.parametrize("controller", ["polar", "bessel-guarded"])
def test_zero_noise_gives_the_exact_oracles_run_to_the_bit(controller: str) -> None:
    # polar reads the pose, the regions and the distance; bessel-guarded the heading, the
    # distance and its odometry: between them every sensor the noise replaces.
    case, limits = first_case(), Limits(time_limit=3.0)
    exact = run_case(make_controller(controller), case, limits)
    zero = run_case(make_controller(controller), case, limits, sensing=SensingSettings())
    assert computed(zero) == computed(exact)
    for name in ("x", "y", "theta"):
        assert np.array_equal(getattr(zero, name), getattr(exact, name))
    noisy = SensingSettings(noise=NoiseSettings(distance=0.02, odometry=0.02, heading=0.02))
    once = run_case(make_controller(controller), case, limits, sensing=noisy)
    assert not np.array_equal(once.x, exact.x)
    if controller == "polar":  # seeded by the case: the same run every time
        again = run_case(make_controller(controller), case, limits, sensing=noisy)
        assert computed(once) == computed(again)


def test_dwa_judges_its_arcs_by_the_regions_it_sees_not_by_the_distance_reading() -> None:
    # The noise study found dwa colliding in 52 of 100 runs at 1 cm of distance noise, none
    # exact: the first piece of every rollout started from the distance reading, and a reading a
    # few millimetres high let an arc into a region it grazed.  Case 17 of random-circles
    # (seed 1) was one such run (a collision 0.4 mm deep).  dwa reads the regions' clearance at
    # its own position now: its run under distance noise is the exact one, to the bit.
    settings = BenchSettings(("random-circles",), ("dwa",), cases=18, seed=1)
    case, limits = build_case(tasks(settings)[17], settings), Limits()
    exact = run_case(make_controller("dwa"), case, limits)
    noisy = SensingSettings(noise=NoiseSettings(distance=0.01))
    with_noise = run_case(make_controller("dwa"), case, limits, sensing=noisy)
    assert exact.status == with_noise.status != "collision"
    assert computed(with_noise) == computed(exact)


def test_the_noise_replaces_only_the_sensors_it_touches() -> None:
    case, limits = first_case(), Limits()
    kinds = {
        noise: [type(s).__name__ for s in sensors_for(make_controller(name), limits, sensing, case)]
        for noise, name, sensing in [
            ("none", "dwa", SensingSettings()),
            ("distance", "dwa", SensingSettings(noise=NoiseSettings(distance=0.01))),
            ("odometry", "dwa", SensingSettings(noise=NoiseSettings(odometry=0.01))),
            ("guarded", "bessel-guarded", SensingSettings(noise=NoiseSettings(odometry=0.01))),
            ("heading", "bessel-guarded", SensingSettings(noise=NoiseSettings(heading=0.01))),
        ]
    }
    assert kinds["none"] == ["PoseReader", "SurroundingsReader", "DistanceReader"]
    assert kinds["distance"] == kinds["none"]  # the reader of a noisy sensor is the same class
    assert kinds["odometry"] == ["EstimatedPoseReader", "SeenSurroundingsReader", "DistanceReader"]
    assert kinds["guarded"] == ["HeadingReader", "DistanceReader", "EstimatedOdometryReader"]
    assert kinds["heading"] == ["HeadingReader", "DistanceReader", "OdometryReader"]
    distance = sensors_for(
        make_controller("dwa"), limits, SensingSettings(noise=NoiseSettings(distance=0.01)), case
    )[2]
    assert distance.sensor.noise == 0.01 and distance.noise.seed == case.index


def test_the_distance_and_heading_readings_have_the_stated_noise() -> None:
    n, sigma, clearance, theta = 20_000, 0.02, 0.7, 1.3
    alpha = FALSE_ALARM / 8
    built = noisy_oracle(NoiseSettings(distance=sigma, heading=sigma), 5.0, 0.05, seed=7)
    distance, heading, pose = built["distance"](), built["heading"](), built["pose"]()
    for sensor in (distance, heading, pose):
        sensor.reset((0.0, 0.0, theta))
    d, h, p = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        readings = Readings(k, 0.05 * k, 0.05, (0.0, 0.0))
        s = sample(k, 0.0, 0.0, theta, clearance)
        for sensor in (distance, heading, pose):
            sensor.read(s, readings)
        d[k], h[k], p[k] = readings.distance, readings.heading, readings.pose[2]
    # One heading sensor: the pose-based controllers' heading is the distance-only ones'.
    assert np.array_equal(h, p)
    for errors in (d - clearance, h - theta):
        assert mean_ok(errors, sigma, alpha) and variance_ok(errors, sigma, alpha)
        # White: a sample's error is uncorrelated with the next's (lag-1 correlation ~ N(0, 1/n)).
        lag = float(np.corrcoef(errors[:-1], errors[1:])[0, 1])
        assert abs(lag) < stats.norm.ppf(1 - alpha / 2) / math.sqrt(n)
    # And the two sensors' errors are independent of each other.
    assert abs(float(np.corrcoef(d, h)[0, 1])) < stats.norm.ppf(1 - alpha / 2) / math.sqrt(n)


def test_the_odometry_drift_is_the_stated_fraction_of_the_distance_at_two_distances() -> None:
    """After a straight run of d from the start, the position error's standard deviation along
    the path and across it is ``odometry * d`` at every d (a random walk's would grow as sqrt(d)
    along it and d^1.5 across it), over 2,000 runs' seeds."""
    fraction, seeds, start, distances = 0.02, 2000, (1.0, -2.0, 0.7), (2.0, 10.0)
    alpha = FALSE_ALARM / 10
    u = np.array([math.cos(start[2]), math.sin(start[2])])
    across = np.array([-u[1], u[0]])
    errors = np.empty((len(distances), seeds, 2))
    for seed in range(seeds):
        estimate = PoseEstimate(NoiseSettings(odometry=fraction), seed)
        estimate.reset(start)
        for i, d in enumerate(distances):
            x, y = np.array(start[:2]) + d * u
            bx, by, btheta = estimate.pose(sample(40, x, y, start[2]))
            assert btheta == start[2]  # the drift is in the position; the heading is the sensor's
            errors[i, seed] = (bx - x, by - y)
    for d, error in zip(distances, errors, strict=True):
        along_error, across_error = error @ u, error @ across
        for e in (along_error, across_error):
            assert mean_ok(e, fraction * d, alpha) and variance_ok(e, fraction * d, alpha)
        correlation = float(np.corrcoef(along_error, across_error)[0, 1])
        assert abs(correlation) < stats.norm.ppf(1 - alpha / 2) / math.sqrt(seeds)
    # At the start the estimate is exact.
    estimate = PoseEstimate(NoiseSettings(odometry=fraction), 3)
    estimate.reset(start)
    assert estimate.pose(sample(0, *start)) == start


def test_a_robot_off_by_a_known_offset_sees_the_regions_displaced_by_it() -> None:
    world = RegionSet((Circle(5.0, 1.0, 0.5), Wall((0.0, -1.0), (0.0, 1.0))))
    estimate = PoseEstimate(NoiseSettings(odometry=0.01), 0)
    estimate.scale, estimate.turn = 0.1, 0.05  # by hand: 10 % long, 0.05 rad to the left
    pose, surroundings = EstimatedPoseReader(estimate), SeenSurroundingsReader(10.0, estimate)
    odometry = EstimatedOdometryReader(estimate)
    readings = Readings(1, 0.05, 0.05, (0.0, 0.0))
    for sensor in (pose, surroundings, odometry):
        sensor.reset((0.0, 0.0, 0.0))
    truth = Sample(1, 0.05, 3.0, 0.0, 0.0, 1.0, Delivery(0.0, 0.0), world)
    for sensor in (pose, surroundings, odometry):
        sensor.read(truth, readings)
    # 3 m driven along x: 0.3 m too far, 0.15 m to the left.
    assert readings.pose == pytest.approx((3.3, 0.15, 0.0), abs=1e-15)
    assert readings.odometry == readings.pose
    seen = readings.surroundings
    assert seen.centres == pytest.approx(np.array([[5.3, 1.15]]), abs=1e-15)
    assert seen.radii.tolist() == [0.5]
    (wall,) = seen.others
    assert wall.point == pytest.approx((0.3, -0.85), abs=1e-15) and wall.normal == pytest.approx(
        (0.0, 1.0)
    )


def test_a_heading_error_turns_what_is_seen_about_the_believed_position() -> None:
    # True pose (0, 0, 0); believed (1, 2, pi/2): a region 3 m ahead is seen 3 m ahead of the
    # believed pose, at (1, 5); a wall 1 m to the right is seen 1 m to the believed pose's right.
    square = Polygon([(2.0, -1.0), (4.0, -1.0), (4.0, 1.0), (2.0, 1.0)])
    near = Surroundings(
        np.array([[3.0, 0.0]]), np.array([0.5]), (Wall((0.0, -1.0), (0.0, 1.0)), square)
    )
    seen = seen_from(near, (0.0, 0.0, 0.0), (1.0, 2.0, math.pi / 2))
    assert seen.centres == pytest.approx(np.array([[1.0, 5.0]]), abs=1e-12)
    wall, polygon = seen.others
    assert wall.point == pytest.approx((2.0, 2.0), abs=1e-12)
    assert wall.normal == pytest.approx((-1.0, 0.0), abs=1e-12)
    expected = [(2.0, 4.0), (2.0, 6.0), (0.0, 6.0), (0.0, 4.0)]
    assert polygon.vertices == pytest.approx(np.array(expected), abs=1e-12)
    # Relative to the robot nothing moved: every clearance from the believed position is the
    # true one from the true position.
    probe = np.array([0.0, 0.0])
    assert seen.clearance(np.array([1.0, 2.0])) == pytest.approx(near.clearance(probe), abs=1e-12)


def test_the_settings_refuse_bad_values_naming_them() -> None:
    assert NoiseSettings.parse("distance=0.02, heading=0.01") == NoiseSettings(0.02, 0.0, 0.01)
    assert NoiseSettings.parse("none").zero and NoiseSettings.parse("").zero
    for text, name in [
        ("distance=-0.1", "noise.distance"),
        ("odometry=nan", "noise.odometry"),
        ("heading=x", "noise.heading"),
        ("distanse=0.1", "noise"),
        ("distance", "noise"),
        ("distance=0.1,distance=0.2", "noise"),
    ]:
        with pytest.raises(ParameterError) as error:
            NoiseSettings.parse(text)
        assert error.value.parameter == name
    with pytest.raises(ParameterError, match="oracle"):
        SensingSettings("lidar", noise=NoiseSettings(heading=0.01))


def test_a_noise_enters_the_settings_and_resume_refuses_another(tmp_path) -> None:
    def settings(**noise: float) -> BenchSettings:
        sensing = SensingSettings(noise=NoiseSettings(**noise))
        return BenchSettings(("cylinder-course",), ("polar",), cases=1, sensing=sensing)

    plain = BenchSettings(("cylinder-course",), ("polar",), cases=1)
    assert settings().to_dict() == plain.to_dict()  # zero noise: the settings before it existed
    noisy = settings(distance=0.01)
    assert noisy.to_dict()["sensing"]["noise"] == {
        "distance": 0.01,
        "odometry": 0.0,
        "heading": 0.0,
    }
    assert (
        len({plain.fingerprint(), noisy.fingerprint(), settings(distance=0.02).fingerprint()}) == 3
    )
    run_bench(noisy, tmp_path)
    with pytest.raises(ParameterError, match="other settings"):
        run_bench(settings(distance=0.02), tmp_path, resume=True)
