"""The batch engine: the analytic method for many start poses at once.

``G(theta)`` does not depend on the case, only ``C`` does, so the Bessel functions are evaluated
once, by scipy, on the grid of ``s = log|theta|`` that the case-by-case engine samples, and shared
by all cases.  Each case is then run by a compiled kernel (:mod:`.hybrid`) as the
hybrid loop runs it: the start fit (eq. 1), the certified hit search with its bisection, the root
polish, the switch of eq. (6) with its statuses, the path length split at cusps and the lowest
clearance, by the same rules as the case-by-case engine, at microseconds per case, one thread per
core.  What stays here is the preparation of the shared tables and the regions, and the frames.
A test holds every field to the case-by-case engine's on thousands of cases.  The rare case whose
certification would need more (a floating-point resolution limit, a switch near the singular
limit) is handed to the case-by-case engine and marked in ``fallback``.

Negative headings reuse the positive ones: ``G(-theta) = diag(-1, 1) G(theta)``, so a case with
``theta0 < 0`` is the mirror image of one with ``|theta0|``; its x coordinates are negated where
clearances are measured.

Memory is bounded by ``chunk``: per chunk, the starts and results (a few numbers per case), plus
in the kernel a few grid-long scratch arrays per block of cases being traced.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _validation as check
from ...core.basis import BESSEL, FACTORIALS, FloatArray
from ...core.frames import Pose
from ...core.hits import ResolutionError
from ...core.obstacles import Region
from ...core.rules import BATCH_STATUS_NAMES as STATUS_NAMES  # the batch engine's statuses
from ...core.rules import GRID_SPACING, PANEL_NODES, PANEL_WEIGHTS, PRECISION_LOST, SINGULAR
from ...core.switching import SingularSystemError
from ...scenario import Scenario
from .. import simulate
from ..analytic import canonical_grid
from ..modes import AVOIDANCE, check_mode
from . import _cache  # noqa: F401  (first: drops a stale compiled kernel before it loads)
from .hybrid import trace_cases
from .layout import Geometry

__all__ = ["STATUS_NAMES", "BatchResult", "pack_regions", "simulate_batch"]

IntArray = np.ndarray[Any, np.dtype[np.int_]]
BoolArray = np.ndarray[Any, np.dtype[np.bool_]]


@dataclass(frozen=True, slots=True)
class BatchResult:
    """Outcomes of many runs of one scenario from different start poses.

    Attributes
    ----------
    x, y, theta : ndarray, shape (n,)
        The start poses, world frame (m, rad).
    status : ndarray of int, shape (n,)
        Index into :data:`STATUS_NAMES`.  ``"rejected"``: a start the scenario would refuse (inside
        a region, or a relative heading of at most ``theta_stop``); ``"singular"``: a switch where
        ``[G; H]`` lost rank, which the case-by-case engine reports by raising
        :class:`besselnav.core.switching.SingularSwitchError`.
    switches : ndarray of int, shape (n,)
    final_distance, min_clearance, path_length : ndarray, shape (n,)
        As in :class:`besselnav.SimulationResult` (m); NaN for rejected starts.
    first_switch : ndarray, shape (n, 2)
        World position of the first switch, NaN where there was none.
    fallback : ndarray of bool, shape (n,)
        Cases computed by the case-by-case engine.
    """

    x: FloatArray
    y: FloatArray
    theta: FloatArray
    status: IntArray
    switches: IntArray
    final_distance: FloatArray
    min_clearance: FloatArray
    path_length: FloatArray
    first_switch: FloatArray
    fallback: BoolArray

    def counts(self) -> dict[str, int]:
        """How many cases ended in each status."""
        return {
            name: int(np.count_nonzero(self.status == k)) for k, name in enumerate(STATUS_NAMES)
        }

    def arrays(self) -> dict[str, np.ndarray[Any, Any]]:
        """Every array by name (for ``numpy.savez``)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def simulate_batch(
    scenario: Scenario,
    x: FloatArray,
    y: FloatArray,
    theta: FloatArray,
    chunk: int = 16384,
    progress: Callable[[float], None] | None = None,
) -> BatchResult:
    """Run ``scenario`` from each start pose ``(x[k], y[k], theta[k])`` (world frame).

    Everything but the start comes from ``scenario``, whose engine must be ``"analytic"`` with the
    exact Bessel basis (the compiled kernel evaluates ``J_n`` itself) and whose regions are
    circles, polygons or walls (:data:`KERNEL_SHAPES`).

    Parameters
    ----------
    scenario : Scenario
        The problem; its start is ignored.
    x, y, theta : ndarray, shape (n,)
        Start poses, world frame (m, rad).
    chunk : int
        Cases processed at a time (memory grows with it).
    progress : callable, optional
        Called with the fraction of the cases done after each chunk.

    Returns
    -------
    BatchResult
        One entry per start pose, in order.

    Raises
    ------
    ValueError
        For an engine or basis the batch method cannot take, or empty, unequal or non-finite
        start arrays.
    """
    if scenario.settings.engine != "analytic":
        raise check.ParameterError(
            "engine",
            "the batch engine is analytic: it needs engine 'analytic' "
            f"(got {scenario.settings.engine!r})",
        )
    check_mode(scenario)  # an unknown mode's name is refused, with the closest known one
    if not AVOIDANCE[scenario.avoidance].batch:
        raise check.ParameterError(
            "avoidance",
            "the batch engine compiles the paper's switching rule only: it needs avoidance "
            f"'paper' (got {scenario.avoidance!r}; the analytic, ode and sampled engines run it)",
        )
    if scenario.controller.basis != BESSEL:
        raise check.ParameterError(
            "basis",
            "the batch engine runs the exact Bessel controller: it needs basis 'bessel' "
            f"(got {scenario.controller.basis.name!r})",
        )
    xs, ys, ths = (np.asarray(v, dtype=np.float64).ravel() for v in (x, y, theta))
    if not (len(xs) == len(ys) == len(ths)) or len(xs) == 0:
        raise check.ParameterError("starts", "x, y and theta must be non-empty and equally long")
    if not (np.isfinite(xs).all() and np.isfinite(ys).all() and np.isfinite(ths).all()):
        raise check.ParameterError("starts", "must all be finite numbers")
    check.integer_at_least("chunk", chunk, 1)
    engine = _BatchEngine(scenario, float(np.max(np.abs(ths - scenario.goal.theta))))
    parts = []
    for start in range(0, len(xs), chunk):
        stop = min(start + chunk, len(xs))
        parts.append(engine.run(xs[start:stop], ys[start:stop], ths[start:stop]))
        if progress is not None:
            progress(stop / len(xs))
    joined = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return BatchResult(x=xs, y=ys, theta=ths, **joined)


def pack_regions(regions: tuple[Region, ...]) -> Geometry:
    """The regions packed as the compiled kernel takes them (:data:`.layout.Geometry`).

    The kernel knows the shapes of :data:`KERNEL_SHAPES`, and reads their parameters from the
    region's ``to_dict()``; any other shape is refused (the case-by-case engines take it).
    """
    packed: dict[str, list[float]] = {shape: [] for shape in KERNEL_SHAPES}
    for region in regions:
        if region.SHAPE not in KERNEL_SHAPES:
            raise check.ParameterError(
                "obstacles",
                f"the batch engine takes {', '.join(KERNEL_SHAPES)} regions, not "
                f"{region.SHAPE!r} (the analytic, ode and sampled engines take any shape)",
            )
        packed[region.SHAPE] += KERNEL_SHAPES[region.SHAPE](region.to_dict())
    polygons = sum(region.SHAPE == "polygon" for region in regions)
    counts = [len(packed["circle"]) / 3, len(packed["wall"]) / 5, polygons]
    return np.array(counts + packed["circle"] + packed["wall"] + packed["polygon"], dtype=float)


#: The shapes the compiled kernel evaluates, each with its packing from ``to_dict()``: circles
#: ``x, y, r``; walls ``px, py, nx, ny, margin``; polygons ``n, margin, x0, y0, ...``.
KERNEL_SHAPES: dict[str, Callable[[dict[str, Any]], list[float]]] = {
    "circle": lambda d: [d["x"], d["y"], d["radius"]],
    "wall": lambda d: [*d["point"], *d["normal"], d["margin"]],
    "polygon": lambda d: [len(d["vertices"]), d["margin"], *np.ravel(d["vertices"])],
}


def _interval_bound_factors(top: FloatArray, terms: int) -> tuple[FloatArray, FloatArray]:
    """Per term and interval (largest ``|theta|`` ``top``), the factors of ``|C_i|`` in the bounds
    of ``|w|`` and ``|dw/ds|``: ``basis.speed_bounds`` for the whole shared grid at once."""
    orders = np.arange(1, terms + 1)
    t = top[:, None]
    j_bound = np.minimum(1.0, (0.5 * t) ** np.arange(terms + 1) / FACTORIALS[: terms + 1])
    odd = 2 * orders + 1
    speed = odd * t ** (orders + 1) * j_bound[:, 1:]
    acceleration = odd * (t ** (orders + 1) * j_bound[:, 1:] + t ** (orders + 2) * j_bound[:, :-1])
    return np.ascontiguousarray(speed.T), np.ascontiguousarray(acceleration.T)  # (N, M-1)


class _BatchEngine:
    """The shared grid and per-scenario constants; :meth:`run` does one chunk."""

    def __init__(self, scenario: Scenario, theta_max: float) -> None:
        self.scenario = scenario
        controller, settings = scenario.controller, scenario.settings
        self.basis, self.terms, self.beta = controller.basis, controller.terms, controller.beta
        self.depth = settings.depth_tolerance
        self.regions = tuple(r.in_goal_frame(scenario.goal) for r in scenario.regions)
        self.geometry = pack_regions(self.regions)
        s_stop = math.log(settings.theta_stop)
        s_top = math.log(max(theta_max, 2 * settings.theta_stop))
        # The case-by-case engine's sample points (its segments add their own ends).
        grid = canonical_grid(s_top + GRID_SPACING, s_stop)
        theta = np.exp(grid)
        half = 0.5 * (grid[1:] - grid[:-1])
        nodes = 0.5 * (grid[1:] + grid[:-1])[:, None] + half[:, None] * PANEL_NODES
        h_nodes = self.basis.velocity_row(np.exp(nodes), self.terms)  # (M-1, 4, N)
        # Each panel's Gauss rule of H/a, summed from the panel to the grid's end.
        panels = np.abs(half)[:, None] * np.einsum("q,jqn->jn", PANEL_WEIGHTS, h_nodes)
        tails = np.concatenate([np.cumsum(panels[::-1], axis=0)[::-1], np.zeros((1, self.terms))])
        speed, acceleration = _interval_bound_factors(theta[:-1], self.terms)
        g = self.basis.position_matrix(theta, self.terms)  # (M, 2, N)
        h = self.basis.velocity_row(theta, self.terms)  # (M, N)
        self.shared = (
            grid,
            np.ascontiguousarray(np.stack([g[:, 0], g[:, 1], h]).transpose(0, 2, 1)),
            h_nodes,
            tails,
            speed,
            acceleration,
            s_stop,
            self.depth,
            PANEL_NODES,
            PANEL_WEIGHTS,
        )

    def run(
        self, xs: FloatArray, ys: FloatArray, ths: FloatArray
    ) -> dict[str, np.ndarray[Any, Any]]:
        goal, settings = self.scenario.goal, self.scenario.settings
        local = np.ascontiguousarray(goal.to_goal_frame(np.stack([xs, ys], axis=-1)))
        limits = (settings.theta_stop, self.beta, goal.tolerance, settings.max_switches)
        status, switches, fallback, values = trace_cases(
            local,
            np.ascontiguousarray(ths - goal.theta),
            self.shared,
            self.geometry,
            bool(self.regions),
            limits,
            self.terms,
        )
        out: dict[str, np.ndarray[Any, Any]] = {
            "status": status.astype(np.int_),
            "switches": switches.astype(np.int_),
            "final_distance": values[:, 0].copy(),
            "min_clearance": values[:, 1].copy(),
            "path_length": values[:, 2].copy(),
            "first_switch": goal.to_world(values[:, 3:5]),
            "fallback": fallback,
        }
        for k in np.flatnonzero(fallback):
            self._fallback(int(k), xs, ys, ths, out)
        return out

    def _fallback(
        self,
        k: int,
        xs: FloatArray,
        ys: FloatArray,
        ths: FloatArray,
        out: dict[str, np.ndarray[Any, Any]],
    ) -> None:
        """The whole case again, by the case-by-case analytic engine."""
        scenario = dataclasses.replace(self.scenario, start=Pose(xs[k], ys[k], ths[k]))
        try:
            result = simulate(scenario)
        except (ResolutionError, SingularSystemError) as error:
            # The case-by-case engine raises where no status can describe the run: its first
            # segment is not resolvable in double precision, or a switch (or, in principle, the
            # start fit) lost rank.  Any other error is a fault, not a status: it propagates.
            resolution = isinstance(error, ResolutionError)
            out["status"][k] = PRECISION_LOST if resolution else SINGULAR
            out["fallback"][k] = True
            return
        out["status"][k] = STATUS_NAMES.index(result.status)
        out["switches"][k] = result.switches
        out["final_distance"][k] = result.final_distance
        out["min_clearance"][k] = result.min_clearance
        out["path_length"][k] = result.path_length
        out["first_switch"][k] = (
            [result.events[0].x, result.events[0].y] if result.events else [np.nan, np.nan]
        )
        out["fallback"][k] = True
