"""The benchmark's suites: seeded, reproducible sets of cases.

* ``random-circles``: a 10 m x 10 m area of random circles (radii 0.1 to 0.35 m before inflation)
  covering 5, 10 or 20 % of it (case ``i`` takes density ``i mod 3``); start and goal drawn at
  least 6 m apart, each at least 0.1 m clear of every inflated circle, the start heading uniform;
  a world whose start and goal are not connected for the robot is drawn again.
* ``cylinder-course``: a course 4.5 m wide and 10 m long between two walls, filled on a 0.15 m grid
  with cylinders of radius 0.0375 m (7.5 cm across) at 5, 10 or 15 % of the grid's cells; a
  corridor wide enough for the robot, wandering from the bottom to the top, is kept empty, so the
  course is passable by construction (and the shortest-path search checks it).  The start is 1 m
  below the course heading into it, the goal 1 m beyond it.
* ``examples``: the repository's example scenarios (``examples/*.toml``), their start and goal.
* a path to a Gazebo SDF world, or a directory of them (:mod:`.sdf`), with the start and goal
  given on the command line.

Every case's regions are inflated by the robot's radius (:func:`.world.inflate`), and every case
carries the shortest free path's length for the path ratio (:mod:`.shortest`).  A case depends on
nothing but the seed, the suite's name and its index.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path

import numpy as np

from ..core.obstacles import Circle, Region, Wall
from .names import SUITE_NAMES
from .shortest import shortest_path
from .world import Case, Limits, World, inflate

#: Share of the ``random-circles`` area its circles cover; case ``i`` takes entry ``i mod 3``.
RANDOM_CIRCLE_DENSITIES = (0.05, 0.10, 0.20)
#: Share of the ``cylinder-course`` grid cells holding a cylinder; case ``i`` takes ``i mod 3``.
COURSE_FILLS = (0.05, 0.10, 0.15)
COURSE_WIDTH, COURSE_LENGTH, COURSE_GRID, CYLINDER_RADIUS = 4.5, 10.0, 0.15, 0.0375
#: The suites ``besselnav bench`` knows by name (others are SDF files or folders of them).
BUILT_IN = SUITE_NAMES
#: A world is drawn again at most this many times before the suite gives up (it never has).
_ATTEMPTS = 100


class SuiteError(ValueError):
    """A suite that cannot be built: one line, naming the suite."""


def case_rng(seed: int, suite: str, index: int, attempt: int = 0) -> np.random.Generator:
    """The generator of one case: seeded by the seed, the suite's name, the index, the attempt."""
    return np.random.default_rng([seed, zlib.crc32(suite.encode()), index, attempt])


def _free(world: World, point: tuple[float, float], margin: float) -> bool:
    return float(world.clearance(np.asarray(point, dtype=float))) >= margin


def random_circles(index: int, seed: int, limits: Limits) -> Case:
    """Case ``index`` of ``random-circles`` (see the module docstring)."""
    density = RANDOM_CIRCLE_DENSITIES[index % len(RANDOM_CIRCLE_DENSITIES)]
    size = 10.0
    for attempt in range(_ATTEMPTS):
        rng = case_rng(seed, "random-circles", index, attempt)
        circles: list[Region] = []
        covered = 0.0
        while covered < density * size * size:
            radius = float(rng.uniform(0.1, 0.35))
            x, y = (float(v) for v in rng.uniform(0.0, size, 2))
            circles.append(inflate(Circle(x, y, radius), limits.robot_radius))
            covered += math.pi * radius * radius
        world = World(tuple(circles), (0.0, size, 0.0, size), name=f"circles {density:.0%}")
        start = goal = (0.0, 0.0)
        for _ in range(200):
            start = (float(rng.uniform(0, size)), float(rng.uniform(0, size)))
            goal = (float(rng.uniform(0, size)), float(rng.uniform(0, size)))
            if (
                math.dist(start, goal) >= 6.0
                and _free(world, start, 0.1)
                and _free(world, goal, 0.1)
            ):
                break
        else:
            continue
        path = shortest_path(world, start, goal)
        if path.connected:
            heading = float(rng.uniform(-math.pi, math.pi))
            return Case(
                "random-circles",
                index,
                world,
                (*start, heading),
                goal,
                shortest=path.length,
                density=density,
            )
    raise SuiteError(f"random-circles: case {index}: no connected world in {_ATTEMPTS} draws")


def cylinder_course(index: int, seed: int, limits: Limits) -> Case:
    """Case ``index`` of ``cylinder-course`` (see the module docstring)."""
    fill = COURSE_FILLS[index % len(COURSE_FILLS)]
    columns = round(COURSE_WIDTH / COURSE_GRID) - 1
    rows = round(COURSE_LENGTH / COURSE_GRID) + 1
    xs = COURSE_GRID * (1 + np.arange(columns))
    ys = COURSE_GRID * np.arange(rows)
    # Half the corridor's width: the robot's radius plus a cylinder's, plus room to turn.
    half = limits.robot_radius + CYLINDER_RADIUS + 0.15
    walls: list[Region] = [
        inflate(Wall((0.0, 0.0), (1.0, 0.0)), limits.robot_radius),
        inflate(Wall((COURSE_WIDTH, 0.0), (-1.0, 0.0)), limits.robot_radius),
    ]
    for attempt in range(_ATTEMPTS):
        rng = case_rng(seed, "cylinder-course", index, attempt)
        # The corridor: a random walk of its centre line across the rows, kept inside the course.
        centre = np.empty(rows)
        centre[0] = rng.uniform(half, COURSE_WIDTH - half)
        for k in range(1, rows):
            centre[k] = np.clip(centre[k - 1] + rng.normal(0, 0.04), half, COURSE_WIDTH - half)
        filled = rng.random((rows, columns)) < fill
        filled &= np.abs(xs[None, :] - centre[:, None]) > half
        cylinders: list[Region] = [
            inflate(Circle(float(xs[c]), float(ys[r]), CYLINDER_RADIUS), limits.robot_radius)
            for r, c in zip(*np.nonzero(filled), strict=True)
        ]
        world = World(
            (*walls, *cylinders),
            (0.0, COURSE_WIDTH, -1.5, COURSE_LENGTH + 1.5),
            name=f"course {fill:.0%}",
        )
        start = (float(centre[0]), -1.0)
        goal = (float(rng.uniform(half, COURSE_WIDTH - half)), COURSE_LENGTH + 1.0)
        if not (_free(world, start, 0.05) and _free(world, goal, 0.05)):
            continue
        path = shortest_path(world, start, goal)
        if path.connected:
            return Case(
                "cylinder-course",
                index,
                world,
                (*start, math.pi / 2),
                goal,
                shortest=path.length,
                density=fill,
            )
    raise SuiteError(f"cylinder-course: case {index}: no passable course in {_ATTEMPTS} draws")


def example_case(path: Path, index: int, limits: Limits) -> Case:
    """The scenario file ``path`` as case ``index`` of ``examples`` (its start and goal pose,
    its regions inflated).

    Raises
    ------
    SuiteError
        If the start or the goal lies inside an inflated region.
    """
    from ..io.scenario_file import load_scenario

    scenario = load_scenario(path)
    start = (scenario.start.x, scenario.start.y, scenario.start.theta)
    goal, goal_theta = (scenario.goal.x, scenario.goal.y), scenario.goal.theta
    inflated = tuple(inflate(r, limits.robot_radius) for r in scenario.regions)
    world = World(inflated, _bounds_around(start, goal), name=path.stem)
    return _case_with_shortest("examples", index, world, start, goal, goal_theta)


def _bounds_around(
    start: tuple[float, ...], goal: tuple[float, ...]
) -> tuple[float, float, float, float]:
    xs, ys = (start[0], goal[0]), (start[1], goal[1])
    pad = 0.25 * max(1.0, math.dist(start[:2], goal[:2]))
    return (min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad)


def _case_with_shortest(
    suite: str,
    index: int,
    world: World,
    start: tuple[float, float, float],
    goal: tuple[float, float],
    goal_theta: float | None,
) -> Case:
    try:
        path = shortest_path(world, start[:2], goal)
    except ValueError as error:  # start or goal inside a region
        raise SuiteError(f"{suite}: {world.name or index}: {error} (after inflation)") from None
    return Case(suite, index, world, start, goal, goal_theta, shortest=path.length)
