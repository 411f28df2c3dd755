"""A recorded robot's bag fed, message by message, to a controller: the commands it would have
sent (``besselnav replay``), an open-loop check on a robot builder's own data.

:func:`read_bag` reads what a replay needs from a ROS 2 bag (an MCAP file or a rosbag2
directory, read with ``rosbags``): the odometry (``nav_msgs/msg/Odometry``), and where the bag
has them the laser scans (``sensor_msgs/msg/LaserScan``), the goal
(``geometry_msgs/msg/PoseStamped`` or ``PointStamped``), the map (the
``visualization_msgs/msg/MarkerArray`` besselnav writes: cylinders are circles, closed line
strips polygons) and the commands the robot was sent (``geometry_msgs/msg/Twist``).  Anything
wrong with the bag is a :class:`BagError`, one line naming the bag and the problem.

:func:`replay` gives the controller, at each odometry message ``k``, the readings it asks for
(``controller.sensors``) as the loop would (:class:`besselnav.loop.Readings`): the pose (heading
unwrapped along the messages, as the loop's heading is never wrapped), the heading, the odometry
and position, the distance to the map's nearest region and the regions within the sensing range,
the latest scan (``readings.scan``, as the loop's :class:`besselnav.core.lidar.Scan`, taken at
the last message at or before its stamp), and as ``applied`` the body speeds of message ``k - 1``
(besselnav's bags hold in each message the speeds applied from it on).  The robot does not
move by the commands: it moves as it was recorded.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import ParameterError
from ..core.basis import FloatArray
from ..core.obstacles import Circle, Polygon, Region, RegionSet
from .extra import typestore
from .recording import Scan

#: What a replay reads, by role, and the topics it reads them from unless told otherwise.
DEFAULT_TOPICS = {
    "odom": "/odom",
    "scan": "/scan",
    "goal": "/goal_pose",
    "regions": "/regions",
    "cmd_vel": "/cmd_vel",
}
#: Roles without which a replay cannot run (the others are read where the bag has them).
REQUIRED = ("odom",)
#: The message types each role accepts.
ACCEPTED = {
    "odom": ("nav_msgs/msg/Odometry",),
    "scan": ("sensor_msgs/msg/LaserScan",),
    "goal": ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PointStamped"),
    "regions": ("visualization_msgs/msg/MarkerArray",),
    "cmd_vel": ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"),
}
#: Where a goal given by position only is looked for when the goal topic is the default.
GOAL_POINT = "/goal_point"
#: Marker types (visualization_msgs/msg/Marker).
CYLINDER, LINE_STRIP = 3, 4


class BagError(ValueError):
    """A bag a replay cannot read: one line naming the bag and the problem."""


@dataclass(frozen=True)
class Recorded:
    """What a replay read from a bag.

    ``t`` (s, from the first odometry message), ``pose`` ``(n, 3)`` (heading unwrapped along the
    messages) and ``velocity`` ``(n, 2)`` (the odometry's body speeds, m/s and rad/s) come from
    the odometry; ``scans`` from the scan topic; ``goal`` ``(x, y, theta or nan)`` or None;
    ``regions`` from the map's markers; ``commands`` ``(m, 3)`` rows of ``(t, v, omega)``, the
    commands recorded, or None.  ``start`` is the first odometry message's bag time, ns.
    """

    path: Path
    topics: dict[str, str]
    t: FloatArray
    pose: FloatArray
    velocity: FloatArray
    start: int
    scans: tuple[Scan, ...] = ()
    goal: tuple[float, float, float] | None = None
    regions: tuple[Region, ...] = ()
    commands: FloatArray | None = None


def parse_topics(items: Sequence[str]) -> dict[str, str]:
    """``ROLE=TOPIC`` items over :data:`DEFAULT_TOPICS`.

    Raises
    ------
    ParameterError
        Naming ``--topics`` for an item without ``=`` or an unknown role.
    """
    topics = dict(DEFAULT_TOPICS)
    for item in items:
        role, sep, topic = item.partition("=")
        if not sep or not topic:
            raise ParameterError("--topics", f"give ROLE=TOPIC, got {item!r}")
        if role not in DEFAULT_TOPICS:
            raise ParameterError(
                "--topics", f"unknown role {role!r}; roles: {', '.join(DEFAULT_TOPICS)}"
            )
        topics[role] = topic
    return topics


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read_bag(path: Path, topics: Mapping[str, str] | None = None) -> Recorded:
    """What a replay needs from the bag at ``path`` (module docstring).

    Parameters
    ----------
    path : Path
        An ``.mcap`` file or a rosbag2 directory.
    topics : mapping, optional
        Topics by role (:data:`DEFAULT_TOPICS`); a role named here that the bag lacks is an
        error, a default one it lacks is left out (the odometry aside: it is required).

    Raises
    ------
    BagError
        A bag that cannot be opened or is cut short, a topic it lacks, a topic of another type
        than its role reads, or a message type whose definition it lacks.
    """
    ts = typestore("BAG")
    from rosbags.highlevel import AnyReader, AnyReaderError

    chosen = dict(DEFAULT_TOPICS)
    given = dict(topics or {})
    chosen.update(given)
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    try:
        with AnyReader([path], default_typestore=ts) as reader:
            present = {c.topic: c for c in reader.connections}
            if chosen["goal"] not in present and "goal" not in given and GOAL_POINT in present:
                chosen["goal"] = GOAL_POINT
            used: dict[str, Any] = {}
            for role, topic in chosen.items():
                if topic in present:
                    used[role] = present[topic]
                elif role in REQUIRED or role in given:
                    listed = ", ".join(sorted(present)) or "none"
                    raise BagError(f"{path}: no topic {topic} ({role}); its topics: {listed}")
            for role, connection in used.items():
                _check_type(path, role, connection)
            decoded: dict[str, list[tuple[int, Any]]] = {role: [] for role in used}
            role_of = {id(c): r for r, c in used.items()}
            for connection, ns, raw in reader.messages(connections=list(used.values())):
                role = role_of[id(connection)]
                try:
                    message = reader.deserialize(raw, connection.msgtype)
                except KeyError as missing:
                    raise BagError(
                        f"{path}: {connection.topic}: the bag lacks the definition of the "
                        f"message type {missing.args[0]}"
                    ) from None
                except (ValueError, IndexError, AssertionError) as error:
                    raise BagError(
                        f"{path}: {connection.topic}: a message does not decode as "
                        f"{connection.msgtype} ({error})"
                    ) from None
                decoded[role].append((ns, message))
    except AnyReaderError as error:
        raise BagError(f"{path}: cannot read the bag ({error})") from None
    except OSError as error:
        raise BagError(f"{path}: cannot read the bag ({error.strerror or error})") from None
    except Exception as error:  # the storage layer's own errors: a cut or corrupt file
        if isinstance(error, BagError | ParameterError):
            raise
        raise BagError(f"{path}: cannot read the bag ({type(error).__name__}: {error})") from None
    return _recorded(path, {r: c.topic for r, c in used.items()}, decoded)


def _check_type(path: Path, role: str, connection: Any) -> None:
    msgtype = connection.msgtype
    if msgtype == "__schemaless__" or not msgtype:
        raise BagError(f"{path}: {connection.topic} has no message type (no schema in the bag)")
    if msgtype not in ACCEPTED[role]:
        raise BagError(
            f"{path}: {connection.topic} carries {msgtype}; a replay reads "
            f"{' or '.join(ACCEPTED[role])} there ({role})"
        )


def _recorded(
    path: Path, topics: dict[str, str], decoded: dict[str, list[tuple[int, Any]]]
) -> Recorded:
    odometry = decoded["odom"]
    if not odometry:
        raise BagError(f"{path}: {topics['odom']} holds no message")
    stamps = np.array([_stamp(m.header) or ns for ns, m in odometry], dtype=np.int64)
    start = int(stamps[0])
    rows = []
    for _, m in odometry:
        p, tw = m.pose.pose, m.twist.twist
        rows.append((p.position.x, p.position.y, _yaw(p.orientation), tw.linear.x, tw.angular.z))
    table = np.array(rows, dtype=np.float64)
    heading = np.unwrap(table[:, 2])  # the loop's heading is continuous, never wrapped
    pose = np.column_stack([table[:, 0], table[:, 1], heading])
    t = (stamps - start) / 1e9
    if np.any(np.diff(t) < 0.0):
        raise BagError(f"{path}: {topics['odom']}: the messages' stamps go back in time")
    scans = tuple(
        Scan(
            (_stamp(m.header) - start) / 1e9,
            float(m.angle_min),
            float(m.angle_increment),
            float(m.range_min),
            float(m.range_max),
            np.asarray(m.ranges, dtype=np.float64),
        )
        for _, m in decoded.get("scan", [])
    )
    goal = None
    if decoded.get("goal"):
        _, g = decoded["goal"][-1]
        if hasattr(g, "pose"):
            goal = (g.pose.position.x, g.pose.position.y, _yaw(g.pose.orientation))
        else:
            goal = (g.point.x, g.point.y, math.nan)
    regions: tuple[Region, ...] = ()
    if decoded.get("regions"):
        regions = _regions(decoded["regions"][-1][1])
    commands = None
    if decoded.get("cmd_vel"):
        sent = []
        for ns, m in decoded["cmd_vel"]:
            twist = m.twist if hasattr(m, "twist") else m
            when = _stamp(m.header) if hasattr(m, "header") else ns
            sent.append(((when - start) / 1e9, float(twist.linear.x), float(twist.angular.z)))
        commands = np.array(sent, dtype=np.float64)
    return Recorded(
        path=path,
        topics=topics,
        t=t,
        pose=pose,
        velocity=table[:, 3:5],
        start=start,
        scans=scans,
        goal=goal,
        regions=regions,
        commands=commands,
    )


def _regions(markers: Any) -> tuple[Region, ...]:
    """The map from a MarkerArray: cylinders are circles (their diameter ``scale.x``), closed line
    strips polygons; other markers (a wall's open line, text, ...) are not regions it can read."""
    out: list[Region] = []
    for marker in markers.markers:
        if marker.type == CYLINDER:
            position = marker.pose.position
            out.append(Circle(float(position.x), float(position.y), float(marker.scale.x) / 2.0))
        elif marker.type == LINE_STRIP and len(marker.points) >= 4:
            points = [(float(p.x), float(p.y)) for p in marker.points]
            if points[0] == points[-1]:
                out.append(Polygon(tuple(points[:-1])))
    return tuple(out)


@dataclass
class Replayed:
    """The commands a controller would have sent: ``commands`` ``(k, 2)`` (m/s, rad/s) at the
    first ``k`` odometry messages of ``recorded`` (all of them, unless the controller ended the
    run itself: ``ending``)."""

    recorded: Recorded
    controller: str
    commands: FloatArray
    ending: str | None = None
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def t(self) -> FloatArray:
        """The times of the replayed odometry messages, s, shape ``(k,)``."""
        return self.recorded.t[: len(self.commands)]

    def recorded_commands(self) -> FloatArray | None:
        """The commands the robot was sent, at the replayed times (the last one recorded at or
        before each), shape ``(k, 2)``; nan before the first; None where the bag has none."""
        commands = self.recorded.commands
        if commands is None:
            return None
        index = np.searchsorted(commands[:, 0], self.t + 1e-9, side="right") - 1
        out = np.full((len(self.t), 2), np.nan)
        seen = index >= 0
        out[seen] = commands[index[seen], 1:]
        return out


def replay(
    recorded: Recorded,
    controller: Any,
    goal: tuple[float, float, float] | None = None,
    limits: Any = None,
) -> Replayed:
    """Feed ``recorded`` to ``controller`` (a :class:`besselnav.loop.Controller`) message by
    message (module docstring).

    Parameters
    ----------
    recorded : Recorded
    controller : Controller
    goal : (x, y, theta or nan), optional
        Instead of the bag's goal.
    limits : besselnav.bench.world.Limits, optional
        The robot's limits the controller is told of (default: the benchmark's, at the rate of
        the odometry).

    Raises
    ------
    ParameterError
        Naming ``--goal`` when neither the bag nor ``goal`` gives one.
    """
    from ..bench.world import Limits
    from ..loop.protocols import Task
    from ..loop.sensors import Readings, Surroundings

    goal = goal if goal is not None else recorded.goal
    if goal is None:
        raise ParameterError(
            "--goal", f"{recorded.path} has no goal topic: give the goal, X Y [THETA]"
        )
    t = recorded.t
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.05
    if not period > 0.0:
        raise BagError(f"{recorded.path}: the odometry's messages share one time")
    limits = limits if limits is not None else Limits(rate=1.0 / period)
    world = RegionSet(recorded.regions)
    start = tuple(float(v) for v in recorded.pose[0])
    sensing = set(controller.sensors)
    task = Task(
        start=start,  # type: ignore[arg-type]
        goal=(float(goal[0]), float(goal[1])),
        goal_theta=None if math.isnan(goal[2]) else float(goal[2]),
        limits=limits.motion,
        rate=1.0 / period,
        regions=recorded.regions if getattr(controller, "map_given", False) else None,
        goal_tolerance=limits.goal_tolerance,
        sensing_range=limits.sensing_range if "surroundings" in sensing else math.inf,
        robot_radius=limits.robot_radius,
    )
    controller.reset(task)
    notify = getattr(controller, "applied", None)
    scan_times = np.array([s.t for s in recorded.scans])
    commands: list[tuple[float, float]] = []
    ending = None
    for k in range(len(t)):
        x, y, theta = (float(v) for v in recorded.pose[k])
        applied = (0.0, 0.0) if k == 0 else tuple(float(v) for v in recorded.velocity[k - 1])
        readings = Readings(k, float(t[k]), period, applied)  # type: ignore[arg-type]
        if "pose" in sensing:
            readings.pose = (x, y, theta)
        if "heading" in sensing:
            readings.heading = theta
        if "odometry" in sensing:
            readings.odometry = (x, y, theta)
        if "position" in sensing:
            readings.position = (x, y)
        if "distance" in sensing:
            readings.distance = world.clearance_at(x, y) if recorded.regions else math.inf
        if "surroundings" in sensing:
            readings.surroundings = Surroundings.around(world, (x, y), limits.sensing_range)
        if scan_times.size:
            latest = int(np.searchsorted(scan_times, t[k] + 1e-9, side="right")) - 1
            if latest >= 0:  # as the loop's scanner gives it: taken at the message of its stamp
                scan = recorded.scans[latest]
                taken = int(np.searchsorted(t, scan.t + 1e-9, side="right")) - 1
                readings.scan = scan.as_loop_scan(taken)
            else:
                readings.scan = None
        command = controller.compute_command(readings)
        if controller.ending is not None:
            ending = controller.ending
            break
        commands.append((float(command[0]), float(command[1])))
        if notify is not None:
            notify(k, float(recorded.velocity[k][0]), float(command[0]))
    return Replayed(
        recorded,
        controller.name,
        np.array(commands, dtype=np.float64).reshape(-1, 2),
        ending,
        controller.counters(),
    )


def write_replay_bag(replayed: Replayed, path: Path) -> Path:
    """The replayed commands as a bag: ``/cmd_vel`` (``geometry_msgs/msg/Twist``) at each
    odometry message replayed, and that message on ``/odom``, stamped with the recorded times
    (the bag's own clock)."""
    from .bag import Messages, write_messages

    ts = typestore("BAG")
    build = Messages(ts)
    recorded = replayed.recorded
    stamps = [recorded.start + round(float(t) * 1e9) for t in replayed.t]

    def stream() -> Iterator[tuple[str, int, Any]]:
        for k, ns in enumerate(stamps):
            yield "/odom", ns, build.odometry(ns, "odom", recorded.pose[k], recorded.velocity[k])
            yield "/cmd_vel", ns, build.twist(*replayed.commands[k])

    channels = [("/odom", "nav_msgs/msg/Odometry"), ("/cmd_vel", "geometry_msgs/msg/Twist")]
    return write_messages(path, channels, stream(), ts)


def csv_rows(replayed: Replayed) -> Iterator[list[str]]:
    """``replay.csv``: a header, then per replayed message its time (s, from the first odometry
    message), the recorded pose, the replayed command and the recorded one (``nan`` where the
    bag has none)."""
    yield ["t", "x", "y", "theta", "v", "omega", "recorded_v", "recorded_omega"]
    recorded = replayed.recorded_commands()
    for k, t in enumerate(replayed.t.tolist()):
        sent = (math.nan, math.nan) if recorded is None else recorded[k]
        row = [t, *replayed.recorded.pose[k], *replayed.commands[k], *sent]
        yield [repr(float(v)) for v in row]


__all__ = [
    "DEFAULT_TOPICS",
    "BagError",
    "Recorded",
    "Replayed",
    "csv_rows",
    "parse_topics",
    "read_bag",
    "replay",
    "write_replay_bag",
]
