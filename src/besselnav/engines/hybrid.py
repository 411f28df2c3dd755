"""The hybrid loop of the analytic and ode engines: trace a segment, switch at its hit, repeat
(Theorem 1).

An engine only has to say how one trajectory piece is traced (:class:`Tracer`); fitting ``C(0)``,
applying the switching law of eq. (6), stopping, sampling and summarising happen here, the same
way for both, which is what lets the engines be compared one against another.  The tests that
end a run, and its statuses, come from :mod:`.rules`, as in the batch kernel
(:mod:`.batch.hybrid`, this loop compiled); what happens at a hit (switch by eq. 6, or end with
which status) is :class:`.boundary.BoundaryRule`'s decision, which the sampled engine asks too
(it runs its own loop: it switches at the measured heading).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from .._moved import moved
from ..avoidance.boundary import Rule
from ..core.basis import FloatArray
from ..core.frames import Goal
from ..core.hits import ResolutionError
from ..core.obstacles import Region, RegionSet
from ..core.rules import PRECISION_LOST, STATUS_NAMES, end_status
from ..result import SimulationResult, SwitchEvent
from ..scenario import Scenario
from .traced_result import Piece, Segment, traced_result


def _in_goal_frame(regions: tuple[Region, ...], goal: Goal) -> tuple[Region, ...]:
    """The regions in ``goal``'s frame; as they are for the origin's pose (no work per region:
    a world of a thousand circles)."""
    if (goal.x, goal.y, goal.theta) == (0.0, 0.0, 0.0):
        return tuple(regions)
    return tuple(region.in_goal_frame(goal) for region in regions)


@dataclass(frozen=True)
class LocalProblem:
    """A scenario seen from the goal: the frame the controller works in."""

    scenario: Scenario
    start_position: FloatArray
    start_theta: float
    regions: tuple[Region, ...]  # goal frame
    t_stop: float
    progress: Callable[[float], None] | None = None

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, progress: Callable[[float], None] | None = None
    ) -> LocalProblem:
        """The scenario in its goal's frame: the start position and heading relative to the goal,
        the regions moved into that frame, and ``t_stop``, s, the time at which ``|theta|`` falls to
        ``theta_stop`` under eq. (3), ``theta(t) = theta0 exp(a t)``.

        Parameters
        ----------
        scenario : Scenario
            The scenario to run.
        progress : callable or None
            Called with the fraction of ``t_stop`` done (:meth:`report`).
        """
        goal = scenario.goal
        theta0 = scenario.start.theta - goal.theta
        # theta(t) = theta0 exp(a t) (eq. 3), so |theta| reaches theta_stop at a known time.
        t_stop = math.log(scenario.settings.theta_stop / abs(theta0)) / scenario.controller.a
        return cls(
            scenario,
            goal.to_goal_frame(scenario.start.position),
            theta0,
            _in_goal_frame(scenario.regions, goal),
            t_stop,
            progress,
        )

    def report(self, t: float) -> None:
        """Tell the progress callback, if any, how far the run has come (time to ``t_stop``)."""
        if self.progress is not None:
            self.progress(min(1.0, t / self.t_stop))

    def clearance(self, points: FloatArray) -> FloatArray:
        """Smallest clearance to any region at goal-frame ``points (..., 2)`` (+inf if none)."""
        return self.packed.clearance(points)

    @functools.cached_property
    def packed(self) -> RegionSet:
        """The goal-frame regions with their circles packed: a world of hundreds of circles
        costs about what a few do (``benchmarks/bench_regions.py``)."""
        return RegionSet(self.regions)

    def nearest_region(self, point: FloatArray) -> int:
        """The index in :attr:`regions` of the region nearest the goal-frame point ``point`` (shape
        ``(2,)``, m): the lowest clearance, the first on a tie."""
        return self.packed.nearest(point)


class Tracer(Protocol):
    """What traces one segment of the hybrid loop: the analytic engine's closed form or the ode
    engine's integration, from a state to the segment's first boundary hit or its end.
    """

    def __call__(
        self,
        problem: LocalProblem,
        t_start: float,
        theta_start: float,
        position_start: FloatArray,
        coefficients: FloatArray,
    ) -> Segment:
        """Trace from the given state until the first boundary hit or ``problem.t_stop``."""
        ...


def run_hybrid(
    scenario: Scenario,
    engine: str,
    trace: Tracer,
    rule: Rule,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Simulate ``scenario`` with segments traced by ``trace`` and ``rule`` at every hit (a fresh
    one: a rule may remember the run's switches); ``progress`` gets fractions done.

    A mode with a run loop of its own (``planned``) runs that loop over the same tracer instead
    (:func:`.modes.run_traced` decides).
    """
    problem = LocalProblem.from_scenario(scenario, None if progress is None else Rising(progress))
    controller, goal = scenario.controller, scenario.goal

    x0, y0 = problem.start_position
    coefficients = controller.fit(float(x0), float(y0), problem.start_theta)
    t, theta, position = 0.0, problem.start_theta, problem.start_position
    segments: list[Segment] = []
    events: list[SwitchEvent] = []
    status = ""
    untraced_switch = False  # the last switch led into a segment that could not be traced
    while True:
        try:
            segment = trace(problem, t, theta, position, coefficients)
        except ResolutionError:
            # Double precision is exhausted (see ResolutionError); what was traced stands.
            if not segments:
                raise
            status, untraced_switch = STATUS_NAMES[PRECISION_LOST], True
            break
        segments.append(segment)
        problem.report(segment.t_end)
        if not segment.hit:
            break
        theta_hit = segment.end_theta
        uncertainty = rule.root_uncertainty(theta_hit, coefficients)
        outcome = rule.at_hit(theta_hit, coefficients, len(events), uncertainty)
        if outcome.solution is None:
            status = str(outcome.status)
            break
        switched = outcome.solution
        hit_world = goal.to_world(segment.end_position)
        events.append(
            SwitchEvent(
                t=segment.t_end,
                theta=theta_hit + goal.theta,
                x=float(hit_world[0]),
                y=float(hit_world[1]),
                u1_before=float(controller.forward_speed(theta_hit, coefficients)),
                u1_after=float(controller.forward_speed(theta_hit, switched.coefficients)),
                obstacle=problem.nearest_region(segment.end_position),
                condition=switched.condition,
            )
        )
        t, theta, position = segment.t_end, theta_hit, segment.end_position
        coefficients = switched.coefficients

    if untraced_switch and events:
        events.pop()  # the switch into the segment that could not be traced never took effect
    final_distance = float(np.hypot(*segments[-1].end_position))
    problem.report(problem.t_stop)
    if not status:
        status = STATUS_NAMES[end_status(final_distance, goal.tolerance)]
    frame = scenario.goal
    return traced_result(
        scenario, engine, status, [Piece(s, frame) for s in segments], events, final_distance
    )


class Rising:
    """Passes on only new highs: an integrator's trial steps can run past a hit found later."""

    def __init__(self, report: Callable[[float], None]) -> None:
        self.report, self.best = report, -1.0

    def __call__(self, fraction: float) -> None:
        if fraction > self.best:
            self.best = fraction
            self.report(fraction)


if not TYPE_CHECKING:  # moved with the one assembly of the traced engines' results
    __getattr__ = moved(__name__, {"sample_counts": "besselnav.engines.traced_result"})
