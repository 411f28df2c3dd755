"""How fast a planned controller drives its segment's path: the paper's timing or the fastest.

A segment's closed-form path ``X(theta) = G(theta) C`` depends on the heading alone; the timing
chooses how the heading moves along it (docs/timing.md):

* ``"exponential"``, the paper's ``theta' = a theta`` with one ``a`` per segment within the
  limits (eq. 3);
* ``"time-optimal"``, the schedule of :func:`besselnav.core.timing.segment_schedule`: the fastest
  heading motion the robot's limits allow, to the segment's hand-over heading (free end) or, on
  the last segment, to the goal at rest.

:class:`HeldSchedule` is what a sampled controller holds for one period on the time-optimal
timing: the schedule's mean turn rate over the period from the measured heading
(:meth:`besselnav.core.timing.Schedule.sample_command`), and the forward speed that moves the
robot along the path of the coefficients it drives *now*, which the controllers correct to the
measured position at every sample (the schedule was built on the segment's planned ``C``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import _validation as check
from ..core.basis import Basis, FloatArray
from ..core.controller import BesselController
from ..core.timing import PlannedSegment, Schedule, TimingLimits, path_slope, segment_schedule
from ..loop.limits import MotionLimits
from ..planning.planner import Planner, Segment

#: Headings per segment at which the exponential timing's speed and slope are evaluated.
_PROFILE_POINTS = 400
#: The timings a planned controller drives by.
TIMINGS = ("exponential", "time-optimal")
#: Share of the acceleration limits (forward and turn) a segment's schedule leaves unused, for
#: the held command to take up the next segment at speed and keep to its path (a hand-over
#: changes the path's curvature, which at speed needs a change of the turn rate).
ACCELERATION_RESERVE = 0.0
#: Periods over which a hand-over's take-up may spread: the end rate of a segment's schedule is
#: the fastest from which the next segment's command is within this many periods' acceleration
#: (:func:`handover_rate`).  It and :data:`ACCELERATION_RESERVE` were chosen by the benchmark's
#: tuning rule (:mod:`besselnav.bench.tuning`: success first, then the median time) on its 60
#: held-out ``random-circles`` cases, over reserves 0, 0.25, 0.5 and periods 1, 2, 4
#: (docs/timing.md has the table).
TAKE_UP_PERIODS = 1


def checked_timing(timing: str) -> str:
    """``timing`` if it is one of :data:`TIMINGS`; else a ParameterError naming ``timing``."""
    if timing not in TIMINGS:
        raise check.ParameterError(
            "timing", f"must be one of {', '.join(map(repr, TIMINGS))}, got {timing!r}"
        )
    return timing


def exponential_scale(
    theta0: float,
    coefficients: FloatArray,
    terms: int,
    limits: MotionLimits,
    rate: float,
    speed_share: float = 1.0,
) -> float:
    """The exponential timing's ``a`` (1/s, < 0) of the path from heading ``theta0`` (rad, via
    frame) on, within the limits along its whole path: ``|a| = min(speed_share v_max / max|w|,
    omega_max / |theta0|, rate / 2, sqrt(acc_max / max|dw/ds|), sqrt(turn_acc_max / |theta0|))``
    over ``_PROFILE_POINTS`` headings (``w = (H/a) C``, ``s = log|theta|`` from 0 to 7;
    ``du1/dt = a^2 dw/ds``, ``du2/dt = a^2 theta``)."""
    s = np.linspace(0.0, 7.0, _PROFILE_POINTS)
    theta = theta0 * np.exp(-s)
    shape = BesselController(a=-1.0, terms=terms)
    w = np.abs(shape.forward_speed(theta, coefficients))  # |H C / a| = |w|
    slope = float(np.max(np.abs(np.gradient(w, s))))
    turn = abs(theta0)
    bounds = [
        speed_share * limits.max_speed / max(float(w.max()), 1e-12),
        limits.max_turn_rate / turn,
        rate / 2,
        math.sqrt(limits.max_acceleration / max(slope, 1e-12)),
        math.sqrt(limits.max_turn_acceleration / turn),
    ]
    return -min(bounds)


def timing_limits(limits: MotionLimits) -> TimingLimits:
    """The loop's limits (body and wheels) as the timing takes them; a ParameterError naming
    ``max_speed`` if none bounds the speed or the turn rate."""
    return TimingLimits(
        limits.max_speed,
        limits.max_turn_rate,
        limits.max_acceleration,
        limits.max_turn_acceleration,
        limits.drive,
    )


class HeldSchedule:
    """The time-optimal schedule of the segment driven, and the command held for each period.

    Parameters
    ----------
    segment : PlannedSegment
        ``theta0`` (rad, relative to the via heading), ``coefficients``, ``handover``, ``final``.
    limits : TimingLimits
    basis : Basis
    turn_rate : float
        The robot's turn rate when the segment starts, rad/s: the schedule starts from it if it
        turns towards the via heading (lowered to the fastest the segment can take), else from
        rest.
    reserve : float
        Share of both acceleration limits the schedule leaves unused (:data:`ACCELERATION_RESERVE`
        in the controllers); the held commands may use the whole limits.
    end_rate : float or None
        Largest ``|theta'|`` at a hand-over heading, rad/s (:func:`handover_rate`); None: free.
    """

    def __init__(
        self,
        segment: PlannedSegment,
        limits: TimingLimits,
        basis: Basis,
        turn_rate: float,
        reserve: float = 0.0,
        end_rate: float | None = None,
    ) -> None:
        towards = turn_rate * segment.theta0 < 0.0
        self.limits = limits
        self.reserve = reserve
        share = 1.0 - reserve
        planned = TimingLimits(
            limits.max_speed,
            limits.max_turn_rate,
            share * limits.max_acceleration,
            share * limits.max_turn_acceleration,
            limits.drive,
        )
        self.schedule: Schedule = segment_schedule(
            segment,
            planned,
            basis=basis,
            start_rate=turn_rate if towards else 0.0,
            clip_start_rate=True,
            end_rate=end_rate,
        )
        self.basis = basis
        self.terms = int(np.asarray(segment.coefficients).size)

    def command(
        self,
        theta: float,
        coefficients: FloatArray,
        period: float,
        previous: tuple[float, float],
    ) -> tuple[float, float]:
        """``(u1, u2)`` (m/s, rad/s) to hold for ``period`` (s) from the heading ``theta`` (rad,
        relative to the via heading), along the path of ``coefficients`` (the segment's ``C`` as
        corrected), after the command ``previous`` applied over the last period.

        The command stays on the path, ``u1 = f u2``, so that no limit of the loop need scale
        it (a scaling of the change from ``previous``, one factor for both components, would
        change the curvature and leave the certified path).  ``f`` is the secant slope of
        ``coefficients``' path over the heading the schedule turns in the period, the chord from
        ``G(theta) C`` to the path one period ahead projected on the middle heading: near the
        goal, where a corrected ``C`` makes the slope vary fast (``G = O(theta^(3/2))``), the
        chord still ends on the path (the goal itself, at ``theta = 0``), where the slope at one
        heading would overshoot it.  At rest it is the slope ``w / theta`` at ``theta``.  ``u2``
        is the schedule's mean turn rate over the period, or, where that breaks a limit from
        ``previous`` (off schedule: a hand-over to a segment of another slope, a disturbed
        heading), the nearest rate that keeps them all (:func:`rate_on_path`).
        """
        schedule = self.schedule
        _, target = schedule.sample_command(theta, period)
        turned = target * period
        if turned != 0.0:
            g = self.basis.position_matrix(np.array([theta, theta + turned]), self.terms)
            chord = (g[1] - g[0]) @ coefficients
            middle = theta + 0.5 * turned
            along = float(chord[0] * math.cos(middle) + chord[1] * math.sin(middle))
            slope = along / turned
        else:
            slope = float(path_slope(self.basis, self.terms, coefficients, theta))
        rate = rate_on_path(slope, target, theta, previous, period, self.limits)
        return slope * rate, rate

    def takes_up(
        self,
        segment: Segment,
        theta: float,
        coefficients: FloatArray,
        turn_rate: float,
        period: float,
    ) -> bool:
        """:func:`takes_up` with this schedule's basis and whole limits: whether the robot at
        ``theta`` on the path of ``coefficients``, turning at ``turn_rate``, can take up
        ``segment`` at once."""
        return takes_up(segment, self.basis, theta, coefficients, turn_rate, self.limits, period)

    def past_end(self, theta: float) -> bool:
        """Whether the heading ``theta`` (rad) has reached or crossed the schedule's end at the
        goal (or via) heading, where its command is rest: a robot that is still off its goal
        there (the hold's drift, an off-lattice goal heading) is driven on by eq. (3), which
        turns back from either side."""
        schedule = self.schedule
        return schedule.theta_end == 0.0 and theta * schedule.theta_start <= 0.0

    def to_via(
        self, theta: float, coefficients: FloatArray, turn_rate: float
    ) -> HeldSchedule | None:
        """The rest of this segment's path from ``theta`` (rad) to its via-pose, arriving at
        rest: where no next segment was planned at the hand-over heading, at which this
        schedule ended at speed.  None if this schedule already ends at rest, or ``theta`` is
        past the via heading."""
        schedule = self.schedule
        if schedule.theta_end == 0.0 or theta * schedule.theta_start <= 0.0:
            return None
        rest = _ToVia(theta, coefficients)
        return HeldSchedule(rest, self.limits, self.basis, turn_rate, self.reserve)


@dataclass(frozen=True, slots=True)
class _ToVia:
    """The rest of a segment's path, to its via-pose at rest, as the timing reads a segment."""

    theta0: float
    coefficients: FloatArray
    handover: float = 0.0
    final: bool = True


def rate_on_path(
    slope: float,
    target: float,
    theta: float,
    previous: tuple[float, float],
    period: float,
    limits: TimingLimits,
) -> float:
    """The turn rate ``theta'`` (rad/s) nearest ``target`` whose command ``(slope theta',
    theta')`` keeps every limit after ``previous`` over ``period`` (s): the speeds, the changes
    within the accelerations times ``period``, the wheels' too; and turns towards 0 (the
    heading's motion is monotone).  Each limit is ``|c theta' - p| <= b``, an interval of
    ``theta'``; where they leave none, the rate with the least largest excess, each excess
    relative to its bound.

    Parameters
    ----------
    slope : float
        ``f = dS/dtheta`` of the path, m/rad.
    target : float
        The schedule's rate, rad/s.
    theta : float
        The heading, rad (0: any sign of rate is towards it).
    previous : (u1, u2)
        The command applied over the last period, m/s and rad/s.
    period : float
        s, > 0.
    limits : TimingLimits
    """
    bounded = _limit_rows(slope, previous, period, limits)
    towards = -math.copysign(1.0, theta) if theta != 0.0 else 0.0
    low, high, _ = _rates_within(bounded, towards)
    if low <= high:
        return min(max(target, low), high)
    # No rate keeps every limit: the least largest excess.  The excess is the largest of the
    # lines +-(c theta' - p) / b - 1, convex and piecewise linear: its least value on the
    # half-line is where two of the lines cross, or at its end, rest.
    lines = [(sign * c / b, -sign * p / b) for c, p, b in bounded for sign in (-1.0, 1.0)]
    candidates = [0.0]
    for i, (m1, q1) in enumerate(lines):
        for m2, q2 in lines[i + 1 :]:
            if m1 != m2:
                crossing = (q2 - q1) / (m1 - m2)
                if crossing * towards >= 0.0:
                    candidates.append(crossing)

    def excess(rate: float) -> float:
        return max(m * rate + q for m, q in lines)

    return min(candidates, key=excess)


def _limit_rows(
    slope: float, previous: tuple[float, float], period: float, limits: TimingLimits
) -> list[tuple[float, float, float]]:
    """Every finite limit of the command ``(slope theta', theta')`` after ``previous`` as
    ``(c, p, b)``: ``|c theta' - p| <= b``."""
    u1, u2 = previous
    rows: list[tuple[float, float, float]] = [
        (slope, 0.0, limits.max_speed),
        (1.0, 0.0, limits.max_turn_rate),
        (slope, u1, limits.max_acceleration * period),
        (1.0, u2, limits.max_turn_acceleration * period),
    ]
    wheels = limits.wheel_limits()
    if wheels is not None:
        radius, track, wheel_speed, wheel_acceleration = wheels
        for side in (-0.5 * track, 0.5 * track):
            rows.append((slope + side, 0.0, radius * wheel_speed))
            rows.append((slope + side, u1 + side * u2, radius * wheel_acceleration * period))
    return [(c, p, b) for c, p, b in rows if math.isfinite(b)]


def _rates_within(
    rows: list[tuple[float, float, float]], towards: float
) -> tuple[float, float, bool]:
    """The interval ``[low, high]`` of rates of the sign ``towards`` (0: either) within every
    row, and whether the rows that do not depend on the rate (``c = 0``) hold."""
    low, high = (0.0, math.inf) if towards > 0 else (-math.inf, 0.0)
    if towards == 0.0:
        low, high = -math.inf, math.inf
    kept = True
    for c, p, b in rows:
        if abs(c) > 1e-12:
            ends = sorted(((p - b) / c, (p + b) / c))
            low, high = max(low, ends[0]), min(high, ends[1])
        else:
            kept = kept and abs(p) <= b
    return low, high, kept


def handover_rate(
    slope_before: float,
    theta_before: float,
    slope_after: float,
    theta_after: float,
    limits: TimingLimits,
    period: float,
    start_top: float = math.inf,
) -> float:
    """The fastest turn rate (rad/s, magnitude) at which a robot on a path of slope
    ``slope_before`` (m/rad) at the hand-over heading ``theta_before`` (rad, its segment's via
    frame) can take up, within one period (s) and the whole acceleration limits, the next
    segment's path of slope ``slope_after`` at its start heading ``theta_after``, whose own
    schedule starts no faster than ``start_top`` (rad/s; :func:`starting_rate`).

    With ``q`` the rate before (towards 0 in the first frame) and ``r`` after (towards 0 in the
    second), the commands ``(f q, q)`` and ``(f' r, r)`` must differ by at most ``a_max T`` and
    ``alpha_max T``, and ``|r| <= start_top``: a linear programme in ``(q, r)`` whose largest
    ``|q|`` is at a vertex of its polygon, found among the crossings of its edges.  0 if only
    rest hands over (the forward acceleration limit alone cannot take up a change of slope at
    speed).  The wheels' limits are not imposed here (the held command still keeps them,
    :func:`rate_on_path`).
    """
    a, b = limits.max_acceleration * period, limits.max_turn_acceleration * period
    if not (math.isfinite(a) and math.isfinite(b)):
        return limits.max_turn_rate  # a change of slope needs no time
    top = limits.max_turn_rate if math.isfinite(limits.max_turn_rate) else 1e3
    before = -math.copysign(1.0, theta_before)
    after = -math.copysign(1.0, theta_after)
    # Each row: (cq, cr, bound): cq q + cr r <= bound.
    rows = [
        (-slope_before, slope_after, a),
        (slope_before, -slope_after, a),
        (-1.0, 1.0, b),
        (1.0, -1.0, b),
        (-before, 0.0, 0.0),
        (0.0, -after, 0.0),
        (before, 0.0, top),  # the polygon closed (equal slopes leave q unbounded)
        (0.0, after, min(top, start_top)),
    ]
    best = 0.0
    for i, (p1, r1, b1) in enumerate(rows):
        for p2, r2, b2 in rows[i + 1 :]:
            det = p1 * r2 - p2 * r1
            if abs(det) < 1e-12:
                continue
            q = (b1 * r2 - b2 * r1) / det
            r = (p1 * b2 - p2 * b1) / det
            if all(pq * q + pr * r <= bound + 1e-12 for pq, pr, bound in rows):
                best = max(best, before * q)
    return best


@dataclass(frozen=True, slots=True)
class Ahead:
    """The segment planned for a hand-over before the robot reaches it (:func:`plan_ahead`)."""

    #: The next segment, planned from the predicted hand-over pose.
    segment: Segment
    #: Its planning time, s.
    seconds: float
    #: The fastest turn rate at the hand-over from which it can be taken up, rad/s: the end rate
    #: of the current segment's schedule.
    end_rate: float


def takes_up(
    segment: Segment,
    basis: Basis,
    theta: float,
    coefficients: FloatArray,
    turn_rate: float,
    limits: TimingLimits,
    period: float,
) -> bool:
    """Whether a robot at heading ``theta`` (rad) on the path of ``coefficients``, turning at
    ``turn_rate`` (rad/s), can take up ``segment`` (planned from its pose) within
    :data:`TAKE_UP_PERIODS` periods of ``period`` s: ``|turn_rate|`` at most the
    :func:`handover_rate` between the two paths' slopes, up to what ``segment``'s own schedule
    can start at (:func:`starting_rate`).  A fresh plan at a hand-over that fails
    this is left for the current segment's certified path, braking, until one passes."""
    terms = int(np.asarray(coefficients).size)
    before = float(path_slope(basis, terms, coefficients, theta))
    after = float(path_slope(basis, terms, segment.coefficients, segment.theta0))
    top = starting_rate(segment, basis, limits)
    fastest = handover_rate(
        before, theta, after, segment.theta0, limits, TAKE_UP_PERIODS * period, top
    )
    return abs(turn_rate) <= fastest * (1.0 + 1e-9)


def plan_ahead(
    planner: Planner,
    segment: Segment,
    basis: Basis,
    progress: float,
    limits: TimingLimits,
    period: float,
) -> Ahead | None:
    """Plan the segment after ``segment`` from its predicted hand-over pose (its path at the
    hand-over heading, where the robot will be if it keeps to it), beyond ``progress`` (m) on the
    route, and the turn rate to reach the hand-over at (:func:`handover_rate` over
    :data:`TAKE_UP_PERIODS` periods of ``period`` s).  None if no segment is found from there
    (the hand-over then plans afresh).

    Planned at the start of a segment, the next one is known before the robot must take it up:
    braking towards a rate it can take up is then part of the current segment's schedule.  A
    Bessel path turns one way only (``theta`` runs monotonically to 0 and ``u1 = f theta'``), so
    a hand-over to a segment that turns the other way passes ``theta' = 0``: the robot slows to
    a stop there, but for the take-up's spread.
    """
    theta_h = math.copysign(segment.handover, segment.theta0)
    qx, qy, psi = segment.via
    terms = int(np.asarray(segment.coefficients).size)
    local = basis.position_matrix(theta_h, terms) @ segment.coefficients
    c, s = math.cos(psi), math.sin(psi)
    point = (qx + c * local[0] - s * local[1], qy + s * local[0] + c * local[1])
    started = time.perf_counter()
    following = planner.plan(
        (point[0], point[1], psi + theta_h), planner.progress_at(point, progress)
    )
    seconds = time.perf_counter() - started
    if following is None:
        return None
    before = float(path_slope(basis, terms, segment.coefficients, theta_h))
    after = float(path_slope(basis, terms, following.coefficients, following.theta0))
    # The take-up's rate is bounded by what the next segment's own schedule can start at: its
    # path may not allow the robot's turn rate there (a slope that the speed limit caps, a short
    # segment that must slow for its own hand-over), and a schedule clipped below the robot's
    # rate commands what the limits cannot reach in one period, off the certified path (the
    # soak's collisions, docs/testing.md).
    top = starting_rate(following, basis, limits)
    rate = handover_rate(
        before, theta_h, after, following.theta0, limits, TAKE_UP_PERIODS * period, top
    )
    return Ahead(following, seconds, rate)


def starting_rate(segment: Segment, basis: Basis, limits: TimingLimits) -> float:
    """The fastest ``|theta'|`` (rad/s) at which ``segment``'s own time-optimal schedule can
    start within ``limits``, whatever it ends at: the fastest start of the schedule that ends at
    rest at its hand-over heading (or at its goal), the most demanding end; a schedule with a
    faster end (its own planned-ahead take-up) can start at least as fast."""
    schedule = segment_schedule(
        segment,
        limits,
        basis=basis,
        start_rate=-math.copysign(limits.max_turn_rate, segment.theta0),
        clip_start_rate=True,
        end_rate=0.0,
    )
    return abs(float(schedule.rates[0]))


def timed_segment(
    segment: Segment,
    planner: Planner | None,
    basis: Basis,
    progress: float,
    limits: TimingLimits,
    turn_rate: float,
    period: float,
) -> tuple[HeldSchedule, Ahead | None]:
    """What a planned controller drives a new ``segment`` by on the time-optimal timing: its
    schedule from ``turn_rate`` (rad/s), and, unless it is the last, the next segment planned
    ahead by ``planner`` beyond ``progress`` (m) (:func:`plan_ahead`), whose take-up rate ends
    the schedule; within ``limits`` at the control ``period`` (s), with
    :data:`ACCELERATION_RESERVE`."""
    ahead = None
    if not segment.final and planner is not None:
        ahead = plan_ahead(planner, segment, basis, progress, limits, period)
    end_rate = None if ahead is None else ahead.end_rate
    held = HeldSchedule(segment, limits, basis, turn_rate, ACCELERATION_RESERVE, end_rate)
    return held, ahead
