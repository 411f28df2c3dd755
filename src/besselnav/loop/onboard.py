"""The sensors a robot carries: a laser scanner, wheel odometry and a gyro.

* :class:`LidarReader` writes ``readings.scan``: the :class:`besselnav.core.lidar.LaserScanner`'s
  scan of the world from the robot's true pose, at the scanner's rate (between scans the last
  one stays, with the sample it was taken at);
* :class:`OdometryReader` writes ``readings.odometry``: the pose integrated from what was sent to
  the wheels (or what its ``wheels`` source says they turned), exact (the default) or with the
  drift of :class:`besselnav.core.odometry.OdometryNoise`, its heading increments from a
  :class:`besselnav.core.odometry.Gyro` where the robot has one; with ``as_pose`` it also writes
  the estimate as ``readings.pose``, so that a controller written for a known pose runs on the
  estimate, never the truth.

On the physics plant both read the simulated hardware instead: the scan's exact ranges cast by
MuJoCo against its geometry (``rays``), the wheels' travel from its encoders (``wheels``); the
scanner's noise, the odometry's drift and the gyro's apply to them as to the kinematic ones.

Their random numbers, like every sensor's, depend only on the seed and the sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from ..core.basis import FloatArray
from ..core.lidar import LaserScanner, Scan
from ..core.obstacles import RegionSet
from ..core.odometry import (
    GYRO_STREAM,
    ODOMETRY_ROTATION_STREAM,
    ODOMETRY_TRANSLATION_STREAM,
    Gyro,
    OdometryNoise,
)
from ..core.sensors import SampleNoise
from .readings import Pose3, Readings, Sample, arc


class WheelSource(Protocol):
    """The wheels' travel and turn since the last call, ``(ds, dtheta)`` (m, rad), counted from
    :meth:`reset`: an :class:`OdometryReader`'s wheels other than what was sent."""

    def reset(self) -> None:
        """Count from the wheels' state now."""
        ...

    def __call__(self) -> tuple[float, float]:
        """``(ds, dtheta)``, m and rad, since the last call or :meth:`reset`."""
        ...


def due(k: int, ratio: float) -> bool:
    """Whether a sensor reading ``ratio`` times per control sample (``<= 1``) reads at sample
    ``k``: when ``floor(k ratio)`` steps up there, and at ``k = 0`` (the position fix's and the
    scanner's clock; :meth:`besselnav.loop.sensors.PositionReader.due` is its form for an array
    of samples, which the closed-form stretches read)."""
    return ratio >= 1.0 or k == 0 or math.floor(k * ratio) != math.floor((k - 1) * ratio)


class LidarReader:
    """The laser scanner.

    Parameters
    ----------
    scanner : LaserScanner
    seed : int
        Seed of its noise.
    rate : float
        Control rate, Hz (the scanner's own ``rate`` is compared with it).
    world : RegionSet or None
        What it scans; None: the run's regions (``sample.world``).  The benchmark's regions are
        inflated by the robot's radius, so it gives the physical obstacles here.
    rays : callable or None
        ``rays(x, y, theta)``: the exact ranges (m, shape ``(beams,)``, ``inf`` beyond the
        maximum range) from the robot's true pose, cast by something else than the scanner's own
        geometry (the physics plant's: :func:`besselnav.physics.laser.scanner_rays`); ``world``
        is then not read.  The scanner's noise, dropout and rate apply as they do to its own.
    """

    name = "scan"

    def __init__(
        self,
        scanner: LaserScanner | None = None,
        seed: int = 0,
        rate: float = 1.0,
        world: RegionSet | None = None,
        rays: Callable[[float, float, float], FloatArray] | None = None,
    ) -> None:
        self.scanner = scanner or LaserScanner()
        self.seed = seed
        self.world = world
        self.rays = rays
        self.ratio = 1.0 if self.scanner.rate is None else min(1.0, self.scanner.rate / rate)
        self.angles = self.scanner.angles()
        self.last: Scan | None = None

    def reset(self, start: Pose3) -> None:
        """Forget the last scan."""
        self.last = None

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.scan``: a new scan of the world from the true pose at the scanner's
        samples (:func:`due`), else the last scan, which keeps the sample it was taken at."""
        if due(sample.k, self.ratio):
            scanner = self.scanner
            if self.rays is not None:
                exact = self.rays(sample.x, sample.y, sample.theta)
            else:
                world = sample.world if self.world is None else self.world
                exact = scanner.true_ranges(world, sample.x, sample.y, sample.theta)
            ranges = scanner.read(exact, *scanner.draws(self.seed, sample.k))
            self.last = Scan(sample.k, self.angles, ranges, scanner.offset, scanner.max_range)
        readings.scan = self.last


class OdometryReader:
    """The pose integrated from what was sent to the wheels (or, with ``wheels``, from what they
    turned), on the exact arc of eq. (2) of each period's travel and turn, from the start pose:
    exact while the wheels do not slip and ``noise`` is None, drifting as :class:`OdometryNoise`
    says otherwise.

    Parameters
    ----------
    noise : OdometryNoise or None
        The wheels' errors; None: exact.
    gyro : Gyro or None
        Where the robot has one, the heading increments are the gyro's (the true turn, slip
        included, with its bias and noise), not the wheels'.
    seed : int
    as_pose : bool
        Also write the estimate as ``readings.pose`` (the benchmark's robots without an oracle).
    wheels : WheelSource or None
        Where the wheels' travel and turn of each period come from: None, what was sent (the
        kinematic plant's wheels turn as told); on the physics plant its encoders
        (:class:`besselnav.physics.sensors.WheelIncrements`: a wheel that slips turns without
        moving the robot).  ``noise`` and ``gyro`` apply to them as to the sent ones.
    """

    name = "odometry"

    def __init__(
        self,
        noise: OdometryNoise | None = None,
        gyro: Gyro | None = None,
        seed: int = 0,
        as_pose: bool = False,
        wheels: WheelSource | None = None,
    ) -> None:
        self.noise = None if noise is None or noise.ideal else noise
        self.wheels = wheels
        self.gyro = gyro
        self.as_pose = as_pose
        self.translation = SampleNoise(seed, ODOMETRY_TRANSLATION_STREAM)
        self.rotation = SampleNoise(seed, ODOMETRY_ROTATION_STREAM)
        self.gyro_noise = SampleNoise(seed, GYRO_STREAM)
        self.pose: Pose3 = (0.0, 0.0, 0.0)
        self._true_theta = 0.0
        self._first = True

    def reset(self, start: Pose3) -> None:
        """Start the estimate at the pose ``start`` (m, m, rad)."""
        self.pose = start
        self._true_theta = start[2]
        self._first = True
        if self.wheels is not None:
            self.wheels.reset()

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the estimate (m, m, rad) as ``readings.odometry`` (and ``readings.pose`` with
        ``as_pose``): the start pose at the first sample, then the last estimate moved by the arc of
        what was sent (or the ``wheels`` turned) over the period that ended at this sample, with
        the wheels' drift and the gyro's heading where there are."""
        if self._first:
            self._first = False
        else:
            self.pose = self._advance(sample, readings.period)
        self._true_theta = sample.theta
        readings.odometry = self.pose
        if self.as_pose:
            readings.pose = self.pose

    def _advance(self, sample: Sample, period: float) -> Pose3:
        x, y, theta = self.pose
        if self.wheels is not None:
            ds, dtheta = self.wheels()
        else:
            sent = sample.sent
            ds, dtheta = sent.v * period, sent.omega * period
        # The period that ended at sample k was driven after sample k - 1: its draws are k - 1's.
        k = sample.k - 1
        if self.noise is not None:
            z1 = float(self.translation.draws(k, 1)[0])
            z2 = float(self.rotation.draws(k, 1)[0])
            ds, dtheta = self.noise.step(ds, dtheta, z1, z2)
        if self.gyro is not None:
            z = float(self.gyro_noise.draws(k, 1)[0])
            dtheta = self.gyro.turn(sample.theta - self._true_theta, period, z)
        # The arc of travel ds turning dtheta: arc() with v = ds / T and omega = dtheta / T.
        return arc(x, y, theta, ds / period, dtheta / period, period)


class NearestReturnReader:
    """The distance reading from the scan (after :class:`LidarReader`): the distance from the
    robot's centre to the scan's nearest return, less ``robot_radius`` (m; ``+inf`` without a
    return), what the paper's one range sensor reads when the robot has a laser scanner."""

    name = "scan-distance"

    def __init__(self, robot_radius: float = 0.0) -> None:
        self.robot_radius = robot_radius

    def reset(self, start: Pose3) -> None:
        """Nothing to clear."""

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write :func:`nearest_return` of ``readings.scan`` as ``readings.distance``, m.

        Raises
        ------
        RuntimeError
            If no scan has been written before it (the scanner must come first in the run's
            sensors).
        """
        scan = readings.scan
        if scan is None:
            raise RuntimeError("scan-distance reads after the scanner")
        readings.distance = nearest_return(scan, self.robot_radius)


def nearest_return(scan: Scan, robot_radius: float) -> float:
    """The distance (m) from the robot's centre to the nearest return of ``scan``, less
    ``robot_radius``; ``+inf`` without a return."""
    hit = scan.returns()
    if not hit.any():
        return math.inf
    mx, my = scan.offset
    a, r = scan.angles[hit], scan.ranges[hit]
    return float(np.min(np.hypot(mx + r * np.cos(a), my + r * np.sin(a)))) - robot_radius


__all__ = [
    "LidarReader",
    "NearestReturnReader",
    "OdometryReader",
    "WheelSource",
    "due",
    "nearest_return",
]
