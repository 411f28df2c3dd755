"""What the sampled engine's two kinds of run set up alike: the paper's and the guarded mode's
(:mod:`.sampled`) and the planned and sensed modes' (:mod:`.sampled_planned`).

Both run a robot in the goal's frame (:class:`.hybrid.LocalProblem`) through
:func:`besselnav.loop.run`: the samples and the time limit of the ideal run, the plant with the
drive's limits and the scenario's disturbances, the loop's settings and the task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.lidar import LaserScanner
from ..core.obstacles import Region
from ..loop import Disturbed, HeadingSettled, KinematicPlant, LoopSettings, Sensor, Task
from ..loop.endings import Ending
from ..loop.onboard import LidarReader, NearestReturnReader
from ..scenario import Scenario
from .hybrid import LocalProblem
from .sampled_result import TIME_LIMIT_FACTOR


@dataclass(frozen=True)
class SampleClock:
    """The run's control rate (Hz) and period (s), the samples of the ideal run (``nominal``,
    its ``t_stop``) and the time limit in samples (:data:`TIME_LIMIT_FACTOR` times it)."""

    rate: float
    period: float
    nominal: int
    step_limit: int

    @classmethod
    def of(cls, scenario: Scenario, problem: LocalProblem) -> SampleClock:
        """The clock of ``scenario``'s run: its control rate (Hz) and period (s), the ideal run's
        samples (:func:`ideal_time` times the rate, rounded up, at least one) and the time limit,
        :data:`TIME_LIMIT_FACTOR` times those, rounded up, plus one."""
        rate = scenario.settings.rate
        nominal = max(1, math.ceil(ideal_time(scenario, problem) * rate))
        return cls(rate, 1.0 / rate, nominal, math.ceil(TIME_LIMIT_FACTOR * nominal) + 1)


def ideal_time(scenario: Scenario, problem: LocalProblem) -> float:
    """The ideal controller's time to ``theta_stop``, s: the start fit's path without a switch,
    at the paper's law (``problem.t_stop``) or on its time-optimal schedule."""
    if scenario.timing == "exponential":
        return problem.t_stop
    from ..core.timing import time_optimal  # compiled passes (numba): loaded when timed

    controller = scenario.controller
    x, y = (float(v) for v in problem.start_position)
    c = controller.fit(x, y, problem.start_theta)
    schedule = time_optimal(
        controller.basis,
        controller.terms,
        c,
        problem.start_theta,
        0.0,
        scenario.timing_limits(),
    )
    return float(schedule.time_at(math.copysign(scenario.settings.theta_stop, problem.start_theta)))


def goal_frame_plant(
    scenario: Scenario,
    clock: SampleClock,
    disturbed: bool,
    regions: tuple[Region, ...] = (),
) -> tuple[KinematicPlant, Disturbed | None]:
    """The kinematic plant with the drive's limits, and the scenario's disturbances on it where
    ``disturbed`` (their kicks and drift in the goal's frame); with ``[robot.plant]`` naming a
    physics plant, that plant (:mod:`besselnav.physics`) with the same limits among ``regions``
    (the goal's frame), and no disturbances (the scenario refuses them)."""
    limits = scenario.limits.with_drive(scenario.drive)
    choice = scenario.plant
    disturbances = (
        Disturbed(
            scenario.disturbances,
            scenario.settings.seed,
            clock.period,
            clock.rate,
            scenario.goal.theta,
        )
        if disturbed
        else None
    )
    if choice.physics:
        from ..physics.plant import MujocoPlant

        physics = MujocoPlant(
            limits,
            choice.robot,
            regions,
            timestep=choice.timestep,
            friction=choice.friction,
        )
        # A closed loop's bookkeeping (the re-fit's) reads the plant's disturbances: none here
        # (the scenario refuses them with a physics plant), the physics has its own slip.
        physics.disturbances = disturbances
        # The sampled engine's runs read the plant's pose and limits as the kinematic plant's.
        return physics, disturbances  # type: ignore[return-value]
    return KinematicPlant(limits, disturbances), disturbances


def loop_settings(
    scenario: Scenario,
    clock: SampleClock,
    time_limit: Ending,
    record_every: int,
    guard_range: bool = False,
) -> LoopSettings:
    """The loop's settings of a sampled run: it ends when the true heading settles within the
    goal tolerance or at ``time_limit``; the lowest clearance is searched at the end."""
    settings = scenario.settings
    return LoopSettings(
        rate=clock.rate,
        endings=(
            HeadingSettled((0.0, 0.0), 0.0, settings.theta_stop, scenario.goal.tolerance),
            time_limit,
        ),
        collision="deferred",
        depth_tolerance=settings.depth_tolerance,
        record_every=record_every,
        event_rows=True,
        guard_range=guard_range,
    )


def goal_frame_task(
    scenario: Scenario,
    problem: LocalProblem,
    plant: KinematicPlant,
    regions: tuple[Region, ...] | None = None,
) -> Task:
    """The task of a run in the goal's frame: from the problem's start to the origin at heading
    0, under the plant's limits; ``regions`` where the controller is given the map."""
    x0, y0 = problem.start_position
    return Task(
        start=(float(x0), float(y0), problem.start_theta),
        goal=(0.0, 0.0),
        goal_theta=0.0,
        limits=plant.limits,
        rate=scenario.settings.rate,
        regions=regions,
        goal_tolerance=scenario.goal.tolerance,
    )


def scan_distance(lidar: LaserScanner, seed: int, rate: float) -> list[Sensor]:
    """The sensors whose distance reading is a laser scanner's nearest return (a scenario's
    ``[sensors.lidar]``): the scanner, of the run's regions, and the nearest return."""
    return [LidarReader(lidar, seed, rate), NearestReturnReader()]
