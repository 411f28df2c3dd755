"""The benchmark's runs: every controller through the one loop (:mod:`besselnav.loop`).

:func:`run_case` builds the same run for every controller of a case:

* the plant: the unicycle moved exactly on the arc of its held command
  (:class:`besselnav.loop.KinematicPlant`) under the case's limits (:attr:`.world.Limits.motion`:
  ``|v| <= max_speed`` and ``|omega| <= max_turn_rate`` by scaling both together, which keeps the
  curvature, then the acceleration limits on the change from the previous command);
* the sensors the controller names (``controller.sensors``, :func:`sensors_for`): for the
  baselines and ``bessel-planned`` the true pose, the regions within ``sensing_range`` and the
  distance reading; for Bessel's distance-only controllers the heading and the distance reading
  (the position is never written), and for ``bessel-guarded`` also its odometry; the map
  (``task.regions``) only to a controller that is given it (``controller.map_given``);
* the endings, in this order at the top of every sample: ``success`` within ``goal_tolerance`` of
  the goal position (the goal heading is not judged), ``timeout`` at ``time_limit``, ``stuck``
  when the distance to the goal did not fall by ``stuck_progress`` for ``stuck_time`` (a
  controller with no admissible command stops and is counted here once it stays stopped);
* the collision check, immediate: every arc is searched as it is driven, the lowest clearance to
  :data:`METRIC_TOLERANCE` and, wherever an arc may dip below zero, to :data:`DEPTH_TOLERANCE`;
  ``collision`` ends the run at the end of the arc that entered a region.

Statuses (:data:`STATUSES`, spelled in :mod:`besselnav.core.statuses`): the four above, and a
controller's own ending: ``zeno``, ``precision_lost``, ``max_switches`` and ``stopped`` (the
heading reached ``theta_stop`` away from the goal) from Bessel's controllers, and ``cascade``
from ``bessel-guarded``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..core.obstacles import RegionSet
from ..core.statuses import BENCH_STATUSES
from ..loop import (
    PLANTS,
    SENSORS,
    DistanceReader,
    GoalReached,
    HeadingReader,
    LoopResult,
    LoopSettings,
    OdometryReader,
    PoseReader,
    Sensor,
    Stuck,
    SurroundingsReader,
    Task,
    TimeLimit,
    run,
)
from ..loop.onboard import LidarReader
from ..loop.run import NEAR, REPORT_TOLERANCE
from ..loop.scan_map import ScanMapReader
from .controllers.base import Controller
from .sensing import SensingSettings
from .world import Case, Limits
from .world import physical as physical_obstacle

#: Every status a benchmark run can end with.
STATUSES = BENCH_STATUSES
#: The minimum clearance is reported to this, m.
METRIC_TOLERANCE = REPORT_TOLERANCE
#: A collision shallower than this may go unseen between samples, m (the engines' depth tolerance).
DEPTH_TOLERANCE = 1e-9
#: One record per run (the loop's result type).
RunRecord = LoopResult

__all__ = [
    "DEPTH_TOLERANCE",
    "METRIC_TOLERANCE",
    "NEAR",
    "STATUSES",
    "RunRecord",
    "apply_limits",
    "run_case",
    "sensors_for",
]


def apply_limits(
    command: tuple[float, float], previous: tuple[float, float], limits: Limits
) -> tuple[float, float]:
    """The command ``(v, omega)`` (m/s, rad/s) the robot can carry out after ``previous``: the
    body stage of :meth:`besselnav.loop.MotionLimits.body` with the benchmark's limits."""
    return limits.motion.body(command, previous, limits.period)


def sensors_for(
    controller: Controller,
    limits: Limits,
    sensing: SensingSettings | None = None,
    case: Case | None = None,
) -> list[Sensor]:
    """The sensors ``controller`` names, as the benchmark builds them.

    Oracle sensing (the default): ideal (the readings are exact; the distance sensor's range is
    unlimited), the regions within ``sensing_range``; a sensor the benchmark does not build
    itself is the registry's (:data:`SENSORS`), made with its defaults.  Lidar sensing
    (:mod:`.sensing`): whatever it names, the odometry (its estimate as the pose), the scanner
    of ``case``'s physical obstacles and the readings built from them, seeded by the case.
    """
    if sensing is not None and sensing.mode == "lidar":
        if case is None:
            raise ValueError("lidar sensing scans a case's world: give the case")
        return lidar_sensors(sensing, limits, case)
    from ..core.sensors import DistanceSensor, HeadingSensor

    built: dict[str, Callable[[], Sensor]] = {
        "pose": PoseReader,
        "heading": lambda: HeadingReader(HeadingSensor(), period=limits.period),
        "distance": lambda: DistanceReader(DistanceSensor()),
        "surroundings": lambda: SurroundingsReader(limits.sensing_range),
        "odometry": OdometryReader,
    }
    sensors = []
    for name in controller.sensors:
        make = built.get(name) or SENSORS.get(name)
        if make is None:
            known = ", ".join(sorted({*built, *SENSORS}))
            raise ValueError(f"{controller.name}: no sensor {name!r} (known: {known})")
        sensors.append(make())
    return sensors


def lidar_sensors(sensing: SensingSettings, limits: Limits, case: Case) -> list[Sensor]:
    """The odometry, the scanner of the case's physical obstacles (its regions less the robot's
    radius) and the readings built from them (:mod:`.sensing`), seeded by the case's index."""
    scanner = sensing.scanner
    physical = RegionSet(
        tuple(physical_obstacle(r, limits.robot_radius) for r in case.world.regions)
    )
    return [
        OdometryReader(sensing.odometry_noise, sensing.gyro, seed=case.index, as_pose=True),
        LidarReader(scanner, seed=case.index, rate=limits.rate, world=physical),
        ScanMapReader(scanner, limits.robot_radius, limits.sensing_range),
    ]


def task_for(controller: Controller, case: Case, limits: Limits) -> Task:
    """What ``controller`` is told of ``case`` at the start of its run."""
    return Task(
        start=tuple(float(c) for c in case.start),  # type: ignore[arg-type]
        goal=(float(case.goal[0]), float(case.goal[1])),
        goal_theta=case.goal_theta,
        limits=limits.motion,
        rate=limits.rate,
        regions=case.world.regions if getattr(controller, "map_given", False) else None,
        goal_tolerance=limits.goal_tolerance,
        sensing_range=limits.sensing_range if "surroundings" in controller.sensors else math.inf,
        robot_radius=limits.robot_radius,
    )


def run_case(
    controller: Controller,
    case: Case,
    limits: Limits,
    plant: str = "kinematic",
    sensing: SensingSettings | None = None,
) -> RunRecord:
    """Run ``controller`` on ``case`` under ``limits`` (see the module docstring), on the plant
    called ``plant`` (:data:`besselnav.loop.PLANTS`; made with the case's limits), sensing as
    ``sensing`` says (None: the oracle)."""
    settings = LoopSettings(
        rate=limits.rate,
        endings=(
            GoalReached(case.goal, limits.goal_tolerance),
            TimeLimit(math.ceil(limits.time_limit * limits.rate - 1e-9), "timeout"),
            Stuck(case.goal, limits.stuck_time, limits.stuck_progress),
        ),
        collision="immediate",
        depth_tolerance=DEPTH_TOLERANCE,
        report_tolerance=METRIC_TOLERANCE,
        stop_on_collision=True,
    )
    if plant not in PLANTS:
        raise ValueError(f"no plant {plant!r} (known: {', '.join(PLANTS)})")
    robot = PLANTS[plant](limits.motion)
    record = run(
        robot,
        sensors_for(controller, limits, sensing, case),
        controller,
        case.world.packed,
        settings,
        task_for(controller, case, limits),
    )
    record.final_distance = math.hypot(case.goal[0] - robot.x, case.goal[1] - robot.y)
    return record.with_path(limits.period)
