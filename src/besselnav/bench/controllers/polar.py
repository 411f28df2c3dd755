"""``polar``: the pose-stabilising law in polar coordinates (Astolfi; Corke, *Robotics, Vision and
Control*, "Moving to a pose").

With ``(dx, dy)`` the goal position minus the robot's, ``theta`` its heading and ``theta_g`` the
goal heading::

    rho   = sqrt(dx^2 + dy^2)
    alpha = wrap(atan2(dy, dx) - theta)            the goal's bearing from the robot's heading
    beta  = wrap(theta_g - theta - alpha)          Corke's beta = -theta - alpha, goal heading 0
    v     = k_rho rho,      omega = k_alpha alpha + k_beta beta

The linearised closed loop is stable for ``k_rho > 0, k_beta < 0, k_alpha - k_rho > 0`` (Corke);
Astolfi's condition for the bearing never to leave ``(-pi/2, pi/2]`` (strong stability) is
``k_alpha + 5/3 k_beta - 2/pi k_rho > 0``.  Near the goal ``rho' = -k_rho rho cos(alpha)``, so
``rho`` decays exponentially, at the rate ``k_rho`` once ``alpha`` has settled.

Backwards.  Corke's rule: when the goal is behind, ``alpha`` outside ``(-pi/2, pi/2]``, the robot
drives backwards: the law is applied to the reversed robot, whose heading is ``theta + pi`` and
whose goal heading is ``theta_g + pi`` (so ``beta`` keeps its formula), and ``v = -k_rho rho``.
The direction is chosen once, from ``alpha`` at the start: under the strong-stability condition
``alpha`` then stays in ``(-pi/2, pi/2]`` (Astolfi), and choosing again at every sample could only
chatter at ``alpha = pm pi/2``.

Goal heading.  ``case.goal_theta``, or if None the direction from the start to the goal: the pose
a robot that starts facing the goal reaches by driving straight.

Gains: ``k_rho = 3, k_alpha = 8, k_beta = -3`` (:data:`TUNED_GAINS`).  :class:`PolarGains`'
defaults are ``3, 8, -1.5``, the textbook example of this law (Siegwart and Nourbakhsh,
*Introduction to Autonomous Mobile Robots*, whose presentation of Astolfi's law Corke's follows;
the book's own figure may use another ``k_beta``, not checked here).  ``polar`` has no
avoidance, so a grid on worlds with regions only chooses which paths happen to miss them (in an
empty world every choice that meets the conditions converges, ``tests/test_bench_controllers.py``);
it is tuned all the same, by the procedure every controller is (:mod:`besselnav.bench.tuning`,
30 held-out cases of each suite at seed 0): the textbook triple, ``(1, 3, -0.5)``,
``(5, 12, -2)`` and ``(3, 8, -3)`` gave success shares 0.033, 0.033, 0.033 and 0.050.  Each
satisfies Corke's conditions and Astolfi's strong one, ``k_alpha + 5/3 k_beta - 2/pi k_rho > 0``
(the chosen: ``8 - 5 - 1.91 = 1.09``).  Under the speed limit (2 m/s) the law
saturates beyond ``rho = 2/3`` m, where the loop scales ``v`` and ``omega`` together: the
closed loop's path in ``(rho, alpha, beta)`` is unchanged, only travelled more slowly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from ... import _validation as check
from .base import POSE_AND_REGIONS, Pose3, Readings, Task, wrap


@dataclass(frozen=True)
class PolarGains:
    """``k_rho`` (1/s, > 0), ``k_alpha`` (1/s, > k_rho), ``k_beta`` (1/s, < 0)."""

    k_rho: float = 3.0
    k_alpha: float = 8.0
    k_beta: float = -1.5

    def __post_init__(self) -> None:
        check.positive("k_rho", self.k_rho)
        check.negative("k_beta", self.k_beta)
        if not self.k_alpha - self.k_rho > 0.0:
            raise check.ParameterError(
                "k_alpha", f"must be > k_rho = {self.k_rho} (stability), got {self.k_alpha}"
            )


def polar_law(
    pose: Pose3, goal: tuple[float, float, float], gains: PolarGains, direction: float
) -> tuple[float, float]:
    """``(v, omega)`` (m/s, rad/s) of the polar law at ``pose`` for the goal pose ``goal``;
    ``direction`` is +1 (forwards) or -1 (backwards: the reversed robot, see the module)."""
    x, y, theta = pose
    dx, dy = goal[0] - x, goal[1] - y
    heading = theta if direction > 0 else theta + math.pi
    rho = math.hypot(dx, dy)
    alpha = wrap(math.atan2(dy, dx) - heading)
    beta = wrap(goal[2] - theta - alpha)
    return direction * gains.k_rho * rho, gains.k_alpha * alpha + gains.k_beta * beta


class _Goal(Protocol):
    """What the goal rules read of a task (a :class:`besselnav.loop.Task` or a case)."""

    @property
    def start(self) -> tuple[float, float, float]: ...

    @property
    def goal(self) -> tuple[float, float]: ...

    @property
    def goal_theta(self) -> float | None: ...


def goal_pose(case: _Goal) -> tuple[float, float, float]:
    """The goal pose: ``case.goal_theta`` or, if None, the direction from start to goal."""
    gx, gy = case.goal
    if case.goal_theta is not None:
        return gx, gy, case.goal_theta
    return gx, gy, math.atan2(gy - case.start[1], gx - case.start[0])


def start_direction(case: _Goal) -> float:
    """+1 when the goal is ahead at the start (``alpha`` in ``(-pi/2, pi/2]``), else -1."""
    x, y, theta = case.start
    gx, gy = case.goal
    alpha = wrap(math.atan2(gy - y, gx - x) - theta)
    return 1.0 if -math.pi / 2 < alpha <= math.pi / 2 else -1.0


#: ``polar``'s gains: the textbook triple with ``k_beta = -3`` (a stronger final turn), chosen by
#: the benchmark's tuning (:mod:`besselnav.bench.tuning`).  :class:`PolarGains`' defaults stay
#: the textbook's, which ``polar-cbf``'s nominal law keeps (its barrier was tuned on them).
TUNED_GAINS = PolarGains(k_beta=-3.0)


class Polar:
    """The polar pose-stabilising law, no avoidance (see the module docstring)."""

    name = "polar"
    sensors = POSE_AND_REGIONS
    map_given = False

    def __init__(self, gains: PolarGains | None = None) -> None:
        self.gains = gains or TUNED_GAINS
        self.ending: str | None = None
        self.goal = (0.0, 0.0, 0.0)
        self.direction = 1.0

    def reset(self, task: Task) -> None:
        """Take the goal pose (:func:`goal_pose`) and the start direction
        (:func:`start_direction`) of ``task``."""
        self.ending = None
        self.goal = goal_pose(task)
        self.direction = start_direction(task)

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """:func:`polar_law` at the true pose: ``(v, omega)``, m/s and rad/s."""
        assert readings.pose is not None
        return polar_law(readings.pose, self.goal, self.gains, self.direction)

    def counters(self) -> dict[str, int]:
        """No counters: ``{}``."""
        return {}
