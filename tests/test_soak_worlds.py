"""Worlds in which the soak of ``bessel-planned`` (``benchmarks/soak_planned.py``) found a
collision, kept as regression tests (issue #32, item 4: any failure is a defect, its world a
test).

The soak of the time-optimal timing and the tuned planner margin of 0.02 m, 24 December 2026:
5 of its first 6,371 worlds collided, all of random-circles at seed 1: cases 266, 665, 994, 1457
and 2012, 3 to 16 mm deep.  The mechanism (case 266, docs/testing.md): at a hand-over the robot took
up the segment planned ahead although that segment's own schedule could not start at the
robot's turn rate (2.1 rad/s onto a schedule clipped to 0.43 rad/s); the first command was out of
reach of the acceleration limits, the plant's scaling took the robot off the certified path, and
the re-plans after a drift beyond the margin ended in braking along an uncertified arc into a
circle.  Fixed in ``controllers/timed.py``: the take-up rate a segment's schedule ends at is
bounded by the fastest its successor's own schedule can start at (``starting_rate``).
"""

from __future__ import annotations

import pytest

from besselnav.bench import suites
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.world import Limits

#: ``(suite, seed, case)`` of every world in which the soak found a collision.
COLLIDED = [("random-circles", 1, 266), ("random-circles", 1, 665), ("random-circles", 1, 994),
            ("random-circles", 1, 1457), ("random-circles", 1, 2012)]  # fmt: skip
BUILDERS = {"random-circles": suites.random_circles, "cylinder-course": suites.cylinder_course}


@pytest.mark.parametrize(("suite", "seed", "index"), COLLIDED)
def test_bessel_planned_keeps_clear_in_the_worlds_the_soak_found_it_colliding(
    suite: str, seed: int, index: int
) -> None:
    limits = Limits()
    case = BUILDERS[suite](index, seed, limits)
    record = run_case(make_controller("bessel-planned"), case, limits)
    assert record.status != "collision" and record.min_clearance >= 0.0
