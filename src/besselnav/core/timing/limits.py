"""The limits a timing respects: speeds, accelerations and, optionally, a differential drive's."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from ..._validation import ParameterError


class Drive(Protocol):
    """What the timing reads of a differential drive
    (:class:`besselnav.core.drive.DifferentialDrive` carries it): wheel radius and track width in
    m, wheel limits in rad/s and rad/s^2 (``math.inf`` for none)."""

    @property
    def wheel_radius(self) -> float:
        """The wheel radius, m."""

    @property
    def track_width(self) -> float:
        """The distance between the wheels, m."""

    @property
    def max_wheel_speed(self) -> float:
        """The limit of each wheel's speed, rad/s (``math.inf`` for none)."""

    @property
    def max_wheel_acceleration(self) -> float:
        """The limit of each wheel's acceleration, rad/s^2 (``math.inf`` for none)."""


def _limit(name: str, value: float | None) -> float:
    """A limit > 0 as a float; None and ``math.inf`` mean none."""
    if value is None:
        return math.inf
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            name, f"must be a number > 0 (or None for none), got {value!r}"
        ) from None
    if not number > 0.0:  # also rejects NaN
        raise ParameterError(name, f"must be > 0 (or None for none), got {number}")
    return number


@dataclass(frozen=True, slots=True, init=False)
class TimingLimits:
    """The robot's limits, each ``> 0``; None or ``math.inf`` for none.

    Parameters
    ----------
    max_speed : float or None
        ``|u1|``, m/s.
    max_turn_rate : float or None
        ``|u2|``, rad/s.
    max_acceleration : float or None
        ``|du1/dt|``, m/s^2.
    max_turn_acceleration : float or None
        ``|du2/dt|``, rad/s^2.
    drive : Drive or None
        A differential drive whose wheel speed (rad/s) and wheel acceleration (rad/s^2) limits
        apply too, e.g. :class:`besselnav.core.drive.DifferentialDrive`.

    At least one of ``max_speed``, ``max_turn_rate`` and the drive's ``max_wheel_speed`` must be
    finite: the time-optimal timing drives as fast as the limits allow, and with none of them the
    heading would turn infinitely fast.
    """

    max_speed: float
    max_turn_rate: float
    max_acceleration: float
    max_turn_acceleration: float
    drive: Drive | None

    def __init__(
        self,
        max_speed: float | None = None,
        max_turn_rate: float | None = None,
        max_acceleration: float | None = None,
        max_turn_acceleration: float | None = None,
        drive: Drive | None = None,
    ) -> None:
        object.__setattr__(self, "max_speed", _limit("max_speed", max_speed))
        object.__setattr__(self, "max_turn_rate", _limit("max_turn_rate", max_turn_rate))
        object.__setattr__(self, "max_acceleration", _limit("max_acceleration", max_acceleration))
        object.__setattr__(
            self, "max_turn_acceleration", _limit("max_turn_acceleration", max_turn_acceleration)
        )
        if drive is not None:
            for name in ("wheel_radius", "track_width"):
                value = getattr(drive, name, None)
                if not isinstance(value, float | int) or not 0.0 < value < math.inf:
                    raise ParameterError(f"drive.{name}", f"must be a number > 0, got {value!r}")
            for name in ("max_wheel_speed", "max_wheel_acceleration"):
                _limit(f"drive.{name}", getattr(drive, name, None))
        object.__setattr__(self, "drive", drive)
        wheel_speed = math.inf if drive is None else float(drive.max_wheel_speed)
        if not math.isfinite(min(self.max_speed, self.max_turn_rate, wheel_speed)):
            raise ParameterError(
                "max_speed",
                "the time-optimal timing needs a speed or turn-rate limit: max_speed, "
                "max_turn_rate or the drive's max_wheel_speed must be finite",
            )

    def wheel_limits(self) -> tuple[float, float, float, float] | None:
        """``(radius m, track m, max wheel speed rad/s, max wheel acceleration rad/s^2)``, or None
        without a drive."""
        if self.drive is None:
            return None
        drive = self.drive
        return (
            float(drive.wheel_radius),
            float(drive.track_width),
            float(drive.max_wheel_speed),
            float(drive.max_wheel_acceleration),
        )
