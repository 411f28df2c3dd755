"""Bessel's controller planning over a map it senses itself: the benchmark's ``bessel-guarded``.

Its parts (``docs/avoidance.md``): the map **sensed**, segments **planned**, the **guarded**
reflex, and two that a sensed map brings (a speed within the space its readings certify free, a
retreat along its own path).  Scenario files name this combination ``avoidance = "sensed"``.

It senses what ``bessel`` senses (its heading and one distance reading, never its position nor
the regions) and uses three more things a distance-only robot has: its start pose and the goal
(as ``bessel``), its **odometry** (the pose integrated from what was sent to the wheels, over
each period by the exact arc of eq. 2: :class:`besselnav.loop.OdometryReader`; the plant moves
the robot on that same arc, so without slip the integrated position is the true one), and the
**history** of its readings along its path.  It is given no map.

* **Sensed map** (:class:`besselnav.avoidance.sensed_map.SensedMap`).  Every sample whose reading is
  within ``detect_range`` and explained by no estimate fits the latest unexplained readings
  (windows of 5 to 40) to a circle, or (over 0.3 m of travel at least) a wall; an estimate that
  explains its window to 1e-8 m, is well conditioned and enters no free disk ``B(p_i, r_i)`` of
  the history joins the map, grown by ``estimate_growth`` plus three times its spread (at most
  :data:`SPREAD_GROWTH`).  At an unexplained contact where no such fit exists (a path too
  straight: both a circle and its mirror image across the path explain the readings) both mirror
  circles that enter no free disk join it.
* **Segments** (as ``bessel-planned``, :mod:`besselnav.controllers.planned`): the
  :class:`besselnav.planning.planner.Planner` plans over the sensed map (empty at the start: the
  first route is the straight line to the goal), each segment certified clear of every estimate
  by the planner's margin; a segment's ``C`` is corrected every sample to the odometry position
  with the least change, re-planned once the corrections add up to half the margin, handed over
  at the planner's hand-over heading, and re-planned whenever the map gains an estimate (if no
  segment is certified then, the robot stops and tries again every ``retry`` samples).
* **Speed within the certified free space.**  The command of eq. (3) is scaled down (``u1`` and
  ``u2`` by one factor: the same path, travelled more slowly) so that the robot can stop, after
  one period and braking at ``max_acceleration``, within the length ``l`` of its predicted path
  that the free disks of its readings certify (half of it counted, as a braking robot leaves
  the predicted path; at least the current reading): ``v T + v^2 / (2 a_max) <= l``.  A region
  the map lacks lies outside every free disk, so it is not within that length of the predicted
  path; the braking path the loop's limits give is not the predicted one, so this is a margin,
  not a guarantee (4 of the benchmark's 400 runs collide).
* **Contact reflex** (``guarded``): a reading within ``contact_margin`` plus the braking distance
  of the closing speed ``c = (r_(k-1) - r_k) / T`` (``c T + c^2 / (2 a_max)``) switches by eq. (6)
  under :class:`besselnav.avoidance.guarded.GuardedRule` (``|beta| |u1| <= max_speed``,
  ``|beta| >= 1``, its cascade detection and ``cascade`` ending) and the contact rule
  (:class:`.reflex.ContactReflex`), unless the segment already commands the reverse of the
  applied speed; the new path gets its own time scale.  Once the reversal has taken effect and
  the map explains the reading (the readings around a contact fit the region met), the next
  segment is planned over the map.  A reflex the contact rule judges ``zeno`` (its path turned
  straight back) stops the robot instead of ending the run, and planning resumes from rest.
* **Retreat.**  At rest, after :data:`RETREAT_AFTER` failed plans, a segment (planned over the
  same sensed map) back to the point :data:`RETREAT` m behind along its own path, then the goal
  is planned again from there.
* **Timing.**  On the **time-optimal** timing, each segment's schedule held for
  the period (:class:`.timed.HeldSchedule`, and the next segment planned ahead, as
  ``bessel-planned``), within the limits with the
  speed limit at :data:`SPEED_SHARE`, then slowed to the certified free space as above.  On the
  paper's **exponential** timing (the default), and for the pieces after a reflex switch on
  either: the time
  scale per segment, as ``bessel-planned`` chooses it (speed, turn and acceleration limits along
  the segment's whole path, at :data:`SPEED_SHARE` of the speed limit), and again for the rest of
  the path at a sample whose command would exceed the speed limit (the re-fit's corrections
  change the path's speed).

Gains: ``N = 4``, ``beta = -5`` (the paper's), the planner's defaults; ``estimate_growth``
0.005 m; ``detect_range`` 3 m and ``contact_margin`` 0.01 m (a quarter of the planner's margin)
chosen by the benchmark's procedure (:mod:`besselnav.bench.tuning`, 30 held-out cases of each
suite at seed 0): ranges 1, 2, 3 m x margins 0.01, 0.02 m gave success shares 0.617 0.567 /
0.617 0.600 / 0.617 0.600, the ties at 0.01 m split by the median time (16.80, 14.90, 14.90 s)
and then the mean (17.466 s at 2 m, 17.458 s at 3 m): the range barely matters.  The module's
other constants (:data:`SPEED_SHARE`, :data:`AHEAD_SHARE`, the retreat's) were chosen while the
rule was developed on the first 20 cases of each suite at seed 1 (the reporting seed) and are
not tuned by the procedure.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .. import _validation as check
from ..avoidance.guarded import GuardedRule
from ..avoidance.sensed_map import Estimate, SensedMap, regions_of
from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.timing import TimingLimits
from ..loop.limits import MotionLimits
from ..loop.protocols import Task
from ..loop.sensors import Pose3, Readings
from ..planning.planner import Planner, PlannerSettings, Segment
from .fitted import SPEED_SLACK
from .free_space import free_length, stopping_speed
from .planned import Pieces, corrected_to
from .reflex import ContactReflex
from .timed import (
    Ahead,
    HeldSchedule,
    checked_timing,
    exponential_scale,
    timed_segment,
    timing_limits,
)

#: The least ``|beta|`` of a reflex switch, a full reversal: with less the new segment turns back
#: into the region within a few samples, which the contact rule stops as ``zeno``.
SWITCH_MIN_BETA = 1.0
#: Share of the speed limit a segment's time scale aims at (the grid's maximum can miss the
#: true one, and the re-fit changes ``C`` a little).
SPEED_SHARE = 0.97
#: Share of the certified length ahead counted for braking: a braking robot (a reflex switch,
#: the loop's acceleration limits) leaves the predicted path.
AHEAD_SHARE = 0.5
#: The most an estimate is grown for its spread, m (the readings are exact: a large spread is
#: an ill-conditioned window, not an uncertain estimate; growing it shuts the robot in).
SPREAD_GROWTH = 0.01
#: Failed attempts to plan, at rest, before a retreat; how far back along its own path the
#: robot retreats, m; within what distance of that point the retreat is done, m.
RETREAT_AFTER = 3
#: How far back along its own path the robot retreats, m.
RETREAT = 0.6
#: Within what distance of the retreat's point the retreat is done, m.
RETREAT_REACHED = 0.1


class SensedBessel:
    """Bessel's controller on segments planned over its sensed map (module docstring).

    Parameters
    ----------
    terms : int
        ``N``, >= 3.
    beta : float
        eq. (6)'s factor at a contact (before the speed cap), < 0.
    settings : PlannerSettings or None
    detect_range : float
        m: readings within this are fitted for the map.
    estimate_growth : float
        m: every estimate is planned around grown by this (plus three times its spread).
    contact_margin : float or None
        m: reading below which the reflex switches (plus the braking distance for a region the
        map lacks); None for a quarter of the planner's margin.
    retry : int
        Samples between attempts when no segment could be planned.
    max_switches : int
    depth_tolerance : float
    theta_stop : float
        rad, where a reflex segment's speed profile ends.
    timing : {"time-optimal", "exponential"}
        How fast each segment's path is driven (module docstring).
    """

    name = "bessel-guarded"
    sensors = ("heading", "distance", "odometry")
    map_given = False

    def __init__(
        self,
        terms: int = 4,
        beta: float = -5.0,
        settings: PlannerSettings | None = None,
        detect_range: float = 3.0,
        estimate_growth: float = 0.005,
        contact_margin: float | None = None,
        retry: int = 5,
        max_switches: int = 200,
        depth_tolerance: float = 1e-9,
        theta_stop: float = 1e-4,
        timing: str = "time-optimal",
    ) -> None:
        self.terms = check.integer_at_least("terms", terms, 3)
        self.timing = checked_timing(timing)
        #: The time-optimal schedule of the segment driven (None on the exponential timing).
        self.held: HeldSchedule | None = None
        self._timing_limits: TimingLimits | None = None
        self._turn_rate = 0.0
        #: The segment planned ahead for the hand-over (time-optimal timing).
        self._next: Ahead | None = None
        self.beta = check.negative("beta", beta)
        self.settings = settings or PlannerSettings()
        self.detect_range = check.positive("detect_range", detect_range)
        self.estimate_growth = check.non_negative("estimate_growth", estimate_growth)
        margin = self.settings.margin / 4 if contact_margin is None else contact_margin
        self.contact_margin = check.positive("contact_margin", margin)
        self.retry = check.integer_at_least("retry", retry, 1)
        self.max_switches = check.integer_at_least("max_switches", max_switches, 0)
        self.depth_tolerance = check.positive("depth_tolerance", depth_tolerance)
        self.theta_stop = check.positive("theta_stop", theta_stop)
        self.ending: str | None = None
        self.controller = BesselController(a=-1.0, beta=beta, terms=terms)
        self.limits = MotionLimits()
        self.rate = 1.0
        self.sensed = SensedMap()
        self.planner: Planner | None = None
        self.segment: Segment | None = None
        self.coefficients: FloatArray = np.zeros(terms)
        self.psi = 0.0
        self.reflex = ContactReflex(self._rule())
        self.position = (0.0, 0.0)
        self.switches = 0
        self.over_speed = 0
        self.plans = 0
        #: Every segment driven, in order.
        self.segments: list[Segment] = []
        self.pieces = Pieces()
        self._heading = 0.0
        self._previous_reading = math.inf
        self._recovering = False
        self._wait = 0
        self._failures = 0
        self._retreat_to: tuple[float, float] | None = None
        self.retreats = 0
        self.stops = 0
        self._u1 = 0.0
        self._drift = 0.0
        self._progress = 0.0

    # -- the run --------------------------------------------------------------------------------

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task``, reading only its start pose, goal, limits and rate (it
        is given no map): an empty sensed map, every count and the pieces cleared, the reflex's
        contact rule started afresh, and the first segment planned from the start pose (the
        straight route to the goal); on the time-optimal timing, the schedule's limits taken from
        ``task.limits`` with the speed limit at :data:`SPEED_SHARE`.

        Parameters
        ----------
        task : Task
            The run's start pose, goal, limits and rate.
        """
        # Only the start pose, the goal and the limits are read: it is given no map.
        case = task
        self.ending = None
        self.limits, self.rate = task.limits, task.rate
        self.reflex.forget()
        self.sensed = SensedMap()
        self.switches = self.over_speed = self.plans = 0
        self.segments = []
        self.pieces.clear()
        self._recovering, self._wait, self._u1 = False, 0, 0.0
        self._failures, self._retreat_to, self.retreats, self.stops = 0, None, 0, 0
        self._drift, self._progress = 0.0, 0.0
        self._previous_reading = math.inf
        self.held, self._turn_rate, self._next = None, 0.0, None
        if self.timing == "time-optimal":
            limits = task.limits
            self._timing_limits = timing_limits(
                replace(limits, max_speed=SPEED_SHARE * limits.max_speed)
            )
        x, y, heading = (float(c) for c in case.start)
        self.position, self._heading = (x, y), heading
        self.planner = Planner((), case.goal, case.goal_theta, self.terms, self.settings)
        self.segment = None
        self._plan((x, y, heading), 0.0)

    @property
    def boundary(self) -> GuardedRule:
        """The reflex's boundary rule (the guarded one)."""
        rule = self.reflex.rule
        assert isinstance(rule, GuardedRule)
        return rule

    @property
    def segment_index(self) -> int:
        """The pieces driven less one (a new segment or a switch starts the next)."""
        return self.pieces.index

    @property
    def final(self) -> bool:
        """Whether it drives the last segment, the one to the goal (or none yet)."""
        return self.segment is None or self.segment.final

    def applied(self, k: int, v: float, command_v: float) -> None:
        """The speed the robot moved at over sample ``k`` (the contact rule's braking)."""
        self.reflex.applied(k, v, self._u1)

    def compute_command(self, sensing: Readings) -> tuple[float, float]:
        """The command at the sample of ``sensing`` (module docstring): the reading recorded in the
        sensed map and a new estimate planned around, the guarded reflex, the correction to the
        odometry position, the retreat and the hand-over, then the segment's command slowed to the
        certified free space.

        Parameters
        ----------
        sensing : Readings
            The sample's readings: its heading (rad), odometry pose (m, m, rad) and distance reading
            (m) are needed.

        Returns
        -------
        tuple of float
            ``(u1, u2)``: forward speed, m/s, and turn rate, rad/s; ``(0, 0)`` at rest (no segment
            certified, a ``zeno`` contact) or at an ending of the reflex.
        """
        k, reflex = sensing.k, self.reflex
        assert sensing.heading is not None and sensing.odometry is not None
        assert sensing.distance is not None
        self.position = sensing.odometry[:2]
        self._turn_rate = sensing.applied[1]
        heading = sensing.heading
        self._heading = heading
        here = (self.position[0], self.position[1], heading)
        reading = sensing.distance
        closing = self._closing(sensing)
        self.sensed.record(self.position, reading)
        if reading <= self.detect_range and self.sensed.estimate() is not None:
            assert self.planner is not None
            self._add(self.sensed.estimates[-1:])
            if not self._recovering:
                self._progress = 0.0
                if not self._plan(here, 0.0):
                    # The segment driven is not certified over the new map: stop and retry.
                    self.segment, self._next = None, None
        segment = self.segment
        if segment is None:
            self._wait -= 1
            if self._wait <= 0 and not self._plan(here, None):
                self._failures += 1
                if self._failures >= RETREAT_AFTER:
                    self._retreat(here)
            if self.segment is None:
                return 0.0, 0.0
        theta = heading - self.psi
        judged = reading - self.contact_margin
        explained = self.sensed.explained(self.position, reading, 1e-3)
        period = sensing.period
        judged -= closing * period + closing * closing / (2.0 * self.limits.max_acceleration)
        decision = reflex.decide(k, judged)
        if decision == "zeno":
            # The reflex did not take the robot out (its path turned back at once): stop, and
            # plan from rest over the map (retreating if need be) instead of switching again.
            self.stops += 1
            self.segment, self._recovering, self._wait = None, False, self.retry
            reflex.forget()
            return 0.0, 0.0
        if not explained and (decision == "switch" or self._recovering):
            # A contact the map does not explain, from a path too straight for a fit: both
            # circles that its readings allow.
            self._add(self.sensed.estimate_at_contact())
        if decision == "switch" and self._reverses(theta, sensing.applied[0]):
            # The segment (just planned over a map that gained the region) already reverses
            # the motion: a switch would send it back.
            decision = None
        if decision == "switch":
            # eq. (6) under the guarded rule, or the end of the run
            reaction = reflex.switch(
                judged, theta, self.coefficients, self.switches, sensing.applied[0]
            )
            if reaction.solution is None:
                self.ending = reaction.ending
                return 0.0, 0.0
            self.pieces.switched(
                k,
                theta,
                self.controller,
                self.coefficients,
                reaction.solution.coefficients,
                reaction.solution.condition,
            )
            self.coefficients = reaction.solution.coefficients
            self.switches += 1
            self._recovering = True
            self._set_gain(theta, self.coefficients, same_frame=True)
        elif self._recovering:
            # Leave the reflex's segment as soon as the map explains the region met and a
            # segment over it is certified from here (the reflex's path may turn back to it).
            if explained and not reflex.braking and self._plan(here, None):
                self._recovering = False
                # A new segment over a map that holds the region met: a contact from now on
                # is a new approach (switch), not the reflex's failure to get out (zeno).
                reflex.forget()
        else:
            self._drift += self._refit(theta)
            assert self.segment is not None
            back = self._retreat_to
            if back is not None and math.dist(self.position, back) <= RETREAT_REACHED:
                self._retreat_to = None
                assert self.planner is not None
                self.planner.route = None  # route again, from here
                self._plan(here, 0.0)
            elif self._drift > 0.5 * self.settings.margin:
                # As bessel-planned: within the margin a segment it cannot take up waits.
                within = self._drift <= self.settings.margin
                if not self._plan(here, None, taking_up=theta if within else None):
                    self._brake_to_via(heading)
            elif not self.segment.final and abs(theta) <= self.segment.handover:
                if self._next is not None:
                    self._drive(self._next.segment)  # planned ahead from the hand-over pose
                elif not self._plan(here, None, taking_up=theta):
                    self._brake_to_via(heading)
        theta = heading - self.psi
        held = self.held
        if held is not None and not self._recovering and not held.past_end(theta):
            u1, u2 = held.command(theta, self.coefficients, period, sensing.applied)
        else:
            u1, u2 = self.controller.command(theta, self.coefficients)  # eq. (3)
        if self.held is None and abs(u1) > self.limits.max_speed:
            # The re-fit's corrections raised the path's speed past the time scale's 3 % of
            # room: time the rest of the path again (the path, a function of theta, is kept).
            self._set_gain(theta, self.coefficients, same_frame=True)
            u1, u2 = self.controller.command(theta, self.coefficients)
        # Slow down (u1 and u2 by one factor: the same path, travelled more slowly) so that the
        # robot can stop within the free space its readings certified along the path ahead.
        safe = self._safe_speed(theta, reading)
        if abs(u1) > safe:
            scale = safe / abs(u1)
            u1, u2 = u1 * scale, u2 * scale
        self._u1 = u1
        if abs(u1) > self.limits.max_speed * (1.0 + SPEED_SLACK):
            self.over_speed += 1  # the loop scales (v, omega) down, keeping the path
        return u1, u2

    def counters(self) -> dict[str, int]:
        """The run's counts so far: reflex switches, samples whose commanded speed exceeded the
        speed limit, planning attempts (a retreat's too), segments driven, estimates in the sensed
        map, retreats, and stops at a ``zeno`` contact."""
        return {
            "switches": self.switches,
            "over_speed": self.over_speed,
            "plans": self.plans,
            "segments": len(self.segments),
            "estimates": len(self.sensed.estimates),
            "retreats": self.retreats,
            "stops": self.stops,
        }

    # -- parts ----------------------------------------------------------------------------------

    def _reverses(self, theta: float, applied: float) -> bool:
        """Whether the current segment commands the opposite of the applied forward speed."""
        u1, _ = self.controller.command(theta, self.coefficients)
        return u1 * applied < 0.0

    def _add(self, estimates: list[Estimate]) -> None:
        """Estimates the map gained, to the planner (grown: module docstring)."""
        if estimates:
            assert self.planner is not None
            grow, most = self.estimate_growth, SPREAD_GROWTH
            self.planner.add_regions(regions_of(estimates, grow, most))

    def _safe_speed(self, theta: float, reading: float) -> float:
        """The largest speed (m/s) from which the robot stops, braking at ``max_acceleration``
        after one period at that speed, within the certified free space ahead: the length ``l``
        of the predicted path from here that stays inside the union of the free disks
        ``B(p_i, r_i - contact_margin)`` of its readings (at least the current one's radius),
        ``v T + v^2 / (2 a_max) = l - contact_margin``."""
        limits = self.limits
        free = max(0.0, reading - self.contact_margin)
        ahead = self._free_ahead(theta)
        reach = max(free, AHEAD_SHARE * ahead)
        return stopping_speed(reach, limits.max_acceleration, 1.0 / self.rate)

    def _free_ahead(self, theta: float) -> float:
        """Length (m) of the predicted path from heading ``theta`` (via frame) that stays within
        the free disks of the readings, up to :data:`.free_space.LOOKAHEAD` m."""
        if self.segment is None or theta == 0.0:
            return 0.0
        return free_length(
            self.controller.basis,
            self.terms,
            self.coefficients,
            theta,
            self.segment.via,  # a reflex switch keeps the frame of its segment
            self.position,
            (np.asarray(self.sensed.points), np.asarray(self.sensed.readings)),
            self.contact_margin,
        )

    def _closing(self, sensing: Readings) -> float:
        """How fast the reading fell over the last period, m/s (clipped to ``[0, |v|]``: the
        clearance is 1-Lipschitz)."""
        reading, previous = sensing.distance, self._previous_reading
        assert reading is not None
        self._previous_reading = reading
        if not (math.isfinite(reading) and math.isfinite(previous)):
            return 0.0
        return min(max(0.0, (previous - reading) / sensing.period), abs(sensing.applied[0]))

    def _rule(self) -> GuardedRule:
        return GuardedRule(
            self.controller,
            self.max_switches,
            self.depth_tolerance,
            self.limits.max_speed,
            self.theta_stop,
            min_beta=SWITCH_MIN_BETA,
            whole_segment=False,
        )

    def _brake_to_via(self, heading: float) -> None:
        """No segment to take over (time-optimal timing): the rest of this one's certified
        path, to rest at its via-pose."""
        if self.held is not None:
            theta = heading - self.psi
            self.held = self.held.to_via(theta, self.coefficients, self._turn_rate) or self.held

    def _plan(self, pose: Pose3, progress: float | None, taking_up: float | None = None) -> bool:
        """Plan the next segment over the sensed map from ``pose`` (odometry), beyond
        ``progress`` on the route (None: where the robot is on it); keep the current segment if
        none is found, or if, with ``taking_up`` (as ``bessel-planned``'s), the robot cannot take
        it up at its speed."""
        assert self.planner is not None
        self.plans += 1
        if progress is None:
            progress = self.planner.progress_at((pose[0], pose[1]), self._progress)
        self._progress = progress
        segment = self.planner.plan((pose[0], pose[1], pose[2]), progress)
        if segment is None and self.planner.route is not None:
            # The route was planned from elsewhere (before a reflex, or a map change): route
            # again from here.
            self.planner.route = None
            self._progress = 0.0
            segment = self.planner.plan((pose[0], pose[1], pose[2]), 0.0)
        if segment is None:
            self._wait = self.retry
            return False
        held = self.held
        if taking_up is not None and held is not None:
            if not held.takes_up(
                segment, taking_up, self.coefficients, self._turn_rate, 1.0 / self.rate
            ):
                return False
        self._failures = 0
        self._retreat_to = None
        self._drive(segment)
        return True

    def _retreat(self, pose: Pose3) -> None:
        """Where no segment to the goal is certified from a pose at rest: a segment back to the
        point :data:`RETREAT` m behind along the robot's own path (free: it was there), over the
        same sensed map; from there the goal is planned again (with a new heading)."""
        assert self.planner is not None
        points = np.asarray(self.sensed.points)
        if len(points) < 2:
            return
        back = np.hypot(*np.diff(points[::-1], axis=0).T).cumsum()
        index = int(np.searchsorted(back, RETREAT))
        if index >= len(back):
            return
        target = points[::-1][index + 1]
        point = (float(target[0]), float(target[1]))
        planner = Planner(self.planner.regions or (), point, None, self.terms, self.settings)
        self.plans += 1
        segment = planner.plan((pose[0], pose[1], pose[2]), 0.0)
        if segment is not None:
            self._failures = 0
            self._retreat_to = point
            self.retreats += 1
            self._drive(segment)

    def _drive(self, segment: Segment) -> None:
        """Drive ``segment`` from now on."""
        self.segment = segment
        self._drift = 0.0
        self.segments.append(segment)
        self.pieces.planned(segment, math.nan)
        self.coefficients = segment.coefficients.copy()
        self.psi = segment.via[2]
        self._set_gain(segment.theta0, segment.coefficients, same_frame=False)
        self._next = None
        if self._timing_limits is not None:
            self.held, self._next = timed_segment(
                segment,
                self.planner,
                self.controller.basis,
                self._progress,
                self._timing_limits,
                self._turn_rate,
                1.0 / self.rate,
            )

    def _set_gain(self, theta0: float, coefficients: FloatArray, same_frame: bool) -> None:
        """The time scale ``a`` (1/s, < 0) of the path from heading ``theta0`` (via frame) on:
        the limits hold along it (module docstring).  The boundary rule follows the controller;
        it keeps its switches' history within one via frame (after a reflex switch) only, since
        it compares their positions."""
        a = exponential_scale(theta0, coefficients, self.terms, self.limits, self.rate, SPEED_SHARE)
        self.controller = BesselController(a=a, beta=self.beta, terms=self.terms)
        previous = self.boundary
        rule = self._rule()
        if same_frame:
            rule.history, rule.in_cascade = previous.history, previous.in_cascade
        self.reflex.rule = rule

    def _refit(self, theta: float) -> float:
        """Correct ``C`` to the odometry position with the least change; the correction, m."""
        via = self.segment.via if self.segment else (0.0, 0.0, 0.0)
        self.coefficients, size = corrected_to(
            self.controller, self.terms, self.coefficients, via, theta, self.position
        )
        return size
