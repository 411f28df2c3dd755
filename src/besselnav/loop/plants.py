"""The robot's motion between samples: the plant a run moves.

A :class:`Plant` owns the robot's true state.  At every sample the loop asks it, in this order,
to apply what acts before the sensors read (:meth:`Plant.disturb`: kicks), then to carry out the
controller's command over one period (:meth:`Plant.actuate`: the limits, then any slip), and to
move (:meth:`Plant.move`).  The first plant is :class:`KinematicPlant`: the unicycle of eq. (2)
moved exactly on the arc of its held inputs (:func:`besselnav.core.drive.unicycle_arc`, zero-order
hold: no ODE solver), under the one limits model (:class:`.limits.MotionLimits`), with the
disturbances of :mod:`besselnav.core.disturbances` (:class:`Disturbed`).  A physics engine is
another plant with the same three methods, registered in :data:`PLANTS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import numpy as np

from ..core.disturbances import (
    KICK_EVENT_STREAM,
    KICK_THETA_STREAM,
    KICK_X_STREAM,
    KICK_Y_STREAM,
    SLIP_LEFT_STREAM,
    SLIP_RIGHT_STREAM,
    Disturbances,
)
from ..core.sensors import SampleNoise
from .limits import Delivery, MotionLimits
from .sensors import Pose3, arc

#: At most this many kicks are listed in a summary (the count is always complete).
LISTED = 1000


class Actuation(NamedTuple):
    """One period's motion: what the actuators were sent (:class:`.limits.Delivery`) and the
    body speeds over the ground ``v, omega`` (m/s, rad/s; the sent ones unless the wheels slip)."""

    sent: Delivery
    v: float
    omega: float


class Plant(Protocol):
    """The robot's motion between samples (see the module docstring).

    Attributes ``x, y, theta`` are the true pose (m, m, rad; the heading is not wrapped);
    ``held`` the body speeds over the ground of the last period and ``sent`` what was sent to the
    actuators over it (the robot starts at rest).  A plant that detects its own contacts with
    the obstacles has ``reports_contact = True`` and ``contact`` (None until the first): the
    loop's collision is then its contact (:mod:`.run`).
    """

    x: float
    y: float
    theta: float
    held: tuple[float, float]
    sent: Delivery

    def reset(self, pose: Pose3) -> None:
        """Place the robot at ``pose``, at rest."""
        ...

    def disturb(self, k: int, t: float) -> bool:
        """Apply what moves the robot at sample ``k`` before the sensors read; whether anything
        did."""
        ...

    def actuate(self, k: int, command: tuple[float, float], period: float) -> Actuation:
        """Carry out the command ``(v, omega)`` over one period from sample ``k``."""
        ...

    def move(self, actuation: Actuation, period: float) -> None:
        """Move the robot over the period as ``actuation`` says."""
        ...


class Disturbed:
    """Slip, kicks and a drift (:class:`besselnav.core.disturbances.Disturbances`) as a plant
    applies them, in the frame the run is computed in.

    Parameters
    ----------
    disturbances : Disturbances
        World frame.
    seed : int
        Seed of the random draws (each quantity its own stream).
    period : float
        Control period, s.
    rate : float
        Control rate, Hz (a scheduled kick is applied at the first sample at or after its time).
    frame : float
        The heading of the run's frame in the world, rad (the sampled engine runs in the goal's
        frame): kicks and the drift are turned into it, and the kicks back for the summary.
    """

    def __init__(
        self, disturbances: Disturbances, seed: int, period: float, rate: float, frame: float = 0.0
    ) -> None:
        c, s = math.cos(frame), math.sin(frame)
        self._world = (c, s)

        def local(dx: float, dy: float) -> tuple[float, float]:
            return c * dx + s * dy, -s * dx + c * dy

        self.slip = disturbances.slip
        self.slipping = self.slip.active
        self.slip_left = SampleNoise(seed, SLIP_LEFT_STREAM)
        self.slip_right = SampleNoise(seed, SLIP_RIGHT_STREAM)
        self.drift_step = tuple(v * period for v in local(*disturbances.drift))
        self.drifting = disturbances.drift != (0.0, 0.0)
        # Scheduled kicks at the first sample at or after their time (rounding t * rate down by
        # a hair, so a kick "at 10 s" at 50 Hz is taken at sample 500, not 501).
        self.scheduled: dict[int, list[tuple[float, float, float]]] = {}
        for kick in disturbances.kicks:
            index = max(0, math.ceil(kick.t * rate - 1e-9))
            self.scheduled.setdefault(index, []).append((*local(kick.dx, kick.dy), kick.dtheta))
        self._kick_samples = np.array(sorted(self.scheduled), dtype=np.int64)
        random = disturbances.random_kicks
        self.random_kicks = random
        self.kick_probability = random.probability(period) if random.active else 0.0
        self.kick_event = SampleNoise(seed, KICK_EVENT_STREAM, uniform=True)
        self.kick_x = SampleNoise(seed, KICK_X_STREAM)
        self.kick_y = SampleNoise(seed, KICK_Y_STREAM)
        self.kick_theta = SampleNoise(seed, KICK_THETA_STREAM)
        self.reset()

    def reset(self) -> None:
        """Clear what was applied (a new run)."""
        self.kicks_applied: list[dict[str, float]] = []
        self.slip_sum = 0.0
        self.slip_squares = 0.0
        self.slip_count = 0

    # -- kicks ----------------------------------------------------------------------------------

    def _random_kicks(self, start: int, count: int) -> np.ndarray[Any, np.dtype[np.intp]]:
        """Indices (from ``start``) of the samples among ``count`` that have a random kick."""
        if not self.kick_probability or count <= 0:
            return np.empty(0, dtype=np.intp)
        return np.flatnonzero(self.kick_event.draws(start, count) < self.kick_probability)

    def first_kick(self, start: int, count: int) -> int:
        """The offset from ``start`` of the first kicked sample among ``count``, or ``count``."""
        first = count
        samples = self._kick_samples
        if samples.size:
            at = int(np.searchsorted(samples, start))
            if at < samples.size and samples[at] < start + count:
                first = int(samples[at] - start)
        random = self._random_kicks(start, min(count, first))
        if random.size:
            first = int(random[0])
        return first

    def kick(self, k: int, t: float) -> tuple[float, float, float]:
        """The kick ``(dx, dy, dtheta)`` (the run's frame) applied at sample ``k``, zero if none."""
        dx = dy = dtheta = 0.0
        for kdx, kdy, kdt in self.scheduled.get(k, ()):
            dx, dy, dtheta = dx + kdx, dy + kdy, dtheta + kdt
        if self._random_kicks(k, 1).size:
            random = self.random_kicks
            dx += random.position * float(self.kick_x.draws(k, 1)[0])
            dy += random.position * float(self.kick_y.draws(k, 1)[0])
            dtheta += random.heading * float(self.kick_theta.draws(k, 1)[0])
        if dx or dy or dtheta:
            c, s = self._world
            self.kicks_applied.append(
                {"t": t, "dx": c * dx - s * dy, "dy": s * dx + c * dy, "dtheta": dtheta}
            )
        return dx, dy, dtheta

    # -- slip -----------------------------------------------------------------------------------

    def slipped(self, k: int, left: float, right: float) -> tuple[float, float]:
        """The wheel speeds over the ground at sample ``k``, rad/s."""
        slip = self.slip
        e_left = slip.bias + slip.noise * float(self.slip_left.draws(k, 1)[0])
        e_right = slip.bias + slip.noise * float(self.slip_right.draws(k, 1)[0])
        self.slip_sum += e_left + e_right
        self.slip_squares += e_left * e_left + e_right * e_right
        self.slip_count += 2
        return left * (1.0 + e_left), right * (1.0 + e_right)

    def summary(self, steps: int) -> dict[str, Any]:
        """What was applied, world frame: the first :data:`LISTED` kicks and their count, the
        slip's sample mean and standard deviation, the drift's displacement over ``steps``."""
        slip: dict[str, Any] = {"samples": self.slip_count // 2}
        if self.slip_count:
            mean = self.slip_sum / self.slip_count
            slip["mean"] = mean
            slip["std"] = math.sqrt(max(0.0, self.slip_squares / self.slip_count - mean * mean))
        c, s = self._world
        dx, dy = (steps * v for v in self.drift_step)
        return {
            "kick_count": len(self.kicks_applied),
            "kicks": self.kicks_applied[:LISTED],
            "slip": slip,
            "drift_displacement": [c * dx - s * dy, s * dx + c * dy],
        }


class KinematicPlant:
    """The unicycle of eq. (2) moved exactly on the arc of its held inputs, under ``limits``,
    with ``disturbances`` (None: none).

    Parameters
    ----------
    limits : MotionLimits
        Applied to every command (:meth:`.limits.MotionLimits.deliver`).
    disturbances : Disturbed or None
        Kicks before the sensors read, slip of each wheel's speed over the ground (needs a
        drive), a drift added to every arc.
    """

    name = "kinematic"

    def __init__(self, limits: MotionLimits, disturbances: Disturbed | None = None) -> None:
        self.limits = limits
        self.disturbances = disturbances
        self.reset((0.0, 0.0, 0.0))

    def reset(self, pose: Pose3) -> None:
        """Place the robot at ``pose`` (m, m, rad), at rest, and clear what the disturbances
        applied."""
        self.x, self.y, self.theta = pose
        self.held: tuple[float, float] = (0.0, 0.0)
        self.sent = Delivery(0.0, 0.0)
        if self.disturbances is not None:
            self.disturbances.reset()

    def disturb(self, k: int, t: float) -> bool:
        """Add the kick due at sample ``k`` (time ``t``, s) to the pose; whether there was one."""
        disturbances = self.disturbances
        if disturbances is None:
            return False
        dx, dy, dtheta = disturbances.kick(k, t)
        if dx or dy or dtheta:
            self.x, self.y, self.theta = self.x + dx, self.y + dy, self.theta + dtheta
            return True
        return False

    def actuate(self, k: int, command: tuple[float, float], period: float) -> Actuation:
        """What the limits deliver of ``command`` ``(v, omega)`` (m/s, rad/s) from the last period's
        sent speeds over ``period`` (s), and the body speeds over the ground: the delivered ones, or
        with slip and a drive the speeds of the slipping wheels."""
        sent = self.limits.deliver(
            command, (self.sent.v, self.sent.omega), (self.sent.left, self.sent.right), period
        )
        disturbances = self.disturbances
        drive = self.limits.drive
        if disturbances is not None and disturbances.slipping and drive is not None:
            # The motor turns at (left, right); the ground moves under the slipping wheels.
            ground_left, ground_right = disturbances.slipped(k, sent.left, sent.right)
            radius = drive.wheel_radius
            v = radius * 0.5 * (ground_left + ground_right)
            turn = radius * (ground_right - ground_left) / drive.track_width
            return Actuation(sent, v, turn)
        return Actuation(sent, sent.v, sent.omega)

    def move(self, actuation: Actuation, period: float) -> None:
        """Move the pose along the exact arc of ``actuation``'s ground speeds over ``period`` (s),
        plus the drift where there is one, and hold the speeds for the next period."""
        x1, y1, theta1 = arc(self.x, self.y, self.theta, actuation.v, actuation.omega, period)
        disturbances = self.disturbances
        if disturbances is not None and disturbances.drifting:
            x1, y1 = x1 + disturbances.drift_step[0], y1 + disturbances.drift_step[1]
        self.x, self.y, self.theta = x1, y1, theta1
        self.held, self.sent = (actuation.v, actuation.omega), actuation.sent


#: Every plant by name: ``factory(limits, **options)``.
PLANTS: dict[str, Callable[..., Plant]] = {"kinematic": KinematicPlant}

__all__ = ["PLANTS", "Actuation", "Disturbed", "KinematicPlant", "Plant"]
