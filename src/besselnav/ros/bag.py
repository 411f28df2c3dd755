"""A :class:`~.recording.Recording` written as a ROS 2 bag: one MCAP file of standard messages.

The topics (frames ``map``, ``odom``, ``base_link``; every stamp the run's own time, from 0):

==================  ========================================  ======================================
topic               type                                      what, how many
==================  ========================================  ======================================
``/ground_truth``   ``nav_msgs/msg/Odometry``                 the true pose and body speeds, frame
                                                              ``map``: one per sample
``/odom``           ``nav_msgs/msg/Odometry``                 the pose the controller had (the
                                                              estimate where there is one, else the
                                                              true pose), frame ``odom``: one per
                                                              sample
``/tf``             ``tf2_msgs/msg/TFMessage``                ``map -> odom`` (the estimate's error;
                                                              identity without one) and ``odom ->
                                                              base_link``: one per sample
``/cmd_vel``        ``geometry_msgs/msg/Twist``               the speeds carried out over each
                                                              period: one per sample but the last
``/scan``           ``sensor_msgs/msg/LaserScan``             frame ``laser``: one per scan, if any
``/tf_static``      ``tf2_msgs/msg/TFMessage``                ``base_link -> laser``, once, with
                                                              scans
``/plan``           ``nav_msgs/msg/Path``                     the route, once, if there is one
``/local_plan``     ``nav_msgs/msg/Path``                     each planned segment's predicted path,
                                                              when it was planned
``/regions``        ``visualization_msgs/msg/MarkerArray``    the map, once at 0: a cylinder per
                                                              circle, a closed line per polygon, a
                                                              line per wall
``/goal_pose``      ``geometry_msgs/msg/PoseStamped``         the goal with its heading, once at 0
``/goal_point``     ``geometry_msgs/msg/PointStamped``        instead, a goal given by position only
==================  ========================================  ======================================

The bag is written with ``rosbags`` (the ``ros`` extra), its message definitions (ROS 2 Humble's)
inside, so any MCAP reader decodes it without ROS.  :func:`write_bag` writes a whole file or
nothing: the bag is made in a temporary directory beside ``path`` and renamed into place.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.obstacles import Circle
from .extra import typestore
from .recording import PathRecord, Recording

#: Topics by role (see the module docstring).
TOPICS = {
    "truth": "/ground_truth",
    "odom": "/odom",
    "tf": "/tf",
    "tf_static": "/tf_static",
    "cmd_vel": "/cmd_vel",
    "scan": "/scan",
    "plan": "/plan",
    "local_plan": "/local_plan",
    "regions": "/regions",
    "goal_pose": "/goal_pose",
    "goal_point": "/goal_point",
}
TYPES = {
    "truth": "nav_msgs/msg/Odometry",
    "odom": "nav_msgs/msg/Odometry",
    "tf": "tf2_msgs/msg/TFMessage",
    "tf_static": "tf2_msgs/msg/TFMessage",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "scan": "sensor_msgs/msg/LaserScan",
    "plan": "nav_msgs/msg/Path",
    "local_plan": "nav_msgs/msg/Path",
    "regions": "visualization_msgs/msg/MarkerArray",
    "goal_pose": "geometry_msgs/msg/PoseStamped",
    "goal_point": "geometry_msgs/msg/PointStamped",
}
MAP, ODOM, BASE, LASER = "map", "odom", "base_link", "laser"
#: Height of the cylinders and the width of the lines that draw the regions, m.
REGION_HEIGHT = 0.5
LINE_WIDTH = 0.05
#: The regions' colour (RGBA, 0 to 1): the figures' grey.
REGION_RGBA = (0.45, 0.45, 0.45, 0.8)


def nanoseconds(t: float) -> int:
    """A run's time ``t`` (s) as a bag's timestamp, ns."""
    return round(t * 1e9)


class Messages:
    """Builds the messages of one bag from rosbags' types (``ts.types``)."""

    def __init__(self, ts: Any) -> None:
        self.ts = ts
        self.T = ts.types

    def time(self, ns: int) -> Any:
        """``builtin_interfaces/msg/Time`` of ``ns`` nanoseconds."""
        return self.T["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )

    def header(self, ns: int, frame: str) -> Any:
        """``std_msgs/msg/Header`` stamped ``ns`` (nanoseconds) in frame ``frame``."""
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def vector(self, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
        """``geometry_msgs/msg/Vector3`` ``(x, y, z)``."""
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def quaternion(self, yaw: float) -> Any:
        # A rotation about z by the heading: (0, 0, sin(yaw / 2), cos(yaw / 2)).
        """``geometry_msgs/msg/Quaternion`` of a rotation by ``yaw`` (rad) about z: ``(0, 0,
        sin(yaw/2), cos(yaw/2))``."""
        return self.T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        )

    def pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        """``geometry_msgs/msg/Pose`` at ``(x, y, z)`` (m) facing ``yaw`` (rad)."""
        point = self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))
        return self.T["geometry_msgs/msg/Pose"](position=point, orientation=self.quaternion(yaw))

    def twist(self, v: float, omega: float) -> Any:
        """``geometry_msgs/msg/Twist`` of forward speed ``v`` (m/s, linear x) and turn rate
        ``omega`` (rad/s, angular z)."""
        return self.T["geometry_msgs/msg/Twist"](
            linear=self.vector(v), angular=self.vector(z=omega)
        )

    def odometry(self, ns: int, frame: str, pose: FloatArray, velocity: FloatArray) -> Any:
        """``nav_msgs/msg/Odometry`` stamped ``ns`` in ``frame``, child ``base_link``: ``pose``
        ``(x, y, theta)`` (m, m, rad) and ``velocity`` ``(v, omega)`` (m/s, rad/s), with zero
        covariances."""
        covariance = np.zeros(36, dtype=np.float64)
        return self.T["nav_msgs/msg/Odometry"](
            header=self.header(ns, frame),
            child_frame_id=BASE,
            pose=self.T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(*pose), covariance=covariance
            ),
            twist=self.T["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(*velocity), covariance=covariance.copy()
            ),
        )

    def transform(self, ns: int, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
        """``geometry_msgs/msg/TransformStamped`` of ``child`` in ``parent`` at ``(x, y)`` (m)
        turned by ``yaw`` (rad), stamped ``ns``."""
        return self.T["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent),
            child_frame_id=child,
            transform=self.T["geometry_msgs/msg/Transform"](
                translation=self.vector(x, y), rotation=self.quaternion(yaw)
            ),
        )

    def path(self, record: PathRecord) -> Any:
        """``nav_msgs/msg/Path`` of ``record``'s poses in the map frame, stamped at ``record.t``."""
        ns = nanoseconds(record.t)
        stamped = self.T["geometry_msgs/msg/PoseStamped"]
        poses = [stamped(header=self.header(ns, MAP), pose=self.pose(*p)) for p in record.poses]
        return self.T["nav_msgs/msg/Path"](header=self.header(ns, MAP), poses=poses)

    def scan(self, scan: Any) -> Any:
        """``sensor_msgs/msg/LaserScan`` of ``scan`` (a :class:`besselnav.ros.recording.Scan`) in
        the laser frame, every beam at the scan's instant, no intensities."""
        ranges = np.asarray(scan.ranges, dtype=np.float32)
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(nanoseconds(scan.t), LASER),
            angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_min + scan.angle_increment * max(0, len(ranges) - 1)),
            angle_increment=float(scan.angle_increment),
            time_increment=0.0,  # every beam at once: the loop reads a scan at one instant
            scan_time=0.0,
            range_min=float(scan.range_min),
            range_max=float(scan.range_max),
            ranges=ranges,
            intensities=np.zeros(0, dtype=np.float32),
        )

    def markers(self, recording: Recording, reach: float) -> Any:
        """``visualization_msgs/msg/MarkerArray`` of the recording's regions in the map frame: a
        cylinder for a circle, a line strip of its outline for another shape (a wall's line
        ``reach`` m each way), none for a shape without an outline."""
        Marker = self.T["visualization_msgs/msg/Marker"]
        colour = self.T["std_msgs/msg/ColorRGBA"](*REGION_RGBA)
        point = self.T["geometry_msgs/msg/Point"]
        out = []
        for index, region in enumerate(recording.regions):
            common = {
                "header": self.header(0, MAP),
                "ns": "regions",
                "id": index,
                "action": Marker.ADD,
                "color": colour,
                "lifetime": self.T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
                "frame_locked": False,
                "colors": [],
                "texture_resource": "",
                "texture": self.T["sensor_msgs/msg/CompressedImage"](
                    header=self.header(0, ""), format="", data=np.zeros(0, dtype=np.uint8)
                ),
                "uv_coordinates": [],
                "text": region.describe(),
                "mesh_resource": "",
                "mesh_file": self.T["visualization_msgs/msg/MeshFile"](
                    filename="", data=np.zeros(0, dtype=np.uint8)
                ),
                "mesh_use_embedded_materials": False,
            }
            if isinstance(region, Circle):
                # A cylinder of the circle's diameter standing on the plane.
                size = 2.0 * region.radius
                out.append(
                    Marker(
                        type=Marker.CYLINDER,
                        pose=self.pose(region.x, region.y, 0.0, z=REGION_HEIGHT / 2),
                        scale=self.vector(size, size, REGION_HEIGHT),
                        points=[],
                        **common,
                    )
                )
                continue
            outline = region.outline(reach)
            if outline is None:
                continue  # a shape with no outline to draw
            out.append(
                Marker(
                    type=Marker.LINE_STRIP,
                    pose=self.pose(0.0, 0.0, 0.0),
                    scale=self.vector(LINE_WIDTH),
                    points=[point(x=float(x), y=float(y), z=0.0) for x, y in outline],
                    **common,
                )
            )
        return self.T["visualization_msgs/msg/MarkerArray"](markers=out)


def _reach(recording: Recording) -> float:
    """How far a wall's line is drawn each way, m: twice the extent of the run and its goal."""
    xs = np.append(recording.pose[:, 0], recording.goal[0])
    ys = np.append(recording.pose[:, 1], recording.goal[1])
    return 2.0 * max(float(np.ptp(xs)), float(np.ptp(ys)), 5.0)


def messages(recording: Recording, ts: Any) -> Iterator[tuple[str, int, Any]]:
    """Every message of the bag of ``recording`` as ``(role, ns, message)``, in time order
    within each role."""
    build = Messages(ts)
    gx, gy, gtheta = recording.goal
    if math.isfinite(gtheta):
        yield (
            "goal_pose",
            0,
            build.T["geometry_msgs/msg/PoseStamped"](
                header=build.header(0, MAP), pose=build.pose(gx, gy, gtheta)
            ),
        )
    else:
        yield (
            "goal_point",
            0,
            build.T["geometry_msgs/msg/PointStamped"](
                header=build.header(0, MAP),
                point=build.T["geometry_msgs/msg/Point"](x=float(gx), y=float(gy), z=0.0),
            ),
        )
    yield "regions", 0, build.markers(recording, _reach(recording))
    if recording.route is not None:
        yield "plan", nanoseconds(recording.route.t), build.path(recording.route)
    for segment in recording.segments:
        yield "local_plan", nanoseconds(segment.t), build.path(segment)
    known = recording.pose if recording.estimate is None else recording.estimate
    for k, t in enumerate(recording.t.tolist()):
        ns = nanoseconds(t)
        true, had, velocity = recording.pose[k], known[k], recording.velocity[k]
        yield "truth", ns, build.odometry(ns, MAP, true, velocity)
        yield "odom", ns, build.odometry(ns, ODOM, had, velocity)
        # map -> odom is what takes the pose the controller had to the true one (the
        # localisation's correction): truth = (map -> odom) o (odom -> base_link).
        correction = float(true[2] - had[2])
        c, s = math.cos(correction), math.sin(correction)
        dx = float(true[0] - (c * had[0] - s * had[1]))
        dy = float(true[1] - (s * had[0] + c * had[1]))
        yield (
            "tf",
            ns,
            build.T["tf2_msgs/msg/TFMessage"](
                transforms=[
                    build.transform(ns, MAP, ODOM, dx, dy, correction),
                    build.transform(ns, ODOM, BASE, *had),
                ]
            ),
        )
        if k < len(recording.t) - 1:
            yield "cmd_vel", ns, build.twist(*velocity)
    if recording.scans:
        # Where the scanner sits on the robot, once: base_link -> laser.
        mx, my = recording.scans[0].offset
        yield (
            "tf_static",
            0,
            build.T["tf2_msgs/msg/TFMessage"](
                transforms=[build.transform(0, BASE, LASER, mx, my, 0.0)]
            ),
        )
    for scan in recording.scans:
        yield "scan", nanoseconds(scan.t), build.scan(scan)


def write_bag(recording: Recording, path: Path, option: str = "--record") -> Path:
    """Write ``recording`` to ``path`` (an ``.mcap`` file; see the module docstring).

    The file appears whole or not at all: it is written in a temporary directory beside
    ``path`` and renamed into place.

    Parameters
    ----------
    recording : Recording
    path : Path
        The bag's file; its directory must exist.  An existing file is replaced.
    option : str
        What asked for the bag, named by the error when ``rosbags`` is missing.

    Returns
    -------
    Path
        ``path``.
    """
    ts = typestore(option)
    roles = sorted({role for role, _, _ in _roles(recording)}, key=list(TOPICS).index)
    return write_messages(
        path,
        [(TOPICS[role], TYPES[role]) for role in roles],
        ((TOPICS[role], ns, message) for role, ns, message in messages(recording, ts)),
        ts,
    )


def write_messages(
    path: Path,
    channels: Sequence[tuple[str, str]],
    stream: Iterable[tuple[str, int, Any]],
    ts: Any,
) -> Path:
    """Write the messages ``stream`` (``(topic, ns, message)``) on ``channels`` (``(topic,
    type)``) to the MCAP file ``path``, in one time order over every topic, as a recorder would
    have written them; whole or not at all (see :func:`write_bag`)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    types = dict(channels)
    with tempfile.TemporaryDirectory(prefix=f".{path.stem}.", dir=path.parent) as scratch:
        bag = Path(scratch) / "bag"
        writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        with writer:
            connections = {
                topic: writer.add_connection(topic, msgtype, typestore=ts)
                for topic, msgtype in channels
            }
            ordered = sorted(
                ((ns, order, topic, message) for order, (topic, ns, message) in enumerate(stream)),
                key=lambda item: (item[0], item[1]),
            )
            for ns, _order, topic, message in ordered:
                writer.write(connections[topic], ns, ts.serialize_cdr(message, types[topic]))
        (written,) = bag.glob("*.mcap")
        staged = Path(scratch) / path.name
        shutil.move(written, staged)
        os.replace(staged, path)
    return path


def _roles(recording: Recording) -> Iterator[tuple[str, int, None]]:
    """The roles the bag of ``recording`` has, without building its messages."""
    yield ("goal_pose" if math.isfinite(recording.goal[2]) else "goal_point"), 0, None
    yield "regions", 0, None
    if recording.route is not None:
        yield "plan", 0, None
    if recording.segments:
        yield "local_plan", 0, None
    yield from (("truth", 0, None), ("odom", 0, None), ("tf", 0, None))
    if len(recording.t) > 1:
        yield "cmd_vel", 0, None
    if recording.scans:
        yield "scan", 0, None
        yield "tf_static", 0, None


__all__ = ["TOPICS", "TYPES", "Messages", "messages", "nanoseconds", "write_bag", "write_messages"]
