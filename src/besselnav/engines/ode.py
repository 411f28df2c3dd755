"""The ode engine: integrates the unicycle of eq. (2) under the commanded inputs of eq. (3).

It trusts no closed form, so it is the engine that shows what a controller whose position model
is not its motion (Corollary 2's small-angle basis) really does, and the independent check of the
analytic engine for the others.  The state is ``(x, y, theta, path length)`` in the goal frame;
the heading is integrated, never wrapped.

Crossings: scipy's terminal events stop the integration at most hits, but ``solve_ivp`` only looks
for a sign change of an event function at the ends of its steps, so a path that dips into a region
and out again inside one step goes unseen.  Each segment is therefore re-examined on the solver's
dense output with the same certified search as the analytic engine
(:func:`besselnav.core.hits.first_hit`), whose speed bound is the controller's ``|u1|`` bound with
a 5 % margin for the interpolant; the earlier of the two hits wins.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..core.basis import FloatArray
from ..core.hits import first_hit, lowest_clearance
from ..core.obstacles import Region
from ..core.rules import ODE_ROOT_TOLERANCE
from ..result import SimulationResult
from ..scenario import Scenario
from .hybrid import LocalProblem
from .modes import run_traced
from .traced_result import Segment

_SUBSTEPS = 4
_INTERPOLANT_MARGIN = 1.05


def simulate_ode(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` with the ode engine: the hybrid loop over :func:`trace_ode`."""
    return run_traced(scenario, "ode", trace_ode, progress)


def trace_ode(
    problem: LocalProblem,
    t_start: float,
    theta_start: float,
    position_start: FloatArray,
    coefficients: FloatArray,
) -> Segment:
    """Integrate one segment from the given state until a boundary hit or ``problem.t_stop``."""
    controller = problem.scenario.controller
    settings = problem.scenario.settings
    a, basis, terms = controller.a, controller.basis, controller.terms

    def rhs(_t: float, state: FloatArray) -> list[float]:
        theta = state[2]
        u1 = a * float(basis.velocity_row(theta, terms) @ coefficients)  # eq. (3)
        return [u1 * math.cos(theta), u1 * math.sin(theta), a * theta, abs(u1)]  # eq. (2)

    events = [_boundary_event(region) for region in problem.regions]
    if problem.progress is not None:
        events.append(_progress_event(problem))
    solution = solve_ivp(
        rhs,
        (t_start, problem.t_stop),
        [position_start[0], position_start[1], theta_start, 0.0],
        method="DOP853",
        rtol=settings.rtol,
        atol=settings.atol,
        dense_output=True,
        events=events or None,
    )
    if not solution.success:
        raise RuntimeError(f"ode engine: the integrator failed: {solution.message}")
    dense = solution.sol
    t_end = float(solution.t[-1])
    hit_time: float | None = t_end if solution.status == 1 else None

    def clearance(times: FloatArray) -> FloatArray:
        return problem.clearance(dense(times)[:2].T)

    steps = solution.t
    fractions = np.linspace(0.0, 1.0, _SUBSTEPS + 1)[:-1]
    grid = np.append((steps[:-1, None] + np.diff(steps)[:, None] * fractions).ravel(), t_end)
    if problem.regions:

        def speed_bound(t_a: FloatArray, t_b: FloatArray) -> FloatArray:
            top = abs(theta_start) * np.exp(a * (np.minimum(t_a, t_b) - t_start))
            bound = abs(a) * top * basis.slope_bound(coefficients, top * _INTERPOLANT_MARGIN)
            return np.asarray(_INTERPOLANT_MARGIN * bound)

        found = first_hit(
            clearance, speed_bound, grid, settings.depth_tolerance, ODE_ROOT_TOLERANCE
        )
        if found is not None and (hit_time is None or found.parameter < hit_time):
            hit_time = found.parameter
    if hit_time is not None:
        t_end = hit_time
    end_state = dense(t_end)
    travelled = np.append(grid[grid < t_end], t_end)

    def evaluate(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        states = dense(np.asarray(times))
        return states[:2].T.copy(), states[2].copy()

    return Segment(
        coefficients=coefficients,
        t_start=t_start,
        t_end=t_end,
        end_position=end_state[:2].copy(),
        end_theta=float(end_state[2]),
        hit=hit_time is not None,
        path_length=float(end_state[3]),
        min_clearance=(
            # Up to its hit the hit search certifies the clearance above -depth.
            lowest_clearance(
                clearance,
                travelled,
                speed_bound,
                -settings.depth_tolerance,
                settings.depth_tolerance,
            )
            if problem.regions
            else math.inf
        ),
        evaluate=evaluate,
    )


def _progress_event(problem: LocalProblem) -> Callable[[float, FloatArray], float]:
    """A never-firing event: scipy evaluates events once per step, a cheap hook for progress."""

    def report(t: float, _state: FloatArray) -> float:
        problem.report(t)
        return 1.0

    return report


def _boundary_event(region: Region) -> Callable[[float, FloatArray], float]:
    """A terminal event for ``solve_ivp`` (read by duck typing) on entering ``region``."""

    def entering(_t: float, state: FloatArray) -> float:
        return float(region.clearance(state[:2]))

    entering.terminal = True  # type: ignore[attr-defined]
    entering.direction = -1.0  # type: ignore[attr-defined]
    return entering
