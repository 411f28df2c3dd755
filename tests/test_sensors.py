"""The sensor models and the noise they draw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from besselnav._validation import ParameterError
from besselnav.core.sensors import (
    DISTANCE_STREAM,
    HEADING_STREAM,
    NOISE_BLOCK,
    DistanceSensor,
    HeadingSensor,
    SampleNoise,
    Sensors,
)


def test_an_ideal_distance_sensor_reads_the_distance() -> None:
    sensor = DistanceSensor()
    distance = np.array([-0.2, 0.0, 0.3, 100.0])
    draws = np.array([0.5, -1.0, 2.0, 0.1])
    np.testing.assert_array_equal(sensor.read(distance, draws, draws), distance)
    assert sensor.ideal and Sensors().ideal
    assert sensor.hysteresis == 0.0


def test_bias_noise_range_and_dropout_are_applied() -> None:
    sensor = DistanceSensor(noise=0.01, bias=0.002, max_range=1.0, dropout=0.25)
    distance = np.array([0.1, 0.1, 0.995, 2.0])
    normal = np.array([1.0, -2.0, 1.0, 0.0])
    uniform = np.array([0.9, 0.1, 0.5, 0.9])
    reading = sensor.read(distance, normal, uniform)
    assert reading[0] == pytest.approx(0.1 + 0.002 + 0.01)
    assert math.isnan(reading[1])  # dropped: uniform draw 0.1 < 0.25
    assert reading[2] == math.inf  # 0.995 + 0.002 + 0.01 beyond the range
    assert reading[3] == math.inf
    assert sensor.hysteresis == pytest.approx(0.05)  # default: 5 standard deviations


def test_the_noise_has_the_stated_distribution() -> None:
    """Kolmogorov-Smirnov against N(0, 1) and U[0, 1), and the dropout rate, on 200,000 samples."""
    normal = SampleNoise(3, DISTANCE_STREAM).draws(0, 200_000)
    uniform = SampleNoise(3, 2, uniform=True).draws(0, 200_000)
    assert stats.kstest(normal, "norm").pvalue > 1e-3
    assert stats.kstest(uniform, "uniform").pvalue > 1e-3
    sensor = DistanceSensor(noise=0.02, dropout=0.3)
    reading = sensor.read(np.zeros(200_000), normal, uniform)
    dropped = np.isnan(reading)
    # Binomial: 5 standard deviations of the count.
    assert abs(dropped.mean() - 0.3) < 5 * math.sqrt(0.3 * 0.7 / 200_000)
    assert np.std(reading[~dropped]) == pytest.approx(0.02, rel=0.01)


def test_draws_depend_only_on_seed_stream_and_sample() -> None:
    whole = SampleNoise(9, HEADING_STREAM).draws(0, 3 * NOISE_BLOCK)
    pieces = SampleNoise(9, HEADING_STREAM)
    for start, count in (
        (5, 10),
        (NOISE_BLOCK - 3, 7),
        (2 * NOISE_BLOCK - 1, NOISE_BLOCK),
        (17, 1),
    ):
        np.testing.assert_array_equal(pieces.draws(start, count), whole[start : start + count])
    # Out of order, and from a fresh object: the same numbers.
    np.testing.assert_array_equal(
        SampleNoise(9, HEADING_STREAM).draws(2 * NOISE_BLOCK + 4, 3),
        whole[2 * NOISE_BLOCK + 4 : 2 * NOISE_BLOCK + 7],
    )
    assert not np.array_equal(SampleNoise(10, HEADING_STREAM).draws(0, 100), whole[:100])
    assert not np.array_equal(SampleNoise(9, DISTANCE_STREAM).draws(0, 100), whole[:100])
    assert SampleNoise(9, HEADING_STREAM).draws(4, 0).shape == (0,)


def test_settings_read_back_as_a_scenario_file_table() -> None:
    sensors = Sensors(DistanceSensor(noise=0.01, max_range=4.0), HeadingSensor(0.002, 0.001))
    assert sensors.to_dict() == {
        "distance": {
            "noise": 0.01,
            "bias": 0.0,
            "max_range": 4.0,
            "dropout": 0.0,
            "hysteresis": pytest.approx(0.05),
        },
        "heading": {"noise": 0.002, "bias": 0.001},
    }
    assert "max_range" not in DistanceSensor().to_dict()  # no limit: no key (JSON has no inf)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: DistanceSensor(noise=-0.01), "distance_sensor.noise: must be >= 0"),
        (lambda: DistanceSensor(noise=math.nan), "distance_sensor.noise: must be a finite"),
        (lambda: DistanceSensor(bias=math.inf), "distance_sensor.bias: must be a finite"),
        (lambda: DistanceSensor(max_range=0.0), "distance_sensor.max_range: must be > 0"),
        (lambda: DistanceSensor(max_range=-3.0), "distance_sensor.max_range: must be > 0"),
        (lambda: DistanceSensor(dropout=-0.1), r"distance_sensor.dropout: must be in \[0, 1\]"),
        (lambda: DistanceSensor(dropout=1.5), r"distance_sensor.dropout: must be in \[0, 1\]"),
        (lambda: DistanceSensor(hysteresis=-1e-3), "distance_sensor.hysteresis: must be >= 0"),
        (lambda: HeadingSensor(noise=-1.0), "heading_sensor.noise: must be >= 0"),
        (lambda: HeadingSensor(bias=math.nan), "heading_sensor.bias: must be a finite"),
    ],
)
def test_bad_sensors_name_the_parameter(build, message) -> None:
    with pytest.raises(ParameterError, match=message):
        build()


def test_the_dropout_bounds_are_allowed() -> None:
    assert DistanceSensor(dropout=0.0).dropout == 0.0
    assert DistanceSensor(dropout=1.0).dropout == 1.0
