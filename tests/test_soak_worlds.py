"""Worlds in which the soak of ``bessel-planned`` (``benchmarks/soak_planned.py``) found a
collision, kept as regression tests (issue #32, item 4: any failure is a defect, its world a
test).

The soak of today's defaults (the time-optimal timing, the tuned planner margin of 0.02 m), 24
December 2026: 4 of its first 2,992 worlds collided, all of random-circles at seed 1: cases 266,
665, 994 and 1457, 3 to 10 mm deep.  The mechanism (case 266, docs/testing.md): at a hand-over
the robot takes up the segment planned ahead from its *predicted* hand-over pose; off that
prediction (turning at 2.1 rad/s where the new path's slope allows at most 1.65 at the speed
limit) the new schedule's command is out of reach of the acceleration limits, the plant's scaling
takes the robot off the certified path, and the re-plans that follow a drift beyond the margin
skip the take-up check, until the robot brakes along an uncertified arc into a circle.  The fixes
tried (checking the take-up against the actual state, the stopping rate at the hand-over) are
measured in docs/testing.md: none was safe without doubling the time to goal, and none is on
main.  Until one is, these fail, strictly: a fix makes them pass and must remove the mark.
"""

from __future__ import annotations

import pytest

from besselnav.bench import suites
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.world import Limits

#: ``(suite, seed, case)`` of every world in which the soak found a collision.
COLLIDED = [("random-circles", 1, 266), ("random-circles", 1, 665), ("random-circles", 1, 994),
            ("random-circles", 1, 1457)]  # fmt: skip
BUILDERS = {"random-circles": suites.random_circles, "cylinder-course": suites.cylinder_course}


@pytest.mark.xfail(
    strict=True,
    reason="open defect: a hand-over takes up the segment planned ahead from the predicted pose "
    "whatever the robot's actual turn rate (tests/test_soak_worlds.py's docstring)",
)
@pytest.mark.parametrize(("suite", "seed", "index"), COLLIDED)
def test_bessel_planned_keeps_clear_in_the_worlds_the_soak_found_it_colliding(
    suite: str, seed: int, index: int
) -> None:
    limits = Limits()
    case = BUILDERS[suite](index, seed, limits)
    record = run_case(make_controller("bessel-planned"), case, limits)
    assert record.status != "collision" and record.min_clearance >= 0.0
