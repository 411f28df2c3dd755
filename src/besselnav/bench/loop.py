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

from ..core.basis import FloatArray
from ..core.obstacles import RegionSet, shrunk
from ..core.statuses import BENCH_STATUSES
from ..loop import (
    PLANTS,
    SENSORS,
    DistanceReader,
    GoalReached,
    HeadingReader,
    Latency,
    LoopResult,
    LoopSettings,
    OdometryReader,
    Plant,
    PoseReader,
    Sensor,
    Stuck,
    SurroundingsReader,
    Task,
    TimeLimit,
    run,
)
from ..loop.footprint import Rectangle
from ..loop.onboard import LidarReader
from ..loop.run import NEAR, REPORT_TOLERANCE
from ..loop.scan_map import ScanMapReader
from ..physics import PLANTS as _PHYSICS  # noqa: F401  (registers the physics plant)
from .controllers.base import Controller
from .noise import noisy_oracle
from .sensing import SensingSettings
from .world import Case, Limits

#: Every status a benchmark run can end with.
STATUSES = BENCH_STATUSES
#: The minimum clearance is reported to this, m.
METRIC_TOLERANCE = REPORT_TOLERANCE
#: A collision shallower than this may go unseen between samples, m (the engines' depth tolerance).
DEPTH_TOLERANCE = 1e-9
#: The plant that moves a physics robot among the case's obstacles (:mod:`besselnav.physics`).
PHYSICS = "mujoco"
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
    plant: Plant | None = None,
) -> list[Sensor]:
    """The sensors ``controller`` names, as the benchmark builds them.

    Oracle sensing (the default): ideal (the readings are exact; the distance sensor's range is
    unlimited), the regions within ``sensing_range``; a sensor the benchmark does not build
    itself is the registry's (:data:`SENSORS`), made with its defaults; on a physics ``plant``
    the odometry is its wheel encoders' (:class:`besselnav.physics.sensors.WheelOdometry`), not
    the integral of what was sent.  Lidar sensing (:mod:`.sensing`): whatever it names, the
    odometry (its estimate as the pose), the scanner of ``case``'s physical obstacles and the
    readings built from them, seeded by the case.  Oracle sensing with noise
    (``sensing.noise``, :mod:`.noise`): the sensors the noise touches replaced by the noisy ones
    of :func:`.noise.noisy_oracle`, seeded by the case; with every noise zero, the exact ones.
    """
    if sensing is not None and sensing.mode == "lidar":
        if case is None:
            raise ValueError("lidar sensing scans a case's world: give the case")
        return lidar_sensors(sensing, limits, case, plant)
    noisy = sensing is not None and not sensing.noise.zero
    if noisy and case is None:
        raise ValueError("noisy readings are seeded by the case: give the case")
    from ..core.sensors import DistanceSensor, HeadingSensor

    built: dict[str, Callable[[], Sensor]] = {
        "pose": PoseReader,
        "heading": lambda: HeadingReader(HeadingSensor(), period=limits.period),
        "distance": lambda: DistanceReader(DistanceSensor()),
        "surroundings": lambda: SurroundingsReader(limits.sensing_range),
        "odometry": OdometryReader,
    }
    if plant is not None and getattr(plant, "name", "") == PHYSICS:
        from ..physics.sensors import WheelOdometry

        built["odometry"] = lambda: WheelOdometry(plant)  # type: ignore[arg-type]
    if noisy:
        assert sensing is not None and case is not None
        period, sensing_range = limits.period, limits.sensing_range
        built.update(noisy_oracle(sensing.noise, sensing_range, period, case.index))
    sensors = []
    for name in controller.sensors:
        make = built.get(name) or SENSORS.get(name)
        if make is None:
            known = ", ".join(sorted({*built, *SENSORS}))
            raise ValueError(f"{controller.name}: no sensor {name!r} (known: {known})")
        sensors.append(make())
    return sensors


def lidar_sensors(
    sensing: SensingSettings, limits: Limits, case: Case, plant: Plant | None = None
) -> list[Sensor]:
    """The odometry, the scanner of the case's physical obstacles (its regions less the robot's
    radius) and the readings built from them (:mod:`.sensing`), seeded by the case's index.

    On the physics ``plant`` the scan's exact ranges are MuJoCo's rays against the plant's own
    geometry (:func:`besselnav.physics.laser.scanner_rays`) and the odometry's wheels are its
    encoders (:class:`besselnav.physics.sensors.WheelIncrements`: the slip of the wheels drifts
    it), under the same noises; the gyro still reads the true turn (the chassis's, slip included).
    """
    scanner = sensing.scanner
    rays: Callable[[float, float, float], FloatArray] | None = None
    wheels = None
    if plant is not None and getattr(plant, "name", "") == PHYSICS:
        from ..physics.laser import scanner_rays
        from ..physics.sensors import WheelIncrements

        rays = scanner_rays(plant, scanner)  # type: ignore[arg-type]
        wheels = WheelIncrements(plant)  # type: ignore[arg-type]
    physical = RegionSet(tuple(shrunk(r, limits.robot_radius) for r in case.world.regions))
    odometry = OdometryReader(
        sensing.odometry_noise, sensing.gyro, seed=case.index, as_pose=True, wheels=wheels
    )
    return [
        odometry,
        LidarReader(scanner, seed=case.index, rate=limits.rate, world=physical, rays=rays),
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


def check_plant(plant: str, robot: str) -> None:
    """Refuse, naming the parameter, a plant that is not registered or a robot it cannot move:
    the physics plant (``"mujoco"``) moves one of :data:`besselnav.physics.ROBOTS`, every other
    plant the ``point`` robot."""
    from .. import _validation as check
    from ..physics import ROBOTS

    if plant not in PLANTS:
        raise check.ParameterError("plant", f"no plant {plant!r} (known: {', '.join(PLANTS)})")
    robots = tuple(ROBOTS) if plant == PHYSICS else ("point",)
    if robot not in robots:
        raise check.ParameterError(
            "robot", f"the {plant} plant moves {' or '.join(robots)}, got {robot!r}"
        )


def make_plant(plant: str, robot: str, case: Case, limits: Limits) -> Plant:
    """The plant called ``plant`` with the case's limits; a physics plant with ``robot`` among
    the case's obstacles (its regions with the inflation by the robot radius taken back)."""
    check_plant(plant, robot)
    if plant != PHYSICS:
        return PLANTS[plant](limits.motion)
    return PLANTS[plant](
        limits.motion, robot=robot, regions=case.world.regions, inflation=limits.robot_radius
    )


def run_case(
    controller: Controller,
    case: Case,
    limits: Limits,
    plant: str = "kinematic",
    robot: str = "point",
    sensing: SensingSettings | None = None,
    latency: Latency = None,
    footprint: Rectangle | None = None,
) -> RunRecord:
    """Run ``controller`` on ``case`` under ``limits`` (see the module docstring), on the plant
    called ``plant`` (:data:`besselnav.loop.PLANTS`; made with the case's limits) moving
    ``robot`` (:func:`make_plant`), sensing as ``sensing`` says (None: the oracle), each command
    acting after ``latency`` (:class:`besselnav.loop.LoopSettings`; None: at once), its
    collisions judged by ``footprint`` (:mod:`besselnav.loop.footprint`; None: the disc of the
    robot's radius)."""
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
        latency=latency,
        footprint=footprint,
    )
    moved = make_plant(plant, robot, case, limits)
    record = run(
        moved,
        sensors_for(controller, limits, sensing, case, moved),
        controller,
        case.world.packed,
        settings,
        task_for(controller, case, limits),
    )
    record.final_distance = math.hypot(case.goal[0] - moved.x, case.goal[1] - moved.y)
    return record.with_path(limits.period)
