"""The ``planned`` avoidance mode's run loop, for the analytic and ode engines.

In place of the hybrid loop's one goal-frame problem, a chain of them (``docs/avoidance.md``,
"planned"):

1. :class:`besselnav.planning.planner.Planner` plans from the robot's pose over the map (the
   scenario's regions as given: a scenario models no robot body, so there is no radius to grow
   them by), towards the scenario's goal pose, with the controller's ``N`` and basis.  Its
   segment is a via-pose ``(q, psi)``, a start heading ``theta0`` and a ``C`` in the via-pose's
   frame.
2. The engine's tracer (:class:`.hybrid.Tracer`) traces the segment as a goal-frame problem whose
   goal is the via-pose: ``theta`` from ``theta0`` to the segment's hand-over heading, or to
   ``theta_stop`` for the last segment (the one to the goal), against the scenario's regions.
   Every segment runs at the scenario's ``a``: ``theta(t) = theta0 exp(a (t - t_k))`` from the
   time ``t_k`` it starts (the path is a function of ``theta`` alone, so ``a`` only sets time).
3. At the hand-over the next segment is planned from the end state, beyond the route length
   already covered, until the last segment reaches ``theta_stop``.
4. A boundary hit (only possible for a region the map lacks, or from a numerical margin the
   certificate does not cover) takes the paper's switch, :meth:`.boundary.BoundaryRule.at_hit`;
   the region is added to the map if it lacked it, and the switched path is traced on in the
   same frame (a hit again switches again) until its clearance is back at the planner's margin
   (at the first of :data:`BACK_SAMPLES` times along it), where the next segment is planned; a
   switched path that never regains the margin runs to the segment's end heading.
5. A pose from which no segment is certified ends the run ``stuck`` (so does a run that has
   planned :data:`MAX_PLANS` segments without reaching the goal).

The result is an ordinary :class:`besselnav.SimulationResult` in world coordinates; each of its
``coefficients`` is in its own segment's via-pose frame (the ``planned`` entry of the summary
lists the via-poses), and ``u2 = a (theta - psi)`` with ``psi`` that segment's via heading.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..avoidance.boundary import Rule
from ..core.frames import Goal, Pose
from ..core.hits import ResolutionError
from ..core.obstacles import Region
from ..core.rules import PRECISION_LOST, STATUS_NAMES, STUCK, end_status
from ..result import SimulationResult, SwitchEvent
from ..scenario import Scenario
from .hybrid import LocalProblem, Rising, Tracer
from .traced_result import Piece, Segment, final_distance_of, traced_result

if TYPE_CHECKING:
    from ..planning.planner import Planner
    from ..planning.planner import Segment as Plan

#: Samples along a switched path at which its clearance is read, to plan again once it has the
#: planner's margin back (the benchmark's controller plans again at the first such reading).
BACK_SAMPLES = 512
#: How much further (in ``log|theta|``) the current path is driven before planning again, when
#: no segment could be certified.
RETRY_STEP = 0.1
#: Most segments one run plans: a run that has not reached the goal by then ends ``stuck``.
MAX_PLANS = 1000


def run_planned(
    scenario: Scenario,
    engine: str,
    trace: Tracer,
    rule: Rule,
    progress: Callable[[float], None] | None = None,
    known: tuple[Region, ...] | None = None,
) -> SimulationResult:
    """Run ``scenario`` under the planned mode with segments traced by ``trace``.

    Parameters
    ----------
    scenario : Scenario
        Validated: ``avoidance = "planned"``, at least one region, ``N >= 3``.
    engine : str
        The engine's name, for the result.
    trace : Tracer
        The engine's tracer (``analytic``: the closed form; ``ode``: eq. 2 integrated).
    rule : Rule
        What happens at a hit (the mode's: the paper's switch).
    progress : callable, optional
        Gets the share of the route covered after each piece (rising, 1 at the end).
    known : tuple of Region, optional
        The planner's map; default the scenario's regions.  A map that lacks a region is how a
        hit (and the paper's switch at it) comes about: the tracer always meets every region.
    """
    run = _PlannedRun(scenario, trace, rule, progress, known)
    run.drive()
    return traced_result(
        scenario,
        engine,
        run.status,
        run.pieces,
        run.events,
        final_distance_of(scenario, run.pieces),
        _summary(run.pieces, run.plans, run.planner),
    )


class _PlannedRun:
    """One run's state: the planner, what has been traced, and the path being driven."""

    def __init__(
        self,
        scenario: Scenario,
        trace: Tracer,
        rule: Rule,
        progress: Callable[[float], None] | None,
        known: tuple[Region, ...] | None,
    ) -> None:
        goal = scenario.goal
        self.scenario, self.trace = scenario, trace
        self.report = None if progress is None else Rising(progress)
        # Here, when a planned run starts: the planner's screening is compiled (numba), which
        # `import besselnav` and the command line's start should not load.
        from ..planning.planner import Planner, PlannerSettings

        self.planner = Planner(
            scenario.regions if known is None else tuple(known),
            (goal.x, goal.y),
            goal.theta,
            scenario.controller.terms,
            PlannerSettings(exact_goal_heading=True),  # the goal pose's heading, not the lattice's
            basis=scenario.controller.basis,
        )
        self.rule = rule  # the mode's rule at a hit: the paper's switch
        self.plans: list[Plan] = []
        self.pieces: list[Piece] = []
        self.events: list[SwitchEvent] = []
        self.status = ""
        self.t = 0.0
        # The path being driven: its problem (frame and end heading), state and coefficients.
        self.problem: LocalProblem | None = None
        self.frame = goal
        self.theta, self.position, self.coefficients = 0.0, np.zeros(2), np.zeros(0)

    def drive(self) -> None:
        """Plan, trace, hand over, until the run ends (its status set)."""
        scenario = self.scenario
        goal = scenario.goal
        pose = (scenario.start.x, scenario.start.y, scenario.start.theta)
        covered = 0.0
        while not self.status:
            plan = self.planner.plan(pose, covered) if len(self.plans) < MAX_PLANS else None
            if plan is None:
                # Keep on the current path (none at the start) and try again a little later, as
                # the benchmark's controller does; at that path's end the run is stuck.
                if not self._extend():
                    final = bool(self.plans) and self.plans[-1].final
                    end = self.frame.to_world(self.position)
                    distance = float(np.hypot(*(end - goal.position)))
                    code = end_status(distance, goal.tolerance) if final else STUCK
                    self.status = self.status or STATUS_NAMES[code]
                    break
            else:
                self.plans.append(plan)
                self.frame = Goal(*plan.via, tolerance=goal.tolerance)
                self.problem = _segment_problem(scenario, pose, plan, self.frame, self.t)
                self.theta, self.position = plan.theta0, self.problem.start_position
                self.coefficients = plan.coefficients
                regained = self._follow(self.problem, switched=False)
                if self.status:
                    break
                if plan.final and not regained:
                    end = self.frame.to_world(self.position)
                    distance = float(np.hypot(*(end - goal.position)))
                    self.status = STATUS_NAMES[end_status(distance, goal.tolerance)]
                    break
            end = self.frame.to_world(self.position)
            pose = (float(end[0]), float(end[1]), self.theta + self.frame.theta)
            covered = self.planner.progress_at((pose[0], pose[1]), covered)  # never back
            route = self.planner.route
            if self.report is not None and route is not None and route.length > 0.0:
                self.report(min(1.0, covered / route.length))
        if self.report is not None:
            self.report(1.0)

    def _extend(self) -> bool:
        """Trace the current path :data:`RETRY_STEP` further in ``log|theta|``, past a hand-over
        towards its via-pose but not beyond ``theta_stop``; False if there is none or it has
        ended (there, or at a status)."""
        problem = self.problem
        if problem is None or self.status:
            return False
        end_heading = self.scenario.settings.theta_stop
        if abs(self.theta) <= end_heading * (1.0 + 1e-12):
            return False
        a = problem.scenario.controller.a
        step = min(RETRY_STEP, math.log(abs(self.theta) / end_heading))
        problem = _until(problem, self.t + step / -a, self.t, self.theta)
        self._follow(problem, switched=False)
        return not self.status

    def _follow(self, problem: LocalProblem, switched: bool) -> bool:
        """Trace the current path in ``problem``: to its end heading, or after a hit (the paper's
        switch) until its clearance is the planner's margin again.  Whether that margin was
        regained (the next segment is then planned from there); ``status`` set if the run ended."""
        trace, rule, controller = self.trace, self.rule, self.scenario.controller
        while True:
            try:
                traced = trace(problem, self.t, self.theta, self.position, self.coefficients)
                back = (
                    _back_beyond(traced, problem, self.planner.settings.margin)
                    if switched
                    else None
                )
                if back is not None:  # the next segment is planned from there
                    short = _until(problem, back, self.t, self.theta)
                    traced = trace(short, self.t, self.theta, self.position, self.coefficients)
            except ResolutionError:
                # Double precision is exhausted (see ResolutionError); what was traced stands,
                # and the switch into the path that could not be traced never took effect.
                if not self.pieces:
                    raise
                if switched:
                    self.events.pop()
                self.status = STATUS_NAMES[PRECISION_LOST]
                return False
            self.pieces.append(Piece(traced, self.frame, len(self.plans) - 1))
            self.t, self.theta, self.position = traced.t_end, traced.end_theta, traced.end_position
            if back is not None:
                return True
            if not traced.hit:
                return False
            outcome = rule.at_hit(
                self.theta, self.coefficients, len(self.events),
                rule.root_uncertainty(self.theta, self.coefficients),
            )  # fmt: skip
            if outcome.solution is None:
                self.status = str(outcome.status)
                return False
            solution = outcome.solution
            hit = self.frame.to_world(self.position)
            obstacle = problem.nearest_region(self.position)
            self.events.append(
                SwitchEvent(
                    t=self.t,
                    theta=self.theta + self.frame.theta,
                    x=float(hit[0]),
                    y=float(hit[1]),
                    u1_before=float(controller.forward_speed(self.theta, self.coefficients)),
                    u1_after=float(controller.forward_speed(self.theta, solution.coefficients)),
                    obstacle=obstacle,
                    condition=solution.condition,
                )
            )
            region = self.scenario.regions[obstacle]
            if region not in self.planner.map.regions:
                self.planner.add_regions((region,))  # the robot has met it: the map has it now
            self.coefficients, switched = solution.coefficients, True


def _segment_problem(
    scenario: Scenario, pose: tuple[float, float, float], plan: Plan, frame: Goal, t: float
) -> LocalProblem:
    """The goal-frame problem of one segment: from ``pose`` to the via-pose ``frame``, ``theta``
    from ``plan.theta0`` to the hand-over heading (the last segment: to ``theta_stop``),
    starting at time ``t``."""
    settings = scenario.settings
    end = settings.theta_stop if plan.final else plan.handover
    local = dataclasses.replace(
        scenario,
        start=Pose(*pose),
        goal=frame,
        settings=dataclasses.replace(settings, theta_stop=end),
        avoidance="paper",  # the segment alone is the paper's problem; the chain is this module's
    )
    problem = LocalProblem.from_scenario(local)
    # The plan's C was fitted at its theta0 exactly (the pose's heading less psi is theta0 to
    # rounding); theta(t) = theta0 exp(a (t - t_k)) reaches the end heading at t_stop.
    duration = math.log(end / abs(plan.theta0)) / scenario.controller.a
    return dataclasses.replace(problem, start_theta=plan.theta0, t_stop=t + duration)


def _back_beyond(traced: Segment, problem: LocalProblem, margin: float) -> float | None:
    """The first time (of :data:`BACK_SAMPLES` along ``traced``, a switched path) at which the
    clearance is ``margin`` again, or None: from there a segment can be certified again."""
    times = np.linspace(traced.t_start, traced.t_end, BACK_SAMPLES)[1:]
    local, _theta = traced.evaluate(times)
    beyond = np.flatnonzero(problem.clearance(local) >= margin)
    return float(times[beyond[0]]) if beyond.size else None


def _until(problem: LocalProblem, t_end: float, t: float, theta: float) -> LocalProblem:
    """``problem`` ending at ``t_end`` instead, for a path at heading ``theta`` at time ``t``."""
    a = problem.scenario.controller.a
    heading = abs(theta) * math.exp(a * (t_end - t))
    return dataclasses.replace(
        problem, scenario=problem.scenario.replace_settings(theta_stop=heading), t_stop=t_end
    )


def _finite(value: float) -> float | None:
    # JSON has no infinity: a segment with no region within its reach has no clearance bound.
    return value if math.isfinite(value) else None


def _summary(pieces: list[Piece], plans: list[Plan], planner: Planner) -> dict[str, Any]:
    """The summary's ``planned`` entry: each segment as planned, and the planning times."""
    first_piece: dict[int, int] = {}
    for k, piece in enumerate(pieces):
        first_piece.setdefault(piece.plan, k)
    milliseconds = [1e3 * plan.seconds for plan in plans]
    return {
        "map_regions": len(planner.map.regions),
        "route_length": None if planner.route is None else planner.route.length,
        "segments": [
            {
                "via": list(plan.via),
                "theta0": plan.theta0,
                "handover": plan.handover,
                "final": plan.final,
                "certified_clearance": _finite(plan.bound),  # inf: no region near it
                "predicted_length": plan.length,
                "first_piece": first_piece.get(k),
                "planning_ms": ms,
            }
            for k, (plan, ms) in enumerate(zip(plans, milliseconds, strict=True))
        ],
        "planning_ms": {
            "median": float(np.median(milliseconds)) if milliseconds else None,
            "max": max(milliseconds, default=None),
            "total": float(sum(milliseconds)),
        },
    }
