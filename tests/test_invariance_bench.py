"""The benchmark's controllers on another writing of the same world (issue #32, item 1), taken
through ``besselnav.bench.loop.run_case(make_controller(name), case, limits)`` alone.

The world is rewritten in every way at once that leaves it the same set: its regions in reverse
order, each listed twice, and a circle nested inside each circle.  A controller that reads the
world as a set (the planner's map, the nearest reading) runs the same to the bit; one that reads
it as a list (a constraint per region) may not.
"""

from __future__ import annotations

import dataclasses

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


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=NOT_YET[n]))
        if n in NOT_YET
        else n
        for n in CONTROLLERS
    ],
)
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
