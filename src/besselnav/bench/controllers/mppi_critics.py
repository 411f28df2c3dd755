"""nav2's MPPI critics (``nav2_mppi_controller/src/critics``), each a function of the batch.

Each critic adds ``(weight x term) ** power`` to every trajectory's cost (shape ``(B,)``), as
nav2's do; the trajectories are ``x, y, yaw`` (the pose at the end of each model step, shape
``(B, T)``) and ``vx`` (the speed held over each step, after the motion model's acceleration
clamp).  The weights, powers and thresholds are nav2's published configuration
(``nav2_bringup/params/nav2_params.yaml``), :class:`CriticSettings`; where the plugin's own
default differs it is named there.

**The cost critic on exact clearance.**  nav2 scores a trajectory point by the inflation
layer's cost at the robot's centre: ``254`` on an obstacle cell, ``253`` within the inscribed
radius (both a collision for a circular robot checked at its centre), and ``252 exp(-k (d -
r_inscribed))`` out to the inflation radius (``d`` the distance from the centre to the nearest
obstacle cell, ``k`` the cost scaling factor; stored as a byte, truncated), ``0`` beyond.  Here
every region is already grown by the robot's radius, so ``d - r_inscribed`` is the point's exact
clearance ``c`` to the regions the controller sees, and :func:`inflation_cost` is that cost as a
function of ``c``: a collision for ``c <= 0``, ``floor(252 exp(-k c))`` for ``0 < c <=
inflation_radius - robot_radius``, ``0`` beyond.  The costmap's 5 cm cells (a distance rounded to
a cell) are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import _validation as check
from ...core.basis import FloatArray

#: nav2_costmap_2d's INSCRIBED_INFLATED_OBSTACLE, and the largest inflated cost below it.
INSCRIBED = 253.0
_INFLATED_TOP = 252.0
#: The cost critic's weight is divided by this (nav2: "normalized by cost value").
_COST_NORMALISER = 254.0


@dataclass(frozen=True)
class CriticSettings:
    """Weights, powers and thresholds of the critics (nav2_bringup's values).

    Distances in m, angles in rad; ``*_offset`` are counts of path points, ``*_step`` strides
    over a trajectory's points, ``*_threshold`` the length of the local path at which the critic
    turns on or off (below it for the goal critics, above it for the others).

    Where the plugin's own default differs from the published configuration: ``path_align``
    weight 10, ratio 0.07; ``path_follow_offset`` 6; ``path_angle`` weight 2.2, max angle 0.785;
    ``cost_near_goal`` 0.5.
    """

    constraint_weight: float = 4.0
    constraint_power: int = 1
    cost_weight: float = 3.81
    cost_power: int = 1
    cost_critical: float = 300.0
    cost_near_collision: float = 253.0
    cost_collision: float = 1_000_000.0
    cost_near_goal: float = 1.0
    cost_step: int = 2
    goal_weight: float = 5.0
    goal_power: int = 1
    goal_threshold: float = 1.4
    goal_angle_weight: float = 3.0
    goal_angle_power: int = 1
    goal_angle_threshold: float = 0.5
    path_align_weight: float = 14.0
    path_align_power: int = 1
    path_align_ratio: float = 0.05
    path_align_step: int = 4
    path_align_threshold: float = 0.5
    path_align_offset: int = 20
    path_follow_weight: float = 5.0
    path_follow_power: int = 1
    path_follow_offset: int = 5
    path_follow_threshold: float = 1.4
    path_angle_weight: float = 2.0
    path_angle_power: int = 1
    path_angle_offset: int = 4
    path_angle_threshold: float = 0.5
    path_angle_max: float = 1.0
    prefer_forward_weight: float = 5.0
    prefer_forward_power: int = 1
    prefer_forward_threshold: float = 0.5

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name.endswith(("_power", "_step")):
                check.integer_at_least(name, value, 1)
            elif name.endswith("_offset"):
                check.integer_at_least(name, value, 0)
            else:
                check.non_negative(name, value)


def powered(term: FloatArray, power: int) -> FloatArray:
    """``term ** power`` (nav2 takes the power only when it is above 1)."""
    return term if power == 1 else term**power


def wrap(angle: FloatArray) -> FloatArray:
    """Angles wrapped into ``[-pi, pi)``, rad."""
    return np.asarray(np.remainder(np.asarray(angle) + math.pi, 2.0 * math.pi) - math.pi)


def constraint_critic(
    vx: FloatArray, dt: float, vx_min: float, vx_max: float, s: CriticSettings
) -> FloatArray:
    """``ConstraintCritic`` (diff drive): the time integral of the speed outside
    ``[vx_min, vx_max]``, ``sum_t (max(vx - vx_max, 0) + max(vx_min - vx, 0)) dt``."""
    over = np.maximum(vx - vx_max, 0.0) + np.maximum(vx_min - vx, 0.0)
    return powered(over.sum(axis=1) * dt * s.constraint_weight, s.constraint_power)


def inflation_cost(clearance: FloatArray, reach: float, scaling: float) -> FloatArray:
    """The inflation layer's cost at points of clearance ``clearance`` (m) to the inflated
    regions (module docstring): 253 at ``c <= 0``, ``floor(252 exp(-scaling c))`` up to
    ``reach`` (the inflation radius less the robot's), 0 beyond."""
    c = np.asarray(clearance, dtype=np.float64)
    inflated = np.floor(_INFLATED_TOP * np.exp(-scaling * np.maximum(c, 0.0)))
    return np.where(c <= 0.0, INSCRIBED, np.where(c <= reach, inflated, 0.0))


def cost_critic(
    clearance: FloatArray, reach: float, scaling: float, near_goal: bool, s: CriticSettings
) -> tuple[FloatArray, bool]:
    """``CostCritic`` at its strided points: per trajectory, ``collision_cost`` if any point
    collides, else the sum of the costs at least 1 (``critical_cost`` for those at or above
    ``near_collision_cost``; the others only away from the goal); times ``weight / 254``, over
    the number of points.  Also whether every trajectory collides (nav2's fail flag).

    ``clearance`` : shape ``(B, P)``, m, at every ``cost_step``-th point of each trajectory.
    """
    cost = inflation_cost(clearance, reach, scaling)
    collides = (clearance <= 0.0).any(axis=1)
    critical = cost >= s.cost_near_collision
    counted = (cost >= 1.0) & ~critical
    total = critical.sum(axis=1) * s.cost_critical
    if not near_goal:
        total = total + np.where(counted, cost, 0.0).sum(axis=1)
    total = np.where(collides, s.cost_collision, total)
    term = total * (s.cost_weight / _COST_NORMALISER / clearance.shape[1])
    return powered(term, s.cost_power), bool(collides.all())


def goal_critic(
    x: FloatArray, y: FloatArray, goal: tuple[float, float], s: CriticSettings
) -> FloatArray:
    """``GoalCritic``: the mean distance of a trajectory's points to the goal (the local path's
    last point), m."""
    distance = np.hypot(x - goal[0], y - goal[1]).mean(axis=1)
    return powered(distance * s.goal_weight, s.goal_power)


def goal_angle_critic(yaw: FloatArray, goal_yaw: float, s: CriticSettings) -> FloatArray:
    """``GoalAngleCritic``: the mean of ``|yaw - goal yaw|`` (wrapped) over a trajectory, rad."""
    angle = np.abs(wrap(yaw - goal_yaw)).mean(axis=1)
    return powered(angle * s.goal_angle_weight, s.goal_angle_power)


def prefer_forward_critic(vx: FloatArray, dt: float, s: CriticSettings) -> FloatArray:
    """``PreferForwardCritic``: the distance driven backwards, ``sum_t max(-vx, 0) dt``, m."""
    backwards = np.maximum(-vx, 0.0).sum(axis=1) * dt
    return powered(backwards * s.prefer_forward_weight, s.prefer_forward_power)


def path_follow_critic(
    x_end: FloatArray,
    y_end: FloatArray,
    path: FloatArray,
    valid: np.ndarray,
    furthest: int,
    s: CriticSettings,
) -> FloatArray:
    """``PathFollowCritic``: the distance from a trajectory's end to the path point
    ``path_follow_offset`` beyond the furthest one reached (the first valid one from there)."""
    last = len(path) - 1
    index = min(furthest + s.path_follow_offset, last)
    while index < last - 1 and not valid[index]:
        index += 1
    distance = np.hypot(x_end - path[index, 0], y_end - path[index, 1])
    return powered(distance * s.path_follow_weight, s.path_follow_power)


def path_angle_critic(
    pose: tuple[float, float, float],
    x_end: FloatArray,
    y_end: FloatArray,
    yaw_end: FloatArray,
    path: FloatArray,
    furthest: int,
    s: CriticSettings,
) -> FloatArray | None:
    """``PathAngleCritic`` (forward preference, its mode 0): where the robot's heading is off
    the bearing of the path point ``path_angle_offset`` beyond the furthest reached by at least
    ``path_angle_max``, ``|bearing of that point from a trajectory's end - its yaw there|``;
    None where it is not."""
    index = min(furthest + s.path_angle_offset, len(path) - 1)
    tx, ty = float(path[index, 0]), float(path[index, 1])
    bearing = math.atan2(ty - pose[1], tx - pose[0])
    if abs(math.remainder(pose[2] - bearing, 2.0 * math.pi)) < s.path_angle_max:
        return None
    angle = np.abs(wrap(np.arctan2(ty - y_end, tx - x_end) - yaw_end))
    return powered(angle * s.path_angle_weight, s.path_angle_power)


def path_align_applies(valid: np.ndarray, furthest: int, s: CriticSettings) -> bool:
    """Whether ``PathAlignCritic`` scores: the trajectories reach ``path_align_offset`` points
    along the path, and no more than ``path_align_ratio`` of the points up to there (and more
    than two) are blocked (nav2 leaves a blocked path to the obstacle critic)."""
    if furthest < s.path_align_offset or furthest == 0:
        return False
    invalid = int(np.count_nonzero(~valid[:furthest]))
    return not (invalid / furthest > s.path_align_ratio and invalid > 2)
