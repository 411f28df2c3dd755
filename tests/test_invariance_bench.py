"""The benchmark's controllers on another writing of the same world (issue #32, item 1), taken
through ``besselnav.bench.loop.run_case(make_controller(name), case, limits)`` alone.

The world is rewritten in every way at once that leaves it the same set: its regions in reverse
order, each listed twice, and a circle nested inside each circle.  A controller that reads the
world as a set (the planner's map, the nearest reading) runs the same to the bit; one that reads
it as a list (a constraint per region) may not.

The world is also moved: turned and shifted with its start and goal, which only a rounding of
every coordinate tells apart.  The run, moved back, must be the same: its status, its steps, its
switches and its path to 1e-9 m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from besselnav.bench import suites
from besselnav.bench.controllers import CONTROLLERS, make_controller
from besselnav.bench.loop import RunRecord, run_case
from besselnav.bench.world import Case, Limits, World
from besselnav.core.obstacles import Circle

LIMITS = Limits()
#: Controllers whose runs a rewriting still changes, and why (for the lead's fix).
NOT_YET: dict[str, str] = {}


def rewritten(case: Case) -> Case:
    regions = case.world.regions
    nested = tuple(
        Circle(r.x + 0.3 * r.radius, r.y - 0.2 * r.radius, 0.4 * r.radius)
        for r in regions
        if isinstance(r, Circle)
    )
    other = (*nested, *regions[::-1], *regions)
    return dataclasses.replace(case, world=World(other, case.world.bounds, case.world.name))


def assert_same_record(a: RunRecord, b: RunRecord) -> None:
    assert a.status == b.status and a.steps == b.steps
    for name in ("x", "y", "theta", "v", "omega"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-9)
    assert abs(a.min_clearance - b.min_clearance) <= 1e-9
    assert a.switches == b.switches


def controllers_but(not_held: dict[str, str], left_out: tuple[str, ...] = ()) -> list[object]:
    """Every controller, those of ``not_held`` as strict xfails with their reason."""
    return [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=not_held[n]))
        if n in not_held
        else n
        for n in CONTROLLERS
        if n not in left_out
    ]


@pytest.mark.parametrize("name", controllers_but(NOT_YET))
def test_a_controller_runs_the_same_on_another_writing_of_its_world(name: str) -> None:
    case = suites.random_circles(1, 1, LIMITS)
    a = run_case(make_controller(name), case, LIMITS)
    b = run_case(make_controller(name), rewritten(case), LIMITS)
    assert_same_record(a, b)


def test_the_planned_controller_runs_the_same_on_another_writing_of_a_cylinder_course() -> None:
    case = suites.cylinder_course(0, 1, LIMITS)
    a = run_case(make_controller("bessel-planned"), case, LIMITS)
    b = run_case(make_controller("bessel-planned"), rewritten(case), LIMITS)
    assert a.status == "success"
    assert_same_record(a, b)


#: Controllers whose run the world moved changes beyond 1e-9 m, and why.
MOVED_NOT_HELD: dict[str, str] = {
    "bessel-planned": (
        "the time-optimal schedule starts from rest at a rate growing as sqrt(theta0 - theta): a "
        "heading one rounding off the segment's start moves the first command by 1e-7 of it, and "
        "the run by 2e-8 m (the same status, steps and segments; the exponential timing holds)"
    ),
    "bessel-guarded": (
        "the same start from rest, then its sensed map's fits: 6e-6 m (the same status and "
        "steps; the exponential timing holds)"
    ),
}
#: Not run: their noise is seeded by the start's and goal's coordinates (mppi.task_generator), so
#: the world moved draws other noise and another run, by design.
MOVED_OTHER_NOISE = ("mppi", "mppi-planned")


def moved(case: Case, angle: float = 0.73, shift: tuple[float, float] = (3.0, -2.0)) -> Case:
    c, s = math.cos(angle), math.sin(angle)

    def move(x: float, y: float) -> tuple[float, float]:
        return c * x - s * y + shift[0], s * x + c * y + shift[1]

    regions = tuple(Circle(*move(r.x, r.y), r.radius) for r in case.world.regions)
    x0, x1, y0, y1 = case.world.bounds
    corners = [move(x, y) for x in (x0, x1) for y in (y0, y1)]
    xs, ys = [p[0] for p in corners], [p[1] for p in corners]
    goal_theta = None if case.goal_theta is None else case.goal_theta + angle
    return dataclasses.replace(
        case,
        world=World(regions, (min(xs), max(xs), min(ys), max(ys)), case.world.name),
        start=(*move(case.start[0], case.start[1]), case.start[2] + angle),
        goal=move(*case.goal),
        goal_theta=goal_theta,
    )


@pytest.mark.parametrize("name", controllers_but(MOVED_NOT_HELD, MOVED_OTHER_NOISE))
def test_a_controller_runs_the_same_in_the_world_moved(name: str) -> None:
    # dwa-planned did not: turning in place at its start, every rollout ends where it stands,
    # and its scores, equal in exact arithmetic, were told apart by each frame's rounding.
    angle, (dx, dy) = 0.73, (3.0, -2.0)
    case = suites.random_circles(1, 1, LIMITS)
    a = run_case(make_controller(name), case, LIMITS)
    b = run_case(make_controller(name), moved(case, angle, (dx, dy)), LIMITS)
    assert a.status == b.status and a.steps == b.steps
    c, s = math.cos(angle), math.sin(angle)
    bx, by = np.asarray(b.x) - dx, np.asarray(b.y) - dy
    np.testing.assert_allclose(c * bx + s * by, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(-s * bx + c * by, a.y, rtol=0, atol=1e-9)
    assert a.switches == b.switches
