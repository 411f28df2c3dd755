"""What a controller is given: the sensors the loop reads at every sample.

A sensor reads the plant's true state and the world at sample ``k`` (:class:`Sample`) and writes
its reading into the sample's :class:`Readings`, which the controller gets.  A controller is given
exactly the readings of the sensors a run was built with, nothing else: a distance-only controller
never sees its position because no sensor writes it.

* :class:`HeadingReader`: ``theta + bias + noise``, optionally through the Kalman filter of
  :mod:`besselnav.core.heading_filter` (``readings.heading`` is then the estimate,
  ``readings.heading_reading`` the raw reading);
* :class:`DistanceReader`: the distance to the nearest region's boundary (the paper's one range
  sensor: the true clearance plus bias and noise, out of range ``+inf``, dropout ``nan``);
* :class:`PositionReader`: a position fix with noise, a rate and an odometry-like random walk
  (the feedback re-fit's sensor);
* :class:`PoseReader`: the true pose (the benchmark's baselines, and ``bessel-planned``);
* :class:`SurroundingsReader`: every region within a sensing range (the benchmark's baselines);
* :class:`OdometryReader` and :class:`LidarReader` (:mod:`.onboard`): wheel odometry, exact or
  drifting, with or without a gyro, and the laser scanner.

The types they share are in :mod:`.readings`.

Every random number comes from a :class:`besselnav.core.sensors.SampleNoise` stream indexed by the
sample, so a reading depends only on the seed, the stream and ``k``.  A new sensor is one class
with ``reset`` and ``read`` (:class:`Sensor`) and one entry in :data:`SENSORS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.heading_filter import HeadingKalman
from ..core.sensors import (
    DISTANCE_STREAM,
    DROPOUT_STREAM,
    HEADING_STREAM,
    ODOMETRY_X_STREAM,
    ODOMETRY_Y_STREAM,
    POSITION_X_STREAM,
    POSITION_Y_STREAM,
    DistanceSensor,
    HeadingSensor,
    PositionSensor,
    SampleNoise,
)
from .limits import Delivery
from .onboard import LidarReader, OdometryReader, due
from .readings import Pose3, Readings, Sample, Sensor, Surroundings, arc

#: What the controllers that know their pose read (the benchmark's baselines).
POSE_AND_REGIONS = ("pose", "surroundings", "distance")
#: What a distance-only controller reads (the paper's robot).
DISTANCE_ONLY = ("heading", "distance")


class HeadingReader:
    """The heading sensor (:class:`besselnav.core.sensors.HeadingSensor`), and its filter.

    Parameters
    ----------
    sensor : HeadingSensor
    seed : int
        Seed of the noise stream.
    period : float
        Control period, s (the filter's model step).
    """

    name = "heading"

    def __init__(self, sensor: HeadingSensor, seed: int = 0, period: float = 1.0) -> None:
        self.sensor = sensor
        self.noise = SampleNoise(seed, HEADING_STREAM)
        self.period = period
        self.kalman: HeadingKalman | None = None
        self.reset((0.0, 0.0, 0.0))

    def reset(self, start: Pose3) -> None:
        """A new filter (:class:`besselnav.core.heading_filter.HeadingKalman`) when the sensor is
        filtered; the start pose is not read."""
        sensor = self.sensor
        self.kalman = (
            HeadingKalman(sensor.noise, sensor.process_noise, self.period)
            if sensor.filtered
            else None
        )

    def draws(self, start: int, count: int) -> FloatArray:
        """The noise of samples ``start .. start + count - 1``, rad (zeros without noise)."""
        sensor = self.sensor
        if not sensor.noise:
            return np.zeros(count)
        return sensor.noise * self.noise.draws(start, count)

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.heading``: the true heading plus bias and noise, rad, or with a filter
        the filter's estimate, the raw reading then in ``readings.heading_reading``."""
        measured = sample.theta + self.sensor.bias + float(self.draws(sample.k, 1)[0])
        kalman = self.kalman
        if kalman is None:
            readings.heading = measured
            return
        readings.heading_reading = measured
        readings.heading = kalman.update(sample.k, measured)

    def note_sent(self, sent: Delivery) -> None:
        """What was sent to the actuators for the period after the last reading (after the wheel
        limits, before any slip, which the robot cannot know): the filter's model of the motion
        until the next."""
        if self.kalman is not None:
            self.kalman.hold(sent.omega)


class DistanceReader:
    """The distance sensor (:class:`besselnav.core.sensors.DistanceSensor`): the true clearance
    at the robot's position, plus bias and noise, with its range and dropout."""

    name = "distance"

    def __init__(self, sensor: DistanceSensor, seed: int = 0) -> None:
        self.sensor = sensor
        self.noise = SampleNoise(seed, DISTANCE_STREAM)
        self.dropout = SampleNoise(seed, DROPOUT_STREAM, uniform=True)

    def reset(self, start: Pose3) -> None:
        """Nothing to clear: a reading depends on the sample alone."""

    def readings(self, start: int, distance: FloatArray) -> FloatArray:
        """Readings (m) of samples ``start ..`` for their true distances ``distance`` (m)."""
        sensor = self.sensor
        if sensor.ideal:
            return distance
        count = len(distance)
        normal = self.noise.draws(start, count) if sensor.noise else distance
        uniform = self.dropout.draws(start, count) if sensor.dropout else distance
        return sensor.read(distance, normal, uniform)

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.distance``, m: the true clearance, or with the sensor's errors as
        :meth:`readings` (``+inf`` out of range, ``nan`` on a dropout)."""
        if self.sensor.ideal:
            readings.distance = sample.clearance
        else:
            readings.distance = float(self.readings(sample.k, np.array([sample.clearance]))[0])


class PositionReader:
    """A position fix (:class:`besselnav.core.sensors.PositionSensor`): the true position plus
    the odometry-like random walk and noise, at the samples its rate gives.

    Parameters
    ----------
    sensor : PositionSensor
    seed : int
    rate : float
        Control rate, Hz (the walk grows by ``drift sqrt(T) N(0, I)`` every period ``T = 1 /
        rate``; the fixes come when ``floor(k sensor.rate / rate)`` steps up, the ratio divided,
        not multiplied by ``T``, which can differ from it by an ulp and move a fix by a sample).
    """

    name = "position"

    def __init__(self, sensor: PositionSensor, seed: int = 0, rate: float = 1.0) -> None:
        period = 1.0 / rate
        self.sensor = sensor
        self.noise_x = SampleNoise(seed, POSITION_X_STREAM)
        self.noise_y = SampleNoise(seed, POSITION_Y_STREAM)
        self.walk_x = SampleNoise(seed, ODOMETRY_X_STREAM)
        self.walk_y = SampleNoise(seed, ODOMETRY_Y_STREAM)
        self.ratio = 1.0 if sensor.rate is None else min(1.0, sensor.rate / rate)
        self.walk = sensor.drift * math.sqrt(period)
        #: The random walk's error at the current sample, m.
        self.odometry = (0.0, 0.0)

    def reset(self, start: Pose3) -> None:
        """Set the random walk's error back to zero."""
        self.odometry = (0.0, 0.0)

    def due(self, samples: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
        """Which of the samples (indices) have a reading."""
        ratio = self.ratio
        if ratio >= 1.0:
            return np.ones(samples.shape, dtype=bool)
        steps_up = np.floor(samples * ratio) != np.floor((samples - 1) * ratio)
        return np.asarray(steps_up | (samples == 0), dtype=bool)

    def walks(self, start: int, count: int) -> tuple[FloatArray, FloatArray]:
        """The random walk's error at samples ``start .. start + count`` (``count + 1`` values)."""
        wx, wy = self.odometry
        if not self.walk:
            return np.full(count + 1, wx), np.full(count + 1, wy)
        out = []
        for stream, w0 in ((self.walk_x, wx), (self.walk_y, wy)):
            w = np.empty(count + 1)
            w[0] = w0
            np.cumsum(self.walk * stream.draws(start, count), out=w[1:])
            w[1:] += w0
            out.append(w)
        return out[0], out[1]

    def fixes(
        self, start: int, x: FloatArray, y: FloatArray, walks: tuple[FloatArray, FloatArray]
    ) -> tuple[FloatArray, FloatArray]:
        """The readings of samples ``start ..`` at true positions ``x, y`` with the walk's
        errors ``walks`` (from :meth:`walks`)."""
        sensor = self.sensor
        count = len(x)
        mx, my = x + walks[0][:count], y + walks[1][:count]
        if sensor.noise:
            mx = mx + sensor.noise * self.noise_x.draws(start, count)
            my = my + sensor.noise * self.noise_y.draws(start, count)
        return mx, my

    def advance(self, start: int, count: int) -> None:
        """Move the random walk on over ``count`` samples from ``start``."""
        if self.walk and count:
            wx, wy = self.walks(start, count)
            self.odometry = (float(wx[count]), float(wy[count]))

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.position`` (m, m) at the samples the rate gives
        (:func:`besselnav.loop.onboard.due`; None at the others), and move the walk on by one
        sample."""
        k = sample.k
        if due(k, self.ratio):  # the scalar form of due(), as the scanner's clock reads it
            mx, my = self.fixes(k, np.array([sample.x]), np.array([sample.y]), self.walks(k, 0))
            readings.position = (float(mx[0]), float(my[0]))
        self.advance(k, 1)


class PoseReader:
    """The true pose, as the benchmark gives it to the controllers that know their pose."""

    name = "pose"

    def reset(self, start: Pose3) -> None:
        """Nothing to clear."""

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the true pose ``(x, y, theta)`` (m, m, rad) as ``readings.pose``."""
        readings.pose = (sample.x, sample.y, sample.theta)


class SurroundingsReader:
    """Every region whose clearance from the robot is within ``sensing_range`` (m), even behind
    other regions (the benchmark's oracle for its baselines)."""

    name = "surroundings"

    def __init__(self, sensing_range: float) -> None:
        self.sensing_range = sensing_range

    def reset(self, start: Pose3) -> None:
        """Nothing to clear."""

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.surroundings``: the regions within ``sensing_range`` of the true
        position."""
        readings.surroundings = Surroundings.around(
            sample.world, (sample.x, sample.y), self.sensing_range
        )


#: Every sensor by name: ``factory(**options)``.
SENSORS: dict[str, Callable[..., Sensor]] = {
    "heading": HeadingReader,
    "distance": DistanceReader,
    "position": PositionReader,
    "pose": PoseReader,
    "surroundings": SurroundingsReader,
    "odometry": OdometryReader,
    "scan": LidarReader,
}

__all__ = [
    "SENSORS",
    "DistanceReader",
    "HeadingReader",
    "LidarReader",
    "OdometryReader",
    "Pose3",
    "PoseReader",
    "PositionReader",
    "Readings",
    "Sample",
    "Sensor",
    "Surroundings",
    "SurroundingsReader",
    "arc",
]
