"""What a robot with a laser scanner and odometry makes of them: the readings the benchmark's
controllers take, built from the scan and the pose estimate, never from the world.

:class:`ScanMapReader` runs after :class:`.onboard.OdometryReader` (which writes the estimate,
``readings.odometry``) and :class:`.onboard.LidarReader` (``readings.scan``).  At every new scan it
updates a :class:`besselnav.mapping.costmap.RollingCostmap` in the odometry's frame, then writes:

* ``readings.surroundings``: a circle about every return the costmap holds within
  ``sensing_range`` of the estimate (:meth:`RollingCostmap.returns_near`: the last return of each
  occupied cell, where it fell), of the robot's radius (the controllers plan for a point, as
  with the oracle's inflated regions) plus two standard deviations of the range noise: the
  union of these discs holds the inflated obstacle's boundary between neighbouring returns
  to the sagitta of their chord (0.7 mm for returns 3.3 cm apart, a quarter degree at 5 m, with
  the benchmark's 0.2 m radius);
* ``readings.distance``: the clearance of the robot's centre from the nearest return, less the
  robot's radius (the point robot's distance reading; ``+inf`` without a return);
* ``readings.heading``: the estimate's heading (the distance-only controllers' heading sensor);
* ``readings.costmap``: the costmap itself (``bessel-lidar`` drives only as fast as lets it stop
  within what it shows free).

Between scans (a scanner slower than the control rate) the map is the last scan's, and the
readings are recomputed from it and the current estimate.
"""

from __future__ import annotations

import numpy as np

from ..core.lidar import LaserScanner
from ..mapping.costmap import CostmapSettings, RollingCostmap
from .onboard import nearest_return
from .readings import Pose3, Readings, Sample
from .sensors import Surroundings

#: The range noise's standard deviations added to the circles about the returns.
NOISE_SIGMAS = 2.0


class ScanMapReader:
    """The readings built from the scan and the odometry's estimate (module docstring).

    Parameters
    ----------
    scanner : LaserScanner
        The scanner whose scans come (its range noise sets the circles' growth).
    robot_radius : float
        m.
    sensing_range : float
        The circles cover the cells within this distance of the estimate, m.
    settings : CostmapSettings or None
        The costmap's; default: nav2's local costmap's at the robot's radius, 10 m wide.
    """

    name = "scan-map"

    def __init__(
        self,
        scanner: LaserScanner,
        robot_radius: float,
        sensing_range: float,
        settings: CostmapSettings | None = None,
    ) -> None:
        self.scanner = scanner
        self.robot_radius = robot_radius
        self.sensing_range = sensing_range
        self.settings = settings or CostmapSettings(
            robot_radius=robot_radius,
            inflation_radius=max(0.55, robot_radius),
            width=max(10.0, 2.0 * sensing_range),
            obstacle_range=sensing_range,
        )
        self.grow = robot_radius + NOISE_SIGMAS * scanner.noise
        self.costmap = RollingCostmap(self.settings)
        self._scan_k = -1

    def reset(self, start: Pose3) -> None:
        """An empty costmap for the new run."""
        self.costmap = RollingCostmap(self.settings)
        self._scan_k = -1

    def read(self, sample: Sample, readings: Readings) -> None:
        """Update the costmap with each new scan at the odometry's estimate, and write
        ``readings.surroundings`` (a circle of radius ``grow``, m, about each return the costmap
        holds within ``sensing_range`` of the estimate), ``readings.distance`` (the scan's nearest
        return less the robot's radius, m), ``readings.heading`` (the estimate's, rad) and
        ``readings.costmap``.

        Raises
        ------
        RuntimeError
            If the odometry or the scan has not been written before it.
        """
        estimate = readings.odometry
        scan = readings.scan
        if estimate is None or scan is None:
            raise RuntimeError("scan-map reads after the odometry and the scanner")
        if scan.k != self._scan_k:
            self.costmap.update(scan, estimate)
            self._scan_k = scan.k
        x, y, theta = estimate
        centres = self.costmap.returns_near((x, y), self.sensing_range)
        readings.surroundings = Surroundings(centres, np.full(len(centres), self.grow))
        readings.distance = nearest_return(scan, self.robot_radius)
        readings.heading = theta
        readings.costmap = self.costmap


__all__ = ["NOISE_SIGMAS", "ScanMapReader", "nearest_return"]
