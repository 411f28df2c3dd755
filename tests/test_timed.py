"""The time-optimal timing in the planned controllers (besselnav.controllers.timed): the held
command keeps the path and every limit, against a brute force and the closed form; and
``bessel-planned`` / ``bessel-guarded`` drive by it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav._validation import ParameterError
from besselnav.bench.controllers import make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.suites import random_circles
from besselnav.bench.world import Limits
from besselnav.controllers.planned import PlannedBessel
from besselnav.controllers.sensed import SensedBessel
from besselnav.controllers.timed import (
    HeldSchedule,
    exponential_scale,
    handover_rate,
    plan_ahead,
    rate_on_path,
    takes_up,
)
from besselnav.core.basis import get_basis
from besselnav.core.controller import BesselController
from besselnav.core.drive import DifferentialDrive, unicycle_arc
from besselnav.core.timing import TimingLimits, path_slope

BENCH = TimingLimits(2.0, 3.0, 4.0, 8.0)
DRIVE = DifferentialDrive(
    wheel_diameter=0.2, track_width=0.5, max_wheel_speed=22.0, max_wheel_acceleration=50.0
)
WHEELED = TimingLimits(2.0, 3.0, 4.0, 8.0, drive=DRIVE)
PAPER = (1.5, -5.0, 2.0)
PERIOD = 0.05


def excesses(rate: np.ndarray, slope: float, previous: tuple[float, float], limits) -> np.ndarray:
    """Each limit's relative excess of the command ``(slope r, r)`` after ``previous``, from the
    wheel speeds of the drive itself (an independent writing of the limits); shape (K, m)."""
    u1, u2 = slope * rate, rate
    rows = [
        np.abs(u1) / limits.max_speed,
        np.abs(u2) / limits.max_turn_rate,
        np.abs(u1 - previous[0]) / (limits.max_acceleration * PERIOD),
        np.abs(u2 - previous[1]) / (limits.max_turn_acceleration * PERIOD),
    ]
    if limits.drive is not None:
        drive = limits.drive
        wheels = np.stack(drive.wheel_speeds(u1, u2))
        before = np.stack(drive.wheel_speeds(np.full_like(u1, previous[0]), previous[1]))
        rows += list(np.abs(wheels) / drive.max_wheel_speed)
        rows += list(np.abs(wheels - before) / (drive.max_wheel_acceleration * PERIOD))
    return np.stack(rows, axis=-1) - 1.0


@pytest.mark.parametrize("limits", [BENCH, WHEELED], ids=["body", "wheels"])
def test_the_rate_on_the_path_is_the_nearest_that_keeps_every_limit(limits) -> None:
    """Against a brute force over a fine grid of rates towards 0: where some rate keeps every
    limit, the chosen one keeps them and is the grid's nearest to the target (to the grid's
    step); where none does, its largest excess is the grid's least."""
    rng = np.random.default_rng(7)
    grid = np.linspace(-4.0, 4.0, 160_001)
    step = grid[1] - grid[0]
    feasible_seen = infeasible_seen = 0
    for _ in range(300):
        slope = float(rng.normal(0.0, 1.5))
        theta = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 2.5))
        if rng.random() < 0.5:  # anywhere
            previous = (float(rng.uniform(-2.0, 2.0)), float(rng.uniform(-3.0, 3.0)))
        else:  # near the path: a command on it, disturbed
            r0 = float(-math.copysign(1.0, theta) * rng.uniform(0.0, 1.0))
            previous = (slope * r0 + float(rng.normal(0.0, 0.1)), r0 + float(rng.normal(0.0, 0.2)))
        # Beyond the turn-rate limit too: a target the limits cut.
        target = float(-math.copysign(1.0, theta) * rng.uniform(0.0, 4.0))
        rate = rate_on_path(slope, target, theta, previous, PERIOD, limits)
        assert rate * theta <= 0.0  # towards 0
        towards = grid[grid * theta <= 0.0]
        worst = excesses(towards, slope, previous, limits).max(axis=1)
        mine = float(excesses(np.array([rate]), slope, previous, limits).max())
        if np.any(worst <= 0.0):
            feasible_seen += 1
            assert mine <= 1e-9
            nearest = towards[worst <= 0.0][np.argmin(np.abs(towards[worst <= 0.0] - target))]
            assert abs(rate - target) <= abs(nearest - target) + step
        else:
            infeasible_seen += 1
            assert mine <= worst.min() + 1e-9
    assert feasible_seen > 60 and infeasible_seen > 60  # both branches exercised
    # The turn-rate limit cutting a target the accelerations would allow.
    assert rate_on_path(0.1, -4.0, 1.0, (-0.29, -2.9), PERIOD, limits) == -3.0


def test_the_handover_rate_is_the_fastest_a_brute_force_finds() -> None:
    """The largest |q| before a hand-over from which some rate r after it makes the commands
    (f q, q) and (f' r, r) differ by at most a_max T and alpha_max T, each rate towards its
    segment's via heading: against a grid of (q, r) pairs."""
    rng = np.random.default_rng(3)
    q = np.linspace(0.0, 3.0, 1501)[:, None]
    r = np.linspace(0.0, 3.0, 1501)[None, :]
    for _ in range(60):
        before, after = (float(rng.normal(0.0, 1.0)) for _ in range(2))
        theta_b, theta_a = (
            float(rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 2.0)) for _ in range(2)
        )
        fastest = handover_rate(before, theta_b, after, theta_a, BENCH, PERIOD)
        sign_b, sign_a = -math.copysign(1.0, theta_b), -math.copysign(1.0, theta_a)
        qs, rs = sign_b * q, sign_a * r  # rates towards 0 in each frame
        ok = (np.abs(after * rs - before * qs) <= 4.0 * PERIOD) & (np.abs(rs - qs) <= 8.0 * PERIOD)
        largest = float(np.max(np.where(ok.any(axis=1), q[:, 0], 0.0)))
        assert largest <= fastest + 1e-9, (before, after, theta_b, theta_a)  # none faster
        # ... and the rate it gives hands over: at q, each limit is an interval of r.
        at = sign_b * fastest
        lows, highs = [0.0 if sign_a > 0 else -np.inf], [np.inf if sign_a > 0 else 0.0]
        for centre, half in ((before * at / after, 4.0 * PERIOD / abs(after)), (at, 8.0 * PERIOD)):
            lows.append(centre - half)
            highs.append(centre + half)
        assert max(lows) <= min(highs) + 1e-9, (before, after, theta_b, theta_a)
    # Without acceleration limits any rate hands over, up to the turn-rate limit.
    assert handover_rate(0.3, 1.0, -2.0, -1.0, TimingLimits(2.0, 3.0), PERIOD) == 3.0


def test_the_handover_rate_keeps_to_what_the_next_schedule_can_start_at() -> None:
    """With the next segment's own schedule starting no faster than ``start_top``, the largest
    |q| from which some |r| <= start_top hands over: against the grid of (q, r) pairs.  Without
    the bound the soak's collisions came about (a take-up at 2.1 rad/s onto a schedule clipped
    to 0.43 rad/s)."""
    rng = np.random.default_rng(5)
    q = np.linspace(0.0, 3.0, 1501)[:, None]
    r = np.linspace(0.0, 3.0, 1501)[None, :]
    for _ in range(40):
        before, after = (float(rng.normal(0.0, 1.0)) for _ in range(2))
        theta_b, theta_a = (
            float(rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 2.0)) for _ in range(2)
        )
        top = float(rng.uniform(0.0, 3.0))
        fastest = handover_rate(before, theta_b, after, theta_a, BENCH, PERIOD, top)
        assert fastest <= handover_rate(before, theta_b, after, theta_a, BENCH, PERIOD) + 1e-12
        sign_b, sign_a = -math.copysign(1.0, theta_b), -math.copysign(1.0, theta_a)
        qs, rs = sign_b * q, sign_a * r
        ok = (np.abs(after * rs - before * qs) <= 4.0 * PERIOD) & (np.abs(rs - qs) <= 8.0 * PERIOD)
        ok &= r <= top
        largest = float(np.max(np.where(ok.any(axis=1), q[:, 0], 0.0)))
        assert largest <= fastest + 1e-9  # none faster
        # ... and the rate it gives hands over: at q, each limit is an interval of |r|.
        at = sign_b * fastest
        lows, highs = [0.0], [top]
        for centre, half in ((before * at / after, 4.0 * PERIOD / abs(after)), (at, 8.0 * PERIOD)):
            lows.append(sign_a * centre - half)
            highs.append(sign_a * centre + half)
        assert max(lows) <= min(highs) + 1e-9, (before, after, theta_b, theta_a, top)
    # Equal slopes (1 m/rad) and a next schedule that starts at 1 rad/s at most: the turn rate
    # may fall by alpha_max T = 0.4 and the speed by a_max T = 0.2 in the period, so 1.2 rad/s.
    assert handover_rate(1.0, 1.0, 1.0, 1.0, BENCH, PERIOD, 1.0) == pytest.approx(1.2)


def test_a_segment_turning_the_other_way_is_not_taken_up_at_speed() -> None:
    """The robot on the paper's path, turning at 2 rad/s towards its via heading, takes up the
    same path (a re-plan of it) at once, but not its mirror image, which turns the other way."""
    c = BesselController(a=-1.0, terms=3).fit(*PAPER)

    class Replanned:
        theta0, coefficients, handover, final = 1.0, c, 0.0, True

    class Mirrored:
        theta0, coefficients, handover, final = (
            -1.0,
            c * np.array([1.0, -1.0, 1.0]),
            0.0,
            True,
        )  # any path turning the other way

    basis = get_basis("bessel")
    assert takes_up(Replanned(), basis, 1.0, c, -2.0, BENCH, PERIOD)
    assert not takes_up(Mirrored(), basis, 1.0, c, -2.0, BENCH, PERIOD)
    assert takes_up(Mirrored(), basis, 1.0, c, 0.0, BENCH, PERIOD)  # at rest, any


def held_run(held: HeldSchedule, c: np.ndarray, limits: TimingLimits) -> tuple[np.ndarray, ...]:
    """The paper's example at 20 Hz on the exact arc under the held commands; commands
    ``(n, 2)`` and poses ``(n + 1, 3)``."""
    x, y, theta = PAPER
    commands, poses, previous = [], [PAPER], (0.0, 0.0)
    for _ in range(400):
        u1, u2 = held.command(theta, c, PERIOD, previous)
        commands.append((u1, u2))
        previous = (u1, u2)
        x, y, theta = (float(v) for v in unicycle_arc(x, y, theta, u1, u2, PERIOD))
        poses.append((x, y, theta))
        if theta == 0.0 and u1 == 0.0 and u2 == 0.0:
            break
    return np.array(commands), np.array(poses)


@pytest.mark.parametrize("limits", [BENCH, WHEELED], ids=["body", "wheels"])
@pytest.mark.parametrize("reserve", [0.0, 0.5])
def test_held_commands_keep_the_path_and_every_limit_and_arrive(limits, reserve) -> None:
    c = BesselController(a=-1.0, terms=3).fit(*PAPER)

    class Final:
        theta0, coefficients, handover, final = PAPER[2], c, 0.0, True

    held = HeldSchedule(Final(), limits, get_basis("bessel"), 0.0, reserve)
    commands, poses = held_run(held, c, limits)
    u1, u2 = commands.T
    previous = np.vstack([[0.0, 0.0], commands[:-1]])
    for k in range(len(commands)):
        share = excesses(np.array([u2[k]]), 0.0, tuple(previous[k]), limits)
        # The forward speed's limits, from the command itself.
        assert abs(u1[k]) <= limits.max_speed * (1 + 1e-9)
        assert abs(u1[k] - previous[k, 0]) <= limits.max_acceleration * PERIOD * (1 + 1e-9)
        assert share[0, 1] <= 1e-9 and share[0, 3] <= 1e-9  # turn rate and turn acceleration
        if limits.drive is not None:
            wheels = np.array(DRIVE.wheel_speeds(u1[k], u2[k]))
            before = np.array(DRIVE.wheel_speeds(previous[k, 0], previous[k, 1]))
            assert np.max(np.abs(wheels)) <= 22.0 * (1 + 1e-9)
            assert np.max(np.abs(wheels - before)) <= 50.0 * PERIOD * (1 + 1e-9)
    # It arrives at the goal heading, in about the schedule's time (a period of slack either way
    # for the hold, and the reserve's schedule is the slower one).
    arrival = PERIOD * int(np.argmax(np.abs(poses[:, 2]) <= 1e-12))
    assert np.abs(poses[-1, 2]) <= 1e-12
    assert abs(arrival - held.schedule.total_time) <= 2 * PERIOD
    # On the closed-form path: the positions against G(theta) C (the arcs' curvature only).
    closed = BesselController(a=-1.0, terms=3).position(poses[:, 2], c)
    assert np.max(np.hypot(*(closed - poses[:, :2]).T)) < 2e-3
    # The time-optimal arrival against the paper's timing within the same limits: 4 s, not 200.
    assert arrival < 6.0


def test_the_reserve_makes_the_schedule_slower_not_the_path_different() -> None:
    c = BesselController(a=-1.0, terms=3).fit(*PAPER)

    class Final:
        theta0, coefficients, handover, final = PAPER[2], c, 0.0, True

    full = HeldSchedule(Final(), BENCH, get_basis("bessel"), 0.0)
    half = HeldSchedule(Final(), BENCH, get_basis("bessel"), 0.0, 0.5)
    assert half.schedule.total_time > full.schedule.total_time
    assert half.schedule.limits.max_acceleration == 2.0
    assert half.limits.max_acceleration == 4.0  # the command may use the whole limit


def test_a_schedule_starts_from_a_turn_rate_towards_its_via_and_ends_at_its_end_rate() -> None:
    """A hand-over's schedule starts from the robot's turn rate if it turns towards the via
    heading (from rest if it turns away), and ends at the end rate asked for."""
    c = BesselController(a=-1.0, terms=3).fit(*PAPER)

    class Handover:
        theta0, coefficients, handover, final = PAPER[2], c, 0.5, False

    basis = get_basis("bessel")
    # At theta = 2 the speed limit allows |theta'| <= v_max / f = 0.0995 rad/s (faster is clipped).
    moving = HeldSchedule(Handover(), BENCH, basis, -0.05, end_rate=0.7)
    assert float(moving.schedule.rates[0]) == pytest.approx(-0.05, rel=1e-12)
    clipped = HeldSchedule(Handover(), BENCH, basis, -1.0)
    assert -0.1 < float(clipped.schedule.rates[0]) < -0.09
    assert abs(float(moving.schedule.rates[-1])) <= 0.7 * (1 + 1e-12)
    away = HeldSchedule(Handover(), BENCH, basis, +0.05)
    assert float(away.schedule.rates[0]) == 0.0
    assert abs(float(away.schedule.rates[-1])) > 0.7  # a free end: faster


def test_the_next_segment_is_planned_from_the_predicted_handover_pose() -> None:
    """plan_ahead plans from where the current segment's path reaches its hand-over heading:
    the next segment starts there (eq. 1 at its theta0, in its via frame), with the heading
    there, computed here from G(theta_h) C in the current segment's frame."""
    limits = Limits()
    case = random_circles(0, 1, limits)
    controller = PlannedBessel(timing="exponential")
    from besselnav.bench.loop import task_for

    controller.reset(task_for(controller, case, limits))
    segment, planner = controller.segment, controller.planner
    assert segment is not None and planner is not None and not segment.final
    basis = get_basis("bessel")
    ahead = plan_ahead(planner, segment, basis, 0.0, BENCH, PERIOD)
    assert ahead is not None
    theta_h = math.copysign(segment.handover, segment.theta0)
    qx, qy, psi = segment.via
    local = basis.position_matrix(theta_h, 4) @ segment.coefficients
    expected = (qx + math.cos(psi) * local[0] - math.sin(psi) * local[1],
                qy + math.sin(psi) * local[0] + math.cos(psi) * local[1])  # fmt: skip
    following = ahead.segment
    fx, fy, fpsi = following.via
    start = basis.position_matrix(following.theta0, 4) @ following.coefficients
    world = (fx + math.cos(fpsi) * start[0] - math.sin(fpsi) * start[1],
             fy + math.sin(fpsi) * start[0] + math.cos(fpsi) * start[1])  # fmt: skip
    assert math.dist(world, expected) < 1e-9
    assert fpsi + following.theta0 == pytest.approx(psi + theta_h, abs=1e-12)
    assert ahead.end_rate == pytest.approx(
        handover_rate(
            float(path_slope(basis, 4, segment.coefficients, theta_h)),
            theta_h,
            float(path_slope(basis, 4, following.coefficients, following.theta0)),
            following.theta0,
            BENCH,
            PERIOD,
        ),
        rel=1e-12,
    )


def test_the_exponential_scale_is_the_least_of_its_bounds() -> None:
    """The paper's timing's a for a segment: each bound made to bind alone, against its value
    computed here (max |w| on a fine grid of headings, w = (H/a) C of eq. 3)."""
    from besselnav.loop.limits import MotionLimits

    c = BesselController(a=-1.0, terms=3).fit(*PAPER)
    theta = PAPER[2] * np.exp(-np.linspace(0.0, 7.0, 20_001))
    w = np.abs(BesselController(a=-1.0, terms=3).forward_speed(theta, c))
    speed = exponential_scale(PAPER[2], c, 3, MotionLimits(max_speed=2.0), 1e9)
    assert speed == pytest.approx(-2.0 / w.max(), rel=1e-4)
    share = exponential_scale(PAPER[2], c, 3, MotionLimits(max_speed=2.0), 1e9, speed_share=0.5)
    assert share == pytest.approx(0.5 * speed, rel=1e-12)
    turn = exponential_scale(PAPER[2], c, 3, MotionLimits(max_turn_rate=3.0), 1e9)
    assert turn == pytest.approx(-3.0 / PAPER[2], rel=1e-12)
    assert exponential_scale(PAPER[2], c, 3, MotionLimits(max_turn_rate=3.0), 2.0) == -1.0
    s = np.linspace(0.0, 7.0, 20_001)
    slope = np.max(np.abs(np.gradient(w, s)))  # du1/dt = a^2 dw/ds, s = log|theta0 / theta|
    forward = exponential_scale(PAPER[2], c, 3, MotionLimits(max_acceleration=4.0), 1e9)
    # The scale's 400 headings see the slope's peak to 5 % (measured 2.5 % here).
    assert forward == pytest.approx(-math.sqrt(4.0 / slope), rel=0.05)
    turning = exponential_scale(PAPER[2], c, 3, MotionLimits(max_turn_acceleration=8.0), 1e9)
    assert turning == pytest.approx(-math.sqrt(8.0 / PAPER[2]), rel=1e-12)


def test_the_rest_to_the_via_pose_arrives_at_rest_from_the_heading_given() -> None:
    c = BesselController(a=-1.0, terms=3).fit(*PAPER)

    class Handover:
        theta0, coefficients, handover, final = PAPER[2], c, 0.5, False

    basis = get_basis("bessel")
    held = HeldSchedule(Handover(), BENCH, basis, 0.0)
    rest = held.to_via(0.4, c, -1.0)
    assert rest is not None
    assert rest.schedule.theta_start == 0.4 and rest.schedule.theta_end == 0.0
    assert float(rest.schedule.rates[0]) == pytest.approx(-1.0, rel=1e-12)
    assert float(rest.schedule.rates[-1]) == 0.0
    assert rest.to_via(0.2, c, -1.0) is None  # it already ends at rest
    assert held.to_via(-0.1, c, 0.0) is None  # past the via heading
    assert rest.past_end(0.0) and rest.past_end(-0.01) and not rest.past_end(0.01)
    assert not held.past_end(0.0)  # a hand-over's end is not the goal's


def test_an_unknown_timing_names_the_parameter() -> None:
    for kind in (PlannedBessel, SensedBessel):
        with pytest.raises(ParameterError, match=r"^timing: must be one of") as raised:
            kind(timing="fast")
        assert raised.value.parameter == "timing"


def test_bessel_planned_drives_faster_on_the_time_optimal_timing() -> None:
    """One benchmark case where the paper's timing is slow: the same success, in less time."""
    limits = Limits()
    case = random_circles(0, 1, limits)
    fast = run_case(make_controller("bessel-planned"), case, limits)
    slow = run_case(make_controller("bessel-planned-exponential"), case, limits)
    assert fast.status == slow.status == "success"
    assert fast.time < 0.85 * slow.time
    assert fast.min_clearance > 0.0
