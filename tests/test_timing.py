"""The time-optimal timing (besselnav.core.timing, issue 24) against independent references.

* The path: eq. (2) integrated by scipy's ``solve_ivp`` under the schedule's ``u1(t), u2(t)``
  lands on the closed form ``X(theta) = G(theta) C`` (eq. 1).
* The limits: every limit, the wheels' included, checked at a dense set of times from the
  commands alone (accelerations by central differences in time, wheel speeds by
  ``DifferentialDrive.wheel_speeds``), and against ``f'`` from the Bessel identity
  ``d/dtheta [theta^n J_n] = theta^n J_(n-1)`` (the module takes it from a Chebyshev series).
* Optimality: a limit binds on every interval of the table or the next; the total time against
  ``toppra`` (an independent TOPP-RA implementation) on the same knots and on a finer grid, and
  against closed forms and quadrature where the profile has one.
* The sampled loop: held commands on the exact arc (``unicycle_arc``) at 20 Hz.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.special import jv
from toppra import algorithm as toppra_algorithm
from toppra import constraint as toppra_constraint
from toppra.interpolator import AbstractGeometricPath

from besselnav._validation import ParameterError
from besselnav.core.basis import BESSEL, SMALL_ANGLE
from besselnav.core.controller import BesselController
from besselnav.core.drive import DifferentialDrive, unicycle_arc
from besselnav.core.timing import (
    Schedule,
    TimingLimits,
    exponential_gain,
    exponential_time,
    segment_schedule,
    table_rate,
    time_optimal,
)
from besselnav.core.timing._passes import passes, worst_excess
from helpers import examples

logging.getLogger("toppra").setLevel(logging.ERROR)

#: The benchmark's limits (besselnav.bench.world.Limits): 2 m/s, 3 rad/s, 4 m/s^2, 8 rad/s^2.
BENCH = TimingLimits(2.0, 3.0, 4.0, 8.0)
#: A drive whose wheel limits bind along the paper's example (a wheel reaches 20 rad/s at 2 m/s).
DRIVE = DifferentialDrive(
    wheel_diameter=0.2, track_width=0.5, max_wheel_speed=22.0, max_wheel_acceleration=50.0
)
WHEELED = TimingLimits(2.0, 3.0, 4.0, 8.0, drive=DRIVE)
PAPER = (1.5, -5.0, 2.0)  # X(0), theta(0) of the paper's example, N = 3
RATE = 20.0  # Hz, the benchmark's control rate


def paper_coefficients(terms: int = 3) -> np.ndarray:
    return BesselController(a=-1.0, terms=terms).fit(*PAPER)


@lru_cache(maxsize=1)
def planned_segments() -> tuple[Any, ...]:
    """The first segments the planner gives on three random-circles worlds (seed 1)."""
    from besselnav.bench import suites
    from besselnav.bench.world import Limits
    from besselnav.planning.planner import Planner, PlannerSettings

    out = []
    for index in (1, 2, 6):
        case = suites.random_circles(index, 1, Limits())
        planner = Planner(
            case.world.regions, case.goal, case.goal_theta, terms=4, settings=PlannerSettings()
        )
        segment = planner.plan(case.start, 0.0)
        assert segment is not None
        out.append(segment)
    return tuple(out)


def random_fit(rng: np.random.Generator, terms: int) -> tuple[np.ndarray, float]:
    """``C`` fitted to a random start pose (goal frame) and its heading."""
    while True:
        x, y = rng.uniform(-5.0, 5.0, 2)
        theta0 = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 3.0))
        if math.hypot(x, y) > 0.5:
            return BesselController(a=-1.0, terms=terms).fit(x, y, theta0), theta0


def slope_exact(c: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``f = sum (2i+1) C_i J_i theta^i`` and ``f' = sum (2i+1) C_i J_(i-1) theta^i`` (the
    identity ``d/dt [t^n J_n] = t^n J_(n-1)``), for the Bessel basis."""
    i = np.arange(1, c.size + 1)
    th = np.asarray(theta, dtype=np.float64)[..., None]
    weight = (2 * i + 1) * c * th**i
    return (weight * jv(i, th)).sum(-1), (weight * jv(i - 1, th)).sum(-1)


# -- the path -----------------------------------------------------------------------------------


def integrate_eq2(schedule: Schedule, pose: tuple[float, float, float]) -> float:
    """Largest distance (m) between eq. (2) integrated under ``u1(t), u2(t)`` and the closed form
    ``G(theta) C`` at the integrated heading, at the end of every interval of the table (each
    integrated on its own: the commands are smooth inside)."""
    shape = BesselController(a=-1.0, terms=schedule.terms)

    def rhs(t: float, y: np.ndarray) -> list[float]:
        u1, u2 = schedule.commands_at_time(t)
        return [float(u1) * math.cos(y[2]), float(u1) * math.sin(y[2]), float(u2)]

    y = np.array(pose, dtype=np.float64)
    worst = 0.0
    for start, end in zip(schedule.times[:-1], schedule.times[1:], strict=True):
        y = solve_ivp(rhs, (start, end), y, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
        closed = shape.position(y[2], schedule.coefficients)
        worst = max(worst, float(np.max(np.abs(closed - y[:2]))))
    return worst


def test_eq2_under_the_schedule_follows_the_paper_path() -> None:
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, WHEELED, intervals=150)
    assert integrate_eq2(schedule, PAPER) < 1e-9
    assert schedule.theta_end == 0.0


def test_eq2_under_the_schedule_follows_random_and_planned_paths() -> None:
    rng = np.random.default_rng(24)
    for terms in (3, 4):
        c, theta0 = random_fit(rng, terms)
        x, y = BesselController(a=-1.0, terms=terms).position(theta0, c)
        schedule = time_optimal(BESSEL, terms, c, theta0, 0.0, BENCH, intervals=120)
        assert integrate_eq2(schedule, (float(x), float(y), theta0)) < 1e-9
    segment = planned_segments()[0]
    c = segment.coefficients
    x, y = BesselController(a=-1.0, terms=4).position(segment.theta0, c)
    schedule = segment_schedule(segment, BENCH, intervals=120)
    assert schedule.theta_end == pytest.approx(math.copysign(segment.handover, segment.theta0))
    assert integrate_eq2(schedule, (float(x), float(y), segment.theta0)) < 1e-9


# -- the limits ---------------------------------------------------------------------------------


def usage_at(schedule: Schedule, t: np.ndarray, h: float) -> dict[str, np.ndarray]:
    """Share of each limit used at times ``t`` (inside ``[h, T - h]``), from the commands alone:
    accelerations by central differences over ``2 h`` s (a difference quotient never exceeds the
    largest derivative between its points), wheel speeds by the drive's own conversion."""
    limits = schedule.limits
    u1, u2 = schedule.commands_at_time(t)
    after, before = schedule.commands_at_time(t + h), schedule.commands_at_time(t - h)
    out = {
        "speed": np.abs(u1) / limits.max_speed,
        "turn rate": np.abs(u2) / limits.max_turn_rate,
        "acceleration": np.abs(after[0] - before[0]) / (2 * h) / limits.max_acceleration,
        "turn acceleration": np.abs(after[1] - before[1]) / (2 * h) / limits.max_turn_acceleration,
    }
    drive = limits.drive
    if isinstance(drive, DifferentialDrive):
        wheels = np.abs(np.stack(drive.wheel_speeds(u1, u2)))
        out["wheel speed"] = wheels.max(axis=0) / drive.max_wheel_speed
        change = np.stack(drive.wheel_speeds(*after)) - np.stack(drive.wheel_speeds(*before))
        out["wheel acceleration"] = (
            np.abs(change).max(axis=0) / (2 * h) / drive.max_wheel_acceleration
        )
    return out


def dense_usage_exact(schedule: Schedule, per: int = 12) -> dict[str, float]:
    """The largest share of each limit at ``per + 1`` points of every interval, from the table's
    stated interpolation (``theta'^2`` linear in ``theta``, so ``theta''`` constant) with the
    exact ``f`` and ``f'`` of the Bessel identity."""
    theta, x = schedule.thetas, schedule.rates**2
    steps = np.abs(np.diff(theta))
    sign = math.copysign(1.0, schedule.theta_start)
    index = np.repeat(np.arange(steps.size), per + 1)
    share = np.tile(np.linspace(0.0, 1.0, per + 1), steps.size)
    xs = x[index] + (x[index + 1] - x[index]) * share
    dq = (x[index + 1] - x[index]) / (2 * steps[index])  # d|theta'|/dt
    f, fp = slope_exact(schedule.coefficients, theta[index] - sign * share * steps[index])
    q = np.sqrt(xs)
    limits = schedule.limits
    return {
        "speed": float(np.max(np.abs(f) * q)) / limits.max_speed,
        "turn rate": float(np.max(q)) / limits.max_turn_rate,
        "acceleration": float(np.max(np.abs(fp * xs - sign * f * dq))) / limits.max_acceleration,
        "turn acceleration": float(np.max(np.abs(dq))) / limits.max_turn_acceleration,
    }


@pytest.mark.parametrize("limits", [BENCH, WHEELED], ids=["bench", "wheels"])
def test_no_limit_is_exceeded_at_a_dense_set_of_times(limits: TimingLimits) -> None:
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, limits)
    # From the commands: not within 10 ms of the ends, where the heading's rounding (1e-16 of
    # theta) is a large share of the few microradians turned and spoils a difference quotient;
    # the stated interpolation is checked there, below.
    h = 1e-4
    t = np.linspace(0.01, schedule.total_time - 0.01, 40_001)
    for name, share in usage_at(schedule, t, h).items():
        assert share.max() <= 1.0 + 1e-9, name
    for name, share_max in dense_usage_exact(schedule).items():
        assert share_max <= 1.0 + 1e-12, name


def test_no_limit_is_exceeded_on_planned_and_random_segments() -> None:
    rng = np.random.default_rng(5)
    schedules = [segment_schedule(segment, BENCH) for segment in planned_segments()]
    schedules += [
        time_optimal(BESSEL, terms, *random_fit(rng, terms), 0.0, BENCH) for terms in (3, 4, 5)
    ]
    for schedule in schedules:
        for name, share_max in dense_usage_exact(schedule).items():
            assert share_max <= 1.0 + 1e-12, name


def test_a_limit_binds_on_every_interval_or_the_next() -> None:
    """Time-optimality, seen from the commands: on each interval of the table (or, where the
    backward pass's bound holds it, on the next) some limit is used to its margin."""
    for limits in (BENCH, WHEELED):
        schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, limits)
        starts, ends = schedule.times[:-1], schedule.times[1:]
        inset = 1e-4 * (ends - starts)
        best = np.zeros(starts.size)
        for t in (starts + inset, ends - inset):
            shares = usage_at(schedule, t, 0.25 * inset)
            best = np.maximum(best, np.max(np.stack(list(shares.values())), axis=0))
        bound = 1.0 - schedule.margin - 1e-5
        assert np.all(np.maximum(best, np.append(best[1:], 0.0)) >= bound)
        assert best[-1] >= bound  # the last interval brakes to rest at the turn acceleration


def test_a_cusp_is_crossed_at_a_non_zero_rate_with_the_forward_speed_reversing() -> None:
    """The paper's path has a cusp (w changes sign) near theta = 1.185 rad: u1 passes through 0
    there while theta' does not; only the acceleration bounds it, |f'| theta'^2 <= a_max."""
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, BENCH)
    theta = np.linspace(1.5, 0.8, 7001)
    u1 = schedule.commands(theta)[0]
    flips = np.flatnonzero(np.diff(np.sign(u1)) != 0)
    assert flips.size == 1
    cusp = float(theta[flips[0]])
    rate = abs(float(schedule.rate_at(cusp)))
    assert rate > 0.5
    assert rate**2 * abs(float(slope_exact(c, np.array(cusp))[1])) <= BENCH.max_acceleration * (
        1 + 1e-3
    )


# -- optimality ---------------------------------------------------------------------------------


class HeadingPath(AbstractGeometricPath):  # type: ignore[misc]
    """The segment as toppra's geometric path over ``p = |theta_start| - |theta|``: joints
    ``S`` (the distance along the path, ``dS/dp = -sign f``, ``d2S/dp2 = f'``), the heading,
    and with a drive the two wheel angles ``(S -+ b theta / 2) / r``.  Position values are not
    needed by toppra's velocity and acceleration constraints (``S`` is left at 0)."""

    def __init__(self, c: np.ndarray, start: float, end: float, drive: Any = None) -> None:
        self.c, self.start, self.drive = c, start, drive
        self.sign = math.copysign(1.0, start)
        self.span = abs(start) - abs(end)

    @property
    def dof(self) -> int:
        return 2 if self.drive is None else 4

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.span])

    def __call__(self, p: Any, order: int = 0) -> np.ndarray:
        p = np.atleast_1d(np.asarray(p, dtype=np.float64))
        theta = self.sign * (abs(self.start) - p)
        f, fp = slope_exact(self.c, theta)
        if order == 0:
            distance, heading = np.zeros_like(p), theta
        elif order == 1:
            distance, heading = -self.sign * f, np.full_like(p, -self.sign)
        else:
            distance, heading = fp, np.zeros_like(p)
        columns = [distance, heading]
        if self.drive is not None:
            r, b = self.drive.wheel_radius, self.drive.track_width
            columns += [(distance - 0.5 * b * heading) / r, (distance + 0.5 * b * heading) / r]
        return np.stack(columns, axis=-1)


def toppra_time(
    c: np.ndarray,
    start: float,
    end: float,
    limits: TimingLimits,
    grid: np.ndarray,
    end_rate: float = 0.0,
) -> float:
    """toppra's (seidel solver) total time from rest to ``end_rate`` on ``grid`` (in ``p``),
    with its stage-wise profile timed at constant acceleration per interval, as its
    ``ParametrizeConstAccel`` does."""
    drive = limits.drive
    speed = [limits.max_speed, limits.max_turn_rate]
    accel = [limits.max_acceleration, limits.max_turn_acceleration]
    if isinstance(drive, DifferentialDrive):
        speed += [drive.max_wheel_speed] * 2
        accel += [drive.max_wheel_acceleration] * 2
    constraints = [
        toppra_constraint.JointVelocityConstraint(np.array(speed)),
        toppra_constraint.JointAccelerationConstraint(np.array(accel)),
    ]
    path = HeadingPath(c, start, end, drive)
    instance = toppra_algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
    _, rate, _ = instance.compute_parameterization(0.0, end_rate)
    assert rate is not None
    return float(np.sum(2.0 * np.diff(grid) / (rate[:-1] + rate[1:])))


def assert_close_to_toppra(schedule: Schedule, same: float) -> None:
    """On the same knots toppra solves the same discrete problem without a margin: the schedule
    is slower by at most its margin's effect.  toppra can be slower: where its seidel step
    fails numerically it lowers ``x`` by 0.1 % and goes on (its documented fallback), which it
    did on ill-conditioned segments (``C`` of order 1e3 to 1e11) by up to 3.4e-4 of the time;
    the schedule keeps the limits there all the same (the dense checks above)."""
    assert same * (1 - 5e-4) <= schedule.total_time <= same * (1 + 2.5 * schedule.margin)


def grid_of(schedule: Schedule) -> np.ndarray:
    return np.asarray(abs(schedule.theta_start) - np.abs(schedule.thetas))


@pytest.mark.parametrize("limits", [BENCH, WHEELED], ids=["bench", "wheels"])
def test_total_time_against_toppra_on_the_paper_example(limits: TimingLimits) -> None:
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, limits)
    same = toppra_time(c, PAPER[2], 0.0, limits, grid_of(schedule))
    assert_close_to_toppra(schedule, same)
    fine = toppra_time(c, PAPER[2], 0.0, limits, np.linspace(0.0, PAPER[2], 8001))
    assert schedule.total_time == pytest.approx(fine, rel=1e-3)


def test_total_time_against_toppra_on_planned_segments() -> None:
    for segment in planned_segments():
        schedule = segment_schedule(segment, BENCH)
        c, start, end = segment.coefficients, schedule.theta_start, schedule.theta_end
        # The free end: toppra pinned to the schedule's end rate (the largest the path allows).
        end_rate = abs(float(schedule.rates[-1]))
        same = toppra_time(c, start, end, BENCH, grid_of(schedule), end_rate)
        assert_close_to_toppra(schedule, same)
        fine = toppra_time(c, start, end, BENCH, np.linspace(0.0, abs(start - end), 8001), end_rate)
        assert schedule.total_time == pytest.approx(fine, rel=1e-3)


@settings(max_examples=examples(6), deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    terms=st.integers(3, 5),
    wheels=st.booleans(),
)
def test_total_time_against_toppra_on_random_segments(seed: int, terms: int, wheels: bool) -> None:
    c, theta0 = random_fit(np.random.default_rng(seed), terms)
    limits = WHEELED if wheels else BENCH
    schedule = time_optimal(BESSEL, terms, c, theta0, 0.0, limits, intervals=1000)
    for name, share_max in dense_usage_exact(schedule, per=4).items():
        assert share_max <= 1.0 + 1e-12, name
    same = toppra_time(c, theta0, 0.0, limits, grid_of(schedule))
    assert_close_to_toppra(schedule, same)
    fine = toppra_time(c, theta0, 0.0, limits, np.linspace(0.0, abs(theta0), 4001))
    assert schedule.total_time == pytest.approx(fine, rel=1e-3)


def test_speed_and_turn_limits_alone_give_the_quadrature_of_their_bound() -> None:
    """Without acceleration limits the profile is the speed limits' bound itself, so the time is
    ``int dtheta / min(omega_max, v_max / |f|)`` (scipy's quad; arriving at rest costs nothing
    without a turn acceleration limit)."""
    c = paper_coefficients()
    limits = TimingLimits(max_speed=2.0, max_turn_rate=3.0)
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, limits, end_rate=None)

    def pace(theta: float) -> float:
        return 1.0 / min(3.0, 2.0 / max(abs(float(slope_exact(c, np.array(theta))[0])), 1e-300))

    exact, _ = quad(pace, 0.0, PAPER[2], limit=400, epsabs=0.0, epsrel=1e-11)
    assert schedule.total_time == pytest.approx(exact / (1 - schedule.margin), rel=2e-6)


# -- finite-time arrival ------------------------------------------------------------------------


def turn_arrival(run: float, rate: float, omega: float, alpha: float) -> float:
    """The least time (s) to turn ``run`` rad and stop, from ``rate`` rad/s, with
    ``|theta'| <= omega`` and ``|theta''| <= alpha`` (bang-bang, hand-derived)."""
    peak = math.sqrt(alpha * run + 0.5 * rate**2)
    if peak <= omega:
        return (2 * peak - rate) / alpha
    cruise = run - (omega**2 - rate**2) / (2 * alpha) - omega**2 / (2 * alpha)
    return (2 * omega - rate) / alpha + cruise / omega


def test_turn_limits_alone_give_the_bang_bang_time() -> None:
    limits = TimingLimits(max_turn_rate=3.0, max_turn_acceleration=8.0)
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, limits)
    scale = 1 - schedule.margin
    assert turn_arrival(PAPER[2], 0.0, 3.0, 8.0) == pytest.approx(2.0 / 3.0 + 3.0 / 8.0)
    exact = turn_arrival(PAPER[2], 0.0, 3.0 * scale, 8.0 * scale)
    # The profile is exact at the knots; its two corners fall inside intervals, whose chord
    # lies below them: a loss of the order of the spacing squared.
    assert exact <= schedule.total_time <= exact * (1 + 1e-6)


def test_the_goal_is_reached_in_finite_time_under_the_turn_limits() -> None:
    """Near the goal f = w / theta vanishes, so the turn limits alone bind: the time from a
    heading to the goal is the bang-bang time from the schedule's rate there; with no turn
    acceleration limit, ``|theta| / omega_max``."""
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, BENCH)
    scale = 1 - schedule.margin
    for theta in (0.05, 0.1, 0.2):
        left = schedule.total_time - float(schedule.time_at(theta))
        rate = abs(float(schedule.rate_at(theta)))
        assert left == pytest.approx(turn_arrival(theta, rate, 3.0 * scale, 8.0 * scale), rel=1e-5)
    # Cruising at omega_max, the forward acceleration f' theta'^2 ~ 4 theta 9 (f ~ 1.5 C1 theta^2)
    # allows it below theta = 0.11 rad.
    free = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, TimingLimits(2.0, 3.0, 4.0), end_rate=None)
    for theta in (0.02, 0.05, 0.08):
        left = free.total_time - float(free.time_at(theta))
        assert left == pytest.approx(theta / (3.0 * (1 - free.margin)), rel=1e-9)


FAST = 1e3  # a limit that does not bind


@pytest.mark.parametrize("start", [2.0, -2.0])
@pytest.mark.parametrize(
    ("limits", "binding"),
    [
        (BENCH, (0, 0)),
        (WHEELED, (0, 0)),
        (TimingLimits(FAST, 0.01), (1, 1)),
        (TimingLimits(FAST, FAST, 1e-3), (2, 2)),
        (TimingLimits(FAST, FAST, FAST, 1e-4), (3, 3)),
        (TimingLimits(FAST, FAST, drive=DifferentialDrive(0.2, 0.5, max_wheel_speed=0.05)), (4, 6)),
        (
            TimingLimits(
                FAST, FAST, drive=DifferentialDrive(0.2, 0.5, max_wheel_acceleration=1e-3)
            ),
            (5, 7),
        ),
    ],
    ids=["bench", "wheels", "turn", "acceleration", "turn-acceleration", "wheel", "wheel-acc"],
)
def test_the_exponential_gain_is_the_least_of_its_bounds(
    limits: TimingLimits, binding: tuple[int, int], start: float
) -> None:
    """``|a|`` is the least of the speed, turn, acceleration and wheel bounds of eq. (3) with
    theta = theta0 exp(a t) (du1/dt = a^2 dw/ds, du2/dt = a^2 theta, s = log|theta|), each
    computed here from the exact w and dw/ds on a finer grid; each bound binds in one case."""
    c = BesselController(a=-1.0, terms=3).fit(PAPER[0], PAPER[1] * math.copysign(1.0, start), start)
    theta = np.linspace(start, 0.0, 40_001)
    f, fp = slope_exact(c, theta)
    w, dw = theta * f, theta * f + theta**2 * fp
    bounds = [
        limits.max_speed / np.abs(w).max(),
        limits.max_turn_rate / abs(start),
        math.sqrt(limits.max_acceleration / np.abs(dw).max()),
        math.sqrt(limits.max_turn_acceleration / abs(start)),
    ]
    drive = limits.drive
    if isinstance(drive, DifferentialDrive):
        r, b = drive.wheel_radius, drive.track_width
        for side in (-1.0, 1.0):
            bounds.append(r * drive.max_wheel_speed / np.abs(w + side * b / 2 * theta).max())
            wheel = np.abs(dw + side * b / 2 * theta).max()
            bounds.append(math.sqrt(r * drive.max_wheel_acceleration / wheel))
    a = exponential_gain(BESSEL, 3, c, start, 0.0, limits)
    assert a == pytest.approx(-min(bounds), rel=1e-6)
    assert int(np.argmin(bounds)) == binding[0 if start > 0 else 1]  # the one meant to bind


def test_the_exponential_timing_respects_the_limits_and_never_arrives() -> None:
    c = paper_coefficients()
    a = exponential_gain(BESSEL, 3, c, PAPER[2], 0.0, BENCH)
    assert a < 0
    theta = np.linspace(PAPER[2], 1e-6, 200_001)
    f, fp = slope_exact(c, theta)
    w, dw = theta * f, theta * f + theta**2 * fp  # dw/ds, s = log|theta|
    shares = [
        np.abs(a * w).max() / 2.0,
        abs(a) * PAPER[2] / 3.0,
        np.abs(a**2 * dw).max() / 4.0,
        a**2 * PAPER[2] / 8.0,
    ]
    assert max(shares) == pytest.approx(1.0, abs=1e-6)
    assert exponential_time(a, PAPER[2], 0.0) == math.inf
    optimal = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, BENCH)
    assert optimal.total_time < exponential_time(a, PAPER[2], 1e-4) / 10


# -- the heading, the time and the table --------------------------------------------------------


def test_time_and_heading_are_monotone_inverses_and_the_table_matches() -> None:
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, WHEELED)
    theta = np.linspace(PAPER[2], 0.0, 10_001)
    t = schedule.time_at(theta)
    assert t[0] == 0.0 and t[-1] == pytest.approx(schedule.total_time, rel=1e-15)
    assert np.all(np.diff(t) > 0)
    assert np.allclose(schedule.theta_at(t), theta, rtol=0, atol=1e-12)
    times = np.linspace(0.0, schedule.total_time, 10_001)
    assert np.all(np.diff(schedule.theta_at(times)) < 0)
    assert schedule.rate_at(theta[0]) == 0.0 and schedule.rate_at(0.0) == 0.0  # rest to rest
    assert np.all(schedule.rate_at(theta[1:-1]) < 0)  # towards 0 from a positive heading
    table = schedule.table()
    assert table.size == schedule.knot_count + 2 and table.nbytes == 8 * table.size
    assert np.allclose(table_rate(table, theta), np.abs(schedule.rate_at(theta)), atol=1e-12)
    single = table_rate(table.astype(np.float32).astype(np.float64), theta)
    assert np.allclose(single, np.abs(schedule.rate_at(theta)), rtol=1e-6, atol=1e-6)


def test_the_mirror_segment_is_the_same_timing() -> None:
    """A negative heading with the mirrored path (y -> -y) has the same rates, times and
    mirrored commands: the sign conventions are consistent."""
    c = paper_coefficients()
    mirror = BesselController(a=-1.0, terms=3).fit(PAPER[0], -PAPER[1], -PAPER[2])
    plus = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, WHEELED)
    minus = time_optimal(BESSEL, 3, mirror, -PAPER[2], 0.0, WHEELED)
    assert np.allclose(minus.times, plus.times, rtol=1e-12)
    assert np.allclose(minus.rates, -plus.rates, rtol=1e-12)
    u1, u2 = minus.commands(-plus.thetas)
    v1, v2 = plus.commands(plus.thetas)
    assert np.allclose(u1, v1, atol=1e-12) and np.allclose(u2, -v2, atol=1e-12)


# -- the sampled loop ---------------------------------------------------------------------------


def run_held(
    schedule: Schedule, pose: tuple[float, float, float], held: str, start: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The robot at 20 Hz under zero-order hold on the exact arc, from ``pose`` at the schedule's
    time ``start``: commands ``(n, 2)`` and poses ``(n + 1, 3)``; ``held`` is ``"mean"``
    (:meth:`Schedule.sample_command`) or ``"point"`` (the schedule's command at the measured
    heading)."""
    period = 1.0 / RATE
    x, y, theta = pose
    commands, poses = [], [pose]
    for _ in range(int((schedule.total_time - start) * RATE) + 3):
        if held == "mean":
            u1, u2 = schedule.sample_command(theta, period)
        else:
            v, omega = schedule.commands(theta)
            u1, u2 = float(v), float(omega)
        commands.append((u1, u2))
        x, y, theta = (float(v) for v in unicycle_arc(x, y, theta, u1, u2, period))
        poses.append((x, y, theta))
    return np.array(commands), np.array(poses)


def test_held_mean_commands_keep_every_limit_at_20_hz() -> None:
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, WHEELED)
    commands, poses = run_held(schedule, PAPER, "mean")
    period = 1.0 / RATE
    u1, u2 = commands.T
    assert np.max(np.abs(u1)) <= 2.0 * (1 + 1e-9)
    assert np.max(np.abs(u2)) <= 3.0 * (1 + 1e-9)
    assert np.max(np.abs(np.diff(u1))) <= 4.0 * period * (1 + 1e-9)
    assert np.max(np.abs(np.diff(u2))) <= 8.0 * period * (1 + 1e-9)
    wheels = np.stack(DRIVE.wheel_speeds(u1, u2))
    assert np.max(np.abs(wheels)) <= 22.0 * (1 + 1e-9)
    assert np.max(np.abs(np.diff(wheels, axis=1))) <= 50.0 * period * (1 + 1e-9)
    # The heading is on schedule at every sample, arrives at the goal heading and stays there.
    k = np.arange(poses.shape[0])
    assert np.allclose(poses[:, 2], schedule.theta_at(k * period), rtol=0, atol=1e-12)
    assert np.all(np.abs(poses[-3:, 2]) <= 1e-12) and np.all(np.abs(commands[-2:]) <= 1e-9)
    assert np.all(np.diff(poses[:, 2]) <= 0)
    # The arcs leave the closed-form path by what one period's curvature allows.
    closed = BesselController(a=-1.0, terms=3).position(poses[:, 2], c)
    assert np.max(np.hypot(*(closed - poses[:, :2]).T)) < 0.05


def test_held_point_commands_break_the_turn_acceleration_when_braking() -> None:
    """The command at the measured heading, held for a period, lags the schedule: braking to the
    goal it changes u2 by up to twice alpha_max T in one period (docs/timing.md)."""
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, BENCH)
    # From rest the command at the measured heading is rest: it never starts.
    commands, _ = run_held(schedule, PAPER, "point")
    assert np.all(commands == 0.0)
    # Under way (from the schedule's pose at 1 s), it lags, and brakes too hard at the end.
    theta = float(schedule.theta_at(1.0))
    x, y = BesselController(a=-1.0, terms=3).position(theta, c)
    commands, poses = run_held(schedule, (float(x), float(y), theta), "point", start=1.0)
    largest = np.max(np.abs(np.diff(commands[:, 1]))) * RATE
    assert 1.5 * 8.0 < largest <= 2.0 * 8.0 * (1 + 1e-9)
    assert poses[-1, 2] < 0.0  # and overshoots the goal heading


def test_a_disturbed_heading_is_limited_by_the_previous_command() -> None:
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, WHEELED)
    period = 1.0 / RATE
    previous = schedule.sample_command(1.9, period)
    jumped = schedule.sample_command(1.2, period)  # the heading jumped ahead (a disturbance)
    limited = schedule.sample_command(1.2, period, previous)
    change = np.subtract(limited, previous)
    assert abs(change[0]) <= 4.0 * period * (1 + 1e-12)
    assert abs(change[1]) <= 8.0 * period * (1 + 1e-12)
    wheels = np.subtract(DRIVE.wheel_speeds(*limited), DRIVE.wheel_speeds(*previous))
    assert np.max(np.abs(wheels)) <= 50.0 * period * (1 + 1e-12)
    ratio = np.subtract(jumped, previous)
    assert change[0] * ratio[1] == pytest.approx(change[1] * ratio[0])  # one factor for both


# -- the kernel ---------------------------------------------------------------------------------


def test_compiled_passes_match_their_python() -> None:
    rng = np.random.default_rng(0)
    knots, m = 40, 3
    steps = rng.uniform(0.01, 0.05, knots)
    a, b = rng.normal(size=(knots + 1, m)), rng.normal(size=(knots + 1, m))
    c, x_max = rng.uniform(1.0, 3.0, m), rng.uniform(1.0, 9.0, knots + 1)
    for end in (0.0, math.inf):
        compiled = passes(steps, a, b, c, x_max, 0.0, end, 1e-12)
        plain = passes.py_func(steps, a, b, c, x_max, 0.0, end, 1e-12)
        for left, right in zip(compiled, plain, strict=True):
            assert np.array_equal(left, right)
        k, bound = np.abs(rng.normal(size=(2 * knots + 1, 2))), np.array([2.0, 3.0])
        aa, bb = rng.normal(size=(2 * knots + 1, m)), rng.normal(size=(2 * knots + 1, m))
        x, inner = compiled[0], rng.uniform(0.3, 0.7, knots)
        assert worst_excess(x, steps, inner, k, bound, aa, bb, c) == worst_excess.py_func(
            x, steps, inner, k, bound, aa, bb, c
        )


def test_other_bases_time_the_motion_their_velocity_row_drives() -> None:
    """The small-angle basis (Corollary 2) does not model its motion, but eq. (2) under its
    commands still moves along dX/dtheta = f [cos, sin]: the limits hold for it as well."""
    c = BesselController(a=-1.0, terms=3, basis="small-angle").fit(*PAPER)
    schedule = time_optimal(SMALL_ANGLE, 3, c, PAPER[2], 0.0, BENCH)
    t = np.linspace(0.01, schedule.total_time - 0.01, 20_001)
    for name, share in usage_at(schedule, t, 1e-4).items():
        assert share.max() <= 1.0 + 1e-9, name


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"max_speed": 0.0}, "max_speed"),
        ({"max_turn_rate": -1.0}, "max_turn_rate"),
        ({"max_acceleration": 0.0}, "max_acceleration"),
        ({"max_turn_acceleration": float("nan")}, "max_turn_acceleration"),
        ({"max_speed": "fast"}, "max_speed"),
        ({}, "max_speed"),  # no speed or turn-rate limit at all
        ({"max_acceleration": 4.0, "max_turn_acceleration": 8.0}, "max_speed"),
        ({"max_speed": math.inf, "max_turn_rate": None}, "max_speed"),
    ],
)
def test_bad_limits_name_the_parameter(kwargs: dict[str, Any], parameter: str) -> None:
    with pytest.raises(ParameterError, match=f"^{parameter}: ") as raised:
        TimingLimits(**kwargs)
    assert raised.value.parameter == parameter


@dataclass(frozen=True)
class LooseDrive:
    """A drive by duck typing only (TimingLimits reads four attributes)."""

    wheel_radius: Any = 0.1
    track_width: Any = 0.5
    max_wheel_speed: Any = 20.0
    max_wheel_acceleration: Any = math.inf


@pytest.mark.parametrize(
    ("drive", "parameter"),
    [
        (LooseDrive(wheel_radius=0.0), "drive.wheel_radius"),
        (LooseDrive(wheel_radius="big"), "drive.wheel_radius"),
        (LooseDrive(track_width=math.inf), "drive.track_width"),
        (LooseDrive(max_wheel_speed=-1.0), "drive.max_wheel_speed"),
        (LooseDrive(max_wheel_acceleration=0.0), "drive.max_wheel_acceleration"),
    ],
)
def test_a_bad_drive_names_its_attribute(drive: LooseDrive, parameter: str) -> None:
    with pytest.raises(ParameterError, match=f"^{parameter}: ") as raised:
        TimingLimits(max_speed=2.0, drive=drive)
    assert raised.value.parameter == parameter


def test_small_limits_and_a_duck_typed_drive_are_accepted() -> None:
    limits = TimingLimits(0.5, 0.3, 0.2, 0.1, drive=LooseDrive())
    assert (limits.max_speed, limits.max_turn_acceleration) == (0.5, 0.1)
    assert limits.wheel_limits() == (0.1, 0.5, 20.0, math.inf)
    assert TimingLimits(max_speed=None, max_turn_rate=3.0).max_speed == math.inf


def test_a_drive_alone_bounds_the_turn_rate() -> None:
    limits = TimingLimits(drive=DRIVE)
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, limits)
    assert math.isfinite(schedule.total_time)


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        ({"theta_start": 0.0}, "theta_start"),
        ({"theta_end": -0.5}, "theta_end"),
        ({"theta_end": 2.5}, "theta_end"),
        ({"start_rate": 0.05}, "start_rate"),  # away from 0 (slower than the limits allow)
        ({"start_rate": -50.0}, "start_rate"),  # too fast for the limits
        ({"end_rate": -1.0}, "end_rate"),
        ({"intervals": 15}, "intervals"),
        ({"terms": 0, "coefficients": []}, "terms"),
        ({"theta_end": 2.0}, "theta_end"),
        ({"basis": 3}, "basis"),
        ({"coefficients": [1.0, 2.0]}, "coefficients"),
        ({"coefficients": [1.0, math.nan, 2.0]}, "coefficients"),
        ({"basis": "bessell"}, "basis"),
        ({"limits": (2.0, 3.0)}, "limits"),
        ({"limits": TimingLimits(max_speed=2.0), "end_rate": None}, "max_turn_rate"),
    ],
)
def test_bad_segments_name_the_parameter(change: dict[str, Any], parameter: str) -> None:
    arguments: dict[str, Any] = {
        "basis": "bessel",
        "terms": 3,
        "coefficients": paper_coefficients(),
        "theta_start": PAPER[2],
        "theta_end": 0.0,
        "limits": BENCH,
        **change,
    }
    with pytest.raises(ParameterError, match=f"^{parameter}: ") as raised:
        time_optimal(**arguments)
    assert raised.value.parameter == parameter


def test_a_start_at_the_turn_rate_limit_is_accepted() -> None:
    """A hand-over at the limit: the next segment may start at exactly omega_max."""
    c = paper_coefficients()
    schedule = time_optimal(BESSEL, 3, c, 0.08, 0.02, BENCH, start_rate=-3.0, end_rate=None)
    assert abs(float(schedule.rates[0])) == pytest.approx(3.0, rel=2 * schedule.margin)


@pytest.mark.parametrize("start", [2.0, -2.0])
def test_the_slope_at_the_knots_by_cosine_transforms_is_the_series(start: float) -> None:
    """The knots are the series' Chebyshev-Lobatto points: f and f' there (and at the inner
    points) by DCTs equal the series evaluated by numpy, and f agrees with the basis itself."""
    from besselnav.core.timing.build import _slope_at_knots, knot_progress, slope_series

    c = BesselController(a=-1.0, terms=3).fit(PAPER[0], PAPER[1] * math.copysign(1.0, start), start)
    knots, end = 300, math.copysign(0.1, start)
    series = slope_series(BESSEL, 3, c, start, end)
    f, fp, inner = _slope_at_knots(series, knots, math.copysign(1.0, start))
    progress = knot_progress(abs(start) - abs(end), knots)
    theta = math.copysign(1.0, start) * (abs(start) - progress)
    inside = theta[:-1] + inner * (theta[1:] - theta[:-1])
    points = np.concatenate((theta, inside))
    scale = np.abs(series.coef).sum()
    assert np.allclose(f, series(points), rtol=0, atol=1e-13 * scale)
    assert np.allclose(fp, series.deriv()(points), rtol=0, atol=1e-11 * scale)
    exact_f, exact_fp = slope_exact(c, points)
    assert np.allclose(f, exact_f, rtol=0, atol=1e-12 * scale)
    assert np.allclose(fp, exact_fp, rtol=0, atol=1e-10 * scale)
    assert np.all((0.24 < inner) & (inner < 0.76))  # 1/4 and 3/4 in the end intervals


# -- what the mutation run of tools/mutate.py showed untested ---------------------------------


@pytest.mark.parametrize("limits", [BENCH, WHEELED], ids=["bench", "wheels"])
@pytest.mark.parametrize("start", [2.0, -2.0])
def test_limit_usage_is_what_the_commands_use(limits: TimingLimits, start: float) -> None:
    """``limit_usage`` (per interval, the larger share at its two ends) against the commands'
    differences at the two ends of each interval."""
    c = BesselController(a=-1.0, terms=3).fit(PAPER[0], PAPER[1] * math.copysign(1.0, start), start)
    schedule = time_optimal(BESSEL, 3, c, start, 0.0, limits, intervals=300)
    starts, ends = schedule.times[:-1], schedule.times[1:]
    inset = 1e-4 * (ends - starts)
    measured: dict[str, np.ndarray] = {}
    for t in (starts + inset, ends - inset):
        for name, share in usage_at(schedule, t, 0.25 * inset).items():
            measured[name] = np.maximum(measured.get(name, 0.0), share)
    usage = schedule.limit_usage()
    assert set(usage) == set(measured)
    for name, share in usage.items():
        assert np.allclose(share, measured[name], rtol=0, atol=2e-3), name


def handover_schedule() -> tuple[Schedule, Any]:
    """A planned segment to its hand-over heading, free end (negative heading in case 2)."""
    segment = planned_segments()[1]
    assert segment.theta0 < 0 and not segment.final
    return segment_schedule(segment, BENCH), segment


def test_the_table_of_a_handover_with_a_negative_heading() -> None:
    schedule, segment = handover_schedule()
    end = -segment.handover
    theta = np.concatenate((np.linspace(segment.theta0, end, 5001), schedule.thetas))
    table = schedule.table()
    assert table[0] == segment.theta0 and table[1] == end
    assert np.allclose(table_rate(table, theta), np.abs(schedule.rate_at(theta)), atol=1e-12)
    assert np.all(schedule.rate_at(theta) >= 0.0)  # towards 0 from a negative heading
    assert table_rate(table, end) == pytest.approx(abs(float(schedule.rates[-1])), rel=1e-12)
    assert table_rate(table, end + 0.3) == table_rate(table, end)  # past the end: clipped


def test_mean_commands_past_a_free_end_hold_the_end_command() -> None:
    """Within a period of a hand-over the mean command continues the end's command past it,
    against the distance along the path by quadrature of the exact slope."""
    schedule, segment = handover_schedule()
    period = 1.0 / RATE
    c, end = segment.coefficients, schedule.theta_end
    end_u1, end_u2 = (float(v) for v in schedule.commands(end))
    assert end_u2 > 0.0  # a free end: still turning
    for before in (0.3, 0.7):  # shares of the period left to the end
        now = schedule.total_time - before * period
        theta = float(schedule.theta_at(now))
        u1, u2 = schedule.sample_command(theta, period)
        beyond = (1 - before) * period
        along, _ = quad(lambda th: float(slope_exact(c, np.array(th))[0]), theta, end)
        assert u2 == pytest.approx((end - theta + end_u2 * beyond) / period, rel=1e-9)
        assert u1 == pytest.approx((along + end_u1 * beyond) / period, rel=1e-7)


def test_the_previous_command_scales_the_change_to_the_binding_limit() -> None:
    """Off schedule, the change from the previous command is scaled by the one factor that
    brings the most constrained of the forward, turn and wheel accelerations to its limit."""
    period = 1.0 / RATE
    slow_wheels = DifferentialDrive(0.2, 0.5, max_wheel_speed=22.0, max_wheel_acceleration=20.0)
    for drive in (None, slow_wheels):
        limits = TimingLimits(2.0, 3.0, 4.0, 8.0, drive=drive)
        schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, limits)
        binding = set()
        near = tuple(np.subtract(schedule.sample_command(1.5, period), (0.01, -0.02)))
        cases = (((0.0, 0.0), 1.2), ((1.9, -0.2), 0.4), ((2.0, -1.5), 0.3), (near, 1.5))
        for previous, theta in cases:
            target = np.array(schedule.sample_command(theta, period))
            change = target - previous
            bounds = {
                "forward": 4.0 * period / abs(change[0]),
                "turn": 8.0 * period / abs(change[1]),
            }
            if drive is not None:
                wheels = np.subtract(drive.wheel_speeds(*target), drive.wheel_speeds(*previous))
                bounds["wheels"] = float(np.min(20.0 * period / np.abs(wheels)))
            factor = min(1.0, *bounds.values())
            assert (factor == 1.0) == (previous is near)  # the last case is within the limits
            if factor < 1.0:
                binding.add(min(bounds, key=bounds.__getitem__))
            limited = schedule.sample_command(theta, period, previous)
            assert np.allclose(limited, np.add(previous, factor * change), rtol=1e-12, atol=1e-15)
        assert binding >= ({"forward", "turn"} if drive is None else {"wheels"}), binding


def test_the_goal_command_is_a_turn_on_the_spot() -> None:
    """At theta = 0 the slope w / theta is 0 (w = O(theta^3)): with a free end at the goal the
    robot still turns there, at omega_max, but does not move."""
    free = time_optimal(BESSEL, 3, paper_coefficients(), 2.0, 0.0, BENCH, end_rate=None)
    u1, u2 = free.commands(0.0)
    assert u1 == 0.0 and u2 == pytest.approx(-3.0 * (1 - free.margin), rel=1e-12)


def test_an_end_rate_bounds_the_end() -> None:
    c = paper_coefficients()
    free = time_optimal(BESSEL, 3, c, 0.08, 0.02, BENCH, start_rate=-1.0, end_rate=None)
    assert abs(float(free.rates[-1])) > 1.3
    capped = time_optimal(BESSEL, 3, c, 0.08, 0.02, BENCH, start_rate=-1.0, end_rate=1.2)
    assert abs(float(capped.rates[-1])) == pytest.approx(1.2, rel=1e-12)
    assert capped.total_time > free.total_time


def test_a_start_just_above_the_limit_is_refused() -> None:
    c = paper_coefficients()
    with pytest.raises(ParameterError, match=r"^start_rate: must be at most 3 rad/s"):
        time_optimal(BESSEL, 3, c, 0.08, 0.02, BENCH, start_rate=-3.0 * (1 + 2e-5), end_rate=None)


def test_a_clipped_start_is_the_fastest_the_refusal_names_and_keeps_every_limit() -> None:
    """A robot handed over faster than the segment can take: with ``clip_start_rate`` the start
    is lowered to the largest rate the refusal states (its independent witness: the same
    request without the clip is refused above it and accepted just below it)."""
    c = paper_coefficients()
    heading = 1.2  # next to the cusp (1.185 rad), where |f'| theta'^2 <= a_max bounds the rate
    with pytest.raises(ParameterError, match=r"^start_rate: must be at most ") as refused:
        time_optimal(BESSEL, 3, c, heading, 0.0, BENCH, start_rate=-2.9)
    fastest = float(str(refused.value).split("at most ")[1].split(" rad/s")[0])
    assert 0.0 < fastest < 2.9
    clipped = time_optimal(BESSEL, 3, c, heading, 0.0, BENCH, start_rate=-2.9, clip_start_rate=True)
    assert abs(float(clipped.rates[0])) == pytest.approx(fastest * (1 - clipped.margin), rel=1e-5)
    below = time_optimal(BESSEL, 3, c, heading, 0.0, BENCH, start_rate=-0.999 * fastest)
    assert clipped.total_time == pytest.approx(below.total_time, rel=1e-3)
    for name, share_max in dense_usage_exact(clipped).items():
        assert share_max <= 1.0 + 1e-12, name


def test_planned_final_segments_and_start_rates_pass_through() -> None:
    @dataclass(frozen=True)
    class Final:
        theta0: float
        coefficients: np.ndarray
        handover: float = 0.0
        final: bool = True

    c = paper_coefficients()
    schedule = segment_schedule(Final(PAPER[2], c), BENCH, intervals=500)
    direct = time_optimal(BESSEL, 3, c, PAPER[2], 0.0, BENCH, intervals=500)
    assert schedule.theta_end == 0.0 and schedule.rates[-1] == 0.0
    assert schedule.total_time == direct.total_time
    moving = segment_schedule(Final(0.08, c), BENCH, start_rate=-1.0, intervals=500)
    assert moving.rates[0] == -1.0 and moving.knot_count == 501


def test_a_schedule_is_read_only() -> None:
    schedule = time_optimal(BESSEL, 3, paper_coefficients(), PAPER[2], 0.0, BENCH, intervals=50)
    from besselnav.core.timing.build import _inner_share, _unit_progress

    for array in (schedule.thetas, schedule.rates, schedule.times, schedule.coefficients):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0
    for cached in (_inner_share(50), _unit_progress(50)):  # shared between schedules
        with pytest.raises(ValueError, match="read-only"):
            cached[0] = 1.0
    assert schedule.path_length(schedule.theta_start) == 0.0  # S is measured from the start


@pytest.mark.parametrize("intervals", [16, 24, 40])
@pytest.mark.parametrize("start", [2.0, -2.0])
def test_few_intervals_still_keep_every_limit(intervals: int, start: float) -> None:
    """With few knots the limits curve away from the profile between them by more than the
    default margin (which is then raised), and with fewer knots than the series has terms its
    values come from the series itself."""
    c = BesselController(a=-1.0, terms=3).fit(PAPER[0], PAPER[1] * math.copysign(1.0, start), start)
    end = math.copysign(0.3, start)
    fine = time_optimal(BESSEL, 3, c, start, end, BENCH, end_rate=None)
    schedule = time_optimal(BESSEL, 3, c, start, end, BENCH, end_rate=None, intervals=intervals)
    assert schedule.knot_count == intervals + 1
    for name, share_max in dense_usage_exact(schedule, per=200).items():
        assert share_max <= 1.0 + 1e-12, name
    assert schedule.total_time < 1.3 * fine.total_time  # coarse, not absurd
    if intervals == 40:
        assert schedule.margin > 5e-5


def test_a_long_turn_needs_a_longer_series_and_keeps_the_limits() -> None:
    c = BesselController(a=-1.0, terms=8).fit(2.0, -3.0, 15.0)
    from besselnav.core.timing import slope_series

    assert slope_series(BESSEL, 8, c, 15.0, 0.0).coef.size > 33
    schedule = time_optimal(BESSEL, 8, c, 15.0, 0.0, BENCH)
    for name, share_max in dense_usage_exact(schedule, per=4).items():
        assert share_max <= 1.0 + 1e-12, name


def test_the_passes_refuse_mismatched_shapes() -> None:
    ones = np.ones((5, 1))
    with pytest.raises(ValueError, match="passes"):
        passes(np.ones(4), ones[:4], ones[:4], np.ones(1), np.ones(5), 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="passes"):
        passes(np.ones(5), ones, ones, np.ones(1), np.ones(5), 0.0, 0.0, 0.0)
