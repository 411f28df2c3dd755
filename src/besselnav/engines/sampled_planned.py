"""The sampled engine for the modes with planned segments: ``planned`` and ``sensed``.

A robot on planned segments re-plans, hands over and corrects its coefficients at every sample,
so the loop (:mod:`besselnav.loop`) takes every sample in Python; its controller is the
library's (:mod:`besselnav.controllers`), the one the benchmark runs under its names:

* ``planned``: :class:`besselnav.controllers.planned.PlannedBessel` (``bessel-planned``), given the
  scenario's regions as its map and its true pose (the ``pose`` sensor) and the distance reading
  for its contact fallback (eq. 6);
* ``sensed``: :class:`besselnav.controllers.sensed.SensedBessel` (``bessel-guarded``), given no map:
  the heading and distance sensors of the scenario and its odometry (the pose integrated from what
  was sent to the wheels), the map built from its readings.

The segments are timed from the robot's limits (``[robot.limits]``, as the benchmark times them)
where a speed limit is given, else at the scenario's ``a`` (as the analytic and ode engines run
the planned mode); ``sensed`` needs the speed and acceleration limits (its speed within the free
space it senses is a braking distance).  The run ends when the last segment's heading settles at
``theta_stop`` (``converged`` within the goal tolerance, else ``stopped``), at ``time_limit``, or
at the controller's own ending.  The time limit is ten times the ideal time to ``theta_stop``
(:data:`TIME_LIMIT_FACTOR`) at the gain that times the run: the scenario's ``a``, or, for a run
timed by the limits, the gain of its first planned segment (:class:`FirstPlanTimeLimit`).

Neither re-fits (they re-plan), and ``planned`` reads its true pose: :func:`.modes.check_mode`
refuses a position sensor, ``feedback = "refit"`` and, for ``planned``, a heading sensor.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..controllers.planned import Pieces, PlannedBessel
from ..controllers.sensed import SensedBessel
from ..loop import (
    DistanceReader,
    HeadingReader,
    OdometryReader,
    PoseReader,
    Sensor,
    TimeLimit,
    run,
)
from ..loop.endings import RunState
from ..planning.planner import PlannerSettings
from ..result import SimulationResult
from ..scenario import Scenario
from .hybrid import LocalProblem
from .modes import AVOIDANCE
from .sampled_parts import (
    SampleClock,
    goal_frame_plant,
    goal_frame_task,
    loop_settings,
    scan_distance,
)
from .sampled_result import TIME_LIMIT_FACTOR, sampled_result


class FirstPlanTimeLimit:
    """``time_limit`` at :data:`TIME_LIMIT_FACTOR` times the time the gain of the first planned
    segment takes from its start heading to ``theta_stop`` (a run timed by the limits is not
    timed by the scenario's ``a``); ``fallback`` samples while no segment has been planned.

    Parameters
    ----------
    rate : float
        Control rate, Hz.
    theta_stop : float
        rad.
    fallback : int
        Samples, until a first segment is planned.
    """

    def __init__(self, rate: float, theta_stop: float, fallback: int) -> None:
        self.rate, self.theta_stop, self.fallback = rate, theta_stop, fallback
        self.steps: int | None = None

    def reset(self) -> None:
        """Forget the time limit of the last run (it is fixed again at its first planned
        segment)."""
        self.steps = None

    def check(self, run: RunState) -> str | None:
        """``"time_limit"`` once the run's sample reaches the limit, else None: ``fallback`` samples
        until a first segment is planned, then (fixed at the first check that finds it)
        ``ceil(TIME_LIMIT_FACTOR max(1, rate max(0, log(|theta0| / theta_stop)) / |a|)) + 1``
        samples, with the first segment's start heading ``theta0`` (rad) and the controller's gain
        ``a`` (1/s) at that check."""
        if self.steps is None:
            controller = run.controller
            plans = controller.pieces.plans  # type: ignore[attr-defined]
            if plans:
                theta0 = abs(plans[0][0].theta0)
                gain = abs(controller.controller.a)  # type: ignore[attr-defined]
                ideal = max(0.0, math.log(theta0 / self.theta_stop)) / gain
                self.steps = math.ceil(TIME_LIMIT_FACTOR * max(1, ideal * self.rate)) + 1
        limit = self.fallback if self.steps is None else self.steps
        return "time_limit" if run.k >= limit else None


def simulate_planned_sampled(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` (``avoidance`` ``planned`` or ``sensed``) with the sampled engine."""
    problem = LocalProblem.from_scenario(scenario, progress)
    settings = scenario.settings
    clock = SampleClock.of(scenario, problem)
    plant, disturbed = goal_frame_plant(
        scenario, clock, scenario.disturbances.active, problem.regions
    )
    lidar = scenario.sensors.lidar
    odometry = scenario.sensors.odometry
    distance: list[Sensor] = (
        scan_distance(lidar, settings.seed, clock.rate)
        if lidar
        else [DistanceReader(scenario.sensors.distance, settings.seed)]
    )
    planner = PlannerSettings(exact_goal_heading=True)  # the goal pose's heading
    bessel = scenario.controller
    sensors: list[Sensor]
    controller: PlannedBessel | SensedBessel
    if AVOIDANCE[scenario.avoidance].map == "sensed":
        controller = SensedBessel(
            terms=bessel.terms,
            beta=bessel.beta,
            settings=planner,
            max_switches=settings.max_switches,
            depth_tolerance=settings.depth_tolerance,
            theta_stop=settings.theta_stop,
            timing=scenario.timing,
        )
        heading = HeadingReader(scenario.sensors.heading, settings.seed, clock.period)
        sensors = [heading, *distance, OdometryReader(odometry, seed=settings.seed)]
        regions = None
    else:
        controller = PlannedBessel(
            terms=bessel.terms,
            beta=bessel.beta,
            settings=planner,
            max_switches=settings.max_switches,
            depth_tolerance=settings.depth_tolerance,
            gain=None if math.isfinite(scenario.limits.max_speed) else bessel.a,
            timing=scenario.timing,
        )
        # With [sensors.odometry], the pose it is given is the odometry's estimate.
        pose: Sensor = (
            PoseReader()
            if odometry is None
            else OdometryReader(odometry, seed=settings.seed, as_pose=True)
        )
        sensors = [pose, *distance]
        regions = problem.regions
    timed_by_limits = math.isfinite(scenario.limits.max_speed)
    time_limit = (
        FirstPlanTimeLimit(clock.rate, settings.theta_stop, clock.step_limit)
        if timed_by_limits
        else TimeLimit(clock.step_limit, "time_limit")
    )
    # Timed by the limits, the run's length is not the ideal controller's: every sample.
    record_every = 1 if timed_by_limits else max(1, clock.nominal // settings.samples)
    run_settings = loop_settings(scenario, clock, time_limit, record_every)
    task = goal_frame_task(scenario, problem, plant, regions)
    record = run(plant, sensors, controller, problem.packed, run_settings, task, problem.report)
    problem.report(problem.t_stop)
    pieces = controller.pieces
    closed_loop = None
    if disturbed is not None:
        # The sampled engine's entry, with no re-fit (these modes re-plan).
        closed_loop = {**disturbed.summary(record.steps), "refits": 0, "refit_times": []}
    return sampled_result(
        scenario,
        problem,
        record,
        plant,
        pieces.switches,
        pieces.coefficients,
        closed_loop=closed_loop,
        planned=_summary(pieces, controller),
    )


def _summary(pieces: Pieces, controller: PlannedBessel | SensedBessel) -> dict[str, Any]:
    """The summary's ``planned`` entry, as the analytic and ode engines give it: each segment as
    planned (via-pose goal frame) and the planning times."""
    milliseconds = [1e3 * seconds for _, seconds, _ in pieces.plans]
    timed = [ms for ms in milliseconds if math.isfinite(ms)]
    planner = controller.planner
    assert planner is not None
    return {
        "map_regions": len(planner.map.regions),
        "route_length": None if planner.route is None else planner.route.length,
        "segments": [
            {
                "via": list(plan.via),
                "theta0": plan.theta0,
                "handover": plan.handover,
                "final": plan.final,
                "certified_clearance": plan.bound if math.isfinite(plan.bound) else None,
                "predicted_length": plan.length,
                "first_piece": first,
                "planning_ms": ms if math.isfinite(ms) else None,
            }
            for (plan, _, first), ms in zip(pieces.plans, milliseconds, strict=True)
        ],
        "planning_ms": {
            "median": float(np.median(timed)) if timed else None,
            "max": max(timed, default=None),
            "total": float(sum(timed)),
        },
    }
