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
"""

from __future__ import annotations

from ..loop.sensors import Pose3, Readings, Sample, arc
from .plant import MujocoPlant


class WheelOdometry:
    """The pose integrated from the wheel encoders of ``plant`` (module docstring)."""

    name = "wheel-odometry"

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.pose: Pose3 = (0.0, 0.0, 0.0)
        self._angles = (0.0, 0.0)

    def reset(self, start: Pose3) -> None:
        self.pose = start
        self._angles = self.plant.encoders

    def read(self, sample: Sample, readings: Readings) -> None:
        left, right = self.plant.encoders
        d_left, d_right = left - self._angles[0], right - self._angles[1]
        self._angles = (left, right)
        robot = self.plant.robot
        r, b = robot.wheel_radius, robot.effective_track
        distance = r * 0.5 * (d_left + d_right)
        turn = r * (d_right - d_left) / b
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
        self.start = float(start[2])

    def read(self, sample: Sample, readings: Readings) -> None:
        readings.yaw_rate = self.plant.yaw_rate  # type: ignore[attr-defined]
        readings.imu_heading = self.start + self.plant.gyro_turn  # type: ignore[attr-defined]


__all__ = ["Gyro", "WheelOdometry"]
