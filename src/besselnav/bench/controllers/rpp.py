"""``rpp``: Regulated Pure Pursuit (Macenski, Singh, Martin and Gines, "Regulated pure pursuit
for robot path tracking", Autonomous Robots 2023), as nav2's
``nav2_regulated_pure_pursuit_controller`` computes its command, on the case's route.

At every sample, with the local path (:class:`besselnav.bench.routes.PathHandler`, nav2's path
handler over :func:`besselnav.bench.routes.route_for`, the same route object as every planned
controller of the case, built at reset over the map it is given) in the robot's frame:

1. **Lookahead** (``getLookAheadDistance``): ``L = clip(|v| lookahead_time, min_lookahead,
   max_lookahead)`` with ``v`` the applied speed (nav2's adaptive, velocity-scaled lookahead).
2. **Carrot** (``nav2_util::getLookAheadPoint``): the point ``L`` m along the local path from its
   first point (interpolated on the piece that crosses it), or the path's end.
3. **Curvature** ``kappa = 2 y / (x^2 + y^2)`` of the arc through the carrot ``(x, y)``.
4. **Rotate to heading**: if the carrot's bearing ``alpha = atan2(y, x)`` exceeds
   ``rotate_to_heading_min_angle``, turn in place: ``v = 0``, ``omega = sign(alpha)
   rotate_to_heading_angular_vel`` within one period's turn acceleration of the applied turn
   rate, and at most ``sqrt(2 a_w |alpha|)`` (so as to stop at the heading).
5. **Regulation** (:func:`curvature_constraint`, :func:`cost_constraint`,
   :func:`approach_constraint`, nav2's ``heuristics``; the cost rule reads the distance reading,
   the robot's clearance): ``v = max(min(v_curvature, v_cost),
   min_speed)`` from the top speed, then ``min(v, max(v d_end / approach_dist,
   min_approach_speed))`` within ``approach_dist`` of the path's end (``d_end`` the straight
   distance to it), then ``omega = v kappa``.
6. **Collision check** (``CollisionChecker::isCollisionImminent``): the command held from the
   pose, stepped by one costmap cell (``resolution / |v|``), for up to
   ``max_allowed_time_to_collision_up_to_carrot`` s and no farther than the carrot; a step inside
   a region in sensing range (clearance <= 0) stops the robot, ``(0, 0)``, counted as
   ``collision_ahead`` (nav2 raises ``NoValidControl``, and its server stops the robot).

**Proximity to obstacles on exact clearance.**  nav2 reads the costmap's cost at the robot's
centre and inverts the inflation law, ``d = r_inscribed + (ln 253 - ln cost) / k``, for the
distance ``d`` from the centre to the nearest obstacle, where the cost is neither free nor
unknown (within the inflation radius).  Here the regions are grown by the robot's radius
(``task.robot_radius``), so that distance is exactly ``r + c``, ``c`` the centre's clearance to
the regions (the distance reading), and it is
used directly: ``v_cost = v cost_scaling_gain d / cost_scaling_dist`` where ``d <
cost_scaling_dist`` and ``c < inflation_radius - r`` (nav2's 253 for the inscribed cost, against
the law's 252, is an offset of 1.3 mm that is left out).

**Kept from nav2** (its plugin's defaults): ``min_lookahead_dist`` 0.3 m,
``rotate_to_heading_angular_vel`` 1.8 rad/s,
``rotate_to_heading_min_angle`` 0.785 rad, ``regulated_linear_scaling_min_radius`` 0.9 m,
``regulated_linear_scaling_min_speed`` 0.25 m/s, ``cost_scaling_dist`` 0.6 m,
``cost_scaling_gain`` 1, ``approach_velocity_scaling_dist`` 0.6 m,
``min_approach_linear_velocity`` 0.05 m/s, ``max_allowed_time_to_collision_up_to_carrot`` 1 s,
forward only, the inflation radius of nav2_bringup's local costmap (0.70 m) and its 0.05 m
resolution for the collision check's step.

**Changed, and why:** the velocity-scaled lookahead is on (nav2's default is a fixed 0.6 m; the
paper's adaptive lookahead is what the issue names); the top speed is the loop's, 2 m/s (nav2's
0.5 m/s), and ``max_angular_accel`` the loop's turn acceleration; the goal heading is never
rotated to: nav2 does that only once its goal checker finds the position reached, which is where
the benchmark's run ends (the same 0.25 m).

**Tuned** (:mod:`besselnav.bench.tuning`, the 60 held-out cases of ``random-circles`` at seed 0,
success share first): ``lookahead_time`` 0.75 s and ``max_lookahead_dist`` 0.6 m, from
``lookahead_time`` 0.75, 1.5 s x ``max_lookahead_dist`` 0.6, 0.9, 1.8 m, whose success shares
were 0.983 0.700 0.583 / 0.967 0.517 0.333 (nav2's 1.5 s, 0.9 m: 0.517).  A longer lookahead
cuts the route's corners by more than its 0.1 m margin at 2 m/s.  The winner lies at the grid's
edge (the shortest lookahead); beyond it was not tried.

Given: the true pose, the regions within sensing range and the distance reading
(``POSE_AND_REGIONS``), and the whole map at the start (``map_given``: the route), as
``bessel-planned``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ... import _validation as check
from ...loop.limits import MotionLimits
from ..routes import PathHandler, Route, route_for
from ..sensing import Surroundings
from .base import POSE_AND_REGIONS, Pose3, Readings, Task

#: nav2's ``calculateCurvature``: a carrot nearer than this (m^2) gives no curvature.
_NEAREST_CARROT2 = 0.001
#: Below this speed (m/s) with a turn above this rate (rad/s), the collision check steps by angle.
_SLOW = 0.01


@dataclass(frozen=True)
class RppSettings:
    """nav2's Regulated Pure Pursuit parameters (module docstring), lengths in m, times in s.

    Parameters
    ----------
    lookahead_time : float
        ``L = |v| lookahead_time``, then clipped.
    min_lookahead_dist, max_lookahead_dist : float
    rotate_to_heading_angular_vel : float
        rad/s.
    rotate_to_heading_min_angle : float
        rad.
    min_radius : float
        ``regulated_linear_scaling_min_radius``.
    min_speed : float
        ``regulated_linear_scaling_min_speed``, m/s.
    cost_scaling_dist, cost_scaling_gain : float
    inflation_radius : float
        From the robot's centre (> the robot's radius).
    approach_dist : float
        ``approach_velocity_scaling_dist``.
    min_approach_speed : float
        ``min_approach_linear_velocity``, m/s.
    collision_time : float
        ``max_allowed_time_to_collision_up_to_carrot``.
    resolution : float
        The costmap's cell, the collision check's step.
    prune_distance : float
        Length of the local path.
    """

    lookahead_time: float = 0.75
    min_lookahead_dist: float = 0.3
    max_lookahead_dist: float = 0.6
    rotate_to_heading_angular_vel: float = 1.8
    rotate_to_heading_min_angle: float = 0.785
    min_radius: float = 0.9
    min_speed: float = 0.25
    cost_scaling_dist: float = 0.6
    cost_scaling_gain: float = 1.0
    inflation_radius: float = 0.70
    approach_dist: float = 0.6
    min_approach_speed: float = 0.05
    collision_time: float = 1.0
    resolution: float = 0.05
    prune_distance: float = 5.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            if name in ("min_approach_speed", "min_speed", "cost_scaling_gain"):
                check.non_negative(name, getattr(self, name))
            else:
                check.positive(name, getattr(self, name))
        if self.min_lookahead_dist > self.max_lookahead_dist:
            raise check.ParameterError(
                "min_lookahead_dist",
                f"must not exceed max_lookahead_dist {self.max_lookahead_dist}, "
                f"got {self.min_lookahead_dist}",
            )


def curvature_constraint(speed: float, curvature: float, min_radius: float) -> float:
    """nav2's ``heuristics::curvatureConstraint``: ``speed`` scaled by ``R / min_radius`` on an
    arc of radius ``R = 1 / |curvature|`` tighter than ``min_radius`` (m/s)."""
    radius = math.inf if curvature == 0.0 else abs(1.0 / curvature)
    if radius < min_radius:
        return speed * (1.0 - abs(radius - min_radius) / min_radius)
    return speed


def cost_constraint(
    speed: float, clearance: float, robot_radius: float, settings: RppSettings
) -> float:
    """nav2's ``heuristics::costConstraint`` at the robot's ``clearance`` to the inflated regions
    (m): with ``d = robot_radius + clearance`` the distance to the nearest obstacle, ``speed gain
    d / cost_scaling_dist`` where ``d < cost_scaling_dist`` and the costmap has a cost there
    (``d`` within the inflation radius), else ``speed`` (module docstring)."""
    d = robot_radius + clearance
    if d < settings.inflation_radius and d < settings.cost_scaling_dist:
        return speed * settings.cost_scaling_gain * d / settings.cost_scaling_dist
    return speed


def approach_constraint(
    speed: float, remaining: float, to_end: float, settings: RppSettings
) -> float:
    """nav2's ``heuristics::approachVelocityConstraint``: within ``approach_dist`` of path left
    (``remaining``, m), ``speed`` scaled by the straight distance to the path's end over
    ``approach_dist``, no lower than ``min_approach_speed`` (and never above ``speed``)."""
    if remaining >= settings.approach_dist:
        return speed
    approach = max(speed * to_end / settings.approach_dist, settings.min_approach_speed)
    return min(speed, approach)


def lookahead_point(distance: float, points: np.ndarray) -> tuple[float, float]:
    """nav2's ``getLookAheadPoint``: the point ``distance`` m along the polyline ``points (n,
    2)`` from its first point, or its last point if it is shorter."""
    pieces = np.hypot(*np.diff(points, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(pieces)])
    i = int(np.searchsorted(along, distance, "left"))  # the first point at or past it
    if i >= len(points):
        return float(points[-1, 0]), float(points[-1, 1])
    if i == 0:
        return float(points[0, 0]), float(points[0, 1])
    t = (distance - along[i - 1]) / pieces[i - 1]
    p = points[i - 1] + t * (points[i] - points[i - 1])
    return float(p[0]), float(p[1])


def robot_frame(points: np.ndarray, pose: Pose3) -> np.ndarray:
    """``points (n, 2)`` (world frame, m) in the frame of ``pose``: x ahead, y to the left."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    d = points - np.array([x, y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


class RegulatedPurePursuit:
    """nav2's Regulated Pure Pursuit on the case's route (module docstring).

    Parameters
    ----------
    settings : RppSettings or None
    route : callable or None
        The route of a task (default :func:`besselnav.bench.routes.route_for`, over the map it
        gives).
    """

    name = "rpp"
    sensors = POSE_AND_REGIONS
    map_given = True

    def __init__(
        self, settings: RppSettings | None = None, route: Callable[[Task], Route] | None = None
    ) -> None:
        self.settings = settings or RppSettings()
        self.route_of = route or route_for
        self.ending: str | None = None
        self.limits = MotionLimits()
        self.robot_radius = 0.0
        self.route: Route | None = None
        self.handler: PathHandler | None = None
        self.rotating = self.collision_ahead = 0

    def reset(self, task: Task) -> None:
        """Take the task's limits, robot radius and route, with its path handler; clear the
        counters.

        Raises
        ------
        ParameterError
            If ``inflation_radius`` does not exceed the task's robot radius.
        """
        if self.settings.inflation_radius <= task.robot_radius:
            raise check.ParameterError(
                "inflation_radius",
                f"must exceed the robot's radius {task.robot_radius} m, "
                f"got {self.settings.inflation_radius}",
            )
        self.ending = None
        self.limits, self.robot_radius = task.limits, task.robot_radius
        self.route = self.route_of(task)
        window = task.sensing_range
        self.handler = PathHandler(self.route, window, self.settings.prune_distance, window)
        self.rotating = self.collision_ahead = 0

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The pure-pursuit command ``(v, omega)`` (m/s, rad/s) to the look-ahead point of the
        local path: a turn on the spot while the point's bearing exceeds
        ``rotate_to_heading_min_angle`` (counted ``rotating``), else the regulated speed along
        the arc through it; ``(0, 0)`` where that arc meets a region within the look-ahead
        (counted ``collision_ahead``)."""
        s, sensing, pose = self.settings, readings, readings.pose
        assert self.handler is not None and pose is not None and sensing.distance is not None
        local = self.handler.local((pose[0], pose[1]))
        rel = robot_frame(local.points, pose)
        v0, w0 = sensing.applied
        lookahead = min(max(abs(v0) * s.lookahead_time, s.min_lookahead_dist), s.max_lookahead_dist)
        cx, cy = lookahead_point(lookahead, rel)
        d2 = cx * cx + cy * cy
        curvature = 2.0 * cy / d2 if d2 > _NEAREST_CARROT2 else 0.0
        angle = math.atan2(cy, cx)
        if abs(angle) > s.rotate_to_heading_min_angle:
            self.rotating += 1
            v, w = 0.0, self._rotate(angle, w0, sensing.period)
        else:
            to_end = math.hypot(float(rel[-1, 0]), float(rel[-1, 1]))
            v = self.regulated(curvature, sensing.distance, local.length, to_end)
            w = v * curvature
        seen = sensing.surroundings
        if seen is not None and self._collision_ahead(pose, (v, w), math.hypot(cx, cy), seen):
            self.collision_ahead += 1
            return 0.0, 0.0
        return v, w

    def regulated(
        self, curvature: float, clearance: float, remaining: float, to_end: float
    ) -> float:
        """Step 5 of the module docstring: the speed (m/s) at ``curvature`` (1/m), the robot's
        ``clearance`` (m), with ``remaining`` m of local path left and ``to_end`` m straight to
        its end."""
        s, top = self.settings, self.limits.max_speed
        by_curvature = curvature_constraint(top, curvature, s.min_radius)
        by_cost = cost_constraint(top, clearance, self.robot_radius, s)
        v = max(min(by_curvature, by_cost), s.min_speed)
        v = approach_constraint(v, remaining, to_end, s)
        return min(max(v, 0.0), top)

    def _rotate(self, angle: float, w0: float, period: float) -> float:
        """nav2's ``rotateToHeading``: the turn rate towards ``angle`` (rad)."""
        s = self.settings
        accel = self.limits.max_turn_acceleration
        sign = 1.0 if angle > 0.0 else -1.0
        w = sign * s.rotate_to_heading_angular_vel
        w = min(max(w, w0 - accel * period), w0 + accel * period)
        stop = math.sqrt(2.0 * accel * abs(angle))
        return sign * stop if abs(w) > stop else w

    def _collision_ahead(
        self, pose: Pose3, command: tuple[float, float], carrot: float, seen: Surroundings
    ) -> bool:
        """Step 6: whether the command held from ``pose`` enters a region before the carrot."""
        if not len(seen):
            return False
        s = self.settings
        v, w = command
        x, y, theta = pose
        if float(seen.clearance(np.array([x, y]))) <= 0.0:
            return True
        if abs(v) < _SLOW and abs(w) > _SLOW:
            if self.robot_radius <= 0.0:
                return False  # a point turning in place does not move
            # Rotating: the step that moves the robot's rim by one cell (its position is fixed).
            step = 2.0 * math.sin(0.5 * s.resolution / self.robot_radius) / abs(w)
        elif v != 0.0:
            step = s.resolution / abs(v)
        else:
            return False
        count = 1
        points = []
        px, py, th = x, y, theta
        while count * step < s.collision_time:
            count += 1
            px += step * v * math.cos(th)
            py += step * v * math.sin(th)
            th += step * w
            if math.hypot(px - x, py - y) > carrot:
                break
            points.append((px, py))
        if not points:
            return False
        return bool((seen.clearance(np.array(points)) <= 0.0).any())

    def counters(self) -> dict[str, int]:
        """``{"rotating": n, "collision_ahead": m}``: the samples turning on the spot and stopped
        for a collision ahead."""
        return {"rotating": self.rotating, "collision_ahead": self.collision_ahead}
