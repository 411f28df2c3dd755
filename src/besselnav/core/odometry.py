"""How a robot knows where it is without a map: wheel odometry that drifts, and a gyro.

Wheel odometry integrates the speeds the wheels were driven at; its error grows with the distance
driven and the angle turned, never shrinks, and the heading's error bends every later metre.  The
model here, per control period of travel ``ds = v T`` and turn ``dtheta = omega T`` (the speeds
sent to the wheels, after their limits), is a random walk in the distance driven, so that it does
not depend on the control rate::

    ds'     = (1 + scale) ds + translation sqrt(|ds|) z1
    dtheta' = dtheta + sqrt(rotation^2 |ds| + turn^2 |dtheta|) z2

(``z1, z2`` standard normal), integrated on the exact arc of eq. (2).  It is the continuous-time
form of the odometry motion model of Thrun, Burgard and Fox's *Probabilistic Robotics* (table
5.6, the model ROS's AMCL calls ``diff``), whose variances grow with the square of the step and
so would vanish as the rate grows.

The gyro (:class:`Gyro`) measures the true turn, slip included, with a bias and an angle random
walk; a robot with one takes its heading increments from it rather than from the wheels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .. import _validation as check

#: Streams of :class:`besselnav.core.sensors.SampleNoise` (the disturbances use 8 to 13).
ODOMETRY_TRANSLATION_STREAM, ODOMETRY_ROTATION_STREAM, GYRO_STREAM = 40, 41, 42


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """The wheel odometry's errors.

    The defaults give a calibrated differential-drive robot's odometry: after a 10 m run the
    distance is off by about 3 cm (1 sigma, ``0.01 sqrt(10)``) and the heading by about 0.03 rad
    (``0.01 sqrt(10)``), which bends the position by about ``0.01 * 10^1.5 / sqrt(3) = 0.18`` m
    sideways: about 2 % of the distance, the order Borenstein and Feng's UMBmark measured on
    calibrated robots (1 to 2 %; several times more before calibration).

    Parameters
    ----------
    translation : float
        Standard deviation of the distance's error after 1 m driven, m per square root of m,
        ``>= 0``.
    rotation : float
        Of the heading's error after 1 m driven, rad per square root of m, ``>= 0``.
    turn : float
        Of the heading's error after 1 rad turned, rad per square root of rad, ``>= 0``.
    scale : float
        Systematic error of the distance (a wheel radius off by this fraction), ``> -1``.
    """

    translation: float = 0.01
    rotation: float = 0.01
    turn: float = 0.02
    scale: float = 0.0

    def __post_init__(self) -> None:
        for name in ("translation", "rotation", "turn"):
            value = check.non_negative(f"odometry.{name}", getattr(self, name))
            object.__setattr__(self, name, value)
        scale = check.finite("odometry.scale", self.scale)
        if not scale > -1.0:
            raise check.ParameterError("odometry.scale", f"must be > -1, got {scale}")
        object.__setattr__(self, "scale", scale)

    @property
    def ideal(self) -> bool:
        """Whether the odometry is exact (every error zero)."""
        return not (self.translation or self.rotation or self.turn or self.scale)

    def step(self, ds: float, dtheta: float, z1: float, z2: float) -> tuple[float, float]:
        """The measured travel (m) and turn (rad) of one period for the driven ``ds`` and
        ``dtheta``, with standard normal draws ``z1`` and ``z2``."""
        travelled = abs(ds)
        measured_ds = (1.0 + self.scale) * ds + self.translation * math.sqrt(travelled) * z1
        spread = math.sqrt(self.rotation**2 * travelled + self.turn**2 * abs(dtheta))
        return measured_ds, dtheta + spread * z2

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[sensors.odometry]`` table."""
        return {
            "translation": self.translation,
            "rotation": self.rotation,
            "turn": self.turn,
            "scale": self.scale,
        }


@dataclass(frozen=True, slots=True)
class Gyro:
    """A yaw-rate gyro, integrated to a heading: each period's measured turn is the true turn
    (slip included) plus ``bias T + noise sqrt(T) z``.

    The defaults are a consumer MEMS IMU's after its start-up calibration: an angle random walk
    of 2.4e-4 rad per square root of second (a noise density of 0.014 deg/s/sqrt(Hz), as
    Bosch's BMI088 states) and a residual bias of 1e-4 rad/s (20 deg an hour).

    Parameters
    ----------
    noise : float
        Angle random walk, rad per square root of second, ``>= 0``.
    bias : float
        Rate bias, rad/s.
    """

    noise: float = 2.4e-4
    bias: float = 1e-4

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", check.non_negative("gyro.noise", self.noise))
        object.__setattr__(self, "bias", check.finite("gyro.bias", self.bias))

    def turn(self, true_turn: float, period: float, z: float) -> float:
        """The measured turn (rad) over a period of ``period`` s in which the robot turned
        ``true_turn`` rad, with the standard normal draw ``z``."""
        return true_turn + self.bias * period + self.noise * math.sqrt(period) * z

    def to_dict(self) -> dict[str, Any]:
        """Its ``noise`` (rad per square root of second) and ``bias`` (rad/s) as a plain dict."""
        return {"noise": self.noise, "bias": self.bias}


__all__ = [
    "GYRO_STREAM",
    "ODOMETRY_ROTATION_STREAM",
    "ODOMETRY_TRANSLATION_STREAM",
    "Gyro",
    "OdometryNoise",
]
