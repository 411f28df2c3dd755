"""The MuJoCo plant in the loop: the sampled engine's paper example on a differential drive
against the kinematic plant, the body's contact deciding the collision, [robot.plant] in
scenario files, and the command line's --plant and --robot."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import run_in_process

mujoco = pytest.importorskip("mujoco")

import besselnav  # noqa: E402
from besselnav.core.obstacles import Circle, RegionSet  # noqa: E402
from besselnav.loop import LoopSettings, MotionLimits, Task, TimeLimit, run  # noqa: E402
from besselnav.loop.limits import BodyLimits  # noqa: E402
from besselnav.loop.sensors import Readings  # noqa: E402
from besselnav.physics import PlantSettings  # noqa: E402
from besselnav.physics.plant import MujocoPlant  # noqa: E402


def _yaw_ratio(robot: str) -> float:
    """The plant's achieved over commanded yaw rate turning in place (2 s after 2 s)."""
    plant = MujocoPlant(MotionLimits(), robot)
    for k in range(80):
        if k == 40:
            theta, t = plant.theta, plant.time
        plant.move(plant.actuate(k, (0.0, 1.0), 0.05), 0.05)
    return (plant.theta - theta) / (plant.time - t)


def test_differential_drive_follows_the_kinematic_plant_on_the_papers_example():
    """The paper's example (its start, goal, beta and terms; a = -0.05 1/s and theta_stop =
    0.01 rad so that it lasts two minutes, not days) at 20 Hz under the Burger's speed limit
    (0.2 m/s, 1 rad/s, 0.5 m/s^2), on the kinematic plant and on the Burger.

    The tolerance, from the model's compliance: the Burger turns at rho = 0.974 of its wheels'
    rate (measured here), so a path that follows its heading schedule bends (1 - rho) less per
    metre, at most (1 - rho) L over its length L.  Measured: 0.055 m at most between the paths
    and 0.044 m between the ends, on L = 6.0 m (the bound: 0.16 m); the run takes 148 s instead
    of 126 s (the heading's slow tail turns less still)."""
    paper = besselnav.paper_scenario()
    scenario = dataclasses.replace(
        paper,
        controller=dataclasses.replace(paper.controller, a=-0.05),
        regions=(),
        limits=BodyLimits(
            max_speed=0.2, max_turn_rate=1.0, max_acceleration=0.5, max_turn_acceleration=1.0
        ),
    ).replace_settings(engine="sampled", rate=20.0, theta_stop=0.01)
    kinematic = besselnav.simulate(scenario)
    physics = besselnav.simulate(
        dataclasses.replace(scenario, plant=PlantSettings("mujoco", "turtlebot3"))
    )
    assert kinematic.status == physics.status == "stopped"
    reference = np.stack([kinematic.x, kinematic.y], axis=1)
    path = np.stack([physics.x, physics.y], axis=1)
    deviation = np.min(
        np.hypot(*(path[:, None, :] - reference[None, :, :]).transpose(2, 0, 1)), axis=1
    )
    bound = (1.0 - _yaw_ratio("turtlebot3")) * kinematic.path_length
    assert 0.1 < bound < 0.2
    assert deviation.max() < bound
    end = math.hypot(physics.final_x - kinematic.final_x, physics.final_y - kinematic.final_y)
    assert end < bound


class _Straight:
    """Drives straight ahead at ``v`` (a controller of the loop's protocol)."""

    name = "straight"
    sensors = ()
    ending = None

    def __init__(self, v: float) -> None:
        self.v = v

    def reset(self, task: Task) -> None:
        pass

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        return (self.v, 0.0)

    def counters(self) -> dict[str, int]:
        return {}


def _straight_run(plant, world: RegionSet):
    settings = LoopSettings(rate=20.0, endings=(TimeLimit(120, "timeout"),), stop_on_collision=True)
    task = Task((0.0, 0.0, 0.0), (10.0, 0.0), None, MotionLimits(), 20.0)
    return run(plant, [], _Straight(0.5), world, settings, task)


def test_the_body_collides_where_the_point_passes():
    """A post 0.25 m beside the path: a point robot grown by 0.1 m passes it, the Jackal's
    0.42 m wide body and wheels touch it; the run ends at the contact's period."""
    post = Circle(2.0, 0.25, 0.05)
    inflated = RegionSet((post.grown(0.1),))
    from besselnav.loop import KinematicPlant

    point = _straight_run(KinematicPlant(MotionLimits()), inflated)
    assert point.status == "timeout" and point.min_clearance > 0.0
    jackal = MujocoPlant(MotionLimits(), "jackal", inflated, inflation=0.1)
    record = _straight_run(jackal, inflated)
    assert record.status == "collision"
    assert jackal.contact is not None
    assert record.steps == jackal.contact.k + 1
    assert math.hypot(jackal.contact.x - 2.0, jackal.contact.y - 0.25) == pytest.approx(
        0.05, abs=2e-3
    )


# -- scenario files -------------------------------------------------------------------------------

_FILE = """
version = 1
[robot]
x = 1.5
y = -5.0
theta = 2.0
[robot.plant]
{plant}
[controller]
a = -0.05
[simulation]
engine = "sampled"
rate = 20.0
"""


def test_scenario_file_names_the_plant(tmp_path: Path):
    path = tmp_path / "s.toml"
    path.write_text(_FILE.format(plant='name = "mujoco"\nrobot = "turtlebot3"\nfriction = 0.8'))
    scenario = besselnav.load_scenario(path)
    assert scenario.plant == PlantSettings("mujoco", "turtlebot3", friction=0.8)
    assert scenario.to_dict()["robot"]["plant"] == {
        "name": "mujoco",
        "robot": "turtlebot3",
        "friction": 0.8,
    }


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        (
            'name = "mujoco"\nrobot = "husky"',
            "robot.plant.robot: must be one of jackal, turtlebot3",
        ),
        ('name = "gazebo"', "robot.plant.name: must be one of kinematic, mujoco"),
        ('name = "mujoco"\nfriction = -1', "robot.plant.friction"),
        ('name = "mujoco"\nwheels = 4', "wheels"),
        ('position = "odometry"', "robot.plant.position: 'odometry' reads a physics plant's"),
    ],
)
def test_scenario_file_refuses_a_bad_plant(tmp_path: Path, plant: str, message: str):
    path = tmp_path / "s.toml"
    path.write_text(_FILE.format(plant=plant))
    with pytest.raises(besselnav.ScenarioError, match=message.replace(".", r"\.")):
        besselnav.load_scenario(path)


# -- the command line -----------------------------------------------------------------------------


def test_bench_names_the_extra_when_mujoco_is_missing(monkeypatch, tmp_path: Path):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    result = run_in_process(
        "bench", "random-circles", "--cases", "1", "--plant", "mujoco", "--out", str(tmp_path / "o")
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "besselnav[physics]" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "o").exists()


def test_bench_refuses_a_robot_the_plant_cannot_move(tmp_path: Path):
    result = run_in_process(
        "bench", "random-circles", "--cases", "1", "--robot", "jackal", "--out", str(tmp_path)
    )
    assert result.returncode == 2
    assert "--robot" in result.stderr and "kinematic plant moves point" in result.stderr


def test_refit_on_the_wheel_odometry_corrects_the_skid_steers_slip():
    """The paper's example on the Jackal (a = -0.1 1/s, 0.5 m/s): the open loop, which knows
    nothing of the skid-steer's slip, ends 0.69 m from the goal; the re-fit on position fixes
    at 5 Hz from the wheel odometry (Clearpath's 1.5 track multiplier) ends 0.077 m away
    (measured: 8.9 times closer; with the true position, 0.031 m).  The tests hold the factor
    to 5 and the open loop's error above the goal tolerance, so that the comparison means
    something."""
    from besselnav.core.feedback import Feedback
    from besselnav.core.sensors import PositionSensor

    paper = besselnav.paper_scenario()
    scenario = dataclasses.replace(
        paper,
        controller=dataclasses.replace(paper.controller, a=-0.1),
        regions=(),
        limits=BodyLimits(
            max_speed=0.5, max_turn_rate=1.0, max_acceleration=1.0, max_turn_acceleration=2.0
        ),
    ).replace_settings(engine="sampled", rate=20.0, theta_stop=0.01)
    open_loop = besselnav.simulate(
        dataclasses.replace(scenario, plant=PlantSettings("mujoco", "jackal"))
    )
    refit = besselnav.simulate(
        dataclasses.replace(
            scenario,
            plant=PlantSettings("mujoco", "jackal", position="odometry"),
            feedback=Feedback("refit", 0.05),
            sensors=dataclasses.replace(scenario.sensors, position=PositionSensor(rate=5.0)),
        )
    )
    assert open_loop.final_distance > 0.5
    assert refit.refits > 0
    assert refit.final_distance * 5.0 < open_loop.final_distance


def test_bench_settings_name_the_plant_only_when_it_is_not_the_kinematic_one():
    """The kinematic runs' settings, and so the fingerprint their chunks resume by, are those
    of before the physics plant; a physics run's carry its plant and robot."""
    from besselnav.bench.runner import BenchSettings

    kinematic = BenchSettings(("random-circles",), ("bessel",))
    physics = BenchSettings(("random-circles",), ("bessel",), plant="mujoco", robot="jackal")
    assert "plant" not in kinematic.to_dict() and "robot" not in kinematic.to_dict()
    assert physics.to_dict()["plant"] == "mujoco" and physics.to_dict()["robot"] == "jackal"
    assert kinematic.fingerprint() != physics.fingerprint()
    with pytest.raises(ValueError, match="robot: the mujoco plant moves jackal or turtlebot3"):
        BenchSettings(("random-circles",), ("bessel",), plant="mujoco")


def test_the_benchmarks_odometry_on_a_physics_plant_is_its_encoders():
    """bessel-guarded reads odometry: on the physics plant it is the wheels' (integrating what
    was sent, its odometry ran ahead of a Jackal that could not keep up, and it stopped short of
    the goal believing it there: 42 of 47 cylinder-course cases ended stuck)."""
    from besselnav.bench.controllers import make_controller
    from besselnav.bench.loop import sensors_for
    from besselnav.bench.world import Limits
    from besselnav.loop import OdometryReader
    from besselnav.physics.sensors import WheelOdometry

    controller = make_controller("bessel-guarded")
    assert "odometry" in controller.sensors
    plant = MujocoPlant(MotionLimits(), "jackal")
    kinds = [type(s) for s in sensors_for(controller, Limits(), plant=plant)]
    assert WheelOdometry in kinds and OdometryReader not in kinds
    assert OdometryReader in [type(s) for s in sensors_for(controller, Limits())]
