"""The benchmark on a laser scanner and odometry (``--sensing lidar``): what the controllers are
given is built from the scan and the estimate, never from the truth nor the map."""

from __future__ import annotations

import numpy as np
import pytest

from besselnav._validation import ParameterError
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case, sensors_for
from besselnav.bench.runner import BenchSettings, build_case, tasks
from besselnav.bench.sensing import SensingSettings
from besselnav.bench.world import Limits
from besselnav.core.lidar import LaserScanner
from besselnav.core.obstacles import Circle, Polygon, RegionSet, Wall, shrunk
from besselnav.loop import Readings


def first_case():
    settings = BenchSettings(("random-circles",), ("dwa",), cases=1, seed=1)
    return build_case(tasks(settings)[0], settings)


class Spy:
    """dwa, recording what it reads at every sample."""

    def __init__(self) -> None:
        self.inner = make_controller("dwa")
        self.name, self.sensors, self.map_given = "spy", self.inner.sensors, False
        self.ending = None
        self.seen: list[Readings] = []

    def reset(self, task):
        self.inner.reset(task)

    def compute_command(self, readings):
        self.seen.append(readings)
        return self.inner.compute_command(readings)

    def counters(self):
        return {}


@pytest.mark.parametrize("odometry", ["wheels", "fused"])
def test_a_controller_gets_the_estimate_never_the_truth(odometry: str) -> None:
    case, limits = first_case(), Limits(time_limit=6.0)
    spy = Spy()
    record = run_case(spy, case, limits, sensing=SensingSettings("lidar", odometry=odometry))
    truth = np.stack([record.x, record.y], -1)
    poses = np.array([r.pose for r in spy.seen])
    # The pose read is the odometry's, which has drifted off the truth by the end.
    assert np.array_equal(poses, np.array([r.odometry for r in spy.seen]))
    assert np.hypot(*(poses[-1, :2] - truth[len(poses) - 1]).T) > 1e-4


def test_the_circles_given_are_about_laser_returns_on_the_physical_obstacles() -> None:
    # With exact odometry the map's frame is the world's: every circle a controller is given is
    # centred on a return, within five sigma of the range noise of a physical obstacle's
    # boundary, and of the robot's radius plus two sigma.
    case, limits = first_case(), Limits(time_limit=6.0)
    spy = Spy()
    run_case(spy, case, limits, sensing=SensingSettings("lidar", odometry="exact"))
    obstacles = RegionSet(tuple(shrunk(r, limits.robot_radius) for r in case.world.regions))
    for k in (0, len(spy.seen) // 2, len(spy.seen) - 1):
        seen = spy.seen[k].surroundings
        assert seen is not None and len(seen) > 0 and not seen.others
        assert np.abs(obstacles.clearance(seen.centres)).max() < 5 * 0.01
        assert np.allclose(seen.radii, limits.robot_radius + 2 * 0.01)
        # And they are the returns within the sensing range of the robot, nothing farther.
        distance = np.hypot(*(seen.centres - np.array(spy.seen[k].pose[:2])).T)
        assert distance.max() <= limits.sensing_range


def test_the_oracle_is_what_it_was() -> None:
    case, limits = first_case(), Limits()
    names = [type(s).__name__ for s in sensors_for(make_controller("dwa"), limits)]
    assert names == ["PoseReader", "SurroundingsReader", "DistanceReader"]
    lidar = sensors_for(make_controller("dwa"), limits, SensingSettings("lidar"), case)
    assert [type(s).__name__ for s in lidar] == ["OdometryReader", "LidarReader", "ScanMapReader"]


def test_a_run_on_lidar_repeats_to_the_bit() -> None:
    case, limits = first_case(), Limits(time_limit=4.0)
    runs = [
        run_case(make_controller("rpp"), case, limits, sensing=SensingSettings("lidar"))
        for _ in range(2)
    ]
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].y, runs[1].y)


def test_the_physical_obstacle_is_the_region_less_the_radius() -> None:
    assert shrunk(Circle(1.0, 2.0, 0.5), 0.2) == Circle(1.0, 2.0, 0.3)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert shrunk(Polygon(square, 0.3), 0.2) == Polygon(square, 0.3 - 0.2)
    # A wall grown by 0.2 stands for the half-plane behind its line; one grown by less than the
    # radius was not grown by it, and is refused.
    assert shrunk(Wall((0.0, 0.0), (1.0, 0.0), 0.2), 0.2) == Wall((0.0, 0.0), (1.0, 0.0), 0.0)
    with pytest.raises(ParameterError, match="robot_radius"):
        shrunk(Wall((0.0, 0.0), (1.0, 0.0), 0.1), 0.2)


def test_the_settings_describe_what_every_controller_is_given() -> None:
    words = SensingSettings("lidar", LaserScanner(field_of_view=180.0, beams=360)).describe()
    assert "180-degree scan of 360 beams" in words and "never the true pose" in words
    settings = BenchSettings(("random-circles",), ("dwa",))
    assert "sensing" not in settings.to_dict()  # the oracle's fingerprint is unchanged
    lidar = BenchSettings(("random-circles",), ("dwa",), sensing=SensingSettings("lidar"))
    assert lidar.to_dict()["sensing"]["mode"] == "lidar"
    assert lidar.fingerprint() != settings.fingerprint()
