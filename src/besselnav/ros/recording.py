"""What a ROS 2 bag of one run holds, in plain arrays: :class:`Recording`, and how a run's result
becomes one.

A recording is independent of the ROS message types: :mod:`.bag` writes it as messages, and the
two runs besselnav makes give one each: a scenario's run (:func:`from_simulation`, a
:class:`besselnav.SimulationResult`) and one controller's run of a benchmark case
(:func:`from_loop`, a :class:`besselnav.loop.LoopResult` with every sample kept).  Everything is
in the map frame and SI units (m, s, rad); times are the run's own, from 0 at the start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validation import ParameterError
from ..core.basis import FloatArray
from ..core.lidar import Scan as LoopScan
from ..core.obstacles import Region

if TYPE_CHECKING:
    from ..bench.world import Case
    from ..loop.result import LoopResult
    from ..result import SimulationResult

#: Headings sampled along a planned segment's predicted path, from ``theta0`` to its hand-over.
SEGMENT_POINTS = 60
#: The last segment (to the goal) is drawn down to this share of ``|theta0|`` (it never hands
#: over; its path nears the goal as ``theta`` falls to zero).
FINAL_SHARE = 1e-3


@dataclass(frozen=True)
class Scan:
    """One planar laser scan, as ``sensor_msgs/msg/LaserScan`` holds it.

    Parameters
    ----------
    t : float
        When it was taken, s.
    angle_min : float
        Bearing of the first beam in the robot's frame, rad (counter-clockwise from ahead).
    angle_increment : float
        Between beams, rad.
    range_min, range_max : float
        The ranges the scanner reports, m (a beam that meets nothing reads ``inf``).
    ranges : ndarray, shape (beams,)
        m.
    offset : (x, y)
        The scanner's position in the robot's frame, m (the bag's ``base_link -> laser``).
    """

    t: float
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: FloatArray
    offset: tuple[float, float] = (0.0, 0.0)

    def as_loop_scan(self, k: int) -> LoopScan:
        """This scan as the loop's laser scanner gives it to a controller (``readings.scan``),
        taken at sample ``k``."""
        angles = self.angle_min + self.angle_increment * np.arange(len(self.ranges), dtype=float)
        ranges = np.asarray(self.ranges, dtype=np.float64)
        return LoopScan(k, angles.astype(np.float64), ranges, self.offset, self.range_max)

    @classmethod
    def of(cls, scan: Any, period: float) -> Scan:
        """A scan as the loop's laser scanner gives it (``readings.scan``: its sample ``k``,
        evenly spaced beam ``angles``, ``ranges``, ``offset`` and ``max_range``), at
        ``k * period`` s."""
        angles = np.asarray(scan.angles, dtype=np.float64)
        step = float(angles[1] - angles[0]) if len(angles) > 1 else 0.0
        if len(angles) > 2 and not np.allclose(np.diff(angles), step, rtol=0.0, atol=1e-9):
            raise ParameterError("scan.angles", "a LaserScan needs evenly spaced beams")
        return cls(
            t=scan.k * period,
            angle_min=float(angles[0]) if len(angles) else 0.0,
            angle_increment=step,
            range_min=0.0,
            range_max=float(scan.max_range),
            ranges=np.asarray(scan.ranges, dtype=np.float64),
            offset=(float(scan.offset[0]), float(scan.offset[1])),
        )

    @property
    def angles(self) -> FloatArray:
        """The beams' bearings, rad, shape ``(beams,)``."""
        return np.asarray(
            self.angle_min + self.angle_increment * np.arange(len(self.ranges)), dtype=np.float64
        )


@dataclass(frozen=True)
class PathRecord:
    """A path the controller planned (a planned segment, the route), shown from time ``t`` on.

    ``poses`` has shape ``(m, 3)``: ``x, y`` (m) and the heading along it (rad).
    """

    t: float
    poses: FloatArray


@dataclass(frozen=True)
class Recording:
    """One run, ready to be written as a ROS 2 bag (:func:`besselnav.ros.bag.write_bag`).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s, non-decreasing (a switch of the analytic engines repeats its time).
    pose : ndarray, shape (n, 3)
        The true pose ``(x, y, theta)`` at each sample (m, m, rad, heading not wrapped).
    velocity : ndarray, shape (n, 2)
        The body speeds ``(v, omega)`` applied from each sample on (m/s, rad/s), what the plant
        carried out of the command; the last row's is the held speed at the end.
    estimate : ndarray, shape (n, 3), or None
        What the controller believed its pose to be, where that differs from the truth (a
        heading filter's estimate: ``x, y`` are then the true position, which that filter does
        not estimate); None where it was given the true pose or none.
    goal : (x, y, theta)
        The goal pose (theta nan where only a position is given).
    regions : tuple of Region
        The map.
    scans : tuple of Scan
        The laser scans, if the run had a scanner.
    segments : tuple of PathRecord
        The planned segments' predicted paths, each from the time it was planned.
    route : PathRecord or None
        The route the planner followed.
    name : str
        What was run (the controller's or the scenario's name), for the bag's metadata.
    """

    t: FloatArray
    pose: FloatArray
    velocity: FloatArray
    goal: tuple[float, float, float]
    regions: tuple[Region, ...] = ()
    estimate: FloatArray | None = None
    scans: tuple[Scan, ...] = ()
    segments: tuple[PathRecord, ...] = ()
    route: PathRecord | None = None
    name: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.t)
        if n == 0:
            raise ParameterError("t", "a recording needs at least one sample")
        if self.pose.shape != (n, 3):
            raise ParameterError("pose", f"must have shape ({n}, 3), got {self.pose.shape}")
        if self.velocity.shape != (n, 2):
            raise ParameterError("velocity", f"must have shape ({n}, 2), got {self.velocity.shape}")
        if self.estimate is not None and self.estimate.shape != (n, 3):
            raise ParameterError("estimate", f"must have shape ({n}, 3), got {self.estimate.shape}")
        if np.any(np.diff(self.t) < 0.0) or self.t[0] < 0.0:
            raise ParameterError("t", "must be non-negative and non-decreasing")

    @property
    def commands(self) -> FloatArray:
        """The commands over each period, shape ``(n - 1, 2)``: the velocity of every sample but
        the last (the run ends there)."""
        return self.velocity[:-1]


def from_simulation(result: SimulationResult) -> Recording:
    """The recording of a scenario's run: its samples, its map, its goal and, under
    ``avoidance = "planned"``, the predicted path of every planned segment."""
    scenario = result.scenario
    pose = np.column_stack([result.x, result.y, result.theta])
    estimate = None
    if result.heading_estimate is not None:
        # The filter's estimate is of the heading; the last row has no reading (nan): there the
        # estimate is the last one made.
        heading = np.array(result.heading_estimate, dtype=np.float64)
        if len(heading) > 1 and not math.isfinite(heading[-1]):
            heading[-1] = heading[-2]
        estimate = np.column_stack([result.x, result.y, heading])
    goal = scenario.goal
    segments: tuple[PathRecord, ...] = ()
    if result.planned is not None:
        segments = _simulation_segments(result)
    return Recording(
        t=np.asarray(result.t, dtype=np.float64),
        pose=pose,
        velocity=np.column_stack([result.u1, result.u2]),
        goal=(goal.x, goal.y, goal.theta),
        regions=tuple(scenario.regions),
        estimate=estimate,
        segments=segments,
        name=scenario.name,
        metadata={"engine": result.engine, "status": result.status},
    )


def _simulation_segments(result: SimulationResult) -> tuple[PathRecord, ...]:
    """Each planned segment's predicted path (its via-pose's frame to the world's), from the
    first sample of its first piece."""
    assert result.planned is not None
    basis = result.scenario.controller.basis
    out = []
    for plan in result.planned["segments"]:
        first = plan["first_piece"]
        if first is None:
            continue
        starts = np.flatnonzero(np.asarray(result.segment) == first)
        t = float(result.t[starts[0]]) if starts.size else float(result.t[0])
        poses = segment_path(
            basis, result.coefficients[first], tuple(plan["via"]), plan["theta0"], plan["handover"]
        )
        out.append(PathRecord(t, poses))
    return tuple(out)


def segment_path(
    basis: Any,
    coefficients: FloatArray,
    via: Sequence[float],
    theta0: float,
    handover: float,
) -> FloatArray:
    """The predicted path of a segment, shape ``(SEGMENT_POINTS, 3)``: ``G(theta) C`` of eq. (1)
    in the via-pose's frame, moved to the world, with the heading ``psi + theta``, for ``theta``
    from ``theta0`` to the hand-over heading (``handover`` 0, the last segment: to
    :data:`FINAL_SHARE` of ``theta0``)."""
    qx, qy, psi = (float(v) for v in via)
    end = abs(handover) if handover > 0.0 else FINAL_SHARE * abs(theta0)
    sign = math.copysign(1.0, theta0)
    theta = sign * np.geomspace(abs(theta0), max(end, 1e-12), SEGMENT_POINTS)
    local = np.array(
        [basis.position_matrix(float(th), len(coefficients)) @ coefficients for th in theta]
    )
    c, s = math.cos(psi), math.sin(psi)
    x = qx + c * local[:, 0] - s * local[:, 1]
    y = qy + s * local[:, 0] + c * local[:, 1]
    return np.column_stack([x, y, psi + theta])


class Listening:
    """A controller that keeps what the loop gives it: at each sample the pose it is given
    (``readings.pose``, else ``readings.odometry``) and the laser scan (``readings.scan``), for
    the estimate and the scans of a recording.  Everything else is the wrapped controller's."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.poses: list[tuple[float, float, float] | None] = []
        self.scans: list[Any] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["inner"], name)

    def reset(self, task: Any) -> None:
        """Forget the poses and scans kept, and reset the wrapped controller for ``task``."""
        self.poses, self.scans = [], []
        self.inner.reset(task)

    def compute_command(self, readings: Any) -> tuple[float, float]:
        """Keep the sample's pose (the given, else the odometry's; None without either) and a new
        scan, and return the wrapped controller's command ``(v, omega)`` (m/s, rad/s)."""
        given = readings.pose if readings.pose is not None else readings.odometry
        self.poses.append(
            None if given is None else (float(given[0]), float(given[1]), float(given[2]))
        )
        scan = getattr(readings, "scan", None)
        if scan is not None and (not self.scans or self.scans[-1] is not scan):
            self.scans.append(scan)  # between scans the loop gives the last one again
        command: tuple[float, float] = self.inner.compute_command(readings)
        return command

    def estimate(self, truth: FloatArray) -> FloatArray | None:
        """The poses it was given, shape of ``truth`` ``(n, 3)`` (the last one given held to
        the end), or None where they were the truth or none."""
        if not self.poses or any(p is None for p in self.poses):
            return None
        given = np.array(self.poses[: len(truth)], dtype=np.float64)
        if len(given) < len(truth):
            given = np.vstack([given, np.repeat(given[-1:], len(truth) - len(given), axis=0)])
        same = np.array_equal(given[: len(self.poses)], truth[: len(self.poses)])
        return None if same else given


def from_loop(record: LoopResult, case: Case, controller: Any = None) -> Recording:
    """The recording of one controller's run of a benchmark case (``record`` with every sample
    kept, as :func:`besselnav.bench.loop.run_case` returns it), with the route and the planned
    segments of ``controller`` where it has a planner (``bessel-planned``), and where it is a
    :class:`Listening` the pose it was given (an estimate, where not the truth) and its scans."""
    samples = record.samples
    if not samples or len(samples["t"]) != record.steps + 1:
        raise ParameterError("record", "needs every sample of the run (steps + 1 rows)")
    pose = np.column_stack([samples["x"], samples["y"], samples["theta"]])
    velocity = np.column_stack([samples["u1"], samples["u2"]])
    # The final row holds the speed held at the end, as every other row the speed from it on.
    goal_theta = math.nan if case.goal_theta is None else float(case.goal_theta)
    segments: tuple[PathRecord, ...] = ()
    route = None
    estimate: FloatArray | None = None
    scans: tuple[Scan, ...] = ()
    if isinstance(controller, Listening):
        estimate = controller.estimate(pose)
        period = float(samples["t"][1] - samples["t"][0]) if record.steps else 0.0
        scans = tuple(Scan.of(scan, period) for scan in controller.scans)
        controller = controller.inner
    planner = getattr(controller, "planner", None)
    pieces = getattr(controller, "pieces", None)
    if planner is not None and getattr(planner, "route", None) is not None:
        points = np.asarray(planner.route.points, dtype=np.float64)
        heading = np.arctan2(np.diff(points[:, 1]), np.diff(points[:, 0]))
        heading = np.append(heading, heading[-1:]) if heading.size else np.zeros(len(points))
        route = PathRecord(0.0, np.column_stack([points, heading]))
    if pieces is not None:
        segment_of = np.asarray(samples["segment"])
        found = []
        for plan, _seconds, first in pieces.plans:
            starts = np.flatnonzero(segment_of == first)
            t = float(samples["t"][starts[0]]) if starts.size else 0.0
            poses = segment_path(
                controller.controller.basis, plan.coefficients, plan.via, plan.theta0, plan.handover
            )
            found.append(PathRecord(t, poses))
        segments = tuple(found)
    return Recording(
        t=np.asarray(samples["t"], dtype=np.float64),
        pose=pose,
        velocity=velocity,
        goal=(float(case.goal[0]), float(case.goal[1]), goal_theta),
        regions=tuple(case.world.regions),
        estimate=estimate,
        scans=scans,
        segments=segments,
        route=route,
        name=record.controller,
        metadata={"status": record.status, "suite": case.suite, "case": case.index},
    )


__all__ = [
    "Listening",
    "PathRecord",
    "Recording",
    "Scan",
    "from_loop",
    "from_simulation",
    "segment_path",
]
