"""The sampled engine: Bessel's controller as a robot's computer runs it, through the loop.

The controller runs at ``rate`` Hz with zero-order hold (:mod:`besselnav.loop`).  At sample ``k``
(time ``t_k = k T``, ``T = 1 / rate``) it

1. reads the heading sensor, ``theta_m = theta_k + bias + noise``, and the distance sensor (the
   distance to the nearest region boundary, see :mod:`besselnav.core.sensors`);
2. on a contact (below), applies the switching law of eq. (6) at the *measured* heading,
   ``C <- controller.switch(theta_m, C)``;
3. commands ``(u1, u2) = (H(theta_m) C, a theta_m)`` (eq. 3); with a drive the plant turns them
   into wheel speeds, scales both wheels together to the speed limit (which keeps the curvature)
   and limits their change to the acceleration limit (:class:`besselnav.loop.MotionLimits`);
4. holds the applied ``(v, omega)`` for one period, over which the unicycle of eq. (2) moves
   exactly on an arc (:class:`besselnav.loop.KinematicPlant`): no ODE solver.

The run ends at the first sample where the true ``|theta - theta_goal| <= theta_stop``, at a hit
after ``max_switches`` switches, when the switching law can no longer be resolved (as in the other
engines, ``precision_lost``), when the contacts come faster than the samples (``zeno``, below), or
after ten times the ideal controller's time (``time_limit``).

Contacts.  A sample is a *contact* when the distance reading is ``<= 0``: the robot is at or
inside a region's boundary.  Whether a contact switches by eq. (6), is ignored, or ends the run
(``zeno``) is decided by the reflex of :mod:`besselnav.controllers.reflex` (the contact rule of
:mod:`besselnav.avoidance.contact` and the scenario's avoidance mode's boundary rule).

Speed.  Between contacts the controller computes whole stretches of samples as arrays from its
closed form (:mod:`.stretches`, the loop's :class:`besselnav.loop.Schedule`); with wheel slip a
compiled loop takes the samples in which nothing needs Python (:mod:`.stepwise`).

Closing the loop.  Disturbances (wheel slip, kicks, a drift) are the plant's
(:class:`besselnav.loop.Disturbed`), the position sensor is a reader
(:class:`besselnav.loop.PositionReader`), the feedback re-fit the controller's
(:class:`besselnav.controllers.fitted.FittedBessel`); every line that uses them is skipped when
none is configured, so the paper's runs are computed exactly as without them.  With ``[sensors.
heading] filter = "kalman"`` the controller commands and switches at the filter's estimate.

Penetration.  The clearance is known at every sample; between samples the robot is on an arc of
known length ``|v| T``, and the clearance is 1-Lipschitz: the loop's deferred collision check
(:class:`besselnav.loop.LowestClearance`) finds the lowest clearance to ``depth_tolerance``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from .._moved import moved
from ..loop import (
    DistanceReader,
    HeadingReader,
    LoopResult,
    PositionReader,
    Sensor,
    TimeLimit,
    start,
)
from ..loop.plants import LISTED
from ..result import SimulationResult
from ..scenario import Scenario
from .hybrid import LocalProblem
from .modes import AVOIDANCE
from .sampled_bessel import SampledBessel
from .sampled_parts import (
    SampleClock,
    goal_frame_plant,
    goal_frame_task,
    loop_settings,
    scan_distance,
)
from .sampled_result import TIME_LIMIT_FACTOR, sampled_result
from .stretches import ClosedFormStretches


class SampledRun:
    """One sampled run of ``scenario``: its parts, built and placed at the start
    (:func:`besselnav.loop.start`), and :meth:`run`, which takes it to its end.

    The parts: the kinematic plant with the drive's limits and the scenario's disturbances, the
    heading, distance and (optional) position readers, :class:`SampledBessel` and its schedule,
    :class:`.stretches.ClosedFormStretches` (``compiled = False`` takes every sample the compiled
    loop would take by the loop's step instead, the reference the parity tests hold it to).
    """

    def __init__(self, scenario: Scenario, progress: Callable[[float], None] | None = None) -> None:
        self.scenario = scenario
        self.problem = problem = LocalProblem.from_scenario(scenario, progress)
        settings = scenario.settings
        clock = SampleClock.of(scenario, problem)
        closed_loop = (
            scenario.disturbances.active
            or scenario.sensors.position is not None
            or scenario.feedback.refit
        )
        plant, self.disturbed = goal_frame_plant(scenario, clock, closed_loop, problem.regions)
        self.plant = plant
        self.heading = HeadingReader(scenario.sensors.heading, settings.seed, clock.period)
        self.distance = DistanceReader(scenario.sensors.distance, settings.seed)
        self.position = (
            None
            if scenario.sensors.position is None
            else PositionReader(scenario.sensors.position, settings.seed, clock.rate)
        )
        if self.position is not None and scenario.plant.position == "odometry":
            from ..physics.sensors import OdometryPosition  # a physics plant's encoders

            self.position = OdometryPosition(
                plant,  # type: ignore[arg-type]
                scenario.sensors.position,  # type: ignore[arg-type]
                settings.seed,
                clock.rate,
            )
        sensors: list[Sensor] = [self.heading]
        if self.position is not None:
            sensors.append(self.position)
        lidar = scenario.sensors.lidar
        sensors += scan_distance(lidar, settings.seed, clock.rate) if lidar else [self.distance]
        self.controller = controller = SampledBessel(scenario)
        self.stretches = ClosedFormStretches(
            controller,
            plant,
            self.heading,
            self.distance,
            self.position,
            scenario.feedback,
            problem.regions,
            clock.step_limit,
            closed_loop,
        )
        # A time-optimal timing is not the closed form's exponential law: no closed-form
        # stretches under it, every sample taken by the loop's step.
        self.stretched = scenario.timing == "exponential"
        if lidar is None and self.stretched:  # a scan is read sample by sample
            controller.schedule = self.stretches  # type: ignore[attr-defined]
        self.settings = loop_settings(
            scenario,
            clock,
            TimeLimit(clock.step_limit, "time_limit"),
            record_every=max(1, clock.nominal // settings.samples),
            guard_range=closed_loop,
        )
        task = goal_frame_task(scenario, problem, plant)
        self.loop = start(plant, sensors, controller, problem.packed, self.settings, task)
        self.loop.progress = problem.report
        self.stretches.run = self.loop

    @property
    def step_limit(self) -> int:
        """The time limit, in samples (``time_limit`` at ten times the ideal time)."""
        return self.stretches.step_limit

    @property
    def compiled(self) -> bool:
        """Whether the compiled loop takes the samples it can (with wheel slip)."""
        return self.stretches.compiled

    @compiled.setter
    def compiled(self, value: bool) -> None:
        self.stretches.compiled = value

    def run(self) -> SimulationResult:
        """Take the run to its end (the loop with the controller's schedule where it applies)."""
        loop = self.loop
        stretched = self.stretched and self.stretches.applies(loop)
        status = self.stretches(loop) if stretched else loop.every_sample()
        record = loop.finish(status)
        self.problem.report(self.problem.t_stop)
        return _result(self, record)


def simulate_sampled(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` with the sampled engine (see the module docstring).

    ``progress``, if given, is called with the fraction of the ideal controller's time covered.
    A mode with planned segments runs its controller sample by sample
    (:mod:`.sampled_planned`).
    """
    if AVOIDANCE[scenario.avoidance].segments == "planned":
        # Here: the planner's screening is compiled (numba), which `import besselnav` and the
        # command line's start should not load.
        from .sampled_planned import simulate_planned_sampled

        return simulate_planned_sampled(scenario, progress)
    return SampledRun(scenario, progress).run()


def _result(sampled: SampledRun, record: LoopResult) -> SimulationResult:
    """The run as a :class:`besselnav.SimulationResult` (world frame)."""
    controller, disturbed = sampled.controller, sampled.disturbed
    closed_loop = None
    if disturbed is not None:
        closed_loop = {
            **disturbed.summary(record.steps),
            "refits": len(controller.refit_times),
            "refit_times": controller.refit_times[:LISTED],
        }
    return sampled_result(
        sampled.scenario,
        sampled.problem,
        record,
        sampled.plant,
        controller.switches,
        controller.all_coefficients,
        filtered=sampled.heading.kalman is not None,
        closed_loop=closed_loop,
    )


__all__ = [
    "TIME_LIMIT_FACTOR",
    "SampledBessel",
    "SampledRun",
    "simulate_sampled",
]


if not TYPE_CHECKING:  # the chunk sizes moved with the closed-form stretches
    __getattr__ = moved(
        __name__, {name: "besselnav.engines.stretches" for name in ("MIN_CHUNK", "MAX_CHUNK")}
    )
