"""Bessel's controller in the shape of a nav2 controller plugin: :class:`Nav2Controller`.

ROS 2 navigation's controller server owns the loop and calls a plugin through
``nav2_core::Controller``: ``configure`` with its parameters, ``activate`` / ``deactivate``,
``setPlan(path)`` with the global planner's path, then ``computeVelocityCommands(pose,
velocity)`` at the controller frequency, ``setSpeedLimit(limit, percentage)`` when a speed filter
asks, ``cancel`` and ``reset``.  :class:`Nav2Controller` has those methods with plain Python types
(poses ``(x, y, yaw)`` in m and rad, twists ``(v, omega)`` in m/s and rad/s, a path a sequence of
poses), so that a ROS 2 node wraps it in a few lines (``examples/ros2/bessel_controller_node.py``)
and its every decision is tested here, without ROS.

What it drives is ``bessel-planned`` (:class:`besselnav.controllers.planned.PlannedBessel`) on
the plan it is given instead of a route of its own: certified closed-form segments of eqs. (1)
and (3) to via-poses ahead on the plan, handed over one to the next, the last to the plan's final
pose with its heading.  The obstacles it is told of (``obstacles`` of :meth:`configure`, regions
grown by the robot's radius) are certified against and give its distance reading; nav2's costmap
is not read (a node that wants it converts the costmap's obstacles to regions).  Its command then
passes through the one limits model (:class:`besselnav.loop.MotionLimits`: ``max_vel_x``,
``max_vel_theta``, ``acc_lim_x``, ``acc_lim_theta`` from the velocity the robot has) and the
speed limit, which scales ``v`` and ``omega`` together so that the path's curvature is kept.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .. import _validation as check
from ..controllers.planned import PlannedBessel
from ..core.basis import FloatArray
from ..core.obstacles import Region, RegionSet
from ..loop.limits import MotionLimits
from ..loop.protocols import Task
from ..loop.sensors import Readings
from ..planning.planner import Planner, PlannerSettings
from ..planning.route import Route, resampled

Pose = tuple[float, float, float]
Twist = tuple[float, float]


class ControllerException(RuntimeError):
    """nav2's ``nav2_core::ControllerException``: no command can be computed (not active, no
    plan, or the controller ended the run itself, e.g. ``zeno``)."""


@dataclass(frozen=True)
class Nav2Parameters:
    """The parameters of :meth:`Nav2Controller.configure`, validated once (nav2's names where
    nav2 has one).

    Parameters
    ----------
    controller_frequency : float
        Hz, > 0: how often ``compute_velocity_commands`` is called (the controller server's).
    max_vel_x : float
        Largest forward speed, m/s, > 0.
    max_vel_theta : float
        Largest turn rate, rad/s, > 0.
    acc_lim_x : float
        Largest change of the forward speed, m/s^2, > 0 (``inf``: none).
    acc_lim_theta : float
        Largest change of the turn rate, rad/s^2, > 0 (``inf``: none).
    xy_goal_tolerance : float
        m, > 0: the last segment drives until the robot is this near the plan's end.
    terms : int
        ``N`` of the controller, >= 3.
    beta : float
        eq. (6)'s factor at a contact fallback, < 0.
    margin : float
        m, > 0: the clearance every segment is certified to keep from the obstacles.
    lookahead : float
        m, > 0: how far along the plan a segment's target is taken.
    handover : float
        m, > 0: the path left to an intermediate via-pose when the next segment takes over.
    spacing : float
        m, > 0: the plan is resampled at this step.
    gain : float or None
        A fixed heading gain ``a`` (1/s, < 0); None: each segment's from the limits.
    obstacles : tuple of Region
        The regions to avoid (grown by the robot's radius), in the plan's frame.
    """

    controller_frequency: float = 20.0
    max_vel_x: float = 0.5
    max_vel_theta: float = 1.0
    acc_lim_x: float = 2.5
    acc_lim_theta: float = 3.2
    xy_goal_tolerance: float = 0.25
    terms: int = 4
    beta: float = -5.0
    margin: float = 0.04
    lookahead: float = 3.0
    handover: float = 0.3
    spacing: float = 0.25
    gain: float | None = None
    obstacles: tuple[Region, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in (
            "controller_frequency",
            "max_vel_x",
            "max_vel_theta",
            "xy_goal_tolerance",
            "margin",
            "lookahead",
            "handover",
            "spacing",
        ):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))
        for name in ("acc_lim_x", "acc_lim_theta"):
            value = float(getattr(self, name))
            if not value > 0.0:  # inf allowed: no limit
                raise check.ParameterError(name, f"must be > 0, got {value}")
            object.__setattr__(self, name, value)
        check.integer_at_least("terms", self.terms, 3)
        check.negative("beta", self.beta)
        if self.gain is not None:
            check.negative("gain", self.gain)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    @classmethod
    def from_mapping(cls, parameters: Mapping[str, Any]) -> Nav2Parameters:
        """From a parameter dictionary (a node's parameters); an unknown name is refused with
        the nearest known one."""
        known = [f.name for f in fields(cls)]
        for name in parameters:
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise check.ParameterError(
                    name, f"unknown parameter{hint}; known: {', '.join(known)}"
                )
        return cls(**parameters)

    @property
    def limits(self) -> MotionLimits:
        """The limits model of ``max_vel_x``, ``max_vel_theta``, ``acc_lim_x`` and
        ``acc_lim_theta``."""
        return MotionLimits(self.max_vel_x, self.max_vel_theta, self.acc_lim_x, self.acc_lim_theta)

    @property
    def period(self) -> float:
        """The control period ``1 / controller_frequency``, s."""
        return 1.0 / self.controller_frequency


@dataclass
class PlanRoute(Planner):
    """The planner on a route given to it (nav2's plan), not one it searches for: from a pose it
    routes to the plan's nearest point, then along the plan.  ``given`` has shape ``(m, 2)``."""

    given: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))

    def plan_route(self, start: tuple[float, float]) -> Route | None:
        """The route from ``start`` (m): straight to the plan's point nearest it, then along the
        plan from there, resampled at ``settings.spacing`` (m); never None."""
        points = np.asarray(self.given, dtype=np.float64)
        here = np.asarray(start, dtype=np.float64)
        nearest = int(np.argmin(np.hypot(*(points - here).T)))
        self.route = resampled(np.vstack([here, points[nearest:]]), self.settings.spacing)
        return self.route


class _OnPlan(PlannedBessel):
    """``bessel-planned`` on a given plan: its planner, made at each reset, is swapped for a
    :class:`PlanRoute` of the same map, goal and settings before the first segment is planned."""

    def __init__(self, plan: FloatArray, **options: Any) -> None:
        # The paper's timing, which settles on the goal pose asymptotically; the time-optimal
        # one comes to rest where its last schedule ends, millimetres off a pose-exact goal
        # (docs/timing.md), and is not yet a nav2 parameter.
        options.setdefault("timing", "exponential")
        super().__init__(**options)
        self.plan = plan

    def _plan(self, pose: Pose, progress: float | None, taking_up: float | None = None) -> bool:
        planner = self.planner
        if planner is not None and not isinstance(planner, PlanRoute):
            self.planner = PlanRoute(
                planner.regions,
                planner.goal,
                planner.goal_theta,
                planner.terms,
                planner.settings,
                given=self.plan,
            )
        return super()._plan(pose, progress, taking_up)


class Nav2Controller:
    """Bessel's controller with the methods of ``nav2_core::Controller`` (module docstring).

    Its life is nav2's: made, :meth:`configure`-d, :meth:`activate`-d; :meth:`set_plan`, then
    :meth:`compute_velocity_commands` at each cycle; :meth:`deactivate` and :meth:`cleanup`.

    Examples
    --------
    >>> controller = Nav2Controller()
    >>> controller.configure({"max_vel_x": 0.5})
    >>> controller.activate()
    >>> controller.set_plan([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 0.0, 0.0)])
    >>> v, omega = controller.compute_velocity_commands((0.0, 0.1, 0.0), (0.0, 0.0))
    """

    def __init__(self) -> None:
        self.parameters: Nav2Parameters | None = None
        self.active = False
        self.plan: FloatArray | None = None
        self.speed_limit = math.inf
        self._inner: _OnPlan | None = None
        self._world = RegionSet(())
        self._k = 0
        self._heading = 0.0
        self._last: Twist = (0.0, 0.0)
        self._cancelling = False

    # -- lifecycle ------------------------------------------------------------------------------

    def configure(self, parameters: Mapping[str, Any] | None = None) -> None:
        """Set the parameters (:class:`Nav2Parameters`, by name; the others keep their defaults).

        Raises
        ------
        ParameterError
            Naming an unknown parameter or one out of its range.
        """
        self.parameters = Nav2Parameters.from_mapping(dict(parameters or {}))
        self._world = RegionSet(self.parameters.obstacles)
        self.reset()

    def activate(self) -> None:
        """From now on it computes commands."""
        self._configured()
        self.active = True

    def deactivate(self) -> None:
        """From now on it refuses to compute commands, until activated again."""
        self.active = False

    def cleanup(self) -> None:
        """Forget the parameters and the plan (nav2's ``cleanup``)."""
        self.deactivate()
        self.parameters = None
        self.plan = None
        self._inner = None

    # -- the plan and the commands --------------------------------------------------------------

    def set_plan(self, path: Sequence[Sequence[float]]) -> None:
        """The global plan: poses ``(x, y, yaw)`` (m, m, rad), the goal last (its yaw is the
        heading to arrive at).  A new plan is followed from the next call on.

        Raises
        ------
        ParameterError
            Naming ``path`` for an empty plan, a pose that is not three finite numbers.
        """
        poses = np.asarray(path, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) == 0:
            raise check.ParameterError("path", "give at least one pose (x, y, yaw)")
        if not np.all(np.isfinite(poses)):
            raise check.ParameterError("path", "every pose must be finite")
        self.plan = poses
        self._inner = None  # a new plan: reset at the next command, from the pose then
        self._cancelling = False

    def compute_velocity_commands(self, pose: Sequence[float], velocity: Sequence[float]) -> Twist:
        """The command ``(v, omega)`` (m/s, rad/s) for the robot at ``pose`` ``(x, y, yaw)``
        (m, m, rad; the plan's frame) moving at ``velocity`` ``(v, omega)``.

        Raises
        ------
        ControllerException
            When not active, without a plan, or when the controller ended the run itself.
        ParameterError
            For a pose or velocity that is not finite.
        """
        parameters = self._configured()
        if not self.active:
            raise ControllerException("the controller is not active: activate() it first")
        if self.plan is None:
            raise ControllerException("no plan: set_plan() first")
        x, y, yaw = (check.finite("pose", float(v)) for v in pose)
        moving = tuple(check.finite("velocity", float(v)) for v in velocity)
        applied: Twist = (moving[0], moving[1])
        limits = parameters.limits
        if self._cancelling:
            # Brake to rest within the acceleration limits; cancel() is done once there.
            self._last = limits.body((0.0, 0.0), applied, parameters.period)
            return self._last
        inner = self._inner
        if inner is None:
            inner = self._start((x, y, yaw))
        else:
            # nav2 gives the yaw wrapped; the controller needs the continuous heading.
            self._heading += math.remainder(yaw - self._heading, 2.0 * math.pi)
            inner.applied(self._k - 1, applied[0], self._last[0])
        readings = Readings(self._k, self._k * parameters.period, parameters.period, applied)
        readings.pose = (x, y, self._heading)
        readings.distance = self._world.clearance_at(x, y) if self._world.regions else math.inf
        command = inner.compute_command(readings)
        if inner.ending is not None:
            raise ControllerException(f"no valid control: the controller ended ({inner.ending})")
        self._k += 1
        v, omega = limits.body(command, applied, parameters.period)
        # The speed limit scales both speeds by one factor, as the limits model does: the
        # curvature, and so the path, is kept.
        if abs(v) > self.speed_limit:
            scale = self.speed_limit / abs(v)
            v, omega = v * scale, omega * scale
        self._last = (v, omega)
        return self._last

    def set_speed_limit(self, speed_limit: float, percentage: bool) -> None:
        """At most ``speed_limit`` m/s, or ``speed_limit`` percent of ``max_vel_x`` when
        ``percentage``; 0 (nav2's ``NO_SPEED_LIMIT``) lifts it.

        Raises
        ------
        ParameterError
            Naming ``speed_limit`` when negative or not finite, or above 100 percent.
        """
        parameters = self._configured()
        limit = check.finite("speed_limit", speed_limit)
        if limit < 0.0 or (percentage and limit > 100.0):
            upper = " and <= 100 as a percentage" if percentage else ""
            raise check.ParameterError("speed_limit", f"must be >= 0{upper}, got {limit}")
        if limit == 0.0:
            self.speed_limit = math.inf
        else:
            self.speed_limit = parameters.max_vel_x * limit / 100.0 if percentage else limit

    def cancel(self) -> bool:
        """Stop: from now on the commands brake to rest within the acceleration limits; True
        once the last command was rest (nav2 calls it until it is)."""
        self._cancelling = True
        return self._last == (0.0, 0.0)

    def reset(self) -> None:
        """Forget the plan's progress, the cancel and the speed limit (a new task follows)."""
        self._inner = None
        self._cancelling = False
        self._last = (0.0, 0.0)
        self.speed_limit = math.inf

    # -- inside ---------------------------------------------------------------------------------

    def _configured(self) -> Nav2Parameters:
        if self.parameters is None:
            raise ControllerException("the controller is not configured: configure() it first")
        return self.parameters

    def _start(self, pose: Pose) -> _OnPlan:
        """Reset the wrapped controller for the plan, from ``pose``."""
        parameters = self._configured()
        assert self.plan is not None
        goal = self.plan[-1]
        settings = PlannerSettings(
            margin=parameters.margin,
            lookahead=parameters.lookahead,
            handover=parameters.handover,
            spacing=parameters.spacing,
            exact_goal_heading=True,
        )
        inner = _OnPlan(
            self.plan[:, :2],
            terms=parameters.terms,
            beta=parameters.beta,
            settings=settings,
            gain=parameters.gain,
        )
        self._k = 0
        self._heading = pose[2]
        inner.reset(
            Task(
                start=pose,
                goal=(float(goal[0]), float(goal[1])),
                goal_theta=float(goal[2]),
                limits=parameters.limits,
                rate=parameters.controller_frequency,
                regions=parameters.obstacles,
                goal_tolerance=parameters.xy_goal_tolerance,
            )
        )
        self._inner = inner
        return inner


__all__ = ["ControllerException", "Nav2Controller", "Nav2Parameters", "PlanRoute"]
