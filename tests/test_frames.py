"""The change to the goal's frame, seen from outside: tests that a wrong rotation fails.

A rotation applied consistently everywhere (start, regions, results) keeps every position and
clearance consistent with every other, so these tests compare against what does not go through
the package's frame code: the robot's own heading, and the change of frame written out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav import (
    BesselController,
    Circle,
    Goal,
    Polygon,
    Pose,
    Scenario,
    load_scenario,
    simulate,
)
from besselnav.core.obstacles import Wall
from besselnav.scenario import SimulationSettings

GOAL = Goal(2.0, 1.0, 0.7)
START = Pose(-1.5, -3.0, 1.9)


def by_hand_to_goal(x: float, y: float, goal: Goal) -> tuple[float, float]:
    """World to goal frame: the goal's axes are (cos g, sin g) and (-sin g, cos g)."""
    dx, dy = x - goal.x, y - goal.y
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    return c * dx + s * dy, -s * dx + c * dy


def by_hand_rotated(x: float, y: float, goal: Goal) -> tuple[float, float]:
    """A direction (no translation) in the goal frame."""
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    return c * x + s * y, -s * x + c * y


def by_hand_to_world(u: np.ndarray, v: np.ndarray, goal: Goal) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    return goal.x + c * u - s * v, goal.y + s * u + c * v


def scenario(engine: str, goal: Goal = GOAL, start: Pose = START, regions=()) -> Scenario:
    settings = SimulationSettings(engine=engine, rate=2000.0) if engine == "sampled" else None
    extra = {"settings": settings} if settings else {}
    return Scenario(
        start=start,
        controller=BesselController(a=-1.0, beta=-3.0, terms=3),
        regions=tuple(regions),
        goal=goal,
        **extra,
    )


@pytest.mark.parametrize("engine", ["analytic", "ode", "sampled"])
def test_the_world_path_leaves_along_the_world_start_heading(engine) -> None:
    """The unicycle moves along its heading (eq. 2): the first step of the world path points
    along (cos theta0, sin theta0), forwards or backwards, whatever the goal's pose.  A chord of
    a path whose heading turns from theta0 to theta1 without reversing points within
    |theta1 - theta0| of theta0 (a wrong rotation sends it 1.5 rad away)."""
    run = simulate(scenario(engine))
    step = np.array([run.x[1] - run.x[0], run.y[1] - run.y[0]])
    assert np.linalg.norm(step) > 0.0
    assert np.sign(run.u1[0]) == np.sign(run.u1[1])  # no cusp in the first step
    direction = np.sign(run.u1[0]) * step / np.linalg.norm(step)
    angle = math.atan2(direction[1], direction[0]) - START.theta
    angle = (angle + math.pi) % (2 * math.pi) - math.pi
    turned = abs(run.theta[1] - run.theta[0])
    assert 0.0 < turned < 0.05
    assert abs(angle) <= turned + 1e-9
    assert run.x[0] == pytest.approx(START.x) and run.y[0] == pytest.approx(START.y)
    assert run.theta[0] == pytest.approx(START.theta)


@pytest.mark.parametrize("engine", ["analytic", "ode", "sampled"])
def test_a_goal_pose_is_the_same_run_done_by_hand_in_the_goal_frame(engine) -> None:
    """The run with a goal pose against the same run set up by hand in the goal's frame (goal at
    the origin, heading 0), its samples mapped back by hand: equal sample by sample."""
    regions_world = (
        Circle(0.4, -1.2, 0.35),
        Polygon([(2.4, -0.6), (3.2, -0.4), (3.0, 0.3)], margin=0.05),
        Wall(point=(0.0, -4.2), normal=(0.2, 1.0), margin=0.1),
    )
    goal_pose = simulate(scenario(engine, regions=regions_world))
    assert goal_pose.switches >= 1  # the regions are in the way: the test sees a switch

    def local_circle(c: Circle) -> Circle:
        return Circle(*by_hand_to_goal(c.x, c.y, GOAL), c.radius)

    local_regions = (
        local_circle(regions_world[0]),
        Polygon([by_hand_to_goal(*p, GOAL) for p in regions_world[1].vertices], margin=0.05),
        Wall(
            point=by_hand_to_goal(*regions_world[2].point, GOAL),
            normal=by_hand_rotated(*regions_world[2].normal, GOAL),
            margin=0.1,
        ),
    )
    local_start = Pose(*by_hand_to_goal(START.x, START.y, GOAL), START.theta - GOAL.theta)
    local = simulate(scenario(engine, goal=Goal(), start=local_start, regions=local_regions))

    x, y = by_hand_to_world(local.x, local.y, GOAL)
    assert len(local.t) == len(goal_pose.t)
    np.testing.assert_allclose(goal_pose.t, local.t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(goal_pose.x, x, atol=1e-9)
    np.testing.assert_allclose(goal_pose.y, y, atol=1e-9)
    np.testing.assert_allclose(goal_pose.theta, local.theta + GOAL.theta, atol=1e-12)
    np.testing.assert_allclose(goal_pose.u1, local.u1, rtol=1e-9, atol=1e-9)
    assert [e.theta for e in goal_pose.events] == pytest.approx(
        [e.theta + GOAL.theta for e in local.events], abs=1e-12
    )
    fx, fy = by_hand_to_world(np.array(local.final_x), np.array(local.final_y), GOAL)
    assert goal_pose.final_x == pytest.approx(float(fx), abs=1e-9)
    assert goal_pose.final_y == pytest.approx(float(fy), abs=1e-9)


def test_the_default_goal_is_the_documented_one(tmp_path) -> None:
    """docs/scenarios.md's [goal] defaults: the origin, heading 0, tolerance 1e-3 m; a file
    without a [goal] table gets the same goal as Goal()."""
    documented = {"x": 0.0, "y": 0.0, "theta": 0.0, "tolerance": 1e-3}
    goal = Goal()
    assert {k: getattr(goal, k) for k in documented} == documented
    path = tmp_path / "no-goal.toml"
    path.write_text("version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n")
    assert load_scenario(path).goal == goal
