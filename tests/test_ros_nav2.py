"""besselnav.ros.Nav2Controller, through the methods of nav2_core::Controller: driving the exact
unicycle (besselnav.loop.KinematicPlant) to a plan's goal by compute_velocity_commands calls,
as nav2's controller server would, with the yaw given wrapped, as nav2 gives it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from besselnav._validation import ParameterError
from besselnav.core.obstacles import Circle, RegionSet
from besselnav.loop import KinematicPlant
from besselnav.ros.nav2 import ControllerException, Nav2Controller

STRAIGHT = [(x, 0.0, 0.0) for x in np.linspace(0.0, 4.0, 17)]
CORNER = [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 2.0, math.pi / 2), (4.0, 2.0, 0.0)]


def ready(parameters: dict[str, Any] | None = None, plan: Any = STRAIGHT) -> Nav2Controller:
    controller = Nav2Controller()
    controller.configure(parameters or {})
    controller.activate()
    controller.set_plan(plan)
    return controller


def drive(
    controller: Nav2Controller,
    start: tuple[float, float, float],
    steps: int,
    plant: KinematicPlant | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``steps`` cycles of the controller server: the pose (yaw wrapped) and velocity in, the
    command out and carried out by the exact unicycle over one period; poses ``(steps + 1, 3)``
    (heading continuous) and commands ``(steps, 2)``."""
    parameters = controller.parameters
    assert parameters is not None
    if plant is None:
        plant = KinematicPlant(parameters.limits)
        plant.reset(start)
    period = parameters.period
    poses, commands = [(plant.x, plant.y, plant.theta)], []
    for k in range(steps):
        yaw = math.remainder(plant.theta, 2.0 * math.pi)
        command = controller.compute_velocity_commands((plant.x, plant.y, yaw), plant.held)
        plant.move(plant.actuate(k, command, period), period)
        poses.append((plant.x, plant.y, plant.theta))
        commands.append(command)
    return np.array(poses), np.array(commands)


@pytest.mark.parametrize(
    ("plan", "start"),
    [(STRAIGHT, (0.0, 0.5, 1.0)), (STRAIGHT, (0.3, -0.4, -2.5)), (CORNER, (0.0, 0.0, 0.0))],
)
def test_it_drives_the_unicycle_to_the_plans_goal_within_its_limits(
    plan: list[tuple[float, float, float]], start: tuple[float, float, float]
) -> None:
    controller = ready(plan=plan)
    poses, commands = drive(controller, start, 1200)  # 60 s at 20 Hz
    gx, gy, gyaw = plan[-1]
    distance = np.hypot(poses[:, 0] - gx, poses[:, 1] - gy)
    # Within the goal tolerance in 20 s; then on to the goal pose, where the heading settles
    # last (theta ~ exp(a t), the position ~ theta^(3/2) faster, eq. (1)).
    assert np.argmax(distance < 0.25) < 400
    assert distance[-1] < 1e-3
    assert abs(math.remainder(poses[-1, 2] - gyaw, 2.0 * math.pi)) < 0.02
    assert np.abs(commands[-1]).max() < 1e-2
    # Every command within the parameters' limits (nav2's defaults here), checked directly.
    p = controller.parameters
    assert p is not None
    assert np.abs(commands[:, 0]).max() <= p.max_vel_x + 1e-12
    assert np.abs(commands[:, 1]).max() <= p.max_vel_theta + 1e-12
    changes = np.abs(np.diff(np.vstack([(0.0, 0.0), commands]), axis=0))
    assert changes[:, 0].max() <= p.acc_lim_x * p.period * (1 + 1e-12)
    assert changes[:, 1].max() <= p.acc_lim_theta * p.period * (1 + 1e-12)


def test_a_wrapped_yaw_is_followed_as_the_continuous_heading() -> None:
    """nav2 gives the yaw in (-pi, pi]; the controller's heading must not jump by 2 pi where the
    robot's turns past pi: its commands are those it gives for the continuous heading."""
    wrapped, continuous = ready(), ready()
    p = wrapped.parameters
    assert p is not None
    plant = KinematicPlant(p.limits)
    plant.reset((0.0, 0.5, 1.0))
    crossed = False
    for k in range(400):
        yaw = math.remainder(plant.theta, 2.0 * math.pi)
        crossed |= abs(yaw - plant.theta) > 1.0
        a = wrapped.compute_velocity_commands((plant.x, plant.y, yaw), plant.held)
        b = continuous.compute_velocity_commands((plant.x, plant.y, plant.theta), plant.held)
        assert a == pytest.approx(b, abs=1e-12), k
        plant.move(plant.actuate(k, a, p.period), p.period)
    assert crossed  # the heading went past pi


def test_it_keeps_clear_of_the_obstacles_it_is_told_of() -> None:
    """A circle off the plan, in the way of the corner the plan's lookahead cuts: driven into
    when the controller is not told of it, round it when it is."""
    circle = Circle(1.6, 0.6, 0.3)
    world = RegionSet((circle,))
    for told, entered in (({}, True), ({"obstacles": (circle,), "margin": 0.1}, False)):
        poses, _ = drive(ready(told, plan=CORNER), (0.0, 0.0, 0.0), 500)
        lowest = min(world.clearance_at(x, y) for x, y, _ in poses)
        assert (lowest < 0.0) is entered, lowest
        assert np.hypot(poses[-1, 0] - 4.0, poses[-1, 1] - 2.0) < 1e-2


def test_a_speed_limit_scales_the_command_and_keeps_its_curvature() -> None:
    free, limited = ready(), ready()
    limited.set_speed_limit(0.1, percentage=False)
    start = (0.0, 0.0, 0.3)
    # The same state at every cycle for both: what the limit changes is the command alone.
    for _ in range(5):
        a = free.compute_velocity_commands(start, (0.3, 0.1))
        b = limited.compute_velocity_commands(start, (0.3, 0.1))
    assert abs(a[0]) > 0.1  # the limit binds
    assert abs(b[0]) == pytest.approx(0.1)
    assert b[1] / b[0] == pytest.approx(a[1] / a[0], rel=1e-12)  # the same curvature
    limited.set_speed_limit(40.0, percentage=True)  # 40 % of max_vel_x = 0.5 m/s
    assert limited.speed_limit == pytest.approx(0.2)
    _, commands = drive(limited, (0.0, 0.5, 1.0), 200)
    assert np.abs(commands[:, 0]).max() <= 0.2 + 1e-12
    limited.set_speed_limit(0.0, percentage=False)  # nav2's NO_SPEED_LIMIT
    assert limited.speed_limit == math.inf
    with pytest.raises(ParameterError, match=r"^speed_limit: must be >= 0"):
        limited.set_speed_limit(-1.0, percentage=False)
    with pytest.raises(ParameterError, match="and <= 100 as a percentage"):
        limited.set_speed_limit(150.0, percentage=True)


def test_cancel_brakes_to_rest_within_the_acceleration_limit() -> None:
    controller = ready()
    p = controller.parameters
    assert p is not None
    plant = KinematicPlant(p.limits)
    plant.reset((0.0, 0.5, 1.0))
    drive(controller, (0.0, 0.5, 1.0), 60, plant)
    speed = abs(plant.held[0])
    assert speed > 0.1  # moving when cancelled
    assert controller.cancel() is False
    _, commands = drive(controller, (0.0, 0.0, 0.0), 20, plant)
    # Braking at acc_lim_x (the larger share of v or omega sets the pace): at rest within the
    # time either takes, and never faster than the limit.
    needed = max(
        speed / (p.acc_lim_x * p.period), abs(commands[0, 1]) / (p.acc_lim_theta * p.period)
    )
    assert np.all(np.abs(commands[math.ceil(needed) + 1 :]) == 0.0)
    assert controller.cancel() is True


def test_reset_and_a_new_plan_start_afresh() -> None:
    used = ready()
    drive(used, (0.0, 0.5, 1.0), 50)
    used.reset()
    fresh = ready()
    pose, velocity = (1.0, 0.2, 0.4), (0.3, 0.0)
    assert used.compute_velocity_commands(pose, velocity) == fresh.compute_velocity_commands(
        pose, velocity
    )
    # A new plan: followed to its own goal.
    used.set_plan([(1.0, 0.2, 0.0), (1.0, 2.0, math.pi / 2)])
    poses, _ = drive(used, (1.0, 0.2, 0.4), 600)
    assert np.hypot(poses[-1, 0] - 1.0, poses[-1, 1] - 2.0) < 1e-2


def test_its_lifecycle_is_nav2s() -> None:
    controller = Nav2Controller()
    with pytest.raises(ControllerException, match="not configured"):
        controller.compute_velocity_commands((0, 0, 0), (0, 0))
    with pytest.raises(ControllerException, match="not configured"):
        controller.activate()
    controller.configure({"max_vel_x": 0.4})
    with pytest.raises(ControllerException, match="not active"):
        controller.compute_velocity_commands((0, 0, 0), (0, 0))
    controller.activate()
    with pytest.raises(ControllerException, match="no plan"):
        controller.compute_velocity_commands((0, 0, 0), (0, 0))
    controller.set_plan(STRAIGHT)
    v, _ = controller.compute_velocity_commands((0, 0.5, 0), (0, 0))
    assert abs(v) <= 0.4
    controller.deactivate()
    with pytest.raises(ControllerException, match="not active"):
        controller.compute_velocity_commands((0, 0.5, 0), (0, 0))
    controller.cleanup()
    with pytest.raises(ControllerException, match="not configured"):
        controller.activate()


def test_bad_parameters_and_plans_are_named() -> None:
    controller = Nav2Controller()
    with pytest.raises(
        ParameterError, match=r"^max_vel: unknown parameter \(did you mean 'max_vel_x'"
    ):
        controller.configure({"max_vel": 1.0})
    with pytest.raises(ParameterError, match=r"^max_vel_theta: must be > 0"):
        controller.configure({"max_vel_theta": 0.0})
    with pytest.raises(ParameterError, match=r"^terms: must be an integer >= 3"):
        controller.configure({"terms": 2})
    controller.configure()
    controller.activate()
    for bad in ([], [(0.0, 0.0)], [(0.0, math.nan, 0.0)]):
        with pytest.raises(ParameterError, match=r"^path: "):
            controller.set_plan(bad)
    controller.set_plan(STRAIGHT)
    with pytest.raises(ParameterError, match=r"^pose: must be a finite number"):
        controller.compute_velocity_commands((math.inf, 0.0, 0.0), (0.0, 0.0))


def test_the_distance_reading_is_the_clearance_at_the_pose_it_is_given(monkeypatch) -> None:
    """What the wrapped controller reads as its distance (its contact fallback's input): at each
    call, the clearance of the pose nav2 gave from the obstacles it was told of, here worked
    out by hand for each shape (a disc, a square with a margin, a wall), and ``inf`` without
    obstacles."""
    from besselnav.controllers.planned import PlannedBessel
    from besselnav.core.obstacles import Polygon, Wall

    read: list[float] = []
    compute = PlannedBessel.compute_command

    def spy(self: PlannedBessel, readings: Any) -> tuple[float, float]:
        read.append(readings.distance)
        return compute(self, readings)

    monkeypatch.setattr(PlannedBessel, "compute_command", spy)

    def by_hand(x: float, y: float) -> list[float]:
        disc = math.hypot(x - 1.0, y + 0.7) - 0.3
        dx, dy = max(2.5 - x, 0.0, x - 3.0), max(0.6 - y, 0.0, y - 1.1)
        inside = -min(x - 2.5, 3.0 - x, y - 0.6, 1.1 - y)
        square = (math.hypot(dx, dy) if dx or dy else inside) - 0.05
        wall = (2.9 - y) - 0.1  # the line y = 2.9, free space below it
        return [disc, square, wall]

    obstacles = (
        Circle(1.0, -0.7, 0.3),
        Polygon([(2.5, 0.6), (3.0, 0.6), (3.0, 1.1), (2.5, 1.1)], margin=0.05),
        Wall((0.0, 2.9), (0.0, -2.0), margin=0.1),
    )
    poses, _ = drive(ready({"obstacles": obstacles}, plan=CORNER), (0.0, 0.0, 0.0), 400)
    assert len(read) == 400
    expected = np.array([by_hand(x, y) for x, y, _ in poses[:-1]])
    assert np.array(read) == pytest.approx(expected.min(axis=1), abs=1e-12)
    # Each shape was the nearest somewhere along the run: each formula was compared.
    assert set(np.argmin(expected, axis=1)) == {0, 1, 2}

    read.clear()
    drive(ready({}, plan=CORNER), (0.0, 0.0, 0.0), 5)
    assert read == [math.inf] * 5
