"""The batch engine: the analytic method for many start poses at once, vectorised across cases.

``G(theta)`` does not depend on the case, only ``C`` does, so the Bessel functions are evaluated
once on a grid of ``s = log|theta|`` shared by all cases, and each case's path on that grid is one
matrix product.  What the analytic engine decides case by case (the certified hit search with
its bisection, the root polish, the switch of eq. 6, the path length split at cusps, the lowest
clearance) is done here on arrays of cases with the same rules, so the results equal the
case-by-case engine's (a test checks all fields on thousands of cases).  The rare case whose
certification would need more than that (a floating-point resolution limit, an approach to a
root that does not certify at once) is handed to the case-by-case engine, exact by construction,
and marked in ``fallback``.

Negative headings reuse the positive ones: ``G(-theta) = diag(-1, 1) G(theta)``, so a case with
``theta0 < 0`` is the mirror image of one with ``|theta0|``; its x coordinates are negated where
clearances are measured.

Memory is bounded by ``chunk``: per chunk the largest arrays hold ``chunk x grid`` positions
(about 16 MB per 1000 cases at the paper's setting).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial.legendre import leggauss

from . import _validation as check
from .basis import _FACTORIALS, BesselTypeBasis, FloatArray
from .engines import simulate
from .engines.analytic import GRID_SPACING, canonical_grid
from .frames import Pose
from .scenario import Scenario

STATUS_NAMES = ("converged", "stopped", "max_switches", "precision_lost", "singular", "rejected")
CONVERGED, STOPPED, MAX_SWITCHES, PRECISION_LOST, SINGULAR, REJECTED = range(6)
IntArray = np.ndarray[Any, np.dtype[np.int_]]
BoolArray = np.ndarray[Any, np.dtype[np.bool_]]

_NODES, _WEIGHTS = leggauss(4)
_PIECES = 60  # most geometric refinement points near a start or a root (as in besselnav.hits)
_MAX_LEVELS = 200
_FINE = 256
_EPS = np.finfo(float).eps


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
        ``[G; H]`` lost rank, which the case-by-case engine reports as an error.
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
    chunk: int = 1024,
    progress: Callable[[float], None] | None = None,
) -> BatchResult:
    """Run ``scenario`` from each start pose ``(x[k], y[k], theta[k])`` (world frame).

    Everything but the start comes from ``scenario``, whose engine must be ``"analytic"`` with a
    basis that models its motion.  ``chunk`` cases are processed at a time (memory grows with it).

    Raises
    ------
    ValueError
        For an engine or basis the batch method cannot take, or empty, unequal or non-finite
        start arrays.
    """
    if scenario.settings.engine != "analytic" or not scenario.controller.basis.models_motion:
        raise check.ParameterError(
            "engine",
            "the batch engine is analytic: it needs engine 'analytic' and a basis whose "
            f"G(theta) C is its motion (got engine {scenario.settings.engine!r}, basis "
            f"{scenario.controller.basis.name!r})",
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


def minimum_norm_batched(matrix: FloatArray, rhs: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:func:`besselnav.switching.minimum_norm_solution` for stacks ``(K, R, N)``, ``(K, R)``.

    Returns the solutions ``(K, N)`` and the equilibrated condition numbers ``(K,)``.
    """
    rows = np.linalg.norm(matrix, axis=2)
    columns = np.linalg.norm(matrix, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = matrix / rows[:, :, None] / columns[:, None, :]
        singular = np.linalg.svd(np.nan_to_num(scaled), compute_uv=False)
        condition = singular[:, 0] / singular[:, -1]
    condition[~np.isfinite(condition)] = np.inf
    q, r = np.linalg.qr(np.transpose(matrix / rows[:, :, None], (0, 2, 1)))
    b = rhs / rows
    weights = np.zeros_like(b)
    for i in range(b.shape[1]):  # forward substitution with R' (lower triangular)
        weights[:, i] = (b[:, i] - np.einsum("kj,kj->k", r[:, :i, i], weights[:, :i])) / r[:, i, i]
    return np.einsum("kni,ki->kn", q, weights), condition


def _acceleration_bound(basis: Any, c: FloatArray, top: FloatArray) -> FloatArray | None:
    """Bound of ``|dw/ds|``, ``w = (H/a)(theta) C`` (the speed along the heading), for
    ``|theta| <= top``; None for bases without one.

    For the Bessel basis ``dw/dtheta = sum (2i+1) C_i (theta^i J_i + theta^(i+1) J_(i-1))``
    (from ``d/dx [x^n J_n] = x^n J_(n-1)``), so with ``|J_n(x)| <= min(1, |x/2|^n / n!)``
    ``|dw/ds| = |theta dw/dtheta| <= sum (2i+1) |C_i| (S^(i+1) b_i + S^(i+2) b_(i-1))``.
    """
    if not (isinstance(basis, BesselTypeBasis) and basis.exact):
        return None
    terms = c.shape[-1]
    orders = np.arange(1, terms + 1)
    s = top[:, None]
    j_bound = np.minimum(1.0, (0.5 * s) ** np.arange(terms + 1) / _FACTORIALS[: terms + 1])
    per_term = s ** (orders + 1) * j_bound[:, 1:] + s ** (orders + 2) * j_bound[:, :-1]
    return np.asarray(np.einsum("jn,kn->kj", per_term, (2 * orders + 1) * np.abs(c)))


class _BatchEngine:
    """The shared grid and per-scenario constants; :meth:`run` does one chunk."""

    def __init__(self, scenario: Scenario, theta_max: float) -> None:
        self.scenario = scenario
        controller, settings = scenario.controller, scenario.settings
        self.basis, self.terms, self.beta = controller.basis, controller.terms, controller.beta
        self.depth = settings.depth_tolerance
        self.regions = tuple(r.in_goal_frame(scenario.goal) for r in scenario.regions)
        self.s_stop = math.log(settings.theta_stop)
        s_top = math.log(max(theta_max, 2 * settings.theta_stop))
        # The case-by-case engine's sample points (its segments add their own ends).
        self.grid = canonical_grid(s_top + GRID_SPACING, self.s_stop)
        theta = np.exp(self.grid)
        self.g_grid = self.basis.position_matrix(theta, self.terms)  # (M, 2, N)
        self.h_grid = self.basis.velocity_row(theta, self.terms)  # (M, N)
        half = 0.5 * (self.grid[1:] - self.grid[:-1])
        nodes = 0.5 * (self.grid[1:] + self.grid[:-1])[:, None] + half[:, None] * _NODES
        self.panel_half = np.abs(half)  # (M-1,)
        self.h_nodes = self.basis.velocity_row(np.exp(nodes), self.terms)  # (M-1, 4, N)
        if self.regions:
            # A grid _FINE times finer, shared too: a lowest clearance is polished on it without
            # evaluating Bessel functions per case.
            self.fine = np.linspace(self.grid[0], self.grid[-1], _FINE * (len(self.grid) - 1) + 1)
            self.g_fine = self.basis.position_matrix(np.exp(self.fine), self.terms)

    # -- the closed form at per-case parameters ------------------------------------------------

    def positions(self, s: FloatArray, c: FloatArray, mirror: FloatArray) -> FloatArray:
        """Goal-frame positions ``(K, P, 2)`` at ``s (K, P)`` for ``C (K, N)``."""
        g = self.basis.position_matrix(np.exp(s), self.terms)
        local = np.einsum("kpan,kn->kpa", g, c)
        local[..., 0] *= mirror[:, None]
        return np.asarray(local, dtype=np.float64)

    def clearance(self, points: FloatArray) -> FloatArray:
        nearest = self.regions[0].clearance(points)
        for region in self.regions[1:]:
            nearest = np.minimum(nearest, region.clearance(points))
        return np.asarray(nearest)

    def clearance_at(self, s: FloatArray, c: FloatArray, mirror: FloatArray) -> FloatArray:
        return self.clearance(self.positions(s, c, mirror))

    def speed_bound(self, s_a: FloatArray, s_b: FloatArray, c: FloatArray) -> FloatArray:
        """``|dX/ds|`` bounds of intervals ``(K, I)``, as the analytic engine's."""
        top = np.exp(np.maximum(s_a, s_b))
        return np.asarray(top * self.basis.slope_bound(c[:, None, :], top))

    def _grid_speed_bound(self, c: FloatArray) -> FloatArray:
        """``|dX/ds|`` bounds on the shared grid's intervals ``[g_j, g_j+1]``, ``(K, M-1)``.

        The general bound adds up ``|C_i|`` term by term and ignores that the terms cancel; where
        the basis allows it, the speeds at both ends plus a bound of the acceleration give a far
        tighter one: ``|X'| <= (|X'(a)| + |X'(b)|) / 2 + max|X''| h / 2`` on an interval.
        """
        top = np.exp(self.grid[:-1])
        general = self.speed_bound(self.grid[None, :-1], self.grid[None, 1:], c)
        acceleration = _acceleration_bound(self.basis, c, top)
        if acceleration is None:
            return general
        speed = np.abs(np.einsum("jn,kn->kj", self.h_grid, c))
        width = np.abs(np.diff(self.grid))[None, :]
        # |X''| <= |w'| + |w| theta, with w = dX/ds along the heading, |w| <= the general bound.
        tight = 0.5 * (speed[:, :-1] + speed[:, 1:]) + 0.5 * width * (acceleration + general * top)
        return np.asarray(np.minimum(general, tight), dtype=np.float64)

    def towards(self, start: FloatArray, end: FloatArray, c: FloatArray) -> FloatArray:
        """Per case, ``besselnav.hits._towards``: points from ``start`` closing in on ``end``,
        only as close as the speed bound needs; the unused ones sit on ``end``."""
        reach = self.speed_bound(start[:, None], end[:, None], c)[:, 0] * np.abs(end - start)
        pieces = np.clip(np.ceil(np.log2(np.maximum(reach / self.depth, 1.0))) + 1, 1, _PIECES)
        k = np.arange(1, _PIECES + 1)[None, :]
        points = end[:, None] + (start - end)[:, None] * np.exp2(-k)
        return np.where(k <= pieces[:, None], points, end[:, None])

    # -- one chunk ---------------------------------------------------------------------------------

    def run(
        self, xs: FloatArray, ys: FloatArray, ths: FloatArray
    ) -> dict[str, np.ndarray[Any, Any]]:
        scenario, goal = self.scenario, self.scenario.goal
        count = len(xs)
        local = goal.to_goal_frame(np.stack([xs, ys], axis=-1))
        relative = ths - goal.theta
        out: dict[str, np.ndarray[Any, Any]] = {
            "status": np.full(count, STOPPED),
            "switches": np.zeros(count, dtype=np.int_),
            "final_distance": np.full(count, np.nan),
            "min_clearance": np.full(count, np.inf),
            "path_length": np.zeros(count),
            "first_switch": np.full((count, 2), np.nan),
            "fallback": np.zeros(count, dtype=bool),
        }
        start_clearance = self.clearance(local) if self.regions else np.full(count, np.inf)
        rejected = (np.abs(relative) <= scenario.settings.theta_stop) | ~(start_clearance > 0)
        out["status"][rejected] = REJECTED
        for name in ("min_clearance", "path_length"):
            out[name][rejected] = np.nan
        mirror = np.where(relative < 0, -1.0, 1.0)
        s_start = np.log(np.where(rejected, 1.0, np.abs(relative)))
        # Fit in the mirrored problem: G(|theta0|) C = diag(sign, 1) X0 (eq. 1).
        target = local * np.stack([mirror, np.ones(count)], axis=-1)
        coefficients, _ = minimum_norm_batched(
            self.basis.position_matrix(np.exp(s_start), self.terms), target
        )
        position = local.copy()
        active = np.flatnonzero(~rejected)
        after_switch = False
        while active.size:
            hit, s_end, fallback = self._segment(
                active, s_start, coefficients, mirror, position, out, after_switch
            )
            for k in active[fallback]:
                self._fallback(int(k), xs, ys, ths, out)
            active, hit, s_end = active[~fallback], hit[~fallback], s_end[~fallback]
            self._finish(active[~hit], s_end[~hit], coefficients, mirror, out)
            hitting, s_hit = active[hit], s_end[hit]
            limit = out["switches"][hitting] >= scenario.settings.max_switches
            self._finish(hitting[limit], s_hit[limit], coefficients, mirror, out, MAX_SWITCHES)
            active = self._switch(
                hitting[~limit], s_hit[~limit], s_start, coefficients, mirror, position, out
            )
            after_switch = True
        return out

    def _segment(
        self,
        active: IntArray,
        s_start: FloatArray,
        coefficients: FloatArray,
        mirror: FloatArray,
        position: FloatArray,
        out: dict[str, np.ndarray[Any, Any]],
        after_switch: bool,
    ) -> tuple[BoolArray, FloatArray, BoolArray]:
        """Trace one segment of each active case: (hit?, ``s`` at its end, needs fallback?)."""
        count = len(active)
        c, m, s0 = coefficients[active], mirror[active], s_start[active]
        grid = self.grid
        first_valid = np.minimum(np.searchsorted(-grid, -s0, side="right"), len(grid) - 1)
        on_grid = np.einsum("jan,kn->kja", self.g_grid, c)  # the batch method's one product
        on_grid[..., 0] *= m[:, None]
        ends = np.full(count, self.s_stop)
        hit = np.zeros(count, dtype=bool)
        fallback = np.zeros(count, dtype=bool)
        if self.regions:
            d_grid = self.clearance(on_grid)
            column = np.maximum(np.arange(len(grid))[None, :], first_valid[:, None])
            s_parts = [s0[:, None]]
            d_parts = [self.clearance(position[active])[:, None]]
            if after_switch:
                # The start lies on a boundary: close in on it, in travel order.
                near = self.towards(grid[first_valid], s0, c)[:, ::-1]
                s_parts.append(near)
                d_parts.append(self.clearance_at(near, c, m))
            s_seq = np.concatenate([*s_parts, grid[column]], axis=1)
            d_seq = np.concatenate([*d_parts, np.take_along_axis(d_grid, column, axis=1)], axis=1)
            head = sum(p.shape[1] for p in s_parts)  # intervals before the first grid point
            lo, hi = s_seq[:, :-1], s_seq[:, 1:]
            slack = np.empty_like(lo)
            slack[:, :head] = self.speed_bound(lo[:, :head], hi[:, :head], c)
            interval = np.minimum(column[:, :-1], len(grid) - 2)  # zero-width ones: any bound
            slack[:, head:] = self._grid_speed_bound(c)[np.arange(count)[:, None], interval]
            slack *= np.abs(hi - lo)
            bracket, fallback = self._first_bracket(s_seq, d_seq, c, m, slack)
            hit = np.isfinite(bracket[:, 0]) & ~fallback
            pending = np.flatnonzero(hit)
            for _ in range(8):
                if not pending.size:
                    break
                roots = self._root(bracket[pending], c[pending], m[pending])
                ends[pending] = roots
                # Certify the approach to each root as the case-by-case search does; a sign
                # change found on the way is an earlier bracket, whose root comes next.
                start = bracket[pending, 0]
                near = self.towards(start, roots, c[pending])
                seq = np.concatenate([start[:, None], near, roots[:, None]], axis=1)
                values = self.clearance_at(seq, c[pending], m[pending])
                again, lost = self._first_bracket(seq, values, c[pending], m[pending])
                fallback[pending[lost]] = True
                earlier = ~lost & (again[:, 1] != roots)
                bracket[pending[earlier]] = again[earlier]
                pending = pending[earlier]
            fallback[pending] = True
            hit &= ~fallback
        else:
            d_grid = np.full((count, len(grid)), np.inf)
        keep = ~fallback
        cases = active[keep]
        out["path_length"][cases] += self._path_length(
            s0[keep], ends[keep], c[keep], first_valid[keep]
        )
        if self.regions:
            lowest = self._lowest(
                s0[keep],
                ends[keep],
                c[keep],
                m[keep],
                d_grid[keep],
                first_valid[keep],
                position[cases],
            )
            out["min_clearance"][cases] = np.minimum(out["min_clearance"][cases], lowest)
        return hit, ends, fallback

    def _first_bracket(
        self,
        s_seq: FloatArray,
        d_seq: FloatArray,
        c: FloatArray,
        m: FloatArray,
        slack: FloatArray | None = None,
    ) -> tuple[FloatArray, BoolArray]:
        """``besselnav.hits.first_hit``'s search, for all cases at once.

        Returns per case the first bracket ``(s_a, s_b, d_a, d_b)`` (NaN where the path provably
        stays clear) and whether the case must fall back to the case-by-case engine.
        """
        count = len(s_seq)
        depth = self.depth
        lo, hi, d_lo, d_hi = s_seq[:, :-1], s_seq[:, 1:], d_seq[:, :-1], d_seq[:, 1:]
        if slack is None:
            slack = self.speed_bound(lo, hi, c) * np.abs(hi - lo)
        entering = (d_hi <= 0.0) & ((d_lo > 0.0) | (d_hi <= -depth))
        uncertain = ~entering & (0.5 * (d_lo + d_hi - slack) <= -depth)
        rows = np.arange(count)
        first = np.where(entering.any(axis=1), np.argmax(entering, axis=1), lo.shape[1])
        clip = np.minimum(first, lo.shape[1] - 1)
        bracket = np.where(
            (first < lo.shape[1])[:, None],
            np.stack([lo[rows, clip], hi[rows, clip], d_lo[rows, clip], d_hi[rows, clip]], 1),
            np.nan,
        )
        fallback = np.zeros(count, dtype=bool)
        # Uncertain intervals before each case's first bracket, flattened, bisected level by level.
        case, index = np.nonzero(uncertain & (np.arange(lo.shape[1])[None, :] < first[:, None]))
        u = np.stack([lo[case, index], hi[case, index], d_lo[case, index], d_hi[case, index]], 1)
        for _ in range(_MAX_LEVELS):
            if not len(case):
                break
            middle = 0.5 * (u[:, 0] + u[:, 1])
            stuck = (middle == u[:, 0]) | (middle == u[:, 1])
            fallback[case[stuck]] = True  # the scalar search raises ResolutionError here
            d_mid = self.clearance_at(middle[:, None], c[case], m[case])[:, 0]
            halves = np.concatenate(
                [
                    np.stack([u[:, 0], middle, u[:, 2], d_mid], 1),
                    np.stack([middle, u[:, 1], d_mid, u[:, 3]], 1),
                ]
            )
            owner = np.concatenate([case, case])
            h_slack = self.speed_bound(halves[:, :1], halves[:, 1:2], c[owner])[:, 0]
            h_slack *= np.abs(halves[:, 1] - halves[:, 0])
            h_enter = (halves[:, 3] <= 0.0) & ((halves[:, 2] > 0.0) | (halves[:, 3] <= -depth))
            h_unsure = ~h_enter & (0.5 * (halves[:, 2] + halves[:, 3] - h_slack) <= -depth)
            # An entering half earlier in travel (larger s) than a case's bracket replaces it.
            for k in np.flatnonzero(h_enter):
                j = owner[k]
                if not np.isfinite(bracket[j, 0]) or halves[k, 0] > bracket[j, 0]:
                    bracket[j] = halves[k]
            before = ~np.isfinite(bracket[owner, 0]) | (halves[:, 1] >= bracket[owner, 0])
            keep = h_unsure & before & ~fallback[owner]
            case, u = owner[keep], halves[keep]
        else:  # pragma: no cover - the speed bound shrinks with the interval
            fallback[case] = True
        # A bracket that starts on or inside the boundary: the scalar search raises there.
        fallback |= np.isfinite(bracket[:, 0]) & (bracket[:, 2] <= 0.0)
        return bracket, fallback

    def _root(self, bracket: FloatArray, c: FloatArray, m: FloatArray) -> FloatArray:
        """Roots in ``bracket`` rows ``(s_a, s_b, d_a > 0, d_b <= 0)``, on the inner side."""
        outer, inner, d_out, d_in = bracket.T.copy()
        for _ in range(200):
            # A case stops as soon as its own bracket is tight: its root must not depend on
            # which other cases share its chunk.
            working = np.abs(inner - outer) > 1e-15 + 4 * _EPS * np.abs(inner)
            if not working.any():
                break
            # Illinois false position, with bisection where it would leave the bracket.
            trial = inner - d_in * (inner - outer) / (d_in - d_out)
            middle = 0.5 * (outer + inner)
            inside_bracket = np.isfinite(trial) & ((trial - outer) * (trial - inner) < 0)
            trial = np.where(inside_bracket, trial, middle)
            d_trial = self.clearance_at(trial[:, None], c, m)[:, 0]
            went_in = (d_trial <= 0.0) & working
            went_out = (d_trial > 0.0) & working
            d_out = np.where(went_in, d_out * 0.5, d_out)
            d_in = np.where(went_out, d_in * 0.5, d_in)
            outer, d_out = np.where(went_out, trial, outer), np.where(went_out, d_trial, d_out)
            inner, d_in = np.where(went_in, trial, inner), np.where(went_in, d_trial, d_in)
        return np.asarray(inner, dtype=np.float64)

    def _path_length(
        self, s0: FloatArray, s1: FloatArray, c: FloatArray, first_valid: IntArray
    ) -> FloatArray:
        """The analytic engine's rule: 4-point Gauss-Legendre per interval, split at cusps."""
        count = len(s0)
        if not count:
            return np.zeros(0)
        grid = self.grid
        inside = (grid[None, :] < s0[:, None]) & (grid[None, :] > s1[:, None])
        last_valid = len(grid) - 1 - np.argmax(inside[:, ::-1], axis=1)
        has_inner = np.asarray(inside.any(axis=1))
        # Whole shared panels [g_j, g_j+1] with both ends inside the segment.
        speeds = np.abs(np.einsum("jqn,kn->kjq", self.h_nodes, c)) @ _WEIGHTS  # (K, M-1)
        panel = np.arange(len(grid) - 1)[None, :]
        whole = (panel >= first_valid[:, None]) & (panel < last_valid[:, None]) & has_inner[:, None]
        total = np.sum(np.where(whole, speeds * self.panel_half, 0.0), axis=1)
        # The two partial panels: start to first grid point, last grid point to the end.
        g_first = np.where(has_inner, grid[first_valid], s1)
        g_last = np.where(has_inner, grid[last_valid], s1)
        ends = np.stack([s0, g_first, g_last, s1], axis=1)  # panels [0,1] and [2,3]
        total += self._gauss(ends[:, 0], ends[:, 1], c) + self._gauss(ends[:, 2], ends[:, 3], c)
        # Cusps: where u1 changes sign inside a panel, replace its rule by the split one.
        signed = np.einsum("jn,kn->kj", self.h_grid, c)
        sign_edges = np.where(inside, np.sign(signed), np.nan)
        s_edges = np.concatenate(
            [s0[:, None], np.where(inside, grid[None, :], np.nan), s1[:, None]], axis=1
        )
        v0 = self._signed_speed(s0[:, None], c)[:, 0]
        v1 = self._signed_speed(s1[:, None], c)[:, 0]
        v_edges = np.concatenate([np.sign(v0)[:, None], sign_edges, np.sign(v1)[:, None]], axis=1)
        order = np.argsort(-np.nan_to_num(s_edges, nan=-np.inf), axis=1, kind="stable")
        s_sorted = np.take_along_axis(s_edges, order, axis=1)
        v_sorted = np.take_along_axis(v_edges, order, axis=1)
        flips = (v_sorted[:, :-1] * v_sorted[:, 1:]) < 0
        case, j = np.nonzero(flips)
        if len(case):
            a, b = s_sorted[case, j], s_sorted[case, j + 1]
            cusp = self._cusps(a, b, c[case])
            whole_rule = self._gauss(a, b, c[case])
            split_rule = self._gauss(a, cusp, c[case]) + self._gauss(cusp, b, c[case])
            np.add.at(total, case, split_rule - whole_rule)
        return np.asarray(total, dtype=np.float64)

    def _signed_speed(self, s: FloatArray, c: FloatArray) -> FloatArray:
        return np.asarray(
            np.einsum("kpn,kn->kp", self.basis.velocity_row(np.exp(s), self.terms), c)
        )

    def _gauss(self, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
        half = 0.5 * (b - a)
        nodes = (0.5 * (a + b))[:, None] + half[:, None] * _NODES
        return np.asarray(np.abs(half) * (np.abs(self._signed_speed(nodes, c)) @ _WEIGHTS))

    def _cusps(self, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
        """Zeros of ``u1`` in ``[a, b]`` (a sign change), by bisection to 1e-11.

        A cusp misplaced by ``delta`` changes the length by about ``|du1/ds| delta^2``, so 1e-11
        is far finer than the 1e-9 agreement with the analytic engine needs.
        """
        v_a = self._signed_speed(a[:, None], c)[:, 0]
        lo, hi = a.copy(), b.copy()
        for _ in range(64):
            working = np.abs(hi - lo) > 1e-11
            if not working.any():
                break
            middle = 0.5 * (lo + hi)
            v_m = self._signed_speed(middle[:, None], c)[:, 0]
            same = np.sign(v_m) == np.sign(v_a)
            lo = np.where(working & same, middle, lo)
            hi = np.where(working & ~same, middle, hi)
        return 0.5 * (lo + hi)

    def _lowest(
        self,
        s0: FloatArray,
        s1: FloatArray,
        c: FloatArray,
        m: FloatArray,
        d_grid: FloatArray,
        first_valid: IntArray,
        start: FloatArray,
    ) -> FloatArray:
        """``besselnav.hits.lowest_clearance`` over ``[start, grid inside, end]``, per case."""
        count = len(s0)
        if not count:
            return np.zeros(0)
        grid = self.grid
        inside = (grid[None, :] < s0[:, None]) & (grid[None, :] > s1[:, None])
        d_start = self.clearance(start)
        d_end = self.clearance_at(s1[:, None], c, m)[:, 0]
        values = np.concatenate(
            [d_start[:, None], np.where(inside, d_grid, np.inf), d_end[:, None]], axis=1
        )
        s_all = np.concatenate(
            [s0[:, None], np.where(inside, grid[None, :], np.nan), s1[:, None]], axis=1
        )
        k = np.argmin(values, axis=1)
        best = values[np.arange(count), k]
        interior = (k > 0) & (k < values.shape[1] - 1)
        if interior.any():
            rows = np.flatnonzero(interior)
            kk = k[rows]
            # Neighbours in travel order: the previous valid sample and the next one.
            prev = np.where(kk - 1 >= 1 + first_valid[rows], s_all[rows, kk - 1], s0[rows])
            nxt = np.where(
                np.isfinite(s_all[rows, np.minimum(kk + 1, values.shape[1] - 1)])
                & (kk + 1 < values.shape[1] - 1),
                s_all[rows, kk + 1],
                s1[rows],
            )
            refined = self._polish_minimum(prev, nxt, c[rows], m[rows])
            best[rows] = np.minimum(best[rows], refined)
        return np.asarray(best, dtype=np.float64)

    def _polish_minimum(
        self, a: FloatArray, b: FloatArray, c: FloatArray, m: FloatArray
    ) -> FloatArray:
        """Minimum of the clearance between ``a`` and ``b`` per case: the lowest point of the
        shared fine grid there, then the vertex of the parabola through it and its neighbours,
        evaluated exactly (accurate to far below 1e-12 m near a smooth minimum)."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        span = 2 * _FINE + 3
        first = np.searchsorted(-self.fine, -hi, side="left")
        index = np.minimum(first[:, None] + np.arange(span)[None, :], len(self.fine) - 1)
        s = self.fine[index]
        valid = (s >= lo[:, None]) & (s <= hi[:, None])
        points = np.einsum("kpan,kn->kpa", self.g_fine[index], c)
        points[..., 0] *= m[:, None]
        values = np.where(valid, self.clearance(points), np.inf)
        j = np.argmin(values, axis=1)
        rows = np.arange(len(a))
        best = values[rows, j]
        inner = (j > 0) & (j < span - 1)
        inner &= np.isfinite(values[rows, np.maximum(j - 1, 0)])
        inner &= np.isfinite(values[rows, np.minimum(j + 1, span - 1)])
        if inner.any():
            r = rows[inner]
            # Successive parabolic interpolation from the fine bracket (a < b < c, f(b) lowest).
            a, b, cc = s[r, j[r] + 1], s[r, j[r]], s[r, j[r] - 1]  # the fine grid descends
            fa, fb, fc = values[r, j[r] + 1], values[r, j[r]], values[r, j[r] - 1]
            for _ in range(6):
                with np.errstate(divide="ignore", invalid="ignore"):
                    p = (b - a) ** 2 * (fb - fc) - (b - cc) ** 2 * (fb - fa)
                    q = (b - a) * (fb - fc) - (b - cc) * (fb - fa)
                    v = b - 0.5 * p / q
                ok = np.isfinite(v) & (v > a) & (v < cc) & (v != b)
                v = np.where(ok, v, b)
                fv = self.clearance_at(v[:, None], c[r], m[r])[:, 0]
                lower = ok & (fv < fb)
                left = v < b
                a, fa = (
                    np.where(lower & ~left, b, np.where(~lower & ok & left, v, a)),
                    np.where(lower & ~left, fb, np.where(~lower & ok & left, fv, fa)),
                )
                cc, fc = (
                    np.where(lower & left, b, np.where(~lower & ok & ~left, v, cc)),
                    np.where(lower & left, fb, np.where(~lower & ok & ~left, fv, fc)),
                )
                b, fb = np.where(lower, v, b), np.where(lower, fv, fb)
            best[r] = np.minimum(best[r], fb)
        return np.asarray(best, dtype=np.float64)

    def _finish(
        self,
        cases: IntArray,
        s_end: FloatArray,
        coefficients: FloatArray,
        mirror: FloatArray,
        out: dict[str, np.ndarray[Any, Any]],
        status: int | None = None,
    ) -> None:
        if not cases.size:
            return
        final = self.positions(s_end[:, None], coefficients[cases], mirror[cases])[:, 0]
        out["final_distance"][cases] = np.hypot(final[:, 0], final[:, 1])
        if status is None:
            reached = out["final_distance"][cases] <= self.scenario.goal.tolerance
            out["status"][cases] = np.where(reached, CONVERGED, STOPPED)
        else:
            out["status"][cases] = status

    def _switch(
        self,
        cases: IntArray,
        s_hit: FloatArray,
        s_start: FloatArray,
        coefficients: FloatArray,
        mirror: FloatArray,
        position: FloatArray,
        out: dict[str, np.ndarray[Any, Any]],
    ) -> IntArray:
        """Eq. (6) at every hit, as the hybrid loop applies it; returns the cases that go on."""
        if not cases.size:
            return cases
        theta = np.exp(s_hit)
        before = coefficients[cases]
        g = self.basis.position_matrix(theta, self.terms)  # (K, 2, N)
        h = self.basis.velocity_row(theta, self.terms)  # (K, N)
        matrix = np.concatenate([g, h[:, None, :]], axis=1)
        rhs = np.concatenate(
            [
                np.einsum("kan,kn->ka", g, before),
                self.beta * np.einsum("kn,kn->k", h, before)[:, None],
            ],
            axis=1,
        )
        after, condition = minimum_norm_batched(matrix, rhs)
        hit_point = self.positions(s_hit[:, None], before, mirror[cases])[:, 0]
        singular = ~(condition < 1e13)
        rounding = 8 * _EPS * np.max(np.einsum("kan,kn->ka", np.abs(g), np.abs(after)), axis=1)
        lost = ~singular & (rounding > self.depth / 4)
        for group, status in ((singular, SINGULAR), (lost, PRECISION_LOST)):
            self._finish(cases[group], s_hit[group], coefficients, mirror, out, status)
        go = ~singular & ~lost
        moving = cases[go]
        first = moving[out["switches"][moving] == 0]
        out["first_switch"][first] = self.scenario.goal.to_world(
            hit_point[go][out["switches"][moving] == 0]
        )
        out["switches"][moving] += 1
        coefficients[moving] = after[go]
        s_start[moving] = s_hit[go]
        position[moving] = hit_point[go]
        return np.asarray(moving, dtype=np.int_)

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
        except RuntimeError:
            out["status"][k] = SINGULAR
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
