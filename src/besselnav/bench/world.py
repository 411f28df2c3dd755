"""Worlds, cases and limits: what every controller of the benchmark is given.

A :class:`World` holds avoidance regions already **inflated by the robot's radius** (circles grow,
polygon margins grow, walls move out), so that every controller plans for a point and a run
collides exactly when the point's clearance falls below zero.  Its clearance is the core's
:class:`besselnav.core.obstacles.RegionSet` (circles packed in arrays, hundreds of cylinders in one
compiled pass), the one the engines use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.obstacles import Region, RegionSet
from ..loop.limits import MotionLimits


def inflate(region: Region, radius: float) -> Region:
    """``region`` grown by ``radius`` (m): the region a point robot must avoid."""
    return region.grown(radius)


@dataclass(frozen=True, eq=False)
class World:
    """Inflated regions and the box the robot stays in.

    Parameters
    ----------
    regions : tuple of Region
        Avoidance regions for a point robot (already inflated), world frame.
    bounds : (x_min, x_max, y_min, y_max)
        The area of interest, m (for plots and grid searches; not a wall unless a region says so).
    name : str
        A label for tables and figures.
    """

    regions: tuple[Region, ...]
    bounds: tuple[float, float, float, float]
    name: str = ""
    _packed: RegionSet = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_packed", RegionSet(self.regions))

    @property
    def packed(self) -> RegionSet:
        """The regions packed for their clearance (circles in arrays)."""
        return self._packed

    @property
    def circles(self) -> tuple[FloatArray, FloatArray]:
        """Centres ``(n, 2)`` and radii ``(n,)`` of the circular regions, m."""
        return self._packed.centres, self._packed.radii

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Smallest signed clearance (m) of points ``(..., 2)`` to any region; +inf if none.

        1-Lipschitz in the position (a minimum of signed distances).
        """
        return self._packed.clearance(points)

    def within(self, point: ArrayLike, sensing_range: float) -> tuple[Region, ...]:
        """The regions whose clearance from ``point`` is at most ``sensing_range`` (m), in the
        order of ``regions``, one clearance at a time (what :class:`.sensing.Surroundings`
        computes in arrays)."""
        p = np.asarray(point, dtype=np.float64)
        return tuple(r for r in self.regions if float(r.clearance(p)) <= sensing_range)


@dataclass(frozen=True)
class Case:
    """One benchmark case: a world, a start pose and a goal.

    ``goal_theta`` is None when the suite gives only a goal position (a controller that needs a
    goal heading states its own rule for choosing one).
    """

    suite: str
    index: int
    world: World
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_theta: float | None = None
    #: Shortest collision-free path length for the point robot among the inflated regions, m.
    shortest: float = math.nan
    #: The world's density parameter (share of the area covered, or the course's fill), if any.
    density: float = math.nan


@dataclass(frozen=True)
class Limits:
    """The robot's limits and the loop's settings, the same for every controller.

    Parameters
    ----------
    robot_radius : float
        m, > 0: by how much every region is inflated.
    max_speed : float
        Largest forward speed in either direction, m/s.
    max_turn_rate : float
        Largest turn rate in either direction, rad/s.
    max_acceleration : float
        Largest change of the forward speed per second, m/s^2.
    max_turn_acceleration : float
        Largest change of the turn rate per second, rad/s^2.
    rate : float
        Control rate, Hz (zero-order hold between samples).
    goal_tolerance : float
        A run succeeds within this distance of the goal, m.
    time_limit : float
        A run that has not succeeded by then times out, s.
    sensing_range : float
        Baselines see every region within this clearance, m.
    stuck_time : float
        A run that has not come closer to the goal by ``stuck_progress`` for this long is stuck, s.
    stuck_progress : float
        m.
    """

    robot_radius: float = 0.2
    max_speed: float = 2.0
    max_turn_rate: float = 3.0
    max_acceleration: float = 4.0
    max_turn_acceleration: float = 8.0
    rate: float = 20.0
    goal_tolerance: float = 0.25
    time_limit: float = 100.0
    sensing_range: float = 5.0
    stuck_time: float = 10.0
    stuck_progress: float = 0.05

    def __post_init__(self) -> None:
        for name in (
            "robot_radius",
            "max_speed",
            "max_turn_rate",
            "max_acceleration",
            "max_turn_acceleration",
            "rate",
            "goal_tolerance",
            "time_limit",
            "sensing_range",
            "stuck_time",
            "stuck_progress",
        ):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))

    @property
    def period(self) -> float:
        """s."""
        return 1.0 / self.rate

    @property
    def motion(self) -> MotionLimits:
        """The robot's limits as every plant applies them (:class:`besselnav.loop.MotionLimits`:
        the body's, no wheels)."""
        return MotionLimits(
            self.max_speed, self.max_turn_rate, self.max_acceleration, self.max_turn_acceleration
        )
