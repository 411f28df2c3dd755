"""Simulation engines: each traces trajectory pieces, the hybrid loop (:mod:`.hybrid`) the rest.

* ``analytic`` (:mod:`.analytic`): the closed form ``X(theta) = G(theta) C``, no time stepping;
  only for bases whose position model is their motion.
* ``ode`` (:mod:`.ode`): integrates eq. (2) with scipy's ``solve_ivp``; any basis.
* ``sampled`` (:mod:`.sampled`): the controller at a sample rate with zero-order hold, sensors
  and wheel limits, as a robot runs it; its own loop, not the hybrid one (it switches at the
  *measured* heading and carries sensor and wheel state across switches).
"""

from __future__ import annotations

from collections.abc import Callable

from ..result import SimulationResult
from ..scenario import Scenario
from .analytic import trace_analytic
from .hybrid import Tracer, run_hybrid
from .ode import trace_ode
from .sampled import simulate_sampled

TRACERS: dict[str, Tracer] = {"analytic": trace_analytic, "ode": trace_ode}


def simulate(
    scenario: Scenario,
    engine: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Run ``scenario`` with its own engine, or with ``engine`` (``"analytic"``, ``"ode"`` or
    ``"sampled"``).

    ``progress``, if given, is called with the fraction of the run done (0 to 1), after each
    segment and, in the ode engine, after each integrator step.

    Raises
    ------
    ValueError
        For an unknown engine, or the analytic engine with a basis that does not model its motion.
    RuntimeError
        When the ode integrator fails.
    """
    if engine is not None and engine != scenario.settings.engine:
        scenario = scenario.replace_settings(engine=engine)  # validates the combination
    name = scenario.settings.engine
    if name == "sampled":
        return simulate_sampled(scenario, progress)
    return run_hybrid(scenario, name, TRACERS[name], progress)


__all__ = ["TRACERS", "simulate"]
