"""What pushes the robot off the controller's path: wheel slip, kicks and a drift velocity.

Bessel's controller as the paper states it measures only the heading (``u1 = H(theta) C``,
``u2 = a theta``, eq. 3), so whatever moves the robot without turning it is carried to the end:
these are the disturbances the sampled engine applies (scenario section ``[disturbances]``,
``docs/scenarios.md``), and what the feedback re-fit (:mod:`besselnav.core.feedback`) corrects.

* :class:`Slip`: each wheel's delivered speed is multiplied by ``1 + e``, ``e = bias + noise
  N(0, 1)`` drawn per wheel and per sample.  The motor still turns at the commanded speed (the
  drive's acceleration limit acts on that); only the ground moves differently.  A common bias
  alone scales ``u1`` and ``u2`` together: the path is travelled faster, not elsewhere (the
  argument of :mod:`besselnav.core.drive`).
* :class:`Kick`: an impulse ``(dx, dy, dtheta)`` (world frame) applied at the first sample at or
  after time ``t``, before the sensors read; :class:`RandomKicks` are kicks at a Poisson rate whose
  components are Gaussian.
* ``drift``: a constant velocity (a slope, a current), world frame, added to the robot's motion.

Randomness: every draw comes from :class:`besselnav.core.sensors.SampleNoise`, one stream per
quantity, so sample ``k``'s disturbance depends only on the seed and ``k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .. import _validation as check

#: SampleNoise streams of the disturbances (the sensors use 0 to 6).
SLIP_LEFT_STREAM, SLIP_RIGHT_STREAM = 8, 9
KICK_EVENT_STREAM, KICK_X_STREAM, KICK_Y_STREAM, KICK_THETA_STREAM = 10, 11, 12, 13


@dataclass(frozen=True, slots=True)
class Slip:
    """Wheel slip: each wheel's delivered speed times ``1 + bias + noise N(0, 1)``.

    Parameters
    ----------
    noise : float
        Standard deviation of ``e``, per sample and wheel, ``>= 0`` (0.05: 5 % slip noise).
    bias : float
        Mean of ``e``, ``> -1`` (a wheel that turns backwards over the ground is not slip).
    """

    noise: float = 0.0
    bias: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", check.non_negative("disturbances.slip.noise", self.noise))
        bias = check.finite("disturbances.slip.bias", self.bias)
        if not bias > -1.0:
            raise check.ParameterError("disturbances.slip.bias", f"must be > -1, got {bias}")
        object.__setattr__(self, "bias", bias)

    @property
    def active(self) -> bool:
        """Whether any slip is applied (a non-zero noise or bias)."""
        return self.noise != 0.0 or self.bias != 0.0

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[disturbances.slip]`` table."""
        return {"noise": self.noise, "bias": self.bias}


@dataclass(frozen=True, slots=True)
class Kick:
    """An impulse at time ``t`` (s, ``>= 0``): position ``(dx, dy)`` (m, world frame) and heading
    ``dtheta`` (rad)."""

    t: float
    dx: float = 0.0
    dy: float = 0.0
    dtheta: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check.non_negative("kick.t", self.t))
        for name in ("dx", "dy", "dtheta"):
            object.__setattr__(self, name, check.finite(f"kick.{name}", getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        """One ``[[disturbances.kicks]]`` entry of a scenario file: ``t, dx, dy, dtheta`` (s, m,
        m, rad)."""
        return {"t": self.t, "dx": self.dx, "dy": self.dy, "dtheta": self.dtheta}


@dataclass(frozen=True, slots=True)
class RandomKicks:
    """Kicks at a Poisson ``rate`` (1/s); each has Gaussian components of standard deviations
    ``position`` (m, each of x and y) and ``heading`` (rad).

    A sample of period ``T`` has a kick with probability ``1 - exp(-rate T)`` (at most one kick
    per sample: the Poisson process seen by a sampled controller).
    """

    rate: float = 0.0
    position: float = 0.0
    heading: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "rate", check.non_negative("disturbances.random_kicks.rate", self.rate)
        )
        for name in ("position", "heading"):
            value = check.non_negative(f"disturbances.random_kicks.{name}", getattr(self, name))
            object.__setattr__(self, name, value)

    @property
    def active(self) -> bool:
        """Whether any kick can come: a positive rate and a positive position or heading spread."""
        return self.rate > 0.0 and (self.position > 0.0 or self.heading > 0.0)

    def probability(self, period: float) -> float:
        """The chance of a kick within one sample period ``period`` (s)."""
        return -math.expm1(-self.rate * period)

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[disturbances.random_kicks]`` table."""
        return {"rate": self.rate, "position": self.position, "heading": self.heading}


@dataclass(frozen=True, slots=True, init=False)
class Disturbances:
    """Everything the sampled engine applies to the robot besides its commands; none by default.

    Parameters
    ----------
    slip : Slip
    kicks : tuple of Kick
        Sorted by time here.
    random_kicks : RandomKicks
    drift : (float, float)
        Constant velocity, m/s, world frame.
    """

    slip: Slip
    kicks: tuple[Kick, ...]
    random_kicks: RandomKicks
    drift: tuple[float, float]

    def __init__(
        self,
        slip: Slip | None = None,
        kicks: tuple[Kick, ...] | list[Kick] = (),
        random_kicks: RandomKicks | None = None,
        drift: tuple[float, float] | list[float] = (0.0, 0.0),
    ) -> None:
        object.__setattr__(self, "slip", slip if slip is not None else Slip())
        object.__setattr__(self, "kicks", tuple(sorted(kicks, key=lambda kick: kick.t)))
        object.__setattr__(
            self, "random_kicks", random_kicks if random_kicks is not None else RandomKicks()
        )
        object.__setattr__(self, "drift", check.finite_pair("disturbances.drift", list(drift)))

    @property
    def active(self) -> bool:
        """True when anything is applied at all."""
        return (
            self.slip.active
            or bool(self.kicks)
            or self.random_kicks.active
            or self.drift != (0.0, 0.0)
        )

    def to_dict(self) -> dict[str, Any]:
        """The layout of a scenario file's ``[disturbances]`` section."""
        return {
            "drift": list(self.drift),
            "slip": self.slip.to_dict(),
            "kicks": [kick.to_dict() for kick in self.kicks],
            "random_kicks": self.random_kicks.to_dict(),
        }
