"""Simulation engines, the one table of them, :data:`ENGINES`, and :func:`simulate`.

* ``analytic`` (:mod:`.analytic`): the closed form ``X(theta) = G(theta) C``, no time stepping;
  only for bases whose position model is their motion.
* ``ode`` (:mod:`.ode`): integrates eq. (2) with scipy's ``solve_ivp``; any basis.
* ``sampled`` (:mod:`.sampled`): the controller at a sample rate with zero-order hold, sensors
  and wheels, as a robot runs it, through the loop of :mod:`besselnav.loop`.

The analytic and ode engines trace segments for the hybrid loop (:mod:`.hybrid`) or, for a mode
with planned segments, that mode's loop (:func:`.modes.run_traced`); the rules every engine
follows (statuses, stopping and precision tests, tolerances) are in :mod:`besselnav.core.rules`.
The batch engine (:mod:`.batch`) runs the analytic method for arrays of start poses; it takes
arrays, not a scenario's start, so it is not in the table.

:data:`AVOIDANCE` (:mod:`.modes`) is the table of avoidance modes (``[controller] avoidance``).
:func:`check` is what a scenario must satisfy for its engine and its mode, beyond the fields a
:class:`besselnav.Scenario` validates itself; :func:`simulate` and the scenario-file reader ask it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .. import _validation as validation
from ..result import SimulationResult
from ..scenario import Scenario
from .analytic import simulate_analytic
from .modes import AVOIDANCE, AvoidanceMode, ModeLoop, RuleFactory, check_mode, register_avoidance
from .ode import simulate_ode
from .sampled import simulate_sampled

#: ``run(scenario, progress)``: what every engine's entry point is.
EngineRun = Callable[[Scenario, "Callable[[float], None] | None"], SimulationResult]


@dataclass(frozen=True, slots=True)
class Engine:
    """One engine, as the rest of the package sees it.

    Parameters
    ----------
    name : str
        The name scenarios use (``[simulation] engine``).
    summary : str
        One line on what it does.
    run : callable
        Its entry point, an :data:`EngineRun`.
    needs_motion_model : bool
        It traces ``X = G(theta) C``, so it needs a basis whose ``G`` is the path its ``H``
        drives (``Basis.models_motion``); :func:`check` refuses other bases.
    sampled : bool
        It runs the controller at ``rate`` with sensors and wheels: commands are held between
        samples, so the rate must exceed ``|a|``, and its summary reports that hardware.
    """

    name: str
    summary: str
    run: EngineRun
    needs_motion_model: bool = False
    sampled: bool = False


#: Every engine by name; :func:`check` validates a scenario's ``engine`` here.
ENGINES: dict[str, Engine] = {
    engine.name: engine
    for engine in (
        Engine(
            "analytic",
            "the closed form, no time stepping",
            simulate_analytic,
            needs_motion_model=True,
        ),
        Engine("ode", "integrates eq. (2) with scipy's solve_ivp", simulate_ode),
        Engine(
            "sampled",
            "the controller at a sample rate, with sensors and wheels",
            simulate_sampled,
            sampled=True,
        ),
    )
}


def check(scenario: Scenario) -> Scenario:
    """``scenario``, if its engine and its avoidance mode can run it; else a
    :class:`besselnav._validation.ParameterError` naming the key (``engine``, ``rate``,
    ``avoidance``, ``terms``, ``regions``, ``basis``, ``limits``, ``feedback`` or a sensor)."""
    name = scenario.settings.engine
    if name not in ENGINES:
        known = ", ".join(repr(e) for e in ENGINES)
        raise validation.ParameterError("engine", f"must be one of {known}, got {name!r}")
    engine = ENGINES[name]
    check_mode(scenario)
    if not engine.sampled and scenario.limits.any and scenario.timing == "exponential":
        # The time-optimal timing keeps the limits in every engine; the paper's law does not.
        raise validation.ParameterError(
            "limits",
            f"the body's limits are applied by the sampled engine only; the {name!r} engine "
            "drives the closed form's own speeds (use engine 'sampled', or [controller] "
            "timing = 'time-optimal')",
        )
    exponential = scenario.timing == "exponential"
    if engine.sampled and exponential and not scenario.settings.rate > -scenario.controller.a:
        # theta_(k+1) = (1 + a / rate) theta_k under zero-order hold: at rate <= |a| the held
        # turn rate overshoots theta = 0 within one period.  (A schedule's held mean command
        # brings the heading exactly to the schedule's at the next sample, whatever a is.)
        raise validation.ParameterError(
            "rate",
            f"must be > |a| = {-scenario.controller.a:g} Hz (one sample period must not turn the "
            f"robot past the goal heading), got {scenario.settings.rate}",
        )
    if engine.needs_motion_model and not scenario.controller.basis.models_motion:
        raise validation.ParameterError(
            "engine",
            f"{engine.name!r} needs a basis whose G(theta) C is the path it drives; basis "
            f"{scenario.controller.basis.name!r} is not (use engine 'ode')",
        )
    return scenario


def simulate(
    scenario: Scenario,
    engine: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Run ``scenario`` with its own engine, or with ``engine`` (a name in :data:`ENGINES`).

    Parameters
    ----------
    scenario : Scenario
        The problem, its fields validated at its construction.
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
    ParameterError
        A :class:`ValueError` naming the key, for an engine or avoidance mode that cannot run the
        scenario (:func:`check`).
    RuntimeError
        When the ode integrator fails; :class:`besselnav.core.switching.SingularSwitchError` at a
        switch where ``[G; H]`` lost rank; :class:`besselnav.core.hits.ResolutionError` when the
        first segment cannot be resolved in double precision.
    """
    if engine is not None and engine != scenario.settings.engine:
        scenario = scenario.replace_settings(engine=engine)
    check(scenario)
    return ENGINES[scenario.settings.engine].run(scenario, progress)


__all__ = [
    "AVOIDANCE",
    "ENGINES",
    "AvoidanceMode",
    "Engine",
    "EngineRun",
    "ModeLoop",
    "RuleFactory",
    "check",
    "register_avoidance",
    "simulate",
]
