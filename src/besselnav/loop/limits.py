"""The robot's limits, one model for every run: the body's and the wheels'.

:class:`MotionLimits` is what every plant applies to a command before it moves the robot, the
sampled engine's and the benchmark's alike:

1. **Body speeds** (when any body limit is finite): ``|v| <= max_speed`` and
   ``|omega| <= max_turn_rate`` by scaling both by one factor, which keeps the curvature
   ``omega / v`` (the path of Bessel's controller is a function of the heading alone, see
   :mod:`besselnav.core.drive`); then the change from the previous command limited to
   ``max_acceleration T`` and ``max_turn_acceleration T``, the change of both scaled by one factor.
2. **Wheels** (with a differential drive): the wheel speeds of the body speeds, both scaled by one
   factor to ``max_wheel_speed`` (the curvature again), then their change limited to
   ``max_wheel_acceleration T`` (:meth:`besselnav.core.drive.DifferentialDrive.deliver`).

A limit that is infinite is not applied: a run without body limits (the sampled engine's) goes
straight to the wheels, and one without a drive (the benchmark's point robot) stops at the body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from .. import _validation as check
from ..core.drive import DifferentialDrive


class Delivery(NamedTuple):
    """What the actuators carry out for one command over one period (a named tuple: one is made
    at every sample).

    ``v, omega``: the body speeds sent (m/s, rad/s), after every limit; ``left, right``: the wheel
    speeds sent (rad/s; 0 without a drive); ``limited``: whether a limit was active.
    """

    v: float
    omega: float
    left: float = 0.0
    right: float = 0.0
    limited: bool = False


def _limit(name: str, value: float) -> float:
    """A limit > 0 (``math.inf`` for none)."""
    number = float(value)
    if not number > 0.0:  # also refuses nan
        raise check.ParameterError(name, f"must be > 0 (inf for none), got {value!r}")
    return number


#: The four body limits, by name.
_BODY = ("max_speed", "max_turn_rate", "max_acceleration", "max_turn_acceleration")


def _any_finite(limits: BodyLimits | MotionLimits) -> bool:
    """Whether any of the four body limits is finite."""
    return not all(math.isinf(getattr(limits, name)) for name in _BODY)


@dataclass(frozen=True, slots=True)
class BodyLimits:
    """The robot body's limits, ``[robot.limits]`` of a scenario file (``inf``: none).

    Parameters
    ----------
    max_speed : float
        Largest forward speed in either direction, m/s.
    max_turn_rate : float
        Largest turn rate in either direction, rad/s.
    max_acceleration : float
        Largest change of the forward speed per second, m/s^2.
    max_turn_acceleration : float
        Largest change of the turn rate per second, rad/s^2.
    """

    max_speed: float = math.inf
    max_turn_rate: float = math.inf
    max_acceleration: float = math.inf
    max_turn_acceleration: float = math.inf

    def __post_init__(self) -> None:
        for name in _BODY:
            object.__setattr__(self, name, _limit(name, getattr(self, name)))

    @property
    def any(self) -> bool:
        """Whether any limit is finite."""
        return _any_finite(self)

    def with_drive(self, drive: DifferentialDrive | None) -> MotionLimits:
        """These limits and ``drive``'s, as a plant applies them."""
        return MotionLimits(
            self.max_speed,
            self.max_turn_rate,
            self.max_acceleration,
            self.max_turn_acceleration,
            drive,
        )

    def to_dict(self) -> dict[str, Any]:
        """The limits set, as ``[robot.limits]`` (an infinite one is left out)."""
        return {n: getattr(self, n) for n in _BODY if math.isfinite(getattr(self, n))}


@dataclass(frozen=True, slots=True)
class MotionLimits:
    """The limits a plant applies to every command (see the module docstring).

    Parameters
    ----------
    max_speed : float
        Largest forward speed in either direction, m/s (``inf``: none).
    max_turn_rate : float
        Largest turn rate in either direction, rad/s.
    max_acceleration : float
        Largest change of the forward speed per second, m/s^2.
    max_turn_acceleration : float
        Largest change of the turn rate per second, rad/s^2.
    drive : DifferentialDrive or None
        The wheels and their limits; None for a robot commanded by its body speeds alone.
    """

    max_speed: float = math.inf
    max_turn_rate: float = math.inf
    max_acceleration: float = math.inf
    max_turn_acceleration: float = math.inf
    drive: DifferentialDrive | None = None

    #: Whether any body limit is finite (else the body stage is skipped); set at construction.
    body_limited: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in _BODY:
            object.__setattr__(self, name, _limit(name, getattr(self, name)))
        object.__setattr__(self, "body_limited", _any_finite(self))

    def body(
        self, command: tuple[float, float], previous: tuple[float, float], period: float
    ) -> tuple[float, float]:
        """The body speeds ``(v, omega)`` (m/s, rad/s) the robot can carry out after
        ``previous`` (the body speeds sent over the last period): the speed limits first, both
        scaled by one factor so that the curvature is kept; then the change from ``previous``
        limited, the change of both scaled by one factor.  ``previous`` lies within the speed
        limits, so the result does too (the box is convex).  A command within every limit is
        returned as it is (``previous + (v - previous)`` need not round back to ``v``).

        Raises ValueError for a non-finite command, which no limit can scale.
        """
        return self._body(command, previous, period)[:2]

    def _body(
        self, command: tuple[float, float], previous: tuple[float, float], period: float
    ) -> tuple[float, float, bool]:
        """:meth:`body` and whether a limit changed the command."""
        v, omega = command
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ValueError(f"the controller commanded a non-finite (v, omega) = ({v}, {omega})")
        scale = max(1.0, abs(v) / self.max_speed, abs(omega) / self.max_turn_rate)
        if scale > 1.0:
            v, omega = v / scale, omega / scale
        dv, domega = v - previous[0], omega - previous[1]
        change = max(
            1.0,
            abs(dv) / (self.max_acceleration * period),
            abs(domega) / (self.max_turn_acceleration * period),
        )
        if change > 1.0:
            return previous[0] + dv / change, previous[1] + domega / change, True
        return v, omega, scale > 1.0

    def deliver(
        self,
        command: tuple[float, float],
        previous: tuple[float, float],
        wheels: tuple[float, float],
        period: float,
    ) -> Delivery:
        """What the robot carries out for ``command`` ``(v, omega)``, after the body speeds
        ``previous`` and the wheel speeds ``wheels`` (rad/s) of the last period."""
        v, omega = command
        limited = False
        if self.body_limited:
            v, omega, limited = self._body(command, previous, period)
        drive = self.drive
        if drive is None:
            return Delivery(v, omega, 0.0, 0.0, limited)
        (left, right), (v, omega), wheel_limited = drive.deliver(v, omega, wheels, period)
        return Delivery(v, omega, left, right, limited or wheel_limited)
