"""The avoidance modes (``[controller] avoidance``): what each is made of, and what runs it.

A mode is a Bessel controller composed of three parts (``docs/avoidance.md``): a **map** (none,
the scenario's regions given, or one it senses), a **segment source** (the start fit, or segments
planned over the map) and a **reflex** at a contact (the paper's eq. 6, or the guarded rule's
speed cap and cascade breaker).  :data:`AVOIDANCE` names the combinations the package runs; each
entry holds what the engines call:

* ``rule(scenario)``: the boundary rule of one run (:mod:`besselnav.avoidance.boundary`,
  :mod:`besselnav.avoidance.guarded`; a rule may remember the run's switches);
* ``loop``: for a mode with planned segments, its run loop over the analytic and ode engines'
  tracer (:func:`.planned.run_planned`), in place of the hybrid loop;
* which engines run it, and what it needs of a scenario (``min_terms``, ``needs_map``).

:func:`run_traced` is where the analytic and ode engines hand a run to its mode's loop;
:func:`check_mode` is what :func:`besselnav.engines.check` asks of a scenario's mode.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass

from .. import _validation as check
from ..avoidance.boundary import BoundaryRule, Rule
from ..avoidance.guarded import GuardedRule, peak_speed
from ..core.basis import BesselTypeBasis
from ..core.sensors import HeadingSensor
from ..result import SimulationResult
from ..scenario import Scenario
from .hybrid import Tracer, run_hybrid
from .planned import run_planned

#: ``rule(scenario)``: the boundary rule of one run.
RuleFactory = Callable[[Scenario], Rule]
#: ``loop(scenario, engine, trace, rule, progress)``: a mode's own run loop over an engine's
#: tracer, in place of the hybrid loop.
ModeLoop = Callable[
    [Scenario, str, Tracer, Rule, "Callable[[float], None] | None"], SimulationResult
]


def paper_rule(scenario: Scenario) -> Rule:
    """The paper's rule, with the settings' guards (:class:`.boundary.BoundaryRule`)."""
    settings = scenario.settings
    return BoundaryRule(scenario.controller, settings.max_switches, settings.depth_tolerance)


def guarded_rule(scenario: Scenario) -> Rule:
    """The guarded rule (:class:`besselnav.avoidance.guarded.GuardedRule`), its speed limit the
    drive's (``max_wheel_speed`` times the wheel radius) or, without a drive or with unlimited
    wheels, the largest speed of the path fitted at the start."""
    settings, controller = scenario.settings, scenario.controller
    limit = math.inf
    drive = scenario.drive
    if drive is not None:
        limit = drive.max_wheel_speed * drive.wheel_radius
    if not math.isfinite(limit):
        local = scenario.goal.to_goal_frame(scenario.start.position)
        theta0 = scenario.start.theta - scenario.goal.theta
        c = controller.fit(float(local[0]), float(local[1]), theta0)
        limit = peak_speed(controller, theta0, c, settings.theta_stop)
    return GuardedRule(
        controller, settings.max_switches, settings.depth_tolerance, limit, settings.theta_stop
    )


@dataclass(frozen=True, slots=True)
class AvoidanceMode:
    """One avoidance mode, ``[controller] avoidance`` (module docstring).

    Parameters
    ----------
    name : str
        The name scenarios use.
    summary : str
        One line on what it does.
    map, segments, reflex : str
        Its parts: ``"none"``, ``"given"`` or ``"sensed"``; ``"fit"`` or ``"planned"``;
        ``"paper"`` or ``"guarded"``.
    rule : callable or None
        Its :data:`RuleFactory`; None for a mode named but not available in this build (a
        scenario asking for it is refused).
    min_terms : int
        The fewest coefficients ``N`` it works with.
    batch : bool
        The batch kernel compiles its rule (only the paper's: :mod:`.batch` refuses the others).
    loop : callable or None
        A run loop that replaces the hybrid loop for this mode in the analytic and ode engines
        (a :data:`ModeLoop`; None: the hybrid loop, with the rule at each hit).
    engines : tuple of str or None
        The engines that run the mode (None: every engine).
    needs_map : bool
        It plans over the map of the regions with the Bessel basis's closed form: a scenario
        without regions is refused, and so is a basis other than ``bessel``.
    needs_limits : bool
        It keeps a speed from which it can brake within what it senses free: a scenario without
        a speed and an acceleration limit (``[robot.limits]``) is refused.
    """

    name: str
    summary: str
    map: str
    segments: str
    reflex: str
    rule: RuleFactory | None
    min_terms: int = 3
    batch: bool = False
    loop: ModeLoop | None = None
    engines: tuple[str, ...] | None = None
    needs_map: bool = False
    needs_limits: bool = False

    @property
    def available(self) -> bool:
        """Whether this build has the mode's rule (a scenario asking for one that has not is
        refused)."""
        return self.rule is not None


#: Every avoidance mode by name; :func:`besselnav.engines.check` validates ``avoidance`` here.
AVOIDANCE: dict[str, AvoidanceMode] = {
    mode.name: mode
    for mode in (
        AvoidanceMode(
            "paper",
            "eq. (6) at every hit, beta as given (the paper's switching law)",
            map="none",
            segments="fit",
            reflex="paper",
            rule=paper_rule,
            min_terms=2,  # no regions, no switch: N = 2 fits a start (Scenario checks the rest)
            batch=True,
        ),
        AvoidanceMode(
            "guarded",
            "eq. (6) with the speed after a switch capped and cascades broken (distance only)",
            map="none",
            segments="fit",
            reflex="guarded",
            rule=guarded_rule,
        ),
        AvoidanceMode(
            "planned",
            "segments certified clear on the map of the regions, chained along the shortest route",
            map="given",
            segments="planned",
            reflex="paper",  # a hit (a region the map lacks) takes the paper's switch
            rule=paper_rule,
            min_terms=3,  # the start fit's 2 equations leave N - 2 >= 1 free coordinates
            loop=run_planned,
            needs_map=True,
        ),
        AvoidanceMode(
            "sensed",
            "segments planned over a map the robot senses with its distance sensor "
            "(the benchmark's bessel-guarded)",
            map="sensed",
            segments="planned",
            reflex="guarded",
            rule=guarded_rule,
            engines=("sampled",),
            needs_limits=True,
        ),
    )
}


def register_avoidance(mode: AvoidanceMode) -> None:
    """Add ``mode`` to :data:`AVOIDANCE`, or replace the entry of its name."""
    AVOIDANCE[mode.name] = mode


def rule_for(scenario: Scenario) -> Rule:
    """A fresh boundary rule for one run of ``scenario``, of the mode its ``avoidance`` names."""
    rule = AVOIDANCE[scenario.avoidance].rule
    assert rule is not None, "check() refuses a mode not available in this build"
    return rule(scenario)


def run_traced(
    scenario: Scenario,
    engine: str,
    trace: Tracer,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Run ``scenario`` with segments traced by an engine's ``trace``: the hybrid loop of
    Theorem 1, or the mode's own loop (``planned``)."""
    mode = AVOIDANCE[scenario.avoidance]
    loop = mode.loop or run_hybrid
    return loop(scenario, engine, trace, rule_for(scenario), progress)


def check_mode(scenario: Scenario) -> None:
    """Refuse a scenario whose mode is unknown, not available in this build, or not given the
    terms, the engine, the regions or the basis it needs (:class:`ParameterError`)."""
    name = scenario.avoidance
    if not isinstance(name, str) or name not in AVOIDANCE:
        close = difflib.get_close_matches(str(name), list(AVOIDANCE), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        known = ", ".join(repr(m) for m in AVOIDANCE)
        raise check.ParameterError("avoidance", f"unknown mode {name!r}{hint}; known: {known}")
    mode = AVOIDANCE[name]
    if not mode.available:
        ready = ", ".join(repr(m.name) for m in AVOIDANCE.values() if m.available)
        raise check.ParameterError(
            "avoidance", f"{name!r} is not available in this build (available: {ready})"
        )
    if scenario.controller.terms < mode.min_terms:
        uses = (
            "the freedom of the start fit, 2 equations in N unknowns"
            if mode.needs_map
            else "the freedom of eq. 6, 3 equations in N unknowns"
        )
        raise check.ParameterError(
            "terms",
            f"must be >= {mode.min_terms} for avoidance {name!r} (it uses {uses}), "
            f"got {scenario.controller.terms}",
        )
    engine = scenario.settings.engine
    if mode.engines is not None and engine not in mode.engines:
        runs = " or ".join(repr(e) for e in mode.engines)
        raise check.ParameterError(
            "engine", f"avoidance {name!r} is not run by the {engine!r} engine (use {runs})"
        )
    if mode.needs_map and not scenario.regions:
        raise check.ParameterError(
            "regions",
            f"avoidance {name!r} plans over the map of the regions to avoid: give at least "
            "one [[obstacles]] region (or use avoidance 'paper')",
        )
    limits = scenario.limits
    if mode.needs_limits and not (
        math.isfinite(limits.max_speed) and math.isfinite(limits.max_acceleration)
    ):
        raise check.ParameterError(
            "limits",
            f"avoidance {name!r} needs the robot's max_speed and max_acceleration "
            "([robot.limits]): it drives only as fast as it can brake within what it senses free",
        )
    basis = scenario.controller.basis
    if (mode.needs_map or mode.segments == "planned") and not (
        isinstance(basis, BesselTypeBasis) and basis.models_motion
    ):
        raise check.ParameterError(
            "basis",
            f"avoidance {name!r} needs basis 'bessel' (its planner screens and certifies "
            f"eq. 1's closed form G(theta) C as the path driven), got {basis.name!r}",
        )
    if engine == "sampled" and mode.segments == "planned":
        _check_planned_inputs(scenario, mode)


def _check_planned_inputs(scenario: Scenario, mode: AvoidanceMode) -> None:
    """Refuse what a sampled robot on planned segments would not read: it re-plans where the
    paper's controller re-fits, and the ``planned`` mode is given its true pose with the map."""
    name = mode.name
    pose = "is given its true pose" if mode.map == "given" else "integrates its odometry"
    if scenario.feedback.refit:
        raise check.ParameterError(
            "feedback",
            f"avoidance {name!r} on the sampled engine re-plans (it {pose}); it has no re-fit "
            "(use feedback 'none')",
        )
    if scenario.sensors.position is not None:
        raise check.ParameterError(
            "sensors.position",
            f"avoidance {name!r} on the sampled engine {pose}: it reads no position sensor "
            "(remove [sensors.position])",
        )
    if mode.map == "given" and scenario.sensors.heading != HeadingSensor():
        raise check.ParameterError(
            "sensors.heading",
            f"avoidance {name!r} on the sampled engine is given its true pose with the map: it "
            "reads no heading sensor (remove [sensors.heading], or use avoidance 'sensed')",
        )


__all__ = [
    "AVOIDANCE",
    "AvoidanceMode",
    "ModeLoop",
    "RuleFactory",
    "check_mode",
    "guarded_rule",
    "paper_rule",
    "register_avoidance",
    "rule_for",
    "run_traced",
]
