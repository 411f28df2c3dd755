"""What the loop asks of a controller, and what it tells it at the start of a run.

:class:`Controller` is shaped like the controller plugins robot builders know (ROS 2 navigation's
``nav2_core::Controller``): it is reset for a task (:class:`Task`: the start, the goal, the limits
and, where it is given one, the map), asked for a command at every sample from the readings of the
run's sensors (:meth:`Controller.compute_command`), may have its speed limit set while it runs, and
reports its own ending and its counters.  The plant and the sensors are :mod:`.plants` and
:mod:`besselnav.loop.sensors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from ..core.obstacles import Region
from .limits import MotionLimits
from .sensors import Pose3, Readings


@dataclass(frozen=True)
class Task:
    """What a controller is told at the start of a run.

    Parameters
    ----------
    start : (x, y, theta)
        The start pose (m, m, rad), the frame the run is computed in.
    goal : (x, y)
        The goal position, m.
    goal_theta : float or None
        The goal heading, rad, or None where only a position is given (a controller that needs a
        heading states its own rule for choosing one).
    limits : MotionLimits
        What the plant will carry out of a command.
    rate : float
        The control rate, Hz (zero-order hold over each period ``1 / rate``).
    regions : tuple of Region or None
        The map, for a controller that is given one (None: it is not).
    goal_tolerance : float
        m: how near the goal position a run counts as there.
    sensing_range : float
        m: how far the run's region sensor reaches (``inf``: no such sensor).
    robot_radius : float
        m: by how much the regions the controller is given (the map, the surroundings, the
        distance reading) were already grown, the robot's radius (0: a point robot), for a
        controller whose costs are distances to the obstacles themselves (nav2's inflation).
    """

    start: Pose3
    goal: tuple[float, float]
    goal_theta: float | None
    limits: MotionLimits
    rate: float
    regions: tuple[Region, ...] | None = None
    goal_tolerance: float = 0.0
    sensing_range: float = math.inf
    robot_radius: float = 0.0

    @property
    def period(self) -> float:
        """The control period, s."""
        return 1.0 / self.rate


class Controller(Protocol):
    """A per-sample controller run by :func:`besselnav.loop.run`.

    Attributes
    ----------
    name : str
        The name it is known by (the benchmark's ``"dwa"``, ``"bessel-planned"``, ...).
    sensors : tuple of str
        The sensors it reads (names in :data:`besselnav.loop.sensors.SENSORS`); a run built for
        it gives it those and no others.
    ending : str or None
        None while it runs; set by :meth:`compute_command` to the name of its own ending (a
        status of :mod:`besselnav.core.statuses`, e.g. ``"zeno"``) when it cannot go on, which
        ends the run with that status before the command is applied.
    """

    @property
    def name(self) -> str:
        """The name it is known by (the benchmark's ``"dwa"``, ``"bessel-planned"``, ...)."""
        ...

    @property
    def sensors(self) -> tuple[str, ...]:
        """The names of the sensors it reads (keys of :data:`besselnav.loop.sensors.SENSORS`)."""
        ...

    ending: str | None

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task`` (clears every counter)."""
        ...

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The command ``(v, omega)`` (m/s, rad/s) for the sample of ``readings``."""
        ...

    def counters(self) -> dict[str, int]:
        """Its own counts for the run so far (e.g. ``{"switches": 2}``)."""
        ...


class Notified(Protocol):
    """A controller that wants to know what the plant carried out of its command (Bessel's,
    whose contact rule waits for a switch's reversal to take effect)."""

    def applied(self, k: int, v: float, command_v: float) -> None:
        """At sample ``k`` the robot moved at forward speed ``v`` (m/s, over the ground) for the
        commanded ``command_v``."""
        ...


class SpeedLimited(Protocol):
    """A controller whose speed limit can be set while it runs (nav2's ``setSpeedLimit``)."""

    def set_speed_limit(self, speed: float) -> None:
        """From now on, command at most ``speed`` m/s."""
        ...


__all__ = ["Controller", "Notified", "SpeedLimited", "Task"]
