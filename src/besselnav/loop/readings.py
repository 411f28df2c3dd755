"""What passes between the loop, its sensors and its controller at each sample: the types.

:class:`Sample` is what the sensors read from (the plant's true state and the world),
:class:`Readings` what they write and the controller gets (among them :class:`Surroundings`,
the regions near the robot), :class:`Sensor` the protocol of a sensor.  The sensors are in
:mod:`besselnav.loop.sensors` (the ones the paper's controllers and the benchmark's oracle use)
and :mod:`besselnav.loop.onboard` (the ones a robot carries: a laser scanner, wheel odometry, a
gyro).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import FloatArray
from ..core.lidar import Scan
from ..core.obstacles import Region, RegionSet, circle_clearance
from .limits import Delivery

if TYPE_CHECKING:
    from ..mapping.costmap import RollingCostmap

Pose3 = tuple[float, float, float]


class Readings:
    """What a controller is given at one sample: the loop's own fields and each sensor's.

    The loop sets ``k`` (sample index), ``t`` (s), ``period`` (s) and ``applied``, the body
    speeds ``(v, omega)`` the robot moved with over the last period (m/s, rad/s; ``(0, 0)`` at the
    first sample: it starts at rest).  The sensors set the others; a field no sensor of the run
    writes stays None, and a new sensor may write a reading of its own under a new name.
    """

    def __init__(self, k: int, t: float, period: float, applied: tuple[float, float]) -> None:
        self.k, self.t, self.period, self.applied = k, t, period, applied
        #: The heading the controller uses, rad (the filter's estimate where there is one).
        self.heading: float | None = None
        #: The heading sensor's raw reading, rad, where a filter gives ``heading``.
        self.heading_reading: float | None = None
        #: The distance reading, m (+inf out of range or in an empty world, nan no reading).
        self.distance: float | None = None
        #: The pose ``(x, y, theta)``, m, m, rad: the truth, or the odometry's estimate where the
        #: run gives the controller an estimate instead (:class:`.onboard.OdometryReader`).
        self.pose: Pose3 | None = None
        #: A position fix ``(x, y)``, m, at the samples it is due.
        self.position: tuple[float, float] | None = None
        #: The regions within the sensing range.
        self.surroundings: Surroundings | None = None
        #: The odometry's pose ``(x, y, theta)``.
        self.odometry: Pose3 | None = None
        #: The laser scanner's latest scan (taken at sample ``scan.k``, which may be earlier).
        self.scan: Scan | None = None
        #: The rolling costmap of the scans, in the odometry's frame.
        self.costmap: RollingCostmap | None = None


@dataclass
class Sample:
    """What the sensors read from at sample ``k``: the plant's true state and the world.

    ``clearance`` is the true clearance at the robot's position (m, +inf without regions), which
    the loop computes once per sample for the sensors and its collision check; ``sent`` is what
    the actuators carried out over the last period (the odometry's and the filter's input).
    """

    k: int
    t: float
    x: float
    y: float
    theta: float
    clearance: float
    sent: Delivery
    world: RegionSet


class Sensor(Protocol):
    """One sensor of a run: it writes its reading of each sample into the readings.

    A sensor that needs to know what the actuators were sent after each reading (a filter's
    model input) has a method ``note_sent(delivery)``, which the loop calls then.
    """

    #: The name it is known by (:data:`SENSORS`).
    name: str

    def reset(self, start: Pose3) -> None:
        """Prepare for a run starting at pose ``start`` (clears any state)."""
        ...

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write the reading of ``sample`` into ``readings``."""
        ...


def arc(x: float, y: float, theta: float, v: float, omega: float, duration: float) -> Pose3:
    """:func:`besselnav.core.drive.unicycle_arc` for one state, in plain floats (the same
    arithmetic, without numpy's call overhead)."""
    half = 0.5 * omega * duration
    chord = v * duration * (math.sin(half) / half if half else 1.0)
    middle = theta + half
    return x + chord * math.cos(middle), y + chord * math.sin(middle), theta + omega * duration


@dataclass(frozen=True, eq=False)
class Surroundings:
    """Regions near the robot: circles as arrays, other shapes as regions.

    Parameters
    ----------
    centres : ndarray, shape (n, 2)
        Centres of the circles, m.
    radii : ndarray, shape (n,)
        Their radii, m.
    others : tuple of Region
        The regions that are not circles (polygons, walls).
    """

    centres: FloatArray
    radii: FloatArray
    others: tuple[Region, ...] = ()

    @classmethod
    def around(cls, world: Any, point: ArrayLike, sensing_range: float) -> Surroundings:
        """The regions of ``world`` (a :class:`besselnav.core.obstacles.RegionSet`, or anything
        with one as ``packed``, as the benchmark's worlds) whose clearance from ``point`` (m) is
        at most ``sensing_range`` (m), circles kept as arrays, the others in the world's order."""
        world = getattr(world, "packed", world)
        p = np.asarray(point, dtype=np.float64)
        centres, radii = world.centres, world.radii
        d = np.hypot(p[0] - centres[:, 0], p[1] - centres[:, 1]) - radii
        seen = d <= sensing_range
        others = tuple(r for r in world.others if float(r.clearance(p)) <= sensing_range)
        return cls(centres[seen], radii[seen], others)

    def __len__(self) -> int:
        return len(self.radii) + len(self.others)

    def near(self, point: ArrayLike, distance: float) -> Surroundings:
        """The subset whose clearance from ``point`` is at most ``distance`` (m)."""
        p = np.asarray(point, dtype=np.float64)
        d = np.hypot(p[0] - self.centres[:, 0], p[1] - self.centres[:, 1]) - self.radii
        keep = d <= distance
        others = tuple(r for r in self.others if float(r.clearance(p)) <= distance)
        return Surroundings(self.centres[keep], self.radii[keep], others)

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Smallest signed clearance (m) of points ``(..., 2)`` to these regions; +inf if none."""
        p = np.asarray(points, dtype=np.float64)
        best = circle_clearance(p, self.centres, self.radii)
        for region in self.others:
            best = np.minimum(best, region.clearance(p))
        return np.asarray(best, dtype=np.float64)

    def barriers(self, point: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Clearance of ``point`` to each region (m, shape ``(len(self),)``, circles first) and
        its gradient, the unit vector pointing away from the nearest boundary point (shape
        ``(len(self), 2)``).

        For a circle the gradient is ``(p - c) / |p - c|``; for a wall its normal; for other
        shapes central differences of the clearance (a signed distance, whose gradient has unit
        length wherever it is differentiable), normalised.
        """
        p = np.asarray(point, dtype=np.float64)
        offset = p - self.centres
        norm = np.hypot(offset[:, 0], offset[:, 1])
        h = [norm - self.radii]
        safe = np.where(norm > 0.0, norm, 1.0)
        grad = [offset / safe[:, None]]
        for region in self.others:
            h.append(np.atleast_1d(np.asarray(region.clearance(p), dtype=np.float64)))
            grad.append(_gradient(region, p)[None, :])
        return np.concatenate(h), np.concatenate(grad).reshape(-1, 2)


#: Step of the central differences that give the gradient of a non-circular region's clearance, m.
_GRADIENT_STEP = 1e-6


def _gradient(region: Region, p: FloatArray) -> FloatArray:
    # Central differences: exact for a wall's linear clearance, a 1e-12 m-order error elsewhere.
    step = _GRADIENT_STEP
    points = p + step * np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    d = np.asarray(region.clearance(points), dtype=np.float64)
    g = np.array([d[0] - d[1], d[2] - d[3]]) / (2 * step)
    length = math.hypot(g[0], g[1])
    return g / length if length > 0.0 else g


__all__ = ["Pose3", "Readings", "Sample", "Sensor", "Surroundings", "arc"]
