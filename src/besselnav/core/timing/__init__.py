"""Time-optimal timing of Bessel's controller: drive a segment's closed-form path as fast as the
robot's limits allow.

A segment's path depends on the heading alone: along any monotone heading motion ``theta(t)``,
eq. (2) with ``u1 = f(theta) theta'``, ``u2 = theta'`` (``f = w / theta``, ``w = (H/a)(theta) C``,
eq. 3) moves along ``dX/dtheta = f [cos theta, sin theta]``, and the paper's law
``theta' = a theta`` is one choice of ``theta(t)`` (``u1 = a w``).  Both commands scale with
``theta'``, so the limits leave a one-dimensional choice at each heading, and the fastest
admissible ``theta'(theta)`` is a time-optimal path parameterization with the heading as the path
parameter (docs/timing.md).

* :class:`TimingLimits`: the limits (speeds, accelerations, a differential drive's wheels).
* :func:`time_optimal`, :func:`segment_schedule`: the schedule of one segment.
* :class:`Schedule`: ``theta'``, time, heading and commands along it, the command to hold for a
  control period (:meth:`Schedule.sample_command`), and its table.
* :func:`exponential_gain`: the paper's law's ``a`` that respects the same limits (the baseline).
"""

from .build import (
    DEFAULT_INTERVALS,
    MIN_INTERVALS,
    PlannedSegment,
    segment_schedule,
    slope_series,
    time_optimal,
)
from .exponential import exponential_gain, exponential_time
from .limits import Drive, TimingLimits
from .schedule import Schedule, path_slope, table_rate

__all__ = [
    "DEFAULT_INTERVALS",
    "MIN_INTERVALS",
    "Drive",
    "PlannedSegment",
    "Schedule",
    "TimingLimits",
    "exponential_gain",
    "exponential_time",
    "path_slope",
    "segment_schedule",
    "slope_series",
    "table_rate",
    "time_optimal",
]
