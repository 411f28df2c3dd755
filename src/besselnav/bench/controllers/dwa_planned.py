"""``dwa-planned``: ``dwa`` scoring progress along the case's route, as ROS's DWB does with its
path critics.

It is :class:`.dwa.DynamicWindow` (the same window, rollouts, admissibility, weights and
normalisation) with one term changed: where ``dwa`` scores the bearing of the goal, each velocity
is scored by nav2's DWB path critics (``dwb_critics``) at the end of its rollout (the command
held for the horizon, 1.5 s, as DWB scores the end of its trajectories), against the local path
(:class:`besselnav.bench.routes.PathHandler` over :func:`besselnav.bench.routes.route_for`, the
same route object as every planned controller of the case):

* ``PathDist``: the distance from the end to the nearest point of the path;
* ``GoalDist``: the distance left to the local goal (the path's last point in range), through the
  path point nearest the end: that distance plus the path's length beyond that point;
* ``PathAlign`` and ``GoalAlign``: ``PathDist`` and ``GoalDist`` of the point
  ``forward_point_distance`` ahead of the end along its heading (both off within that distance
  of the goal, as DWB turns them off there): they make the heading count,

summed with DWB's scales as nav2_bringup set them (32, 24, 32 and 24; ``forward_point_distance``
0.1 m).  The sum ``D`` (a cost) enters ``dwa``'s objective as ``max D - D`` over the window,
which ``dwa``'s normalisation by the largest admissible value maps onto ``[0, 1]`` like its other
terms.  A velocity whose held arc meets a region within the horizon (its ``dist``, from
``dwa``'s rollouts, shorter than the arc) scores 0 there: DWB's obstacle critic rejects a
trajectory that collides anywhere within its simulated time, and without that the route's pull
on the rollout's end drives the robot into the regions the route bends round (``dwa``'s
admissibility asks only that it can stop before them).

DWB's grid distances (Manhattan, in costmap cells, routed around obstacles) are taken as straight
distances to the route's samples, which the route already takes around the map's regions; its
other critics (obstacle cost, oscillation, rotate to goal) are ``dwa``'s own clearance and
velocity terms or have no part here (no goal heading is judged).

Given: the true pose, the regions within sensing range and the distance reading, as ``dwa``,
and the whole map at the start (``map_given``: the route), as ``bessel-planned``.

Weights: ``alpha, beta, gamma = 0.4, 0.3, 0.3`` (route, clearance, velocity) and ``dwa``'s 1.5 s
horizon, chosen by :mod:`besselnav.bench.tuning` (the 60 held-out cases of ``random-circles`` at
seed 0) from ``dwa``'s three weightings (0.8, 0.1, 0.1), (0.6, 0.2, 0.2), (0.4, 0.3, 0.3), which
all succeeded in 0.967 of the cases; the tie went to the lowest median time of the successes
(12.18, 11.83 and 10.88 s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ... import _validation as check
from ...core.drive import unicycle_arc
from ..routes import LocalPath, PathHandler, Route, route_for
from .base import Pose3, Readings, Task
from .dwa import DynamicWindow, WindowSettings


@dataclass(frozen=True)
class PathCritics:
    """DWB's path critics' scales and settings (nav2_bringup's values; lengths in m).

    Parameters
    ----------
    path_dist, goal_dist, path_align, goal_align : float
        Scales, >= 0.
    forward_point_distance : float
        PathAlign's point ahead of the trajectory's end.
    prune_distance : float
        Length of the local path.
    """

    path_dist: float = 32.0
    goal_dist: float = 24.0
    path_align: float = 32.0
    goal_align: float = 24.0
    forward_point_distance: float = 0.1
    prune_distance: float = 5.0

    def __post_init__(self) -> None:
        for name in ("path_dist", "goal_dist", "path_align", "goal_align"):
            check.non_negative(name, getattr(self, name))
        check.positive("forward_point_distance", self.forward_point_distance)
        check.positive("prune_distance", self.prune_distance)


def path_terms(x: np.ndarray, y: np.ndarray, local: LocalPath) -> tuple[np.ndarray, np.ndarray]:
    """``PathDist`` and ``GoalDist`` (m) of points ``(x, y)`` (each shape ``(m,)``) against
    ``local``: the distance to the nearest path point, and that plus the path beyond it."""
    path = local.points
    offset = np.stack([x, y], axis=-1)[:, None, :] - path[None, :, :]
    distance = np.hypot(offset[..., 0], offset[..., 1])
    nearest = np.argmin(distance, axis=1)
    path_dist = distance[np.arange(len(x)), nearest]
    return path_dist, path_dist + (local.length - local.along[nearest])


class DwaPlanned(DynamicWindow):
    """``dwa`` with DWB's path critics on the case's route (module docstring).

    Parameters
    ----------
    settings : WindowSettings or None
        ``dwa``'s, by default with the weights of the module docstring.
    critics : PathCritics or None
    route : callable or None
        The route of a task (default :func:`besselnav.bench.routes.route_for`, over the map it
        gives).
    """

    name = "dwa-planned"
    map_given = True

    def __init__(
        self,
        settings: WindowSettings | None = None,
        critics: PathCritics | None = None,
        route: Callable[[Task], Route] | None = None,
    ) -> None:
        super().__init__(settings or WindowSettings(alpha=0.4, beta=0.3, gamma=0.3))
        self.critics = critics or PathCritics()
        self.route_of = route or route_for
        self.route: Route | None = None
        self.handler: PathHandler | None = None
        self.local: LocalPath | None = None
        self._dist = np.zeros(0)

    def reset(self, task: Task) -> None:
        """``dwa``'s reset, and the task's route with its path handler (whose window is the
        task's sensing range)."""
        super().reset(task)
        self.route = self.route_of(task)
        window = task.sensing_range
        self.handler = PathHandler(self.route, window, self.critics.prune_distance, window)
        self.local = None

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """``dwa``'s command scored with the path critics on the local path at the current pose."""
        pose = readings.pose
        assert self.handler is not None and pose is not None
        self.local = self.handler.local((pose[0], pose[1]))
        return super().compute_command(readings)

    def _distances(
        self, pose: Pose3, v: np.ndarray, w: np.ndarray, sensing: Readings, v_hi: float
    ) -> np.ndarray:
        """``dwa``'s ``dist(v, omega)``, kept for :meth:`_heading`'s rejection of the arcs that
        meet a region within the horizon."""
        self._dist = super()._distances(pose, v, w, sensing, v_hi)
        return self._dist

    def _heading(
        self, pose: Pose3, v: np.ndarray, w: np.ndarray, period: float, accel: float
    ) -> np.ndarray:
        """``max D - D``, ``D`` the weighted sum of DWB's path critics at each rollout's end; 0
        for an arc that meets a region within the horizon."""
        assert self.local is not None
        c = self.critics
        x, y, theta = pose
        xe, ye, yaw = unicycle_arc(x, y, theta, v, w, self.settings.horizon)
        path_dist, goal_dist = path_terms(xe, ye, self.local)
        cost = c.path_dist * path_dist + c.goal_dist * goal_dist
        goal = self.local.points[-1]
        if math.hypot(x - goal[0], y - goal[1]) > c.forward_point_distance:
            f = c.forward_point_distance
            align, goal_align = path_terms(xe + f * np.cos(yaw), ye + f * np.sin(yaw), self.local)
            cost = cost + c.path_align * align + c.goal_align * goal_align
        horizon = self.settings.horizon
        blocked = self._dist < np.minimum(v * horizon, self.settings.dist_cap) - 1e-9
        return np.asarray(np.where(blocked, 0.0, cost.max() - cost), dtype=np.float64)
