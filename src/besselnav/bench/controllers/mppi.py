"""``mppi`` and ``mppi-planned``: nav2's MPPI controller (``nav2_mppi_controller``).

Model predictive path integral control as nav2 implements it (``Optimizer::evalControl``), at
every sample, with ``u`` the control sequence (``T`` steps of ``model_dt``) kept between calls:

1. **State.**  The speed now: the last command, clamped to what the accelerations reach in one
   period from the applied ``(v, omega)`` (nav2's ``prepare``, closed loop).  The local path
   (:class:`besselnav.bench.routes.PathHandler`, nav2's path handler) and its length.
2. **Samples.**  ``u``'s first element clamped to what the accelerations reach from the speed
   now; ``B`` sequences ``u + eps``, ``eps ~ N(0, diag(vx_std^2, wz_std^2))`` drawn afresh at
   every call (nav2_bringup's ``regenerate_noises: true``).
3. **Rollouts** (:func:`._mppi_kernel.rollout`): nav2's diff-drive motion model (each step's speed
   clamped to what the accelerations reach from the step before; the turn rate likewise), each
   step on the exact arc.
4. **Critics** (:mod:`.mppi_critics`), in nav2_bringup's order and with its weights: constraint,
   cost (the inflation cost of the regions in sensing range, stopping at the first critic that
   finds every trajectory in collision), goal, goal angle, path align, path follow, path angle,
   prefer forward.
5. **Update** (:mod:`.mppi_update`; :func:`~.mppi_update.weighted_update`, nav2's
   ``updateControlSequence``): with ``S_k`` the cost of sample ``k`` plus ``gamma / std^2 sum_t
   eps_kt u_t`` for each axis, ``w_k = exp(-(S_k - min S) / temperature) / sum``, and ``u =
   sum_k w_k (u + eps_k)``; then the Savitzky-Golay filter of nav2
   (:func:`~.mppi_update.savitzky_golay`: a 9-point quadratic window over the last four commands
   sent and the sequence, its last element left as it is) and the limits
   (:func:`~.mppi_update.constrained`: speeds, then accelerations step by step from the speed
   now).
6. **Validation and fallback**: the optimal sequence's trajectory over its first
   ``collision_lookahead_time`` (2 s) must keep out of the regions in range (nav2's default
   trajectory validator); if it does not, or if every sample collides, the sequence is reset to
   zero and the optimisation run again, ``retry_attempt_limit`` (1) times; then the controller
   fails for this sample and commands ``(0, 0)`` (nav2 raises ``NoValidControl``, and its server
   stops the robot), counted as ``failures`` (each reset as ``fallbacks``).
7. **Command** ``u[0]``; ``u`` shifted one step (its last element repeated) for the next call.

**Given.**  ``mppi``: what ``dwa`` is given (``POSE_AND_REGIONS``: the true pose, the regions
within sensing range and the distance reading); with no map there is no route, and the path
critics follow the straight line from the robot to the goal, made again at every sample (what
nav2's planner, which re-plans every second, gives on a map without obstacles).
``mppi-planned``: also the whole map at the start (``map_given``), as ``bessel-planned``: its
path is the route over it (:func:`besselnav.bench.routes.route_for`, the same object for every
controller of the case).

**Kept from nav2**: the optimiser (batch 2000, 56 steps of 0.05 s, one iteration, gamma 0.015),
the motion model's clamps, the critics, their order, weights, powers and thresholds, the softmax
update with its ``gamma`` term, the Savitzky-Golay filter, the limits applied to the sequence, the
path handler's pruning, the validator and the fallback: nav2_bringup's ``nav2_params.yaml``
throughout (where the plugin's own default differs: batch 1000, see
:class:`.mppi_critics.CriticSettings`).

**Changed, and why:**

* *The first element is the command sent.*  nav2 pins the sequence's first element to the speed
  now and sends the second (its rollouts hold the speed now for a step: a model of the time from
  measurement to actuation).  The benchmark's loop applies each command at once over the next
  period, so the rollouts start with the command sent, which is clamped to what the
  accelerations reach from the speed now (nav2's branch for a sequence that is not shifted);
  the sequence is still shifted after each call, and the filter's window is the four commands
  sent before, then the sequence.
* *Exact arcs*: each rollout step moves on the exact arc of its ``(v, omega)``, the plant of the
  loop (nav2: forward Euler with the heading at the start of the step), at the same cost.
* *Exact clearance instead of a costmap*: the cost critic's cost is the inflation layer's as a
  function of the exact clearance to the regions in sensing range (:mod:`.mppi_critics`), the
  inflation radius and scaling of nav2_bringup's local costmap (0.70 m from the centre, 3.0/m;
  the regions are grown by the robot's radius, ``task.robot_radius``, so the inflation reaches
  0.70 m less that beyond them); the regions are the costmap, the sensing range its extent, and
  points beyond it are free.
* *Scaled to the benchmark's robot*: the speed and turn limits and accelerations are the loop's
  (:class:`besselnav.bench.world.Limits`: 2 m/s, 3 rad/s, 4 m/s^2, 8 rad/s^2; nav2's 0.5 m/s,
  1.9 rad/s, 3, 3.5), the sampling deviations the same shares of them as nav2's (0.4 of the top
  speed, 0.21 of the top turn rate: nav2's 0.2 m/s and 0.4 rad/s; at 0.2 m/s the gamma term's
  pull towards zero held the 2 m/s robot near 0.6 m/s, and nav2's README asks for larger
  deviations on a faster robot), reversing down to ``-reverse_share`` of the top speed (nav2:
  -0.35 of 0.5), ``model_dt`` the loop's period (nav2 requires them equal to shift the
  sequence), and the path handler's ``prune_distance`` 5 m, the sensing range (nav2: 2 m for
  0.5 m/s; at 2 m/s the 2.8 s horizon reaches 5.6 m, and nav2's README asks for a prune distance
  in proportion to the speed and horizon: the path follow critic cannot drive faster than the
  path it is shown).
* *No goal heading*: where the case gives none the goal angle critic aims at the direction of the
  path's last piece (a planner's last pose faces along it).

**Tuned** (:mod:`besselnav.bench.tuning`, 30 held-out cases of each suite at seed 0, success
share first, then the median time), from temperature 0.15, 0.3, 0.6 at nav2's cost critic weight
3.81 and weight 7.62 at 0.3: ``mppi`` nav2's own temperature 0.3 and weight 3.81 (success shares
0.650 0.717 0.700 / 0.700); ``mppi-planned`` temperature 0.6 and weight 3.81
(:data:`PLANNED_SETTINGS`; 0.983 1.000 1.000 / 1.000, the ties split by the median time, 9.07,
8.57 and 8.98 s), at the grid's edge (the highest temperature; beyond it was not tried).  (On the
procedure's former cases, 60 of ``random-circles`` alone, both had chosen 0.6.)

Randomness: a :class:`numpy.random.Generator` seeded at reset from ``seed`` and the task's start
and goal (:func:`task_generator`): a run depends on nothing else, so it is the same with any
number of workers.  (Two cases with the same start and goal draw the same noise; the
benchmark's suites draw both at random.  Before the one-loop redesign the case's suite and index
were mixed in too, which the controller is no longer told: the tuning below drew other noise.)

Its time per step is measured by ``benchmarks/bench_mppi.py`` (``docs/benchmark.md``).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from ... import _validation as check
from ...core.basis import FloatArray
from ...core.obstacles import Polygon, Wall
from ...loop.limits import MotionLimits
from ..routes import LocalPath, PathHandler, Route, route_for, straight_route
from ..sensing import Surroundings
from . import mppi_critics as critics
from .base import POSE_AND_REGIONS, Pose3, Readings, Task
from .mppi_critics import CriticSettings
from .mppi_update import (
    SAVITZKY_GOLAY,
    clamp_by_accel,
    constrained,
    savitzky_golay,
    weighted_update,
)

#: Cell of the grid that finds the circles near each rollout point, m.
_CLEARANCE_CELL = 0.15


@dataclass(frozen=True)
class MppiSettings:
    """nav2's MPPI parameters (nav2_bringup's values; module docstring).

    Parameters
    ----------
    batch_size : int
        Sampled sequences per iteration.
    time_steps : int
        Steps per sequence.
    iteration_count : int
    temperature : float
        Of the softmax, > 0 (tuned; nav2's is 0.3).
    gamma : float
        Weight of the control-cost term of the update, >= 0.
    vx_std_share, wz_std_share : float
        Sampling standard deviations as shares of the top speed and turn rate, > 0 (nav2's
        ``vx_std`` 0.2 m/s of its 0.5 m/s, ``wz_std`` 0.4 rad/s of its 1.9 rad/s).
    reverse_share : float
        Lowest speed as a share of the top speed, reversed (``vx_min = -reverse_share
        max_speed``), in [0, 1].
    retry_attempt_limit : int
        Resets and re-runs before a sample fails.
    collision_lookahead_time : float
        Time of the optimal trajectory checked for collision, s.
    inflation_radius : float
        Inflation layer's radius from the robot's centre, m (> the robot's radius).
    cost_scaling_factor : float
        Inflation layer's decay, 1/m.
    prune_distance : float
        Length of the local path, m.
    sgf_order : {1, 2}
        Savitzky-Golay filter's order.
    critics : CriticSettings
    seed : int
        Mixed into every case's generator.
    """

    batch_size: int = 2000
    time_steps: int = 56
    iteration_count: int = 1
    temperature: float = 0.3
    gamma: float = 0.015
    vx_std_share: float = 0.4
    wz_std_share: float = 0.4 / 1.9
    reverse_share: float = 0.7
    retry_attempt_limit: int = 1
    collision_lookahead_time: float = 2.0
    inflation_radius: float = 0.70
    cost_scaling_factor: float = 3.0
    prune_distance: float = 5.0
    sgf_order: int = 2
    critics: CriticSettings = field(default_factory=CriticSettings)
    seed: int = 0

    def __post_init__(self) -> None:
        check.integer_at_least("batch_size", self.batch_size, 1)
        check.integer_at_least("time_steps", self.time_steps, 2)
        check.integer_at_least("iteration_count", self.iteration_count, 1)
        check.integer_at_least("retry_attempt_limit", self.retry_attempt_limit, 0)
        check.integer_at_least("seed", self.seed, 0)
        for name in (
            "temperature",
            "vx_std_share",
            "wz_std_share",
            "collision_lookahead_time",
            "inflation_radius",
            "cost_scaling_factor",
            "prune_distance",
        ):
            check.positive(name, getattr(self, name))
        check.non_negative("gamma", self.gamma)
        share = check.non_negative("reverse_share", self.reverse_share)
        if share > 1.0:
            raise check.ParameterError("reverse_share", f"must be in [0, 1], got {share}")
        if self.sgf_order not in SAVITZKY_GOLAY:
            raise check.ParameterError("sgf_order", f"must be 1 or 2, got {self.sgf_order!r}")
        if not isinstance(self.critics, CriticSettings):
            raise check.ParameterError("critics", "must be a CriticSettings")


def task_generator(task: Task, seed: int) -> np.random.Generator:
    """The generator of one run: seeded by ``seed`` and the task's start and goal."""
    where = np.array([*task.start, *task.goal], dtype=np.float64).tobytes()
    return np.random.default_rng([seed, zlib.crc32(where)])


class Mppi:
    """nav2's MPPI controller on the straight line to the goal (module docstring)."""

    name = "mppi"
    sensors = POSE_AND_REGIONS
    map_given = False

    def __init__(self, settings: MppiSettings | None = None) -> None:
        self.settings = settings or MppiSettings()
        s = self.settings
        self.ending: str | None = None
        # Until reset: the task's limits, period, sensing range and inflation's reach.
        self.limits = MotionLimits()
        self.dt = 1.0
        self.window = math.inf
        self.reach = s.inflation_radius
        self.goal = (0.0, 0.0)
        self.goal_theta: float | None = None
        self.route: Route | None = None
        self.handler: PathHandler | None = None
        self.rng = np.random.default_rng(s.seed)
        self.sequence = np.zeros((2, s.time_steps))
        self.history = np.zeros((4, 2))
        self.last = (0.0, 0.0)
        self.vx_min = 0.0
        self.accel = np.zeros(3)
        self.stds = (0.0, 0.0)
        self.fallbacks = self.failures = 0

    def _route(self, task: Task) -> Route | None:
        """The global route (None: the straight line to the goal at every sample)."""
        return None

    def reset(self, task: Task) -> None:
        """Take the task's limits, goal, route and period (nav2's ``model_dt``), seed the run's
        generator (:func:`task_generator`) and clear the sequence and the counters.

        Raises
        ------
        ParameterError
            If ``inflation_radius`` does not exceed the task's robot radius, or a speed, turn-rate
            or acceleration limit is infinite (the sampling spreads are shares of them).
        """
        s, limits = self.settings, task.limits
        self.reach = s.inflation_radius - task.robot_radius
        if self.reach <= 0.0:
            raise check.ParameterError(
                "inflation_radius",
                f"must exceed the robot's radius {task.robot_radius} m, got {s.inflation_radius}",
            )
        for name in ("max_speed", "max_turn_rate", "max_acceleration", "max_turn_acceleration"):
            if not math.isfinite(getattr(limits, name)):
                # The sampling deviations and the sequence's clamps are shares of them.
                raise check.ParameterError(name, f"{self.name} needs a finite {name}, got inf")
        self.ending = None
        self.limits = limits
        self.dt = task.period  # model_dt: nav2 requires the controller's period
        self.goal, self.goal_theta = task.goal, task.goal_theta
        self.rng = task_generator(task, s.seed)
        self.route = self._route(task)
        self.window = window = task.sensing_range
        self.handler = (
            None
            if self.route is None
            else PathHandler(self.route, window, s.prune_distance, window)
        )
        self.vx_min = -s.reverse_share * limits.max_speed
        self.accel = np.array(
            [limits.max_acceleration, -limits.max_acceleration, limits.max_turn_acceleration]
        )
        self.stds = (s.vx_std_share * limits.max_speed, s.wz_std_share * limits.max_turn_rate)
        self._restart()
        self.fallbacks = self.failures = 0

    def _restart(self) -> None:
        """nav2's ``Optimizer::reset``: the sequence, the filter's history, the last command."""
        self.sequence = np.zeros((2, self.settings.time_steps))
        self.history = np.zeros((4, 2))
        self.last = (0.0, 0.0)

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The first ``(v, omega)`` (m/s, rad/s) of the sequence after ``iteration_count`` MPPI
        iterations from the reachable speeds; an invalid sequence is restarted (counted
        ``fallbacks``) up to ``retry_attempt_limit`` times, after which the robot stops (counted
        ``failures``)."""
        s, limits, sensing, pose = self.settings, self.limits, readings, readings.pose
        assert pose is not None
        period = sensing.period
        v0, w0 = sensing.applied
        up, turn = limits.max_acceleration * period, limits.max_turn_acceleration * period
        speed = (
            min(max(self.last[0], v0 - up), v0 + up),
            min(max(self.last[1], w0 - turn), w0 + turn),
        )
        local = self._local(pose)
        seen = sensing.surroundings or Surroundings(np.zeros((0, 2)), np.zeros(0))
        attempts = 0
        while True:
            fail = False
            for _ in range(s.iteration_count):
                fail = self._iterate(pose, speed, local, seen)
            if not fail and self._valid(pose, speed, seen):
                break
            self.fallbacks += 1
            self._restart()
            attempts += 1
            if attempts > s.retry_attempt_limit:
                self.failures += 1
                return 0.0, 0.0
        v, w = float(self.sequence[0, 0]), float(self.sequence[1, 0])
        self.sequence[:, :-1] = self.sequence[:, 1:].copy()  # nav2's shiftControlSequence
        self.last = (v, w)
        return v, w

    def _local(self, pose: Pose3) -> LocalPath:
        position = (pose[0], pose[1])
        if self.handler is not None:
            return self.handler.local(position)
        window = self.window
        line = straight_route(position, self.goal)
        return PathHandler(line, window, self.settings.prune_distance, window).local(position)

    def _iterate(
        self, pose: Pose3, speed: tuple[float, float], local: LocalPath, seen: Surroundings
    ) -> bool:
        """One optimisation (steps 2 to 5); whether every sample collided."""
        from ._mppi_kernel import rollout

        s, u, dt = self.settings, self.sequence, self.dt
        up, turn = self.limits.max_acceleration * dt, self.limits.max_turn_acceleration * dt
        u[0, 0] = clamp_by_accel(speed[0], u[0, 0], -up, up)
        u[1, 0] = min(max(u[1, 0], speed[1] - turn), speed[1] + turn)
        noise = self.rng.standard_normal((2, s.batch_size, s.time_steps))
        stds = self.stds
        vx, x, y, yaw = rollout(
            np.array(pose, dtype=np.float64),
            np.array(speed, dtype=np.float64),
            u,
            noise,
            np.array(stds),
            dt,
            self.accel,
        )
        costs, fail = self.score(pose, vx, x, y, yaw, local, seen)
        update = weighted_update(costs, u, noise, stds, s.temperature, s.gamma)
        update, self.history = savitzky_golay(update, self.history, s.sgf_order)
        self.sequence = constrained(update, speed, self.limits, self.vx_min, dt)
        return fail

    def score(
        self,
        pose: Pose3,
        vx: FloatArray,
        x: FloatArray,
        y: FloatArray,
        yaw: FloatArray,
        local: LocalPath,
        seen: Surroundings,
    ) -> tuple[FloatArray, bool]:
        """The critics' cost of each trajectory (step 4), and whether every one collides."""
        c, dt = self.settings.critics, self.dt
        costs = critics.constraint_critic(vx, dt, self.vx_min, self.limits.max_speed, c)
        step = c.cost_step
        points = np.stack([x[:, ::step], y[:, ::step]], axis=-1)
        clearance = self.clearance(points, seen)
        near_goal = local.length < c.cost_near_goal
        scaling = self.settings.cost_scaling_factor
        term, fail = critics.cost_critic(clearance, self.reach, scaling, near_goal, c)
        costs = costs + term
        if fail:
            return costs, True
        length, path = local.length, local.points
        if length <= c.goal_threshold:
            costs += critics.goal_critic(x, y, (float(path[-1, 0]), float(path[-1, 1])), c)
        if length <= c.goal_angle_threshold:
            costs += critics.goal_angle_critic(yaw, self._goal_yaw(local), c)
        uses_path = length >= min(
            c.path_align_threshold, c.path_follow_threshold, c.path_angle_threshold
        )
        if uses_path:
            from ._mppi_kernel import furthest_reached, path_align

            furthest = furthest_reached(x, y, path, local.along)
            valid = self.clearance(path[None, :-1], seen)[0] > 0.0
            if length >= c.path_align_threshold and critics.path_align_applies(valid, furthest, c):
                mean = path_align(x, y, path, local.along, valid, furthest, c.path_align_step)
                costs += critics.powered(mean * c.path_align_weight, c.path_align_power)
            if len(path) >= 2 and length >= c.path_follow_threshold:
                costs += critics.path_follow_critic(x[:, -1], y[:, -1], path, valid, furthest, c)
            if length >= c.path_angle_threshold:
                term_angle = critics.path_angle_critic(
                    pose, x[:, -1], y[:, -1], yaw[:, -1], path, furthest, c
                )
                if term_angle is not None:
                    costs += term_angle
        if length >= c.prefer_forward_threshold:
            costs += critics.prefer_forward_critic(vx, dt, c)
        return costs, False

    def _goal_yaw(self, local: LocalPath) -> float:
        """The goal critics' heading: the case's goal heading where the local path ends at the
        goal and one is given, else the direction of the path's last piece."""
        end = local.points[-1]
        if self.goal_theta is not None and math.dist(end, self.goal) < 1e-9:
            return self.goal_theta
        return float(local.yaws[-1])

    def clearance(self, points: FloatArray, seen: Surroundings) -> FloatArray:
        """Clearance of ``points (..., 2)`` to ``seen`` where below the inflation's reach (the
        inflation radius less the robot's), ``+inf`` beyond (no cost), m."""
        from ._mppi_kernel import capped_clearance

        flat = np.ascontiguousarray(points.reshape(-1, 2))
        walls = [r for r in seen.others if isinstance(r, Wall)]
        table = np.array([[*w.point, *w.normal, w.margin] for w in walls]).reshape(-1, 5)
        shapes = [r for r in seen.others if isinstance(r, Polygon)]
        polygons = (
            np.concatenate([np.zeros((0, 2)), *(g.vertices for g in shapes)]),
            np.cumsum([0] + [len(g.vertices) for g in shapes]).astype(np.int64),
            np.array([g.margin for g in shapes], dtype=np.float64),
        )
        d = capped_clearance(
            flat, seen.centres, seen.radii, table, polygons, self.reach, _CLEARANCE_CELL
        )
        for region in seen.others:
            if not isinstance(region, Wall | Polygon):
                d = np.minimum(d, region.clearance(flat))
        return np.asarray(d.reshape(points.shape[:-1]))

    def _valid(self, pose: Pose3, speed: tuple[float, float], seen: Surroundings) -> bool:
        """nav2's default trajectory validator: the optimal sequence's first
        ``collision_lookahead_time`` s keep out of the regions."""
        from ._mppi_kernel import rollout

        s = self.settings
        count = min(s.time_steps, int(s.collision_lookahead_time / self.dt))
        _, x, y, _ = rollout(
            np.array(pose, dtype=np.float64),
            np.array(speed, dtype=np.float64),
            np.ascontiguousarray(self.sequence[:, :count]),
            np.zeros((2, 1, count)),
            np.zeros(2),
            self.dt,
            self.accel,
        )
        if not len(seen):
            return True
        return bool((seen.clearance(np.stack([x[0], y[0]], axis=-1)) > 0.0).all())

    def counters(self) -> dict[str, int]:
        """``{"fallbacks": n, "failures": m}``: restarts of the sequence and samples it gave up
        on."""
        return {"fallbacks": self.fallbacks, "failures": self.failures}


#: ``mppi-planned``'s settings: :class:`MppiSettings`' but the temperature, 0.6, the tuning's
#: winner for it (``mppi``'s is nav2's 0.3; module docstring).
PLANNED_SETTINGS = MppiSettings(temperature=0.6)


class MppiPlanned(Mppi):
    """``mppi`` on the case's route (module docstring); ``settings`` None:
    :data:`PLANNED_SETTINGS`."""

    name = "mppi-planned"
    map_given = True

    def __init__(self, settings: MppiSettings | None = None) -> None:
        super().__init__(settings or PLANNED_SETTINGS)

    def _route(self, task: Task) -> Route:
        return route_for(task)
