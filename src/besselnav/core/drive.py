"""The robot as hardware runs it: the unicycle under held inputs, and its differential drive.

Two pieces, both pure and vectorised:

* :func:`unicycle_arc`, the exact solution of the unicycle of eq. (2) when ``(u1, u2) = (v, omega)``
  is held constant over an interval (zero-order hold): an arc of a circle, or a line when
  ``omega = 0``.  No ODE solver is involved.
* :class:`DifferentialDrive`, the wheels that realise ``(v, omega)``: wheel diameter, track width,
  a maximum wheel speed and an optional wheel acceleration limit, the conversion
  ``(v, omega) <-> (omega_left, omega_right)`` and a saturation that keeps the path's curvature.

Why saturating both wheels by the same factor keeps the path: the unicycle's path as a function of
its heading obeys ``dX/dtheta = (u1 / u2) [cos theta, sin theta]`` (eq. 2), so scaling ``u1`` and
``u2`` together changes only how fast the path is travelled, not where it goes.  Clipping each wheel
separately would change ``u1 / u2``, the curvature, and send the robot elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from .basis import FloatArray


def sinc(z: ArrayLike) -> FloatArray:
    """``sin(z) / z`` with the value 1 at ``z = 0``, elementwise.

    ``sin`` is computed to full relative precision even for tiny ``z``, so the quotient is accurate
    for every ``z``: the limit ``omega -> 0`` of an arc needs no special series.
    """
    zz = np.asarray(z, dtype=np.float64)
    out = np.ones_like(zz)
    np.divide(np.sin(zz), zz, out=out, where=zz != 0.0)
    return out


def unicycle_arc(
    x: ArrayLike,
    y: ArrayLike,
    theta: ArrayLike,
    v: ArrayLike,
    omega: ArrayLike,
    duration: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact solution of eq. (2) over ``duration`` with ``(u1, u2) = (v, omega)`` held constant.

    With ``theta(s) = theta + omega s`` the position moves along the chord of the arc::

        theta' = theta + omega tau,         m = theta + omega tau / 2  (the mean heading)
        X'     = X + v tau sinc(omega tau / 2) [cos m, sin m]

    which is ``(v / omega) [sin theta' - sin theta, cos theta - cos theta']`` rewritten without its
    cancellation as ``omega -> 0`` (the line ``X + v tau [cos theta, sin theta]`` is the limit).

    Parameters
    ----------
    x, y : array_like
        Start position, m.
    theta : array_like
        Start heading, rad (not wrapped).
    v : array_like
        Forward speed ``u1``, m/s.
    omega : array_like
        Turn rate ``u2``, rad/s.
    duration : array_like
        Time the inputs are held, s.  All arguments broadcast together.

    Returns
    -------
    x, y, theta : ndarray
        The state after ``duration``, in the broadcast shape.
    """
    tau = np.asarray(duration, dtype=np.float64)
    turn = np.asarray(omega, dtype=np.float64) * tau
    half = 0.5 * turn
    chord = np.asarray(v, dtype=np.float64) * tau * sinc(half)
    start = np.asarray(theta, dtype=np.float64)
    middle = start + half
    return (
        np.asarray(np.asarray(x, dtype=np.float64) + chord * np.cos(middle)),
        np.asarray(np.asarray(y, dtype=np.float64) + chord * np.sin(middle)),
        np.asarray(start + turn),
    )


def _limit(name: str, value: float) -> float:
    """A positive limit; ``math.inf`` means none."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise check.ParameterError(name, f"must be a number > 0, got {value!r}") from None
    if not number > 0.0:  # also rejects NaN
        raise check.ParameterError(name, f"must be > 0, got {number}")
    return number


@dataclass(frozen=True, slots=True)
class DifferentialDrive:
    """Two driven wheels on a common axle.

    Parameters
    ----------
    wheel_diameter : float
        m, > 0.
    track_width : float
        Distance between the two wheels' contact points, m, > 0.
    max_wheel_speed : float
        Largest wheel speed in either direction, rad/s, > 0; ``math.inf`` for none.
    max_wheel_acceleration : float
        Largest change of a wheel's speed per second, rad/s^2, > 0; ``math.inf`` (the default) for
        none.  Applied by the sampled engine as a limit on the change between two samples.
    """

    wheel_diameter: float
    track_width: float
    max_wheel_speed: float = math.inf
    max_wheel_acceleration: float = math.inf

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "wheel_diameter", check.positive("wheel_diameter", self.wheel_diameter)
        )
        object.__setattr__(self, "track_width", check.positive("track_width", self.track_width))
        object.__setattr__(self, "max_wheel_speed", _limit("max_wheel_speed", self.max_wheel_speed))
        object.__setattr__(
            self,
            "max_wheel_acceleration",
            _limit("max_wheel_acceleration", self.max_wheel_acceleration),
        )

    @property
    def wheel_radius(self) -> float:
        """m."""
        return 0.5 * self.wheel_diameter

    def wheel_speeds(self, v: ArrayLike, omega: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(omega_left, omega_right)``, rad/s, for forward speed ``v`` (m/s) and turn rate
        ``omega`` (rad/s)::

            omega_left  = (v - omega b / 2) / r,     omega_right = (v + omega b / 2) / r

        with ``r`` the wheel radius and ``b`` the track width (a positive ``omega`` turns left,
        counter-clockwise, as in eq. 2).
        """
        vv = np.asarray(v, dtype=np.float64)
        spin = np.asarray(omega, dtype=np.float64) * (0.5 * self.track_width)
        r = self.wheel_radius
        return (vv - spin) / r, (vv + spin) / r

    def body_speeds(self, left: ArrayLike, right: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(v, omega)`` (m/s, rad/s) from wheel speeds (rad/s), inverting :meth:`wheel_speeds`:
        ``v = r (omega_l + omega_r) / 2``, ``omega = r (omega_r - omega_l) / b``.
        """
        wl = np.asarray(left, dtype=np.float64)
        wr = np.asarray(right, dtype=np.float64)
        r = self.wheel_radius
        return r * 0.5 * (wl + wr), r * (wr - wl) / self.track_width

    def deliver(
        self,
        v: float,
        omega: float,
        previous: tuple[float, float],
        duration: float,
    ) -> tuple[tuple[float, float], tuple[float, float], bool]:
        """What the wheels deliver for the command ``(v, omega)`` (m/s, rad/s), in plain floats.

        The wheel speeds of :meth:`wheel_speeds`, both scaled by the one factor
        ``max_wheel_speed / max(|omega_left|, |omega_right|)`` when the faster exceeds the limit
        (which keeps the curvature, see the module docstring), then limited in their change from
        ``previous`` (the wheel speeds one sample earlier, rad/s) over ``duration`` (s) by
        :meth:`limit_change`.  The sampled engine applies its drive through this method alone.

        Returns
        -------
        (left, right), (v, omega), limited
            The wheel speeds (rad/s), the body speeds they give (m/s, rad/s, by
            :meth:`body_speeds`), and whether a limit was active.
        """
        radius, half_track = self.wheel_radius, 0.5 * self.track_width
        left, right = (v - omega * half_track) / radius, (v + omega * half_track) / radius
        fastest = max(abs(left), abs(right))
        saturated = fastest > self.max_wheel_speed
        if saturated:
            scale = self.max_wheel_speed / fastest
            left, right = left * scale, right * scale
        (left, right), accelerating = self.limit_change(previous, (left, right), duration)
        body = (radius * 0.5 * (left + right), radius * (right - left) / self.track_width)
        return (left, right), body, saturated or accelerating

    def limit_change(
        self,
        previous: tuple[float, float],
        target: tuple[float, float],
        duration: float,
    ) -> tuple[tuple[float, float], bool]:
        """Wheel speeds one sample after ``previous``, moving towards ``target`` (rad/s).

        Neither wheel may change by more than ``max_wheel_acceleration * duration``: when the
        request asks for more, the change of both wheels is scaled by the same factor, so the wheel
        speeds move along the straight line from ``previous`` to ``target`` in the wheel plane.
        Both ends lie within ``max_wheel_speed`` (a box, hence convex), so the result does too.

        Returns
        -------
        (left, right), limited
            The wheel speeds, and whether the limit was active.
        """
        step = self.max_wheel_acceleration * duration
        dl, dr = target[0] - previous[0], target[1] - previous[1]
        largest = max(abs(dl), abs(dr))
        if largest <= step:
            return target, False
        fraction = step / largest
        return (previous[0] + fraction * dl, previous[1] + fraction * dr), True

    def to_dict(self) -> dict[str, Any]:
        """The drive as a scenario file's ``[robot.drive]`` (a limit not set is left out)."""
        data: dict[str, Any] = {
            "wheel_diameter": self.wheel_diameter,
            "track_width": self.track_width,
        }
        if math.isfinite(self.max_wheel_speed):
            data["max_wheel_speed"] = self.max_wheel_speed
        if math.isfinite(self.max_wheel_acceleration):
            data["max_wheel_acceleration"] = self.max_wheel_acceleration
        return data
