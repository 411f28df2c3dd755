"""The benchmark's sampled loop: its collision check between samples, its metrics, its limits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from besselnav import Circle
from besselnav.bench.loop import apply_limits, run_case
from besselnav.bench.sensing import Readings
from besselnav.bench.world import Case, Limits, World

EMPTY = World((), (-20.0, 20.0, -20.0, 20.0))


class Scripted:
    """A controller that commands whatever ``law(k)`` says and keeps what it was shown."""

    name = "scripted"
    map_given = False

    def __init__(self, law, sensors: tuple[str, ...] = ("pose", "surroundings", "distance")):
        self.law = law
        self.sensors = sensors
        self.ending: str | None = None
        self.commands: list[tuple[float, float]] = []
        self.seen: list[Readings] = []

    def reset(self, task) -> None:
        self.ending = None

    def compute_command(self, readings):
        self.seen.append(readings)
        command = self.law(readings.k)
        self.commands.append(command)
        return command

    def counters(self) -> dict[str, int]:
        return {}


def straight(speed: float = 2.0):
    return Scripted(lambda k: (speed, 0.0))


# -- collisions between samples -------------------------------------------------------------------

FAST = Limits(max_acceleration=1e4)  # 2 m/s from the first sample: samples every 0.1 m


def test_a_region_crossed_between_two_samples_is_a_collision() -> None:
    # Samples at x = 0.0, 0.1, 0.2, ...: the disc of radius 0.02 at x = 0.35 lies between two,
    # 0.03 m clear of both, and the path crosses it.
    world = World((Circle(0.35, 0.0, 0.02),), (-1, 5, -1, 1))
    record = run_case(straight(), Case("t", 0, world, (0.0, 0.0, 0.0), (4.0, 0.0)), FAST)
    assert record.status == "collision"
    assert record.min_clearance == pytest.approx(-0.02, abs=1e-6)
    assert np.all(world.clearance(np.stack([record.x, record.y], axis=-1)) > 0.0)
    assert record.steps == 4  # ends with the arc from x = 0.3 to x = 0.4


def test_a_near_miss_between_two_samples_is_not_a_collision() -> None:
    world = World((Circle(0.35, 0.025, 0.02),), (-1, 5, -1, 1))
    record = run_case(straight(), Case("t", 0, world, (0.0, 0.0, 0.0), (4.0, 0.0)), FAST)
    assert record.status == "success"
    assert record.min_clearance == pytest.approx(0.005, abs=2e-4)


def test_a_collision_on_a_turning_arc_between_samples() -> None:
    # Full circles of radius 1 about (0, 1); each period turns 0.15 rad (0.15 m of arc, whose
    # chord is a millimetre inside).  A disc of radius 1 cm on the circle, halfway between two
    # samples, 0.075 m of arc from either.
    limits = Limits(max_acceleration=1e4, max_turn_acceleration=1e4, max_speed=3, max_turn_rate=3)
    theta = 0.075 + 0.15 * 3  # the middle of the fourth arc
    centre = (math.sin(theta), 1.0 - math.cos(theta))
    world = World((Circle(*centre, 0.01),), (-2, 2, -1, 3))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (5.0, 5.0))
    record = run_case(Scripted(lambda k: (3.0, 3.0)), case, limits)
    assert record.status == "collision"
    assert record.steps == 4
    assert np.all(world.clearance(np.stack([record.x, record.y], axis=-1)) > 0.0)


# -- metrics --------------------------------------------------------------------------------------


def test_metrics_of_a_straight_run_against_hand_computation() -> None:
    # From rest at 4 m/s^2 and 20 Hz: v = 0.2, 0.4, 0.6, 0.8, then 1.0 m/s. After n >= 4 periods
    # x = 0.05 (0.2 + 0.4 + 0.6 + 0.8) + 0.05 (n - 4) = 0.1 + 0.05 (n - 4); the goal at 10.02 with
    # tolerance 0.25 is reached at x >= 9.77: n = 198, x = 9.8, t = 9.9 s.
    limits = Limits()
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (10.02, 0.0))
    record = run_case(straight(1.0), case, limits)
    assert record.status == "success"
    assert record.steps == 198
    assert record.time == pytest.approx(9.9)
    assert record.path_length == pytest.approx(9.8)
    assert record.final_distance == pytest.approx(0.22)
    # effort: 0.05 (0.04 + 0.16 + 0.36 + 0.64) + 0.05 * 194 * 1.0^2
    assert record.effort == pytest.approx(0.06 + 9.7)
    # |dv/dt|: the speed rises by 1.0 m/s in all, over 9.9 s
    assert record.mean_abs_dv == pytest.approx(1.0 / 9.9)
    assert record.min_clearance == math.inf
    assert record.near_share == 0.0
    assert record.x[-1] == pytest.approx(9.8)
    assert np.all(record.y == 0.0)
    assert record.compute_us_median > 0.0 and record.compute_us_p99 >= record.compute_us_median


def test_near_share_counts_the_samples_within_a_tenth_of_a_metre() -> None:
    # A straight run at 1 m/s along y = 0, past a wall 0.05 m away from x = 2 on.
    from besselnav import Polygon

    block = Polygon([(2.0, 0.05), (20.0, 0.05), (20.0, 1.0), (2.0, 1.0)])
    world = World((block,), (-1, 21, -2, 2))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (10.02, 0.0))
    record = run_case(straight(1.0), case, Limits())
    # Within 0.1 m of the block: beside it, or within sqrt(0.1^2 - 0.05^2) of its corner.
    before = np.maximum(2.0 - record.x[:-1], 0.0)
    near = np.count_nonzero(np.hypot(before, 0.05) < 0.1) / record.steps
    assert near > np.count_nonzero(record.x[:-1] >= 2.0) / record.steps
    assert record.near_share == pytest.approx(near)
    assert record.min_clearance == pytest.approx(0.05)


def test_to_dict_is_json_without_infinities() -> None:
    record = run_case(straight(1.0), Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (3.0, 0.0)), Limits())
    text = json.dumps(record.to_dict(), allow_nan=False)
    data = json.loads(text)
    assert data["min_clearance"] is None and data["status"] == "success"
    assert "x" not in data
    assert len(record.to_dict(arrays=True)["x"]) == record.steps + 1


# -- statuses -------------------------------------------------------------------------------------


def test_timeout_and_stuck() -> None:
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (10.0, 0.0))
    record = run_case(straight(0.0), case, Limits(stuck_time=3.0))
    assert record.status == "stuck" and record.time == pytest.approx(3.0)
    # Slow but steady progress is not stuck: 0.02 m/s gains 0.05 m every 2.5 s.
    record = run_case(straight(0.02), case, Limits(time_limit=20.0, stuck_time=3.0))
    assert record.status == "timeout" and record.time == pytest.approx(20.0)


def test_a_distance_only_controller_sees_its_heading_and_its_reading_only() -> None:
    world = World((Circle(0.0, 3.0, 1.0),), (-5, 5, -5, 5))
    controller = Scripted(lambda k: (1.0, 0.5), sensors=("heading", "distance"))
    run_case(controller, Case("t", 0, world, (0.0, 0.0, 0.3), (5.0, 5.0)), Limits(time_limit=1.0))
    for readings in controller.seen:
        assert readings.pose is None and readings.position is None
        assert readings.odometry is None and readings.surroundings is None
        assert readings.heading is not None and math.isfinite(readings.heading)
    assert controller.seen[0].heading == 0.3
    assert controller.seen[0].distance == pytest.approx(2.0)
    # The heading it sees is the true one (ideal sensor).  The change to (1, 0.5) is scaled as one
    # to the speed's 0.2 m/s a period (4 m/s^2 at 20 Hz), so the turn rate rises 0.1 rad/s a
    # period: 0.1, ..., 0.5 rad/s over the first five periods, 0.075 rad in all.
    assert controller.seen[5].heading == pytest.approx(0.3 + 0.05 * 1.5, abs=1e-12)


# -- limits ---------------------------------------------------------------------------------------


def test_the_limits_are_never_exceeded() -> None:
    rng = np.random.default_rng(3)
    wild = rng.normal(scale=20.0, size=(400, 2))
    controller = Scripted(lambda k: (float(wild[k, 0]), float(wild[k, 1])))
    limits = Limits(time_limit=20.0, stuck_time=100.0)
    record = run_case(controller, Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (15.0, 15.0)), limits)
    assert record.steps == 400
    tiny = 1e-12
    assert np.all(np.abs(record.v) <= limits.max_speed + tiny)
    assert np.all(np.abs(record.omega) <= limits.max_turn_rate + tiny)
    period = limits.period
    dv = np.diff(record.v, prepend=0.0)
    domega = np.diff(record.omega, prepend=0.0)
    assert np.all(np.abs(dv) <= limits.max_acceleration * period + tiny)
    assert np.all(np.abs(domega) <= limits.max_turn_acceleration * period + tiny)
    assert np.max(np.abs(dv)) == pytest.approx(limits.max_acceleration * period)


def test_the_speed_limits_keep_the_curvature() -> None:
    limits = Limits(max_acceleration=1e9, max_turn_acceleration=1e9)
    for command in [(5.0, 1.0), (-3.0, 7.5), (1.0, -9.0), (0.0, 4.0)]:
        v, omega = apply_limits(command, (0.0, 0.0), limits)
        assert v * command[1] == pytest.approx(omega * command[0])
        assert max(abs(v) / 2.0, abs(omega) / 3.0) == pytest.approx(1.0)
    # Within the limits, nothing changes.
    assert apply_limits((1.0, -2.0), (0.9, -1.9), Limits()) == (1.0, -2.0)
    # The change of both scaled together: from (0, 0) the curvature is kept too.
    v, omega = apply_limits((2.0, 1.0), (0.0, 0.0), Limits())
    assert (v, omega) == pytest.approx((0.2, 0.1))
    with pytest.raises(ValueError, match="non-finite"):
        apply_limits((math.nan, 0.0), (0.0, 0.0), Limits())


# -- what the baselines sense ---------------------------------------------------------------------


def test_surroundings_are_the_regions_within_range_with_their_gradients() -> None:
    from besselnav import Polygon, Wall
    from besselnav.bench.sensing import Surroundings

    square = Polygon([(2.0, -1.0), (4.0, -1.0), (4.0, 1.0), (2.0, 1.0)], margin=0.2)
    wall = Wall((0.0, -3.0), (0.0, 1.0), margin=0.2)
    circles = (Circle(0.0, 2.0, 0.5), Circle(9.0, 0.0, 0.5))
    world = World((*circles, square, wall), (-10, 10, -10, 10))
    seen = Surroundings.around(world, (0.0, 0.0), 5.0)
    assert len(seen) == len(world.within((0.0, 0.0), 5.0)) == 3  # not the circle 8.5 m away
    h, n = seen.barriers(np.array([0.5, 0.0]))
    # Circle at (0, 2): 2.06 - 0.5 along (0.5, -2) / 2.06; square: 1.5 - 0.2 along -x; wall: 3 - 0.2
    assert h == pytest.approx([math.hypot(0.5, 2.0) - 0.5, 1.3, 2.8])
    assert n[0] == pytest.approx(np.array([0.5, -2.0]) / math.hypot(0.5, 2.0))
    assert n[1] == pytest.approx([-1.0, 0.0], abs=1e-6)
    assert n[2] == pytest.approx([0.0, 1.0])
    points = np.array([[0.5, 0.0], [3.0, 1.5], [1.0, -2.5]])
    assert seen.clearance(points) == pytest.approx(world.clearance(points))


def test_a_dip_past_an_arc_ending_near_a_boundary_is_found() -> None:
    # Samples at x = 0.0, 0.1, 0.2, 0.3, ...: a circle of radius 1e-5 on the path, 6e-5 m before
    # the sample at x = 0.3, which it leaves 5e-5 m from its boundary (within the reporting
    # tolerance).  The arc from 0.2 to 0.3 runs through it (1e-5 m deep), and its Lipschitz
    # bound, (0.09993 + 5e-5 - 0.1) / 2 = -1e-5, is above the reporting tolerance's threshold
    # (5e-5 - 1e-4): only the entry test, bound < -depth tolerance, sends it to the search.
    world = World((Circle(0.3 - 6e-5, 0.0, 1e-5),), (-1, 5, -1, 1))
    record = run_case(straight(), Case("t", 0, world, (0.0, 0.0, 0.0), (4.0, 0.0)), FAST)
    assert record.status == "collision"
    assert record.steps == 3  # ends with the arc from x = 0.2 to x = 0.3
    assert record.min_clearance == pytest.approx(-1e-5, abs=1e-9)
    samples = world.clearance(np.stack([record.x, record.y], axis=-1))
    assert np.all(samples > 0.0) and samples[-1] == pytest.approx(5e-5, abs=1e-9)
