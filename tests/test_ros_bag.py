"""ROS 2 bags (``run --record``, ``bench --record``; besselnav.ros.bag), read back by the MCAP
project's readers (``mcap``, ``mcap-ros2-support``), which share no code with ``rosbags``, the
writer: every message decodes, and the counts, times and poses are the run's, as its
trajectory.csv (written by other code) and bench.json give them."""

from __future__ import annotations

import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from besselnav.core.obstacles import Circle, Polygon, Wall
from besselnav.ros import PathRecord, Recording, Scan
from besselnav.ros.bag import write_bag
from helpers import run_in_process

KALMAN = """version = 1
name = "kalman"
[robot]
x = 1.5
y = -5.0
theta = 2.0
[controller]
a = -2.0
beta = -5.0
terms = 4
[simulation]
engine = "sampled"
rate = 20.0
[sensors.heading]
noise = 0.01
filter = "kalman"
"""


def read_bag(path: Path) -> dict[str, list[tuple[int, str, Any]]]:
    """Every message of the bag by topic: ``(log time ns, schema name, decoded message)``."""
    topics: dict[str, list[tuple[int, str, Any]]] = defaultdict(list)
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            topics[channel.topic].append((message.log_time, schema.name, decoded))
    return dict(topics)


def stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def yaw(q: Any) -> float:
    """The heading of a quaternion about z (the full formula, not the writer's inverse)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrapped(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * angle))


def trajectory(path: Path) -> dict[str, np.ndarray]:
    with path.open() as stream:
        rows = list(csv.DictReader(stream))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def pose_of(odometry: Any) -> tuple[float, float, float]:
    p = odometry.pose.pose
    return p.position.x, p.position.y, yaw(p.orientation)


def compose(parent: Any, child: Any) -> tuple[float, float, float]:
    """``parent o child`` of two planar transforms (TransformStamped)."""
    px, py, pa = parent.translation.x, parent.translation.y, yaw(parent.rotation)
    cx, cy, ca = child.translation.x, child.translation.y, yaw(child.rotation)
    return (
        px + math.cos(pa) * cx - math.sin(pa) * cy,
        py + math.sin(pa) * cx + math.cos(pa) * cy,
        pa + ca,
    )


@pytest.fixture
def blank_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """``run``'s figures, drawn blank: the bag is what these tests read."""
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "trajectory_figure", lambda _result: Blank())
    monkeypatch.setattr(plotting, "timeseries_figure", lambda _result: Blank())


@pytest.mark.usefixtures("blank_figures")
def test_a_run_bag_holds_the_trajectory_message_by_message(tmp_path: Path) -> None:
    bag = tmp_path / "two.mcap"
    done = run_in_process(
        "run", "two-circles", "--out", str(tmp_path / "out"), "--record", str(bag), "--quiet"
    )
    assert done.returncode == 0, done.stderr
    track = trajectory(tmp_path / "out" / "trajectory.csv")
    n = len(track["t"])
    topics = read_bag(bag)
    ns = np.round(track["t"] * 1e9).astype(np.int64)
    for topic in ("/ground_truth", "/odom", "/tf"):
        assert len(topics[topic]) == n, topic
        assert [m[0] for m in topics[topic]] == ns.tolist(), topic
    assert len(topics["/cmd_vel"]) == n - 1
    assert [m[0] for m in topics["/cmd_vel"]] == ns[:-1].tolist()
    truth = topics["/ground_truth"]
    assert {m[1] for m in truth} == {"nav_msgs/msg/Odometry"}
    poses = np.array([pose_of(m[2]) for m in truth])
    assert [stamp(m[2].header) for m in truth] == ns.tolist()
    assert {m[2].header.frame_id for m in truth} == {"map"}
    assert {m[2].child_frame_id for m in truth} == {"base_link"}
    np.testing.assert_array_equal(poses[:, 0], track["x"])
    np.testing.assert_array_equal(poses[:, 1], track["y"])
    np.testing.assert_allclose(wrapped(poses[:, 2] - track["theta"]), 0.0, atol=1e-12)
    twist = np.array([(m[2].linear.x, m[2].angular.z) for m in topics["/cmd_vel"]])
    np.testing.assert_array_equal(twist[:, 0], track["u1"][:-1])
    np.testing.assert_array_equal(twist[:, 1], track["u2"][:-1])
    # No estimate: the odometry is the truth, map -> odom the identity.
    np.testing.assert_array_equal(np.array([pose_of(m[2]) for m in topics["/odom"]]), poses)
    first = topics["/tf"][0][2].transforms
    assert [(f.header.frame_id, f.child_frame_id) for f in first] == [
        ("map", "odom"),
        ("odom", "base_link"),
    ]
    # The map: two circles as cylinders of their diameter; the goal, with its heading.
    ((_, kind, markers),) = topics["/regions"]
    assert kind == "visualization_msgs/msg/MarkerArray"
    assert [(m.type, m.pose.position.x, m.pose.position.y, m.scale.x) for m in markers.markers] == [
        (3, 0.3, -1.2, 0.6),
        (3, 1.6, 1.0, 0.5),
    ]
    ((_, kind, goal),) = topics["/goal_pose"]
    assert (goal.pose.position.x, goal.pose.position.y, yaw(goal.pose.orientation)) == (0, 0, 0)


@pytest.mark.usefixtures("blank_figures")
def test_an_estimate_is_the_odometry_and_the_tree_still_gives_the_truth(tmp_path: Path) -> None:
    scenario = tmp_path / "kalman.toml"
    scenario.write_text(KALMAN)
    bag = tmp_path / "k.mcap"
    done = run_in_process(
        "run", str(scenario), "--out", str(tmp_path / "o"), "--record", str(bag), "--quiet"
    )
    assert done.returncode == 0, done.stderr
    track = trajectory(tmp_path / "o" / "trajectory.csv")
    topics = read_bag(bag)
    odom = np.array([pose_of(m[2]) for m in topics["/odom"]])
    estimate = track["heading_estimate"]
    # The last row has no reading (nan in the CSV): the bag holds the last estimate made.
    np.testing.assert_allclose(wrapped(odom[:-1, 2] - estimate[:-1]), 0.0, atol=1e-12)
    assert np.max(np.abs(wrapped(odom[:, 2] - track["theta"]))) > 1e-3  # it is not the truth
    assert {m[2].header.frame_id for m in topics["/odom"]} == {"odom"}
    for k, (_, _, tf) in enumerate(topics["/tf"]):
        x, y, theta = compose(tf.transforms[0].transform, tf.transforms[1].transform)
        assert math.isclose(x, track["x"][k], abs_tol=1e-9)
        assert math.isclose(y, track["y"][k], abs_tol=1e-9)
        assert abs(wrapped(np.array(theta - track["theta"][k]))) < 1e-9


def test_scans_regions_and_paths_of_a_recording(tmp_path: Path) -> None:
    """A synthetic recording with what the loop's runs may not all have yet: laser scans, a
    polygon and a wall, a route and planned segments, a goal given by position only."""
    t = np.arange(5) * 0.1
    pose = np.column_stack([t, 2 * t, 0.1 * t])
    ranges = [np.array([1.0, 2.5, np.inf]) + k for k in range(3)]
    scans = tuple(Scan(0.1 * k, -0.5, 0.5, 0.05, 8.0, r) for k, r in enumerate(ranges))
    route = PathRecord(0.0, np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.5]]))
    segments = (PathRecord(0.0, pose[:3]), PathRecord(0.2, pose[2:]))
    polygon = Polygon(((0.0, 1.0), (1.0, 1.0), (1.0, 2.0)))
    wall = Wall((0.0, 3.0), (0.0, -1.0))
    recording = Recording(
        t=t,
        pose=pose,
        velocity=np.ones((5, 2)),
        goal=(4.0, 5.0, math.nan),
        regions=(Circle(1.0, 0.0, 0.25), polygon, wall),
        scans=scans,
        segments=segments,
        route=route,
    )
    topics = read_bag(write_bag(recording, tmp_path / "s.mcap"))
    assert [m[0] for m in topics["/scan"]] == [0, 100_000_000, 200_000_000]
    for (_, kind, scan), expected in zip(topics["/scan"], ranges, strict=True):
        assert kind == "sensor_msgs/msg/LaserScan"
        np.testing.assert_array_equal(np.asarray(scan.ranges), expected.astype(np.float32))
        assert scan.angle_max == pytest.approx(-0.5 + 2 * 0.5)
        # LaserScan holds float32.
        assert (scan.range_min, scan.range_max) == (np.float32(0.05), 8.0)
        assert scan.header.frame_id == "laser"
    ((_, kind, plan),) = topics["/plan"]
    assert kind == "nav_msgs/msg/Path"
    assert [(p.pose.position.x, p.pose.position.y) for p in plan.poses] == [(0, 0), (1, 1)]
    assert [m[0] for m in topics["/local_plan"]] == [0, 200_000_000]
    assert [len(m[2].poses) for m in topics["/local_plan"]] == [3, 3]
    markers = topics["/regions"][0][2].markers
    assert [m.type for m in markers] == [3, 4, 4]  # a cylinder, two line strips
    outline = [(p.x, p.y) for p in markers[1].points]
    assert outline == [(0, 1), (1, 1), (1, 2), (0, 1)]  # the polygon, closed
    line = np.array([(p.x, p.y) for p in markers[2].points])
    np.testing.assert_allclose(line[:, 1], 3.0)  # along the wall's line
    assert "/goal_pose" not in topics
    ((_, kind, goal),) = topics["/goal_point"]
    assert (kind, goal.point.x, goal.point.y) == ("geometry_msgs/msg/PointStamped", 4.0, 5.0)


def test_bench_bags_are_the_benchmarks_runs(tmp_path: Path) -> None:
    bags = tmp_path / "bags"
    done = run_in_process(
        "bench",
        "random-circles",
        "--cases",
        "1",
        "--controllers",
        "bessel-planned,polar",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "out"),
        "--record",
        str(bags),
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    runs = json.loads((tmp_path / "out" / "bench.json").read_text())["runs"]
    chunk = json.loads((tmp_path / "out" / "chunks" / "random-circles-00000.json").read_text())
    paths = {r["controller"]: r["path"] for r in chunk["runs"]}
    assert sorted(p.name for p in bags.glob("*.mcap")) == [
        "random-circles-00000-bessel-planned.mcap",
        "random-circles-00000-polar.mcap",
    ]
    for run in runs:
        topics = read_bag(bags / f"random-circles-00000-{run['controller']}.mcap")
        assert len(topics["/cmd_vel"]) == run["steps"]
        assert len(topics["/ground_truth"]) == run["steps"] + 1
        period = 1.0 / 20.0
        assert topics["/ground_truth"][-1][0] == round(run["steps"] * period * 1e9)
        final = pose_of(topics["/ground_truth"][-1][2])
        # The gallery keeps the path of the first cases, every STEP-th sample from the first:
        # the bag's poses at those samples.
        xs, ys, headings = paths[run["controller"]]
        step = max(1, len(topics["/ground_truth"]) // 400)
        kept = np.array([pose_of(m[2]) for m in topics["/ground_truth"][::step]])
        np.testing.assert_array_equal(kept[:, :2], np.column_stack([xs, ys]))
        # And its heading (the gallery turns a rectangular footprint with it), as the bag's yaw.
        turned = np.remainder(np.asarray(headings) - kept[:, 2] + math.pi, 2 * math.pi) - math.pi
        np.testing.assert_allclose(turned, 0.0, atol=1e-12)
        # The distance to the goal from the bag's last pose is the benchmark's.
        goal = topics["/goal_point"][0][2].point
        assert math.hypot(goal.x - final[0], goal.y - final[1]) == pytest.approx(
            run["final_distance"], abs=1e-9
        )
    planned = next(r for r in runs if r["controller"] == "bessel-planned")
    topics = read_bag(bags / "random-circles-00000-bessel-planned.mcap")
    assert len(topics["/local_plan"]) == planned["counters"]["segments"]
    assert len(topics["/plan"]) == 1
    truth = {m[0]: pose_of(m[2]) for m in topics["/ground_truth"]}
    gaps = []
    for ns, _, path in topics["/local_plan"]:
        # Each segment is fitted to the pose it was planned from: its predicted path starts
        # there (eq. 1 at theta0).  A fresh plan starts where the robot is at the first sample
        # it drives it; one planned ahead (the time-optimal timing, controllers.timed.plan_ahead)
        # starts at the predicted hand-over pose, which the robot passes within the sample at
        # which it hands over: at most one period's travel at the speed limit before it.
        start = path.poses[0].pose
        x, y, _ = truth[ns]
        gaps.append(math.hypot(start.position.x - x, start.position.y - y))
    assert max(gaps) <= 2.0 * period
    assert min(gaps) < 1e-6  # the first segment, planned at the start pose
    route = topics["/plan"][0][2].poses
    goal = topics["/goal_point"][0][2].point
    assert (route[-1].pose.position.x, route[-1].pose.position.y) == pytest.approx((goal.x, goal.y))


def test_missing_rosbags_is_one_line_naming_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)  # import fails
    done = run_in_process(
        "run", "two-circles", "--out", str(tmp_path / "o"), "--record", str(tmp_path / "b.mcap")
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "besselnav: error: --record: ROS 2 bags need the rosbags library: pip install "
        "'besselnav[ros]' (from a checkout: pip install '.[ros]')"
    ]
    assert list(tmp_path.iterdir()) == []  # refused before the run: nothing written


@pytest.mark.usefixtures("blank_figures")
def test_a_failed_bag_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import besselnav.ros.bag as bag_module

    real = bag_module.write_bag

    def failing(recording: Recording, path: Path, option: str = "--record") -> Path:
        real(recording, path, option)  # a whole file written, then the disk fills
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(bag_module, "write_bag", failing)
    done = run_in_process(
        "run", "two-circles", "--out", str(tmp_path / "o"), "--record", str(tmp_path / "b.mcap")
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"besselnav: error: --record: cannot write {tmp_path / 'b.mcap'}: No space left on device"
    ]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ("b.txt", "--record: name a file ending in .mcap, got {tmp}/b.txt"),
        ("no/b.mcap", "--record: no directory {tmp}/no"),
    ],
)
def test_a_bad_record_path_is_refused_before_the_run(
    tmp_path: Path, record: str, message: str
) -> None:
    done = run_in_process(
        "run", "two-circles", "--out", str(tmp_path / "o"), "--record", str(tmp_path / record)
    )
    assert done.returncode == 2
    assert done.stderr.strip() == "besselnav: error: " + message.format(tmp=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_bench_record_into_its_out_directory_is_refused(tmp_path: Path) -> None:
    done = run_in_process(
        "bench", "random-circles", "--cases", "1", "--controllers", "polar",
        "--out", str(tmp_path / "o"), "--record", str(tmp_path / "o"),
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip() == "besselnav: error: --record: give a directory other than --out"
    assert list(tmp_path.iterdir()) == []


def test_a_failed_bench_bag_leaves_no_bags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import besselnav.ros.bench_record as bench_record

    written: list[Path] = []

    def failing(recording: Recording, path: Path, option: str = "--record") -> Path:
        if written:
            raise OSError(28, "No space left on device")
        written.append(write_bag(recording, path, option))  # the first bag, whole
        return path

    monkeypatch.setattr(bench_record, "write_bag", failing)
    done = run_in_process(
        "bench", "random-circles", "--cases", "1", "--controllers", "polar,dwa", "--workers", "1",
        "--out", str(tmp_path / "out"), "--record", str(tmp_path / "bags"), "--quiet",
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "besselnav: error: --record: cannot write random-circles-00000-dwa.mcap: "
        "No space left on device"
    )
    assert written and not written[0].exists()  # the bag written first is gone too
    assert not (tmp_path / "bags").exists()
    assert not (tmp_path / "out" / "bench.json").exists()


def test_importing_the_package_loads_neither_rosbags_nor_matplotlib() -> None:
    import subprocess

    code = (
        "import sys, besselnav, besselnav.ros, besselnav.cli\n"
        "heavy = ('rosbags', 'matplotlib', 'mcap')\n"
        "loaded = [m for m in sys.modules if m.split('.')[0] in heavy]\n"
        "print(loaded)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


class FakeScan:
    """Shaped as the loop's laser scan (``readings.scan``): sample, beam angles, ranges, the
    scanner's offset on the robot and its range."""

    def __init__(self, k: int, ranges: np.ndarray) -> None:
        self.k, self.ranges = k, ranges
        self.angles = np.linspace(-1.0, 1.0, 5)
        self.offset = (0.1, 0.0)
        self.max_range = 8.0


class FakeScanner:
    """A sensor writing a scan every 4th sample (the last one between), and the pose 1 cm off
    in x, as an odometry standing in for the pose would."""

    name = "fake-scanner"

    def reset(self, start: tuple[float, float, float]) -> None:
        self.last: FakeScan | None = None

    def read(self, sample: Any, readings: Any) -> None:
        if sample.k % 4 == 0:
            self.last = FakeScan(sample.k, np.full(5, min(sample.clearance, 8.0)) + sample.k)
        readings.scan = self.last
        readings.pose = (sample.x + 0.01, sample.y, sample.theta)


def test_a_benchmark_run_with_scans_and_an_estimate(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What the controller was given, kept by :class:`besselnav.ros.recording.Listening` as
    the benchmark re-runs a case: its scans on /scan, its pose as the odometry's estimate."""
    from besselnav.bench.controllers import make_controller
    from besselnav.bench.loop import run_case
    from besselnav.bench.suites import random_circles
    from besselnav.bench.world import Limits
    from besselnav.loop import SENSORS
    from besselnav.ros.recording import Listening, from_loop

    monkeypatch.setitem(SENSORS, "fake-scanner", FakeScanner)
    limits = Limits()
    case = random_circles(0, 0, limits)
    inner = make_controller("polar")
    inner.sensors = (*inner.sensors, "fake-scanner")  # type: ignore[misc]
    listening = Listening(inner)
    record = run_case(listening, case, limits)  # type: ignore[arg-type]
    topics = read_bag(write_bag(from_loop(record, case, listening), tmp_path / "scan.mcap"))
    steps = record.steps
    calls = len(listening.poses)  # the samples the controller was asked at
    assert calls in (steps, steps + 1)
    scanned = [k for k in range(calls) if k % 4 == 0]
    assert [m[0] for m in topics["/scan"]] == [round(k * limits.period * 1e9) for k in scanned]
    for (_, _, scan), k in zip(topics["/scan"], scanned, strict=True):
        assert scan.header.frame_id == "laser"
        assert (scan.angle_min, scan.angle_max) == pytest.approx((-1.0, 1.0))
        assert scan.angle_increment == pytest.approx(0.5)
        assert np.asarray(scan.ranges)[0] >= k  # the ranges of sample k
    ((_, _, static),) = topics["/tf_static"]
    (link,) = static.transforms
    assert (link.header.frame_id, link.child_frame_id) == ("base_link", "laser")
    assert (link.transform.translation.x, link.transform.translation.y) == (0.1, 0.0)
    truth = np.array([pose_of(m[2]) for m in topics["/ground_truth"]])
    odom = np.array([pose_of(m[2]) for m in topics["/odom"]])
    np.testing.assert_allclose(odom[:calls, 0], truth[:calls, 0] + 0.01, atol=1e-12)
    np.testing.assert_allclose(odom[:calls, 1], truth[:calls, 1], atol=1e-12)
    # The controller's counters and ending are the wrapped one's.
    assert record.controller == "polar"
