"""Sensors read from the physics: the wheel encoders and their odometry, the gyro and its heading.

Each is a loop sensor (:class:`besselnav.loop.Sensor`) built on the plant it reads
(:class:`.plant.MujocoPlant`), not on the loop's true state:

* :class:`WheelOdometry` reads the encoders (the wheel joints' angles, each side's mean) and
  integrates the arc of eq. (2) of each period's increments, ``ds = r (dl + dr) / 2`` and
  ``dtheta = r (dr - dl) / b`` on the robot's effective track ``b``, from the start pose; it
  writes ``readings.odometry`` (the kinematic loop's :class:`besselnav.loop.OdometryReader`
  integrates what was *sent*, this one what the wheels *turned*: a wheel that slips turns without
  moving the robot, and the odometry drifts as a robot's does);
* :class:`Gyro` reads the IMU's yaw rate (MuJoCo's gyro at the chassis' IMU site, rad/s) into
  ``readings.yaw_rate``, and the heading integrated from it at every physics step (the plant's
  ``gyro_turn``: an IMU integrates at its own rate, not the controller's) into
  ``readings.imu_heading``, from the start heading.

Both are exact readings of the simulated hardware (no noise of their own).

:class:`OdometryPosition` is the position sensor of a scenario (``[sensors.position]``) read from
the wheel odometry instead of the true position (``[robot.plant] position = "odometry"``): the
sampled engine's re-fit (``feedback = "refit"``) then closes the loop on what the robot's own
encoders say, at the sensor's rate and with its noise (its random walk is left out: the
odometry's drift is the physics').
"""

from __future__ import annotations

import numpy as np

from ..core.sensors import PositionSensor
from ..loop.sensors import Pose3, PositionReader, Readings, Sample, arc
from .plant import MujocoPlant


class WheelIncrements:
    """The travel and turn of ``plant``'s wheels since the last call, from its encoders: each
    side's angle increment times the wheel radius, ``ds = r (dl + dr) / 2`` and
    ``dtheta = r (dr - dl) / b`` on the robot's effective track ``b``."""

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self._angles = (0.0, 0.0)

    def reset(self) -> None:
        """Count from the encoders' angles now."""
        self._angles = self.plant.encoders

    def __call__(self) -> tuple[float, float]:
        """``(ds, dtheta)``, m and rad, since the last call (or :meth:`reset`)."""
        left, right = self.plant.encoders
        d_left, d_right = left - self._angles[0], right - self._angles[1]
        self._angles = (left, right)
        robot = self.plant.robot
        r, b = robot.wheel_radius, robot.effective_track
        return r * 0.5 * (d_left + d_right), r * (d_right - d_left) / b


class WheelOdometry:
    """The pose integrated from the wheel encoders of ``plant`` (module docstring)."""

    name = "wheel-odometry"

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.pose: Pose3 = (0.0, 0.0, 0.0)
        self._wheels = WheelIncrements(plant)

    def reset(self, start: Pose3) -> None:
        """Start the estimate at ``start`` (m, m, rad) and the encoders' count from their angles
        now."""
        self.pose = start
        self._wheels.reset()

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.odometry`` (m, m, rad): the estimate moved along the arc of the
        encoders' increments since the last reading (the model's wheel radius and effective
        track)."""
        distance, turn = self._wheels()
        x, y, theta = self.pose
        # The arc of the period's increments: speeds distance / T and turn / T over T.
        self.pose = arc(x, y, theta, distance, turn, 1.0)
        readings.odometry = self.pose


class Gyro:
    """The IMU's yaw rate and the heading integrated from it, read from ``plant``."""

    name = "gyro"

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.start = 0.0

    def reset(self, start: Pose3) -> None:
        """The integrated heading starts at the heading of ``start``, rad."""
        self.start = float(start[2])

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.yaw_rate`` (rad/s, the IMU's at the sample) and
        ``readings.imu_heading`` (rad, the start heading plus the yaw rate integrated at every
        physics step)."""
        readings.yaw_rate = self.plant.yaw_rate  # type: ignore[attr-defined]
        readings.imu_heading = self.start + self.plant.gyro_turn  # type: ignore[attr-defined]


class OdometryPosition(PositionReader):
    """The position fixes of ``sensor`` taken from the wheel odometry of ``plant``.

    Parameters
    ----------
    plant : MujocoPlant
    sensor : PositionSensor
        Its rate and noise (its drift is not added: the odometry drifts by itself).
    seed : int
    rate : float
        Control rate, Hz.
    """

    def __init__(
        self, plant: MujocoPlant, sensor: PositionSensor, seed: int = 0, rate: float = 1.0
    ) -> None:
        super().__init__(PositionSensor(noise=sensor.noise, rate=sensor.rate), seed, rate)
        self.wheels = WheelOdometry(plant)

    def reset(self, start: Pose3) -> None:
        """:meth:`PositionReader.reset`, and the wheel odometry started at ``start``."""
        super().reset(start)
        self.wheels.reset(start)

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.position`` (m, m) at the samples the rate gives: the wheel odometry's
        position with the sensor's noise (no added walk).  The odometry's own estimate is kept
        apart: ``readings.odometry`` is not written."""
        own = Readings(readings.k, readings.t, readings.period, readings.applied)
        self.wheels.read(sample, own)
        assert own.odometry is not None
        x, y, _ = own.odometry
        k = sample.k
        if bool(self.due(np.array([k]))[0]):
            mx, my = self.fixes(k, np.array([x]), np.array([y]), self.walks(k, 0))
            readings.position = (float(mx[0]), float(my[0]))


__all__ = ["Gyro", "OdometryPosition", "WheelIncrements", "WheelOdometry"]
