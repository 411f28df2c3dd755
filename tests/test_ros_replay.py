"""``besselnav replay`` (besselnav.ros.replay): a benchmark run's own bag replayed to its own
controller gives back the commands the benchmark's loop carried out, through the benchmark's
limits; the readings are fed as the loop feeds them; every bad bag is one line, exit 2, and
nothing written."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory

from besselnav.bench.loop import apply_limits
from besselnav.bench.world import Limits
from besselnav.ros import Recording, Scan
from besselnav.ros.bag import write_bag
from besselnav.ros.replay import read_bag, replay
from helpers import run_in_process

CONTROLLERS = ("bessel-planned", "bessel")


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One random-circles case recorded by the benchmark for each of :data:`CONTROLLERS`."""
    root = tmp_path_factory.mktemp("replay")
    done = run_in_process(
        "bench", "random-circles", "--cases", "1", "--controllers", ",".join(CONTROLLERS),
        "--workers", "1", "--out", str(root / "bench"), "--record", str(root / "bags"), "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return root / "bags"


def rows(path: Path) -> list[dict[str, float]]:
    with path.open() as stream:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(stream)]


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_run_replayed_to_its_controller_gives_its_commands_back(
    bags: Path, tmp_path: Path, name: str
) -> None:
    bag = bags / f"random-circles-00000-{name}.mcap"
    out = tmp_path / "r"
    done = run_in_process("replay", str(bag), "--controller", name, "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "replay.csv",
        "replay.mcap",
        "replay.png",
    ]
    table = rows(out / "replay.csv")
    # What the loop did with each command: the benchmark's limits after the speed held before
    # (apply_limits), which the bag recorded as /cmd_vel; the last odometry message is the
    # run's end, where no command was carried out.
    limits = Limits()
    held = (0.0, 0.0)
    for row in table[:-1]:
        carried = apply_limits((row["v"], row["omega"]), held, limits)
        assert carried == pytest.approx((row["recorded_v"], row["recorded_omega"]), abs=1e-9)
        held = (row["recorded_v"], row["recorded_omega"])
    # The replay's bag: one /cmd_vel per replayed message, the CSV's commands, at its times.
    with (out / "replay.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        sent = [
            (message.log_time, decoded.linear.x, decoded.angular.z)
            for _, channel, message, decoded in reader.iter_decoded_messages()
            if channel.topic == "/cmd_vel"
        ]
    assert [s[0] for s in sent] == [round(r["t"] * 1e9) for r in table]
    assert [s[1:] for s in sent] == [(r["v"], r["omega"]) for r in table]


def test_replay_with_another_controller_and_a_goal(bags: Path, tmp_path: Path) -> None:
    """A bag replayed to another controller than drove it: the commands differ, the goal given
    overrides the bag's, and the figure is drawn."""
    bag = bags / "random-circles-00000-bessel-planned.mcap"
    out = tmp_path / "polar"
    done = run_in_process(
        "replay", str(bag), "--controller", "polar", "--goal", "1", "2", "--out", str(out),
        "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = rows(out / "replay.csv")
    assert len(table) > 10
    first = table[0]
    # polar's first command turns towards the goal it was given, (1, 2): the bearing's side.
    bearing = math.atan2(2 - first["y"], 1 - first["x"])
    turn = math.remainder(bearing - first["theta"], 2 * math.pi)
    assert first["omega"] * turn > 0
    assert (out / "replay.png").stat().st_size > 10_000


class Listener:
    """A controller that keeps what it is given and commands a fixed speed."""

    name = "listener"
    sensors = ("pose", "heading", "distance")

    def __init__(self) -> None:
        self.ending: str | None = None
        self.seen: list[Any] = []
        self.told: list[tuple[int, float, float]] = []

    def reset(self, task: Any) -> None:
        self.task = task

    def compute_command(self, readings: Any) -> tuple[float, float]:
        self.seen.append(readings)
        return 0.5, 0.1

    def counters(self) -> dict[str, int]:
        return {}

    def applied(self, k: int, v: float, command_v: float) -> None:
        self.told.append((k, v, command_v))


def test_the_readings_a_replay_feeds(tmp_path: Path) -> None:
    """Heading unwrapped, applied speeds of the message before, the latest scan at or before
    each message (a synthetic bag: the lead's scanner may not record scans yet), the distance to
    the map from the markers."""
    from besselnav.core.obstacles import Circle

    n = 12
    t = np.arange(n) * 0.25
    heading = np.linspace(3.0, 4.0, n)  # crosses pi: the quaternions wrap it, the replay not
    pose = np.column_stack([np.linspace(0, 1, n), np.zeros(n), heading])
    velocity = np.column_stack([np.arange(n) * 0.1, np.arange(n) * 0.01])
    scans = tuple(Scan(0.3 + 0.6 * j, -1.0, 0.5, 0.1, 5.0, np.full(5, 1.0 + j)) for j in range(4))
    recording = Recording(
        t=t,
        pose=pose,
        velocity=velocity,
        goal=(5.0, 0.0, math.nan),
        regions=(Circle(0.5, 2.0, 0.5),),
        scans=scans,
    )
    bag = write_bag(recording, tmp_path / "synthetic.mcap")
    listener = Listener()
    replayed = replay(read_bag(bag), listener)
    assert len(replayed.commands) == n
    assert listener.task.goal == (5.0, 0.0) and listener.task.goal_theta is None
    for k, readings in enumerate(listener.seen):
        assert readings.k == k and readings.t == pytest.approx(t[k])
        assert readings.heading == pytest.approx(heading[k], abs=1e-12)
        assert readings.pose[:2] == pytest.approx(tuple(pose[k, :2]))
        applied = (0.0, 0.0) if k == 0 else tuple(velocity[k - 1])
        assert readings.applied == pytest.approx(applied)
        # The circle at (0.5, 2) of radius 0.5: the distance to its boundary, by hand.
        assert readings.distance == pytest.approx(math.hypot(pose[k, 0] - 0.5, 2.0) - 0.5)
        due = [s for s in scans if s.t <= t[k] + 1e-12]
        expected = due[-1] if due else None
        scan = getattr(readings, "scan", None)
        if expected is None:
            assert scan is None
        else:
            # Taken at the last message at or before its stamp.
            assert t[scan.k] <= expected.t + 1e-9
            assert scan.k + 1 == len(t) or t[scan.k + 1] > expected.t + 1e-9
            np.testing.assert_array_equal(scan.ranges, expected.ranges)
    # As the loop tells a controller that asks (Notified): what the robot moved at over each
    # sample, the recorded speed from it on, beside what it was commanded.
    assert listener.told == [(k, pytest.approx(velocity[k, 0]), 0.5) for k in range(n)]
    # The commands the synthetic recording holds: the velocity of each sample but the last.
    recorded = replayed.recorded_commands()
    assert recorded is not None
    np.testing.assert_allclose(recorded[:-1], velocity[:-1])


# -- bad bags -------------------------------------------------------------------------------------


def _bad(tmp_path: Path, *args: str) -> str:
    out = tmp_path / "out"
    done = run_in_process("replay", *args, "--out", str(out), "--quiet")
    assert done.returncode == 2, done.stdout + done.stderr
    assert not out.exists()  # nothing written, not even the directory
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("besselnav: error: ")
    return lines[0].removeprefix("besselnav: error: ")


def _mcap(path: Path, channels: Iterator[tuple[str, str, bytes]] | list[Any]) -> Path:
    """An MCAP file with one message per ``(topic, schema name, schema text)`` (schema name ""
    for a channel without a schema)."""
    with path.open("wb") as stream:
        writer = McapWriter(stream)
        writer.start(profile="ros2", library="test")
        for topic, name, text in channels:
            schema = writer.register_schema(name, "ros2msg", text) if name else 0
            channel = writer.register_channel(topic, "cdr", schema)
            writer.add_message(channel, log_time=0, data=b"\x00\x01\x00\x00", publish_time=0)
        writer.finish()
    return path


def test_a_truncated_bag(bags: Path, tmp_path: Path) -> None:
    whole = (bags / "random-circles-00000-bessel.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole[: len(whole) // 2])
    message = _bad(tmp_path, str(cut), "--controller", "bessel")
    assert message.startswith(f"{cut}: cannot read the bag (")


def test_not_a_bag(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag")
    assert _bad(tmp_path, str(junk), "--controller", "bessel").startswith(
        f"{junk}: cannot read the bag ("
    )
    missing = tmp_path / "missing.mcap"
    assert _bad(tmp_path, str(missing), "--controller", "bessel") == (
        f"{missing}: no such file or directory"
    )


def test_an_unknown_topic(bags: Path, tmp_path: Path) -> None:
    bag = bags / "random-circles-00000-bessel.mcap"
    message = _bad(tmp_path, str(bag), "--controller", "bessel", "--topics", "odom=/wheels")
    assert message.startswith(f"{bag}: no topic /wheels (odom); its topics: /cmd_vel, ")
    # A role the bag lacks only by default is left out; named, it is required.
    message = _bad(tmp_path, str(bag), "--controller", "bessel", "--topics", "scan=/scan")
    assert message.startswith(f"{bag}: no topic /scan (scan); its topics: ")


def test_a_topic_of_the_wrong_type(tmp_path: Path) -> None:
    bag = _mcap(tmp_path / "string.mcap", [("/odom", "std_msgs/msg/String", b"string data\n")])
    assert _bad(tmp_path, str(bag), "--controller", "bessel") == (
        f"{bag}: /odom carries std_msgs/msg/String; a replay reads nav_msgs/msg/Odometry "
        "there (odom)"
    )


def test_a_missing_message_type(tmp_path: Path) -> None:
    # An odometry whose definition names a type the bag does not define.
    bag = _mcap(
        tmp_path / "undefined.mcap",
        [("/odom", "nav_msgs/msg/Odometry", b"my_msgs/Covariance covariance\n")],
    )
    assert _bad(tmp_path, str(bag), "--controller", "bessel") == (
        f"{bag}: /odom: the bag lacks the definition of the message type my_msgs/msg/Covariance"
    )
    schemaless = _mcap(tmp_path / "schemaless.mcap", [("/odom", "", b"")])
    assert _bad(tmp_path, str(schemaless), "--controller", "bessel") == (
        f"{schemaless}: /odom has no message type (no schema in the bag)"
    )


def test_bad_options(bags: Path, tmp_path: Path) -> None:
    bag = str(bags / "random-circles-00000-bessel.mcap")
    assert _bad(tmp_path, bag, "--controller", "besel").startswith(
        "--controller: unknown controller 'besel' (did you mean 'bessel'?)"
    )
    assert _bad(tmp_path, bag, "--controller", "bessel", "--topics", "odom") == (
        "--topics: give ROLE=TOPIC, got 'odom'"
    )
    assert _bad(tmp_path, bag, "--controller", "bessel", "--topics", "wheel=/w").startswith(
        "--topics: unknown role 'wheel'; roles: odom, scan, goal, regions, cmd_vel"
    )
    assert _bad(tmp_path, bag, "--controller", "bessel", "--goal", "1") == (
        "--goal: give X Y or X Y THETA"
    )


def test_a_bag_without_a_goal_needs_one(tmp_path: Path) -> None:
    from besselnav.ros.bag import Messages, write_messages
    from besselnav.ros.extra import typestore

    ts = typestore()
    build = Messages(ts)
    odometry = [
        ("/odom", k * 50_000_000, build.odometry(k * 50_000_000, "odom", np.zeros(3), np.zeros(2)))
        for k in range(3)
    ]
    bag = write_messages(
        tmp_path / "goalless.mcap", [("/odom", "nav_msgs/msg/Odometry")], odometry, ts
    )
    assert _bad(tmp_path, str(bag), "--controller", "polar") == (
        f"--goal: {bag} has no goal topic: give the goal, X Y [THETA]"
    )
    done = run_in_process(
        "replay", str(bag), "--controller", "polar", "--goal", "1", "0",
        "--out", str(tmp_path / "given"), "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert len(rows(tmp_path / "given" / "replay.csv")) == 3


def test_the_figure_shows_where_a_replay_ended() -> None:
    """A controller that ends the replay itself (its own status): the replayed part of the path
    is drawn apart from the rest, and the pose where it ended marked."""
    from besselnav.plots.replay import replay_figure

    pose = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)])
    t = np.arange(4) * 0.1
    figure = replay_figure(t, pose, np.ones((4, 2)), None, (), (1.0, 0.0), "ended")
    plane = figure.axes[0]
    labels = [line.get_label() for line in plane.get_lines()]
    assert labels[:3] == ["recorded", "replayed", "replay ended"]
    ended = plane.get_lines()[2]
    assert (ended.get_xdata()[0], ended.get_ydata()[0]) == (pose[3, 0], pose[3, 1])
    whole = replay_figure(np.arange(10) * 0.1, pose, np.ones((10, 2)), None, (), None, "whole")
    assert whole.axes[0].get_lines()[0].get_label() == "recorded path"
