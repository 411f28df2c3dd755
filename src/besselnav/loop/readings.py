"""What passes between the loop, its sensors and its controller at each sample: the types.

:class:`Sample` is what the sensors read from (the plant's true state and the world),
:class:`Readings` what they write and the controller gets, :class:`Sensor` the protocol of a
sensor.  The sensors are in :mod:`besselnav.loop.sensors` (the ones the paper's controllers
and the benchmark's oracle use) and :mod:`besselnav.loop.onboard` (the ones a robot carries:
a laser scanner, wheel odometry, a gyro).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from ..core.lidar import Scan
from ..core.obstacles import RegionSet
from .limits import Delivery

if TYPE_CHECKING:
    from ..mapping.costmap import RollingCostmap
    from .sensors import Surroundings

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


__all__ = ["Pose3", "Readings", "Sample", "Sensor", "arc"]
