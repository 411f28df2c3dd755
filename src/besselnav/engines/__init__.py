"""Simulation engines, and the one table of them, :data:`ENGINES`.

* ``analytic`` (:mod:`.analytic`): the closed form ``X(theta) = G(theta) C``, no time stepping;
  only for bases whose position model is their motion.
* ``ode`` (:mod:`.ode`): integrates eq. (2) with scipy's ``solve_ivp``; any basis.
* ``sampled`` (:mod:`.sampled`): the controller at a sample rate with zero-order hold, sensors
  and wheel limits, as a robot runs it; its own loop, not the hybrid one (it switches at the
  *measured* heading and carries sensor and wheel state across switches).

The analytic and ode engines trace segments for the hybrid loop (:mod:`.hybrid`); the rules
every engine follows (statuses, stopping and precision tests, tolerances) are in :mod:`.rules`.
The batch engine (:mod:`.batch`) runs the analytic method for arrays of start poses; it takes
arrays, not a scenario's start, so it is not in the table.

An engine's module loads when the engine first runs: this package is imported by the scenario
(which validates its engine against :data:`ENGINES`) and by the core modules (for
:mod:`.rules`), so it must not import them back at import time.

:data:`AVOIDANCE` is the table of avoidance modes (``[controller] avoidance``): each names the
module and factory of the boundary rule (:class:`.boundary.BoundaryRule` and its kin) that the
engines build for a run, loaded the same way, when first used.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import import_module
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    from ..result import SimulationResult
    from ..scenario import Scenario
    from .boundary import Rule
    from .hybrid import Tracer

#: ``run(scenario, progress)``: what every engine's entry point is.
EngineRun = Callable[["Scenario", "Callable[[float], None] | None"], "SimulationResult"]


@dataclass(frozen=True, slots=True)
class Engine:
    """One engine, as the rest of the package sees it.

    Parameters
    ----------
    name : str
        The name scenarios use (``[simulation] engine``).
    summary : str
        One line on what it does.
    module, function : str
        Where its entry point, an :data:`EngineRun`, lives (module relative to this package).
    needs_motion_model : bool
        It traces ``X = G(theta) C``, so it needs a basis whose ``G`` is the path its ``H``
        drives (``Basis.models_motion``); :class:`besselnav.Scenario` refuses other bases.
    sampled : bool
        It runs the controller at ``rate`` with sensors and wheels: commands are held between
        samples, so the rate must exceed ``|a|``, and its summary reports that hardware.
    """

    name: str
    summary: str
    module: str
    function: str
    needs_motion_model: bool = False
    sampled: bool = False

    def entry_point(self) -> EngineRun:
        """The engine's run function (its module is imported on first use)."""
        return cast(EngineRun, getattr(import_module(self.module, __name__), self.function))


#: Every engine by name; :class:`besselnav.SimulationSettings` validates its ``engine`` here.
ENGINES: dict[str, Engine] = {
    engine.name: engine
    for engine in (
        Engine(
            "analytic",
            "the closed form, no time stepping",
            ".analytic",
            "simulate_analytic",
            needs_motion_model=True,
        ),
        Engine("ode", "integrates eq. (2) with scipy's solve_ivp", ".ode", "simulate_ode"),
        Engine(
            "sampled",
            "the controller at a sample rate, with sensors and wheels",
            ".sampled",
            "simulate_sampled",
            sampled=True,
        ),
    )
}


#: ``factory(scenario)``: the boundary rule of one run (the interface :class:`.boundary.Rule`).
RuleFactory = Callable[["Scenario"], "Rule"]
#: ``loop(scenario, engine, trace, progress)``: a mode's own run loop over an engine's tracer
#: (:class:`.hybrid.Tracer`), in place of the hybrid loop (``planned``: :mod:`.planned`).
ModeLoop = Callable[
    ["Scenario", str, "Tracer", "Callable[[float], None] | None"], "SimulationResult"
]


@dataclass(frozen=True, slots=True)
class AvoidanceMode:
    """One avoidance mode, ``[controller] avoidance`` (``docs/avoidance.md``).

    Parameters
    ----------
    name : str
        The name scenarios use.
    summary : str
        One line on what it does.
    module, factory : str or None
        Where its :data:`RuleFactory` lives (module relative to this package); ``module`` None
        for a mode named but not available in this build (a scenario asking for it is refused).
    min_terms : int
        The fewest coefficients ``N`` it works with (a mode that uses the freedom of eq. 6
        needs more than its 3 equations).
    batch : bool
        The batch kernel compiles its rule (only the paper's: :mod:`.batch` refuses the others).
    loop : str
        ``"module.function"`` of a run loop that replaces the hybrid loop for this mode (a
        :data:`ModeLoop`; empty: the hybrid loop, with the rule at each hit).
    engines : tuple of str or None
        The engines that run the mode (None: every engine); :class:`besselnav.Scenario` refuses
        the others.
    needs_map : bool
        It plans over the map of the regions with the Bessel basis's closed form: a scenario
        without regions is refused, and so is a basis other than ``bessel`` (the planner screens
        with eq. 1's ``J_n``, and certifies ``G(theta) C`` as the path driven).
    """

    name: str
    summary: str
    module: str | None
    factory: str = ""
    min_terms: int = 3
    batch: bool = False
    loop: str = ""
    engines: tuple[str, ...] | None = None
    needs_map: bool = False

    @property
    def available(self) -> bool:
        return self.module is not None

    def rule_factory(self) -> RuleFactory:
        """The mode's rule factory (its module is imported on first use)."""
        if self.module is None:
            raise RuntimeError(f"avoidance {self.name!r} is not available in this build")
        target: object = import_module(self.module, __name__)
        for name in self.factory.split("."):  # "Class.method" as well as "function"
            target = getattr(target, name)
        return cast(RuleFactory, target)

    def loop_function(self) -> ModeLoop:
        """The mode's own run loop (its module is imported on first use)."""
        module, _, function = self.loop.rpartition(".")
        return cast(ModeLoop, getattr(import_module(module, __name__), function))


#: Every avoidance mode by name; :class:`besselnav.Scenario` validates ``avoidance`` here.
AVOIDANCE: dict[str, AvoidanceMode] = {
    mode.name: mode
    for mode in (
        AvoidanceMode(
            "paper",
            "eq. (6) at every hit, beta as given (the paper's switching law)",
            ".boundary",
            "BoundaryRule.of",
            min_terms=2,  # no regions, no switch: N = 2 fits a start (Scenario checks the rest)
            batch=True,
        ),
        AvoidanceMode(
            "guarded",
            "eq. (6) with the speed after a switch capped and cascades broken (distance only)",
            ".guarded",
            "GuardedRule.of",
        ),
        AvoidanceMode(
            "planned",
            "segments certified clear on the map of the regions, chained along the shortest route",
            ".boundary",  # a hit (a region the map lacks) takes the paper's switch
            "BoundaryRule.of",
            min_terms=3,  # the start fit's 2 equations leave N - 2 >= 1 free coordinates
            loop=".planned.run_planned",
            engines=("analytic", "ode"),
            needs_map=True,
        ),
    )
}


def register_avoidance(mode: AvoidanceMode) -> None:
    """Add ``mode`` to :data:`AVOIDANCE`, or replace the entry of its name (a mode's module
    makes itself available this way; the table's entry keeps the name known before)."""
    AVOIDANCE[mode.name] = mode


def simulate(
    scenario: Scenario,
    engine: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Run ``scenario`` with its own engine, or with ``engine`` (a name in :data:`ENGINES`).

    Parameters
    ----------
    scenario : Scenario
        The problem, validated at its construction.
    engine : str, optional
        ``"analytic"``, ``"ode"`` or ``"sampled"``; default the scenario's own.
    progress : callable, optional
        Called with the fraction of the run done (0 to 1), after each segment and, in the ode
        engine, after each integrator step.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For an unknown engine, or the analytic engine with a basis that does not model its motion.
    RuntimeError
        When the ode integrator fails; :class:`besselnav.core.switching.SingularSwitchError` at a
        switch where ``[G; H]`` lost rank; :class:`besselnav.core.hits.ResolutionError` when the
        first segment cannot be resolved in double precision.
    """
    if engine is not None and engine != scenario.settings.engine:
        scenario = scenario.replace_settings(engine=engine)  # validates the combination
    return ENGINES[scenario.settings.engine].entry_point()(scenario, progress)


__all__ = [
    "AVOIDANCE",
    "ENGINES",
    "AvoidanceMode",
    "Engine",
    "EngineRun",
    "ModeLoop",
    "RuleFactory",
    "register_avoidance",
    "simulate",
]
