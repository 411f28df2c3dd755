"""What a controller of the benchmark is given at each sample: the loop's readings.

The benchmark's runs give every controller the readings of the sensors it names
(:func:`besselnav.bench.loop.sensors_for`; the sensors are :mod:`besselnav.loop.sensors`):

* the **baselines** and ``bessel-planned`` see the true pose (``readings.pose``) and
  :class:`Surroundings`, every region whose clearance from the robot is within the sensing range,
  circles packed in arrays so that rollouts and barrier constraints are vectorised;
* **Bessel's distance-only controllers** see only the heading (``readings.heading``) and the
  distance reading (``readings.distance``), the paper's one range sensor (``bessel-guarded`` also
  its odometry).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._moved import moved
from ..loop.sensors import Readings, Surroundings

__all__ = ["Readings", "Surroundings"]


if not TYPE_CHECKING:  # Sensing is gone: besselnav._moved.GONE says what replaced it
    __getattr__ = moved(__name__, {})
