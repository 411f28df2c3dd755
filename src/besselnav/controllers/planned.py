"""Bessel's controller on segments planned over a map it is given: ``bessel-planned``.

It is given the map at the start (``task.regions``) and its pose at every sample (the ``pose``
sensor), sees the regions within its sensing range (``surroundings``), and drives the segments of
:class:`besselnav.planning.planner.Planner`: each a closed-form path of eqs. (1) and (3) to a
via-pose, chosen from the start fit's family of solutions and certified clear of every region by
the planner's margin.  Its parts (``docs/avoidance.md``): the map **given**, segments
**planned**, the **paper's** reflex (:class:`.reflex.ContactReflex`).

* **Reset.**  The route over the map and the first segment from the start pose.
* **Each sample**, at heading ``theta = heading - psi`` (``psi`` the via heading):

  1. a region in sensing range that the map lacks is added to it, and the segment re-planned (a
     circle centred inside the known map, a laser return on a mapped region, is not lacking);
  2. the segment's ``C`` is corrected to the measured position with the least change
     (``G(theta) dC = X_measured - G(theta) C``, minimum norm): the drift of zero-order hold and
     of the acceleration limits (which change ``v`` and ``omega`` by one factor, and so the
     path's curvature) is taken out as it arises; a drift beyond half the margin re-plans.  The
     drift is the sum of the corrections since the segment began, on a robot that moves as a
     unicycle; on a robot seen to **slide** sideways (the pose's chord over a period across
     its middle heading by more than :data:`SLIDE_DETECTED`, 1 um: a unicycle's is zero to
     rounding, a skid-steer's pose point slides by millimetres in every turn) it is the largest
     distance of the corrected path's rest from the certified path (:func:`path_offset`), the
     quantity the certificate needs: the corrected path clears every region by the margin less
     it.  The sum also counts the corrections along the path (a robot that lags its turn rate
     reaches its position at another heading than the path's), which a sliding robot makes at
     every sample: summed, they re-planned a MuJoCo Jackal every two or three samples, each new
     segment taken up off the robot's motion (docs/physics.md).  On the exact unicycle the sum is
     kept: the distance there changed every recorded benchmark run and slowed some (the
     fixtures' random-circles case 3: 117 samples to the goal against 78), the sum's re-plans
     renewing the schedule from the measured state;
  3. **hand-over**: once ``|theta|`` falls to the segment's hand-over heading (the predicted
     path left to the via-pose is the planner's ``handover``), the next segment is planned from
     the measured pose; the last segment, to the goal, runs until the loop's goal tolerance;
  4. **contact fallback**: a distance reading below ``contact_margin`` (the margin was lost, as
     certification for the kinematic model does not cover everything the loop does) switches by
     the paper's law, eq. (6), under the contact rule
     (:class:`besselnav.avoidance.contact.ContactRule`) and the paper's boundary rule; once the
     reading is back above the margin, the next segment is planned;
  5. the command: on the **time-optimal** timing, the segment's schedule held for
     the period (:class:`.timed.HeldSchedule`: the fastest heading motion along the path the
     limits allow, to the hand-over heading at speed or to the goal at rest, each segment
     starting from the robot's turn rate); on the paper's **exponential** timing (the
     default: docs/timing.md says why), eq. (3),
     ``(u1, u2) = (a H(theta) C, a theta)``.  After a contact fallback's switch, eq. (3) with
     the segment's ``a``, the paper's law.

* **Time scale** of the exponential timing per segment, unless fixed (``gain``): as ``bessel``
  chooses it for its first segment and with the acceleration limits: ``|a| = min(v_max / max|w|,
  omega_max / |theta0|, rate / 2, sqrt(acc_max / max|dw/ds|), sqrt(turn_acc_max / |theta0|))``
  over the segment (``w = (H/a) C``, ``s = log|theta|``; ``du1/dt = a^2 dw/ds``,
  ``du2/dt = a^2 theta``).

Planning time per segment is recorded (``plan_ms``, the median in the counters as
``plan_us_median``); a segment that cannot be planned leaves the robot on its current one (or at
rest), trying again every ``retry`` samples.

Gains: ``N = 4``, ``beta = -5`` (the paper's), the planner's defaults
(:class:`besselnav.planning.planner.PlannerSettings`); ``contact_margin`` a quarter of the
planner's margin.  Not tuned on the held-out cases.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import _validation as check
from ..avoidance.boundary import BoundaryRule
from ..core.basis import Basis, FloatArray
from ..core.controller import BesselController
from ..core.obstacles import Circle, Region
from ..core.switching import SingularSystemError, minimum_norm_solution
from ..core.timing import TimingLimits
from ..loop.limits import MotionLimits
from ..loop.protocols import Task
from ..loop.sensors import POSE_AND_REGIONS, Pose3, Readings
from ..planning.planner import Planner, PlannerSettings, Segment
from .fitted import SwitchRecord
from .reflex import ContactReflex
from .timed import (
    Ahead,
    HeldSchedule,
    checked_timing,
    exponential_scale,
    timed_segment,
    timing_limits,
)

#: The planner's settings of ``bessel-planned``: its defaults but the margin, 0.02 m, which the
#: benchmark's tuning chose (:mod:`besselnav.bench.tuning`: margins 0.02, 0.04, 0.08 m x route
#: margins 0.1, 0.2 m on 30 held-out cases of each suite; 0.02 and 0.04 m at 0.1 m both reached
#: every goal, and the median time, 6.72 s against 6.85 s, chose 0.02 m).  The engines' planned
#: mode keeps :class:`PlannerSettings`' own 0.04 m.
TUNED_SETTINGS = PlannerSettings(margin=0.02)
#: Sideways displacement over one period (m) beyond which the robot is taken to slide
#: (:func:`slid`): a unicycle moves on the arc of its heading, so that its sideways displacement
#: is zero to rounding (1e-16 m); a skid-steer's pose point slides by millimetres.
SLIDE_DETECTED = 1e-6


class Pieces:
    """What a planned controller drove, piece by piece: every segment it planned and every
    switch it made, in order (what the sampled engine's result lists).  ``index`` counts the
    pieces less one: the controller's ``segment_index``, which the loop follows."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Forget every piece, segment and switch (a new run): ``index`` back to 0."""
        self.index = 0
        #: ``C`` of every piece, in the frame of its segment's via-pose.
        self.coefficients: list[FloatArray] = []
        #: Every switch of eq. (6).
        self.switches: list[SwitchRecord] = []
        #: ``(segment, planning time in s, index of its first piece)`` of every segment driven.
        self.plans: list[tuple[Segment, float, int]] = []

    def planned(self, segment: Segment, seconds: float) -> None:
        """A segment adopted after ``seconds`` (s) of planning: its ``C`` starts a new piece (the
        index moves on, except for the run's first piece) and the segment is listed with the index
        of that piece."""
        if self.coefficients:
            self.index += 1
        self.plans.append((segment, seconds, self.index))
        self.coefficients.append(segment.coefficients)

    def switched(
        self,
        k: int,
        theta: float,
        controller: BesselController,
        before: FloatArray,
        after: FloatArray,
        condition: float,
    ) -> None:
        """A switch of eq. (6) at sample ``k``: the coefficients ``after`` start a new piece, and
        the switch is recorded with the forward speeds of eq. (3) before and after.

        Parameters
        ----------
        k : int
            The sample of the switch.
        theta : float
            The heading at the switch, rad, in the frame of the segment's via-pose.
        controller : BesselController
            The segment's controller (its basis and gain give the forward speeds, m/s).
        before, after : ndarray, shape (N,)
            ``C`` before and after the switch.
        condition : float
            The condition number of the system eq. (6) solved.
        """
        self.index += 1
        self.coefficients.append(after)
        u1_before = float(controller.forward_speed(theta, before))
        u1_after = float(controller.forward_speed(theta, after))
        self.switches.append(SwitchRecord(k, theta, u1_before, u1_after, condition))


class PlannedBessel:
    """Planned segments of Bessel's controller (see the module docstring).

    Parameters
    ----------
    terms : int
        ``N``, >= 3.
    beta : float
        eq. (6)'s factor at a contact fallback, < 0.
    settings : PlannerSettings or None
        None: :data:`TUNED_SETTINGS` (the planner's defaults with the benchmark's tuned margin).
    contact_margin : float or None
        Reading (m) below which the fallback switches; None for a quarter of the margin.
    retry : int
        Samples between attempts when no segment could be planned.
    max_switches : int
    depth_tolerance : float
    gain : float or None
        A fixed heading gain ``a`` (1/s, < 0) for every segment; None: each segment's from the
        limits.
    timing : {"time-optimal", "exponential"}
        How fast each segment's path is driven (module docstring); ``gain`` applies to the
        exponential timing and to the pieces after a fallback switch.
    """

    name = "bessel-planned"
    sensors = POSE_AND_REGIONS
    map_given = True

    def __init__(
        self,
        terms: int = 4,
        beta: float = -5.0,
        settings: PlannerSettings | None = None,
        contact_margin: float | None = None,
        retry: int = 5,
        max_switches: int = 200,
        depth_tolerance: float = 1e-9,
        gain: float | None = None,
        timing: str = "time-optimal",
    ) -> None:
        self.terms = check.integer_at_least("terms", terms, 3)
        self.timing = checked_timing(timing)
        #: The time-optimal schedule of the segment driven (None on the exponential timing).
        self.held: HeldSchedule | None = None
        self.fixed_gain = None if gain is None else check.negative("gain", gain)
        self.beta = check.negative("beta", beta)
        self.settings = settings or TUNED_SETTINGS
        margin = self.settings.margin / 4 if contact_margin is None else contact_margin
        self.contact_margin = check.positive("contact_margin", margin)
        self.retry = check.integer_at_least("retry", retry, 1)
        self.max_switches = max_switches
        self.depth_tolerance = depth_tolerance
        self.ending: str | None = None
        self.controller = BesselController(a=-1.0, beta=beta, terms=terms)
        self.planner: Planner | None = None
        self.segment: Segment | None = None
        self.coefficients: FloatArray = np.zeros(terms)
        self.psi = 0.0
        self.limits = MotionLimits()
        self.rate = 1.0
        self.reflex = ContactReflex(BoundaryRule(self.controller, max_switches, depth_tolerance))
        self.switches = 0
        self.appeared = 0
        #: Planning time of every segment, s.
        self.plan_seconds: list[float] = []
        #: Every segment driven, in order.
        self.segments: list[Segment] = []
        #: ``(theta, C before, C after, beta)`` of every fallback switch (eq. 6).
        self.switch_log: list[tuple[float, FloatArray, FloatArray, float]] = []
        self.pieces = Pieces()
        self._known: set[tuple[float, float, float]] = set()
        self._known_others: list[Region] = []
        self._recovering = False
        self._wait = 0
        self._u1 = 0.0
        self._drift = 0.0
        #: Whether the robot was seen to slide sideways (:func:`slid`) in this run.
        self._slides = False
        self._pose: Pose3 = (0.0, 0.0, 0.0)
        self._progress = 0.0
        self._turn_rate = 0.0
        self._timing_limits: TimingLimits | None = None
        #: The segment planned ahead for the hand-over (time-optimal timing).
        self._next: Ahead | None = None

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task``: its counts, logs and pieces cleared, the reflex's contact
        rule started afresh, the planner built over the map it is given (``task.regions``) to the
        goal, and the route and first segment planned from the start pose (module docstring,
        *Reset*); on the time-optimal timing, the schedule's limits taken from ``task.limits``.

        Parameters
        ----------
        task : Task
            The run's start pose, goal, map, limits and rate.
        """
        case = task
        self.ending = None
        self.limits, self.rate = task.limits, task.rate
        self.reflex.forget()
        self.switches = self.appeared = 0
        self.plan_seconds, self.segments, self.switch_log = [], [], []
        self.pieces.clear()
        self._recovering, self._wait, self._u1 = False, 0, 0.0
        self._drift, self._progress = 0.0, 0.0
        self._slides, self._pose = False, task.start
        self._turn_rate = 0.0
        self.held, self._next = None, None
        self._timing_limits = timing_limits(task.limits) if self.timing == "time-optimal" else None
        regions = task.regions or ()
        self._known = {(c.x, c.y, c.radius) for c in regions if isinstance(c, Circle)}
        self._known_others = [r for r in regions if not isinstance(r, Circle)]
        self.planner = Planner(regions, case.goal, case.goal_theta, self.terms, self.settings)
        self.segment = None
        self._plan(case.start, 0.0)

    @property
    def segment_index(self) -> int:
        """The pieces driven less one (a new segment or a switch starts the next)."""
        return self.pieces.index

    @property
    def slides(self) -> bool:
        """Whether the robot was seen to slide sideways in this run (:func:`slid` beyond
        :data:`SLIDE_DETECTED` over a period): from then on the drift is the corrected path's
        distance from the certified one (module docstring)."""
        return self._slides

    @property
    def final(self) -> bool:
        """Whether it drives the last segment, the one to the goal (or none yet)."""
        return self.segment is None or self.segment.final

    def applied(self, k: int, v: float, command_v: float) -> None:
        """The speed the robot moved at over sample ``k`` (the contact rule's braking)."""
        self.reflex.applied(k, v, self._u1)

    def compute_command(self, sensing: Readings) -> tuple[float, float]:
        """The command at the sample of ``sensing``: the map's new regions, the correction to the
        measured position, the hand-over, the contact fallback and the command of the segment's
        timing (module docstring, *Each sample*).

        Parameters
        ----------
        sensing : Readings
            The sample's readings: its pose (m, m, rad) and distance reading (m) are needed, its
            surroundings (the regions in sensing range) are used where given.

        Returns
        -------
        tuple of float
            ``(u1, u2)``: forward speed, m/s, and turn rate, rad/s; ``(0, 0)`` at an ending of the
            reflex, or while no segment could be planned.
        """
        k = sensing.k
        pose = sensing.pose
        assert pose is not None and sensing.distance is not None
        self._turn_rate = sensing.applied[1]
        self._slides = self._slides or slid(self._pose, pose) > SLIDE_DETECTED
        self._pose = pose
        if sensing.surroundings is not None and self._new_regions(sensing):
            self._progress = 0.0
            self._plan(pose, 0.0)
        segment = self.segment
        if segment is None:
            self._wait -= 1
            if self._wait <= 0:
                self._plan(pose, None)
            if self.segment is None:
                return 0.0, 0.0
            segment = self.segment
        theta = pose[2] - self.psi
        reading = sensing.distance
        # The paper's law, eq. (6), where the certified margin was lost.
        judged = reading - self.contact_margin
        reaction = self.reflex.judge(
            k, judged, theta, self.coefficients, self.switches, sensing.applied[0]
        )
        if reaction.ending is not None:
            self.ending = reaction.ending
            return 0.0, 0.0
        if reaction.solution is not None:
            after = reaction.solution.coefficients
            self.switch_log.append((theta, self.coefficients, after, self.beta))
            self.pieces.switched(
                k, theta, self.controller, self.coefficients, after, reaction.solution.condition
            )
            self.coefficients = after
            self.switches += 1
            self._recovering = True
        elif self._recovering:
            if reading > self.settings.margin and self._plan(pose, None):
                self._recovering = False
        else:
            size = self._refit(theta, pose)
            if self._slides:
                # The robot slides sideways: the corrected path's distance from the certified one.
                self._drift = path_offset(
                    self.controller.basis,
                    self.terms,
                    self.coefficients,
                    segment.coefficients,
                    theta,
                    segment.theta0,
                )
            else:
                self._drift += size
            if self._drift > 0.5 * self.settings.margin:
                # Within the margin the corrected path is still clear: a new segment the robot
                # cannot take up at its speed waits, the robot braking along this one.
                within = self._drift <= self.settings.margin
                if not self._plan(pose, None, taking_up=theta if within else None):
                    self._to_via(theta)
            elif not segment.final and abs(theta) <= segment.handover:
                if self._next is not None:
                    # Planned ahead from the hand-over pose, its take-up within the limits.
                    self._adopt(self._next.segment, self._next.seconds)
                elif not self._plan(pose, None, taking_up=theta):
                    self._to_via(theta)
            theta = pose[2] - self.psi
        held = self.held
        if held is not None and not self._recovering and not held.past_end(theta):
            u1, u2 = held.command(theta, self.coefficients, sensing.period, sensing.applied)
        else:
            u1, u2 = self.controller.command(theta, self.coefficients)  # eq. (3)
        self._u1 = u1
        return u1, u2

    def _plan(self, pose: Pose3, progress: float | None, taking_up: float | None = None) -> bool:
        """Plan the next segment from ``pose``, beyond ``progress`` on the route (None: where the
        robot is on it, no farther back than the last plan's); keep the current segment if none
        is found, or if, on the time-optimal timing and with ``taking_up`` (the heading on the
        current segment: a hand-over, or a drift within the margin), the robot cannot take it up
        at its speed (:func:`.timed.takes_up`)."""
        assert self.planner is not None
        started = time.perf_counter()
        if progress is None:
            progress = self.planner.progress_at((pose[0], pose[1]), self._progress)
        self._progress = progress
        segment = self.planner.plan((pose[0], pose[1], pose[2]), progress)
        seconds = time.perf_counter() - started
        self.plan_seconds.append(seconds)
        if segment is None:
            self._wait = self.retry
            return False
        held = self.held
        if taking_up is not None and held is not None:
            if not held.takes_up(
                segment, taking_up, self.coefficients, self._turn_rate, 1.0 / self.rate
            ):
                return False
        self._adopt(segment, seconds)
        return True

    def _adopt(self, segment: Segment, seconds: float) -> None:
        """Drive ``segment`` (planned in ``seconds``) from now on; on the time-optimal timing,
        plan the next one ahead (:func:`.timed.plan_ahead`)."""
        self.pieces.planned(segment, seconds)
        self.segment = segment
        self._drift = 0.0
        self.segments.append(segment)
        self.coefficients = segment.coefficients.copy()
        self.psi = segment.via[2]
        a = self._gain(segment) if self.fixed_gain is None else self.fixed_gain
        self.controller = BesselController(a=a, beta=self.beta, terms=self.terms)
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
            if self._next is not None:
                self.plan_seconds.append(self._next.seconds)
        self.reflex.rule = BoundaryRule(self.controller, self.max_switches, self.depth_tolerance)

    def _to_via(self, theta: float) -> None:
        """No next segment at the hand-over: time the rest of this one's certified path to its
        via-pose, arriving at rest (its schedule ended at the hand-over heading at speed)."""
        if self.held is not None:
            self.held = self.held.to_via(theta, self.coefficients, self._turn_rate) or self.held

    def _gain(self, segment: Segment) -> float:
        """The segment's ``a`` (1/s, < 0): the limits hold along its whole path (docstring)."""
        return exponential_scale(
            segment.theta0, segment.coefficients, self.terms, self.limits, self.rate
        )

    def _refit(self, theta: float, pose: Pose3) -> float:
        """Correct ``C`` to the measured position with the least change; the correction, m."""
        via = self.segment.via if self.segment else (0.0, 0.0, 0.0)
        self.coefficients, size = corrected_to(
            self.controller, self.terms, self.coefficients, via, theta, (pose[0], pose[1])
        )
        return size

    def _new_regions(self, sensing: Readings) -> bool:
        """Add the sensed regions the map lacks; whether there were any."""
        seen = sensing.surroundings
        assert seen is not None and self.planner is not None
        new: list[Region] = []
        # A seen circle whose centre lies inside the known map is of an obstacle the map holds
        # (a laser return on a mapped region's boundary): nothing to add.  The oracle's circles
        # are the map's own, which the set of known circles already skips.
        centres = seen.centres
        known_map = self.planner.known_map
        inside = known_map.clearance(centres) < 0.0 if len(centres) else np.zeros(0, dtype=bool)
        for (x, y), r, explained in zip(
            centres.tolist(), seen.radii.tolist(), inside.tolist(), strict=True
        ):
            if not explained and (x, y, r) not in self._known:
                self._known.add((x, y, r))
                new.append(Circle(x, y, r))
        for region in seen.others:
            if all(region is not other and region != other for other in self._known_others):
                self._known_others.append(region)
                new.append(region)
        if new:
            self.appeared += len(new)
            self.planner.add_regions(tuple(new))
        return bool(new)

    def counters(self) -> dict[str, int]:
        """The run's counts so far: switches of the contact fallback, segments driven, planning
        attempts, regions that appeared (added to the map), and the median and largest planning
        time, µs."""
        plans = np.asarray(self.plan_seconds) * 1e6
        return {
            "switches": self.switches,
            "segments": len(self.segments),
            "plans": len(self.plan_seconds),
            "appeared": self.appeared,
            "plan_us_median": int(np.median(plans)) if plans.size else 0,
            "plan_us_max": int(plans.max()) if plans.size else 0,
        }


def corrected_to(
    controller: BesselController,
    terms: int,
    coefficients: FloatArray,
    via: tuple[float, float, float],
    theta: float,
    position: tuple[float, float],
) -> tuple[FloatArray, float]:
    """``C`` corrected with the least change (minimum norm) so that ``G(theta) C`` is
    ``position`` (world frame, m) in the frame of the segment's via-pose ``via``; with the
    correction's size, m (``inf``, and ``C`` unchanged, where ``G`` has lost rank)."""
    qx, qy, psi = via
    c, s = math.cos(psi), math.sin(psi)
    dx, dy = position[0] - qx, position[1] - qy
    measured = np.array([c * dx + s * dy, -s * dx + c * dy])
    g = controller.basis.position_matrix(theta, terms)
    residual = measured - g @ coefficients
    size = float(np.hypot(*residual))
    if size > 0.0:
        try:
            return coefficients + minimum_norm_solution(g, residual).coefficients, size
        except SingularSystemError:
            return coefficients, math.inf
    return coefficients, size


def slid(before: Pose3, after: Pose3) -> float:
    """The sideways part (m) of the displacement from pose ``before`` to pose ``after`` (m, m,
    rad): the chord's component across the heading halfway between the two.  A unicycle moves
    along the arc of its heading, whose chord lies along that middle heading: zero to rounding."""
    middle = 0.5 * (before[2] + after[2])
    dx, dy = after[0] - before[0], after[1] - before[1]
    return abs(-dx * math.sin(middle) + dy * math.cos(middle))


def path_offset(
    basis: Basis,
    terms: int,
    corrected: FloatArray,
    certified: FloatArray,
    theta: float,
    theta0: float,
    points: int = 64,
) -> float:
    """How far (m) the rest of the corrected path strays from the certified one: the largest
    distance from a point of ``corrected``'s path between the heading ``theta`` and the via
    heading to the path of ``certified`` from ``theta0`` to the via heading (rad, both in the via
    frame), each as a polyline of ``points`` and ``2 points`` headings.  The certified path clears
    every region by the margin, so the corrected one clears them by the margin less this."""
    ahead = basis.position_matrix(np.linspace(theta, 0.0, points), terms) @ corrected
    curve = basis.position_matrix(np.linspace(theta0, 0.0, 2 * points), terms) @ certified
    start, step = curve[:-1], np.diff(curve, axis=0)
    length2 = np.maximum(np.einsum("ij,ij->i", step, step), 1e-300)
    along = np.einsum("pij,ij->pi", ahead[:, None, :] - start[None], step) / length2
    nearest = start[None] + np.clip(along, 0.0, 1.0)[..., None] * step[None]
    gaps = np.linalg.norm(ahead[:, None, :] - nearest, axis=-1)
    return float(gaps.min(axis=1).max())
