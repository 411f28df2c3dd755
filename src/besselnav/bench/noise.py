"""Noisy oracle readings: the benchmark's oracle sensing with a noisy range sensor, a drifting
odometry and a noisy heading (``besselnav bench --noise distance=D,odometry=F,heading=H``).

:class:`NoiseSettings` says how much of each; :func:`noisy_oracle` builds the sensors that
replace the exact ones of :func:`besselnav.bench.loop.sensors_for` (only those a non-zero noise
touches: with every noise zero the runs are the oracle's, to the bit).  Every draw comes from a
:class:`besselnav.core.sensors.SampleNoise` stream seeded by the case's index, so a run depends
only on its case and its settings, not on how many workers ran the benchmark.

* **Distance** (``distance``, m): the distance reading is the true clearance at the true position
  plus ``N(0, distance^2)``, drawn afresh at every sample
  (:class:`besselnav.core.sensors.DistanceSensor`'s noise; it may read below zero near a contact).
* **Heading** (``heading``, rad): the heading reading is the true heading plus ``N(0,
  heading^2)``, white from sample to sample (:class:`besselnav.core.sensors.HeadingSensor`'s
  noise): an absolute heading sensor's error (a compass, an IMU's fused yaw), the paper's model of
  the heading sensor.  A random walk is the error of an integrated gyro, which the odometry's
  drift below already stands for.  The pose given to the controllers that know their pose has
  this heading too, and every region they see is placed with it (below).
* **Odometry** (``odometry``, a fraction): the position the robot believes is the odometry's,
  ``p_hat = p + (s I + a J)(p - p_0)`` with ``p_0`` the start, ``J`` the quarter turn and ``s``,
  ``a`` drawn once per run from ``N(0, odometry^2)``: a distance scale off by ``s`` and a
  direction of travel off by ``a`` rad, the systematic errors of a wheel odometry, fixed for a
  run and random between runs.  After a straight run of ``d`` metres the error is ``s d`` along
  the path and ``a d`` across it: ``odometry * d``, one sigma, on each axis, at every distance.
  (The random walk of :class:`besselnav.core.odometry.OdometryNoise` grows as ``sqrt(d)`` along
  the path and ``d^1.5`` across it: no choice of its parameters is a fraction of the distance at
  more than one distance.)  The error is of the displacement from the start: a path that comes
  back shrinks it again.  The pose-based controllers are given ``(p_hat, heading reading)`` as
  ``readings.pose``, ``bessel-guarded`` the same as ``readings.odometry``.
* **What the pose-based controllers see** (with a heading noise or an odometry drift): the regions
  within the sensing range of the true position (what the sensor sweeps), each where it is
  *relative to the robot*, placed in the world by the pose the robot believes:
  ``c' = p_hat + R(theta_hat - theta)(c - p)`` (:func:`seen_from`).  A controller that keeps what
  it saw, or that is given the map, or that steers for the goal, meets the drift as a robot does;
  what it sees at one sample, relative to itself, is right.

The collision check and the metrics judge the true pose (the loop's plant), whatever the readings.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import _validation as check
from ..core.frames import Goal
from ..core.sensors import HEADING_STREAM, DistanceSensor, HeadingSensor, SampleNoise
from ..loop.readings import Pose3, Readings, Sample, Sensor, Surroundings
from ..loop.sensors import DistanceReader, HeadingReader

#: The :class:`SampleNoise` stream of the odometry's two errors of a run (``s`` at sample 0,
#: ``a`` at 1); the core's streams are 0 to 6, 8 to 13, 20 and 40 to 42.
ODOMETRY_DRIFT_STREAM = 43
#: The keys of ``--noise``, in its order, with their units.
NOISE_KEYS = {"distance": "m", "odometry": "fraction of the distance", "heading": "rad"}


@dataclass(frozen=True)
class NoiseSettings:
    """How noisy the oracle's readings are (module docstring); all zero (the default): exact.

    Parameters
    ----------
    distance : float
        Standard deviation of the distance reading's error, m, ``>= 0``.
    odometry : float
        Standard deviation of the odometry's position error per metre of displacement from the
        start, along and across it (a fraction: 0.01 is 1 % of the distance), ``>= 0``.
    heading : float
        Standard deviation of the heading reading's error, white per sample, rad, ``>= 0``.
    """

    distance: float = 0.0
    odometry: float = 0.0
    heading: float = 0.0

    def __post_init__(self) -> None:
        for name in NOISE_KEYS:
            value = check.non_negative(f"noise.{name}", getattr(self, name))
            object.__setattr__(self, name, value)

    @classmethod
    def parse(cls, text: str) -> NoiseSettings:
        """The settings of ``--noise``'s ``KEY=VALUE[,KEY=VALUE...]`` (keys of
        :data:`NOISE_KEYS`; those not given are zero; ``none`` or an empty text: all zero).

        Raises
        ------
        ParameterError
            Naming ``noise`` for a malformed item or an unknown key, ``noise.KEY`` for a value
            that is not a number ``>= 0``.
        """
        values: dict[str, float] = {}
        items = [item.strip() for item in text.split(",") if item.strip()]
        if items == ["none"]:
            return cls()
        for item in items:
            key, equals, value = (part.strip() for part in item.partition("="))
            if not equals:
                raise check.ParameterError("noise", f"give KEY=VALUE items, got {item!r}")
            if key not in NOISE_KEYS:
                import difflib

                close = difflib.get_close_matches(key, NOISE_KEYS, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                known = ", ".join(NOISE_KEYS)
                raise check.ParameterError("noise", f"unknown key {key!r}{hint}; known: {known}")
            if key in values:
                raise check.ParameterError("noise", f"{key} given twice")
            try:
                values[key] = float(value)
            except ValueError:
                raise check.ParameterError(
                    f"noise.{key}", f"must be a number >= 0, got {value!r}"
                ) from None
        return cls(**values)

    @property
    def zero(self) -> bool:
        """Whether every reading is exact (every noise zero)."""
        return not (self.distance or self.odometry or self.heading)

    def to_dict(self) -> dict[str, float]:
        """``{"distance": m, "odometry": fraction, "heading": rad}``."""
        return {"distance": self.distance, "odometry": self.odometry, "heading": self.heading}

    def describe(self) -> str:
        """The noises, in words (for a table's caption); ``"exact"`` when all zero."""
        if self.zero:
            return "exact"
        parts = []
        if self.distance:
            parts.append(f"distance sigma {100 * self.distance:g} cm")
        if self.odometry:
            parts.append(f"odometry drift sigma {100 * self.odometry:g} % of the distance")
        if self.heading:
            parts.append(f"heading sigma {self.heading:g} rad, white")
        return ", ".join(parts)

    def drift(self, seed: int) -> tuple[float, float]:
        """The odometry's errors of the run seeded ``seed``: the distance scale's ``s`` and the
        direction of travel's ``a`` (rad), each ``N(0, odometry^2)``; ``(0, 0)`` without drift."""
        if not self.odometry:
            return 0.0, 0.0
        z = SampleNoise(seed, ODOMETRY_DRIFT_STREAM).draws(0, 2)
        return self.odometry * float(z[0]), self.odometry * float(z[1])


class PoseEstimate:
    """The pose a robot of :class:`NoiseSettings` believes it has: the odometry's position and
    the heading reading (module docstring), from the true pose of each sample.

    Parameters
    ----------
    noise : NoiseSettings
    seed : int
        The case's index: the seed of the heading's and the odometry's draws.
    """

    def __init__(self, noise: NoiseSettings, seed: int) -> None:
        self.noise = noise
        self.scale, self.turn = noise.drift(seed)
        self.heading = SampleNoise(seed, HEADING_STREAM)  # the heading sensor's own stream
        self.start = (0.0, 0.0)

    def reset(self, start: Pose3) -> None:
        """Start the odometry at the position of ``start`` (m, m, rad)."""
        self.start = (start[0], start[1])

    def pose(self, sample: Sample) -> Pose3:
        """``(x_hat, y_hat, theta_hat)`` (m, m, rad) at ``sample``: the true pose with the
        odometry's error ``(s I + a J)(p - p_0)`` and the heading's draw of the sample."""
        x, y, theta = sample.x, sample.y, sample.theta
        if self.scale or self.turn:
            dx, dy = x - self.start[0], y - self.start[1]
            x, y = x + self.scale * dx - self.turn * dy, y + self.scale * dy + self.turn * dx
        if self.noise.heading:
            theta = theta + self.noise.heading * float(self.heading.draws(sample.k, 1)[0])
        return x, y, theta


def seen_from(surroundings: Surroundings, true: Pose3, believed: Pose3) -> Surroundings:
    """``surroundings`` as a robot at the pose ``true`` that believes it is at ``believed`` places
    them: each region where it is relative to the robot, put in the world by ``believed``,
    ``c' = p_hat + R(theta_hat - theta)(c - p)`` (circles' centres; polygons' vertices, walls'
    points and normals moved alike by :meth:`besselnav.core.obstacles.Region.in_goal_frame`)."""
    x, y, theta = true
    bx, by, btheta = believed
    turn = btheta - theta
    c, s = math.cos(turn), math.sin(turn)
    offset = surroundings.centres - np.array([x, y])
    centres = np.column_stack(
        (bx + c * offset[:, 0] - s * offset[:, 1], by + s * offset[:, 0] + c * offset[:, 1])
    )
    others = surroundings.others
    if others:
        # in_goal_frame(g) maps X to R(-g.theta)(X - g.position): with g.theta = -turn and
        # g.position = p - R(-turn) p_hat it is p_hat + R(turn)(X - p).
        gx, gy = x - (c * bx + s * by), y - (-s * bx + c * by)
        frame = Goal(gx, gy, -turn)
        others = tuple(region.in_goal_frame(frame) for region in others)
    return Surroundings(centres, surroundings.radii.copy(), others)


class EstimatedPoseReader:
    """``readings.pose``: the pose the robot believes (:class:`PoseEstimate`), not the truth."""

    name = "pose"

    def __init__(self, estimate: PoseEstimate) -> None:
        self.estimate = estimate

    def reset(self, start: Pose3) -> None:
        """Start the estimate at ``start``."""
        self.estimate.reset(start)

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the believed pose (m, m, rad) as ``readings.pose``."""
        readings.pose = self.estimate.pose(sample)


class EstimatedOdometryReader(EstimatedPoseReader):
    """``readings.odometry``: the believed pose (``bessel-guarded``'s odometry)."""

    name = "odometry"

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the believed pose (m, m, rad) as ``readings.odometry``."""
        readings.odometry = self.estimate.pose(sample)


class SeenSurroundingsReader:
    """``readings.surroundings``: the regions within ``sensing_range`` (m) of the true position,
    placed by the believed pose (:func:`seen_from`)."""

    name = "surroundings"

    def __init__(self, sensing_range: float, estimate: PoseEstimate) -> None:
        self.sensing_range = sensing_range
        self.estimate = estimate

    def reset(self, start: Pose3) -> None:
        """Start the estimate at ``start``."""
        self.estimate.reset(start)

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the regions near the true position, as the robot places them."""
        true = (sample.x, sample.y, sample.theta)
        near = Surroundings.around(sample.world, true[:2], self.sensing_range)
        readings.surroundings = seen_from(near, true, self.estimate.pose(sample))


def noisy_oracle(
    noise: NoiseSettings, sensing_range: float, period: float, seed: int
) -> dict[str, Callable[[], Sensor]]:
    """The oracle's sensors that ``noise`` changes, by name (the others stay exact): the
    distance reading with a distance noise, the heading with a heading noise, the pose and the
    surroundings with either a heading noise or an odometry drift, the odometry with a drift.
    They share one :class:`PoseEstimate` seeded ``seed``; ``period`` is the control period, s."""
    built: dict[str, Callable[[], Sensor]] = {}
    if noise.distance:
        sensor = DistanceSensor(noise=noise.distance)
        built["distance"] = lambda: DistanceReader(sensor, seed=seed)
    if noise.heading:
        heading = HeadingSensor(noise=noise.heading)
        built["heading"] = lambda: HeadingReader(heading, seed=seed, period=period)
    if noise.heading or noise.odometry:
        estimate = PoseEstimate(noise, seed)
        built["pose"] = lambda: EstimatedPoseReader(estimate)
        built["surroundings"] = lambda: SeenSurroundingsReader(sensing_range, estimate)
        if noise.odometry:
            built["odometry"] = lambda: EstimatedOdometryReader(estimate)
    return built


__all__ = [
    "NOISE_KEYS",
    "ODOMETRY_DRIFT_STREAM",
    "EstimatedOdometryReader",
    "EstimatedPoseReader",
    "NoiseSettings",
    "PoseEstimate",
    "SeenSurroundingsReader",
    "noisy_oracle",
    "seen_from",
]
