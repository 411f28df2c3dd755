"""The loop: the one place where, sample by sample, a robot senses, is commanded and moves.

Three protocols and one function (``docs/architecture.md``, "The loop"):

* :class:`Plant` (:mod:`.plants`): the robot's motion between samples, under the one limits model
  (:class:`MotionLimits`); the exact unicycle arc is :class:`KinematicPlant`;
* :class:`Sensor` (:mod:`.sensors`): what the controller is given (heading, distance, position,
  pose, regions within range, odometry), each with its noise, rate and seed;
* :class:`Controller` (:mod:`.protocols`): shaped like ROS 2 navigation's controller plugins;
* :func:`run`: one loop, one continuous collision check (:mod:`.collision`), one set of statuses
  (:mod:`besselnav.core.statuses`), one result type (:class:`LoopResult`).

The sampled engine (:mod:`besselnav.engines.sampled`) and the benchmark (:mod:`besselnav.bench`)
both run through it.  A new plant, sensor or ending is one class and one registration line
(:data:`PLANTS`, :data:`SENSORS`; ``docs/extending.md``).
"""

from .collision import ImmediateCheck, LowestClearance, lowest_on_arcs
from .endings import Ending, GoalReached, HeadingSettled, Stuck, TimeLimit
from .limits import Delivery, MotionLimits
from .onboard import LidarReader
from .plants import PLANTS, Actuation, Disturbed, KinematicPlant, Plant
from .protocols import Controller, Notified, SpeedLimited, Task
from .result import LoopResult
from .run import LoopRun, Schedule, run, start
from .sensors import (
    SENSORS,
    DistanceReader,
    HeadingReader,
    OdometryReader,
    PoseReader,
    PositionReader,
    Readings,
    Sample,
    Sensor,
    Surroundings,
    SurroundingsReader,
)
from .settings import Latency, LoopSettings, check_latency, delay_samples

__all__ = [
    "PLANTS",
    "SENSORS",
    "Actuation",
    "Controller",
    "Delivery",
    "DistanceReader",
    "Disturbed",
    "Ending",
    "GoalReached",
    "HeadingReader",
    "HeadingSettled",
    "ImmediateCheck",
    "KinematicPlant",
    "Latency",
    "LidarReader",
    "LoopResult",
    "LoopRun",
    "LoopSettings",
    "LowestClearance",
    "MotionLimits",
    "Notified",
    "OdometryReader",
    "Plant",
    "PoseReader",
    "PositionReader",
    "Readings",
    "Sample",
    "Schedule",
    "Sensor",
    "SpeedLimited",
    "Stuck",
    "Surroundings",
    "SurroundingsReader",
    "Task",
    "TimeLimit",
    "check_latency",
    "delay_samples",
    "lowest_on_arcs",
    "run",
    "start",
]
