"""The planned mode's planner: certified segments chained along a global path over the known map.

Given the map (regions already grown by the robot's radius), the goal and the controller's
``N``, :class:`Planner` does three things:

1. **Route.**  The shortest path of a point from the start to the goal among the regions grown
   by a further ``route_margin`` (:func:`besselnav.planning.visibility.shortest_path`, the
   tangent visibility graph), tried at smaller margins (halving, then 0) if that closes the way.
   It is resampled every ``spacing`` m; each sample ``q`` carries its remaining route length
   ``r(q)``.
2. **Segment.**  From the robot's pose, a segment to a target ``q`` ahead on the route (up to
   ``targets`` samples within ``lookahead`` m of the robot's place on it, the farthest first; the
   goal itself when in reach) with via heading ``psi = heading - theta0`` and every ``C`` of the
   fit's family ``C = P X0 + d Z z`` (:mod:`.segment`; ``d`` the distance to ``q``) for ``z`` on
   ``null_grid`` (each of the ``N - 2`` coordinates; default -0.5, 0, 0.5).  ``theta0`` comes
   first from the direct relation: a segment is direct when its start, in the via-pose's frame,
   has ``y / x ~ (3/4) theta0`` (to leading order ``X ~ C1 [theta^3/2, 3 theta^4/8]``), i.e. when
   the heading is off the bearing of ``q`` by ``theta0 / 4``: so ``theta0 = 4 (bearing offset)``
   times each of ``direct_factors`` (default 1, 0.7, 1.4, 0.45, 2; a value beyond pi dropped,
   one below ``smallest_theta0`` raised to it with its sign, and for an offset below
   ``smallest_theta0``, the robot heading at ``q``, the first value's opposite too: it may turn
   either way); then ``+-theta0_grid`` (turns; default 0.3, 0.7, 1.2, 1.8, 2.6 rad).  Each is
   snapped to the planner's lattice of ``theta0`` values, whose grids are computed once
   (:class:`.segment.Lattice`).  A goal with a heading fixes ``psi`` for the last segment.  The
   cost is the predicted path length plus ``(1 + hop_cost / lookahead) r(q)``; candidates are
   screened in cost order and the first certified by ``margin`` is taken (if the screening's
   bound certifies none, up to ``refine`` whose samples kept the margin go to the certified
   search, in cost order).  Ties go to the earlier candidate in a fixed order (targets farthest
   first, then the lattice's order, then ``z``'s), so the same inputs give the same plan.  The
   margin is at most half the start's clearance (no segment from a start on a region's
   boundary); if no candidate beyond the robot's progress is certified, the route is planned
   again from the robot's place (it has left the route: a fallback, a drift) and searched from
   its start.
3. **Hand-over.**  A segment to an intermediate target is left, and the next one planned from the
   robot's pose, once the path left to the via-pose is ``handover`` m (or half the segment, if
   shorter): at the heading ``theta_h`` where the predicted remaining length reaches it.  The last
   segment (to the goal) is never handed over.

The planner never reads the controller's ``a``: the path is a function of ``theta`` alone and
the caller chooses ``a`` per segment (the drive's limits).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _validation as check
from ..core.basis import Basis, FloatArray, get_basis
from ..core.obstacles import Region, RegionSet
from ..core.switching import minimum_norm_solution
from .canonical import CanonicalMap
from .route import Route, resampled, route_path
from .segment import Headings, Lattice, PackedMap, certify, evaluate, headings

#: ``|theta0|`` values of the general grid (rad), each taken with both signs.
THETA0_GRID = (0.3, 0.7, 1.2, 1.8, 2.6)
#: Multiples of the direct relation's ``theta0`` (four times the target's bearing offset).
DIRECT_FACTORS = (1.0, 0.7, 1.4, 0.45, 2.0)
#: ``theta0`` lattice: magnitudes per sign, log-spaced from ``smallest_theta0`` to pi.
LATTICE_PER_SIGN = 64
#: Null-space coordinates per dimension, in units of the start's distance to the target.
NULL_GRID = (-0.5, 0.0, 0.5)


@dataclass(frozen=True)
class PlannerSettings:
    """Parameters of the planner (lengths in m).

    Parameters
    ----------
    margin : float
        Clearance every certified segment keeps from the map's regions (``> 0``): it absorbs what
        the kinematic model leaves out (sampling, the drive's limits).
    route_margin : float
        Extra growth of the regions for the route (``>= margin`` advised), so that its samples
        can be reached with the margin.
    spacing : float
        Route resampling step.
    lookahead : float
        How far along the route targets are taken.
    targets : int
        Targets per plan, at most (spread evenly over the lookahead, the farthest included).
    handover : float
        Path left to an intermediate via-pose when the next segment takes over.
    hop_cost : float
        Added to each segment's cost (m), so that one direct hop is preferred to several.
    detour : float
        Candidates whose *extent* (the screening's upper bound of ``|p - start| + |p - q|``
        along the path, at least that sum's largest value and, near a fast start, above the
        path's length) exceeds this many times the distance to their target, plus ``handover``,
        are not taken: the screening then needs only the circles within that ellipse, grown by
        twice the margin, around start and target.
    refine : int
        Candidates in cost order given to the certified search when the screening bound alone
        does not certify them (default 24).
    smallest_theta0 : float
        Least ``|theta0|`` (rad): near 0 the fit's ``C`` grows like ``theta0^-3``.
    direct_factors : tuple of float
        Multiples of the direct ``theta0`` tried first (each ``> 0``; none: the grid alone).
    null_grid : tuple of float
        Null-space coordinates tried per dimension (units of the start-to-target distance).
    theta0_grid : tuple of float
        ``|theta0|`` values tried, each with both signs (rad).
    exact_goal_heading : bool
        For a goal with a heading, re-fit the chosen last segment at the exact ``theta0`` (the
        heading less the goal's) instead of its lattice value, which is off by up to 3.4 % of
        it, so that the path arrives at the goal's heading; the re-fit (the least change of
        ``C``) is certified by the certified search, and if it is not, the lattice segment is
        kept.  Off by default (the benchmark's ``bessel-planned`` plans on the lattice); the
        engines' planned mode turns it on.
    """

    margin: float = 0.04
    route_margin: float = 0.1
    spacing: float = 0.25
    lookahead: float = 3.0
    targets: int = 6
    handover: float = 0.3
    hop_cost: float = 0.3
    detour: float = 1.6
    refine: int = 24
    smallest_theta0: float = 0.05
    direct_factors: tuple[float, ...] = DIRECT_FACTORS
    null_grid: tuple[float, ...] = NULL_GRID
    theta0_grid: tuple[float, ...] = THETA0_GRID
    exact_goal_heading: bool = False

    def __post_init__(self) -> None:
        for name in ("margin", "spacing", "lookahead", "handover"):
            check.positive(name, getattr(self, name))
        check.non_negative("route_margin", self.route_margin)
        check.integer_at_least("targets", self.targets, 1)
        if not self.theta0_grid or min(self.theta0_grid) <= 0.0:
            raise check.ParameterError("theta0_grid", "must be a non-empty list of values > 0")
        if not self.null_grid:
            raise check.ParameterError("null_grid", "must be a non-empty list")
        if any(f <= 0.0 for f in self.direct_factors):
            raise check.ParameterError(
                "direct_factors", "must be values > 0 (the list may be empty)"
            )


@dataclass(frozen=True)
class Segment:
    """One certified segment.

    ``via`` is the via-pose ``(x, y, psi)`` (world, m and rad), ``theta0 = heading - psi`` at its
    start, ``coefficients`` its ``C`` (in the via-pose's frame), ``null`` the null-space
    coordinates ``z`` it was chosen at, ``length`` its predicted path length to the via-pose,
    ``top_speed`` its largest ``|w| = |u1 / a|`` (m), ``handover`` the ``|theta|`` at which it
    hands over (0: never, the last segment), ``bound`` the certified lowest clearance (m) from
    the regions the screening read (the circles within the target's ellipse of
    :attr:`PlannerSettings.detour` and every other region; ``inf`` if there were none), or the
    margin when the certified search decided,
    ``final`` whether the via-pose is the goal, ``progress`` the route length up to the target
    and ``seconds`` the planning time.
    """

    via: tuple[float, float, float]
    theta0: float
    coefficients: FloatArray
    null: tuple[float, ...]
    length: float
    top_speed: float
    handover: float
    bound: float
    final: bool
    progress: float
    seconds: float


@dataclass
class Planner:
    """Plans certified segments over a known map (see the module docstring).

    Parameters
    ----------
    regions : tuple of Region
        The known map, regions already grown by the robot's radius.
    goal : (x, y)
        m, world.
    goal_theta : float or None
        Goal heading (rad), or None to let the planner choose the approach heading.
    terms : int
        ``N``, >= 3 (one free coordinate at least, and eq. (6) at a contact).
    settings : PlannerSettings
    basis : str or Basis
    """

    regions: tuple[Region, ...] | None
    goal: tuple[float, float]
    goal_theta: float | None = None
    terms: int = 4
    settings: PlannerSettings = field(default_factory=PlannerSettings)
    basis: Basis | str = "bessel"
    route: Route | None = field(default=None, init=False)
    _map: RegionSet = field(init=False, repr=False)
    _canonical: CanonicalMap = field(init=False, repr=False)
    _packed: PackedMap = field(init=False, repr=False)
    _lattice: Lattice = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.regions is None:
            raise check.ParameterError(
                "regions", "the planned mode needs the map of the regions to avoid"
            )
        self.terms = check.integer_at_least("terms", self.terms, 3)
        if isinstance(self.basis, str):
            self.basis = get_basis(self.basis)
        self.goal = check.finite_pair("goal", self.goal)
        # The map's one writing (.canonical): duplicates and nested circles dropped, the rest
        # in a fixed order, so that the plan does not depend on how the map was listed.
        self._canonical = CanonicalMap(self.regions)
        self._map = RegionSet(self._canonical.regions)
        self._packed = PackedMap.of(self._map)
        self._lattice = Lattice.build(
            self.basis, self.terms, self.settings.smallest_theta0, LATTICE_PER_SIGN
        )

    @property
    def map(self) -> RegionSet:
        """The map it plans over (:attr:`known_map`)."""
        return self._map

    @property
    def known_map(self) -> RegionSet:
        """The map as the planner holds it (canonical: duplicates and nested circles dropped)."""
        return self._map

    def add_regions(self, regions: tuple[Region, ...]) -> None:
        """Regions the map lacked: added, and the route dropped (the next plan routes again)."""
        assert self.regions is not None
        regions = tuple(regions)  # read twice below
        self.regions = (*self.regions, *regions)
        # Made canonical from what the new regions change (.canonical.CanonicalMap): the same
        # writing as the whole map's, without testing hundreds of circles against each other.
        self._map = RegionSet(self._canonical.add(regions))
        self._packed = PackedMap.of(self._map)
        self.route = None

    def progress_at(self, point: tuple[float, float], floor: float) -> float:
        """Route length (m) at the route sample nearest to ``point`` among those at or beyond
        ``floor`` (m): how far along the route a robot there is (0 without a route)."""
        if self.route is None:
            return 0.0
        ahead = np.flatnonzero(self.route.along >= floor)
        if ahead.size == 0:
            return floor
        offset = self.route.points[ahead] - np.asarray(point)
        return float(self.route.along[ahead[int(np.argmin(np.hypot(*offset.T)))]])

    def plan_route(self, start: tuple[float, float]) -> Route | None:
        """The route from ``start`` (see the module docstring), or None if none exists."""
        assert self.regions is not None
        # The map's one writing (.canonical), as every search of the planner reads it.
        found = route_path(self._map.regions, start, self.goal, self.settings.route_margin)
        self.route = None if found is None else resampled(found[0].points, self.settings.spacing)
        return self.route

    def plan(self, pose: tuple[float, float, float], progress: float = 0.0) -> Segment | None:
        """The best certified segment from ``pose`` (m, m, rad) to a target beyond ``progress``
        (route length already covered, m), or None if no candidate is certified (then, for
        ``progress > 0``, none of a route planned again from ``pose`` either; see the module
        docstring)."""
        started = time.perf_counter()
        if self.route is None and self.plan_route((pose[0], pose[1])) is None:
            return None
        route = self.route
        assert route is not None
        best = self._search(pose, route, progress)
        if best is None and progress > 0.0:
            # Off the route's assumptions (a fallback, a drift): route again from here.
            if self.plan_route((pose[0], pose[1])) is not None:
                assert self.route is not None
                best = self._search(pose, self.route, 0.0)
        if best is None:
            return None
        seconds = time.perf_counter() - started
        return Segment(**{**best.__dict__, "seconds": seconds})

    def _targets(
        self, pose: tuple[float, float, float], route: Route, progress: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Targets ahead ``(J, 2)``, their remaining route length and their route position."""
        s = self.settings
        ahead = (route.along > progress + 1e-9) & (route.along <= progress + s.lookahead)
        index = np.flatnonzero(ahead)
        if index.size == 0:
            index = np.array([len(route.along) - 1])
        if s.targets == 1:
            index = index[-1:]  # the farthest alone (the spread below would keep the nearest)
        if index.size > s.targets:
            pick = np.unique(np.round(np.linspace(0, index.size - 1, s.targets)).astype(int))
            index = index[pick]
        index = index[::-1]  # the farthest first
        points = route.points[index]
        return points, route.length - route.along[index], route.along[index]

    def _search(
        self, pose: tuple[float, float, float], route: Route, progress: float
    ) -> Segment | None:
        s = self.settings
        basis = self.basis
        assert isinstance(basis, Basis)
        x, y, heading = pose
        start = np.array([x, y])
        d_start = float(self._map.clearance(start))
        margin = min(s.margin, 0.5 * d_start)
        if margin <= 0.0:
            return None
        points, remaining, along = self._targets(pose, route, progress)
        null_dims = self.terms - 2
        mesh = np.stack(np.meshgrid(*[s.null_grid] * null_dims, indexing="ij"), -1)
        z_grid = mesh.reshape(-1, null_dims)  # (Z, N - 2)
        lattice = self._lattice
        goal = np.asarray(self.goal)
        blocks: list[tuple[int, int]] = []  # (target, lattice index) per block of len(z_grid)
        seen = np.zeros((len(points), len(self._packed.radii)), dtype=bool)
        longest = np.zeros(len(points))
        for j, q in enumerate(points):
            rel = start - q
            distance = float(np.hypot(*rel))
            final = bool(np.hypot(*(q - goal)) < 1e-9)
            if distance < 1e-6 and not final:
                continue  # a target where the robot already is: no segment to it makes progress
            # Paths whose extent (|p - start| + |p - q| along them) is at most ``longest`` only:
            # the circles beyond that ellipse, grown by the margin, are not screened
            # (``PackedMap.within``), so a path beyond it is not certified.
            longest[j] = s.detour * distance + s.handover
            seen[j] = self._packed.within(start, q, longest[j] + 2.0 * margin)
            chosen = {lattice.nearest(t) for t in self._offsets(heading, rel, final)}
            blocks += [(j, g) for g in sorted(chosen)]
        if not blocks:
            return None
        target = np.repeat(np.array([b[0] for b in blocks]), len(z_grid))
        grid = np.repeat(np.array([b[1] for b in blocks]), len(z_grid))
        theta0 = lattice.values[grid]
        psi = heading - theta0
        rel = start[None, :] - points[target]
        cos, sin = np.cos(psi), np.sin(psi)
        local = np.stack([cos * rel[:, 0] + sin * rel[:, 1], -sin * rel[:, 0] + cos * rel[:, 1]], 1)
        fits, nulls = lattice.fit, lattice.null  # (L, N, 2), (L, N, N - 2)
        distance = np.hypot(rel[:, 0], rel[:, 1])
        z = np.tile(z_grid, (len(blocks), 1))
        coefficients = np.einsum("kij,kj->ki", fits[grid], local) + distance[:, None] * np.einsum(
            "kij,kj->ki", nulls[grid], z
        )
        # Predicted lengths first (no clearance needed), then the screening in cost order.
        w = np.abs(np.einsum("kmn,kn->km", lattice.velocity[grid], coefficients))
        ds = lattice.ds
        predicted = np.sum(0.5 * (w[:, 1:] + w[:, :-1]) * ds[None, :], axis=1)
        estimate = predicted + (1.0 + s.hop_cost / s.lookahead) * remaining[target]
        order = np.argsort(estimate, kind="stable")
        lowest, bound, length, fastest, extent, found = evaluate(
            lattice, coefficients, grid, psi, points[target], target, start, self._packed, seen,
            margin, order, longest,
        )  # fmt: skip
        # The first candidate the screening certifies; else, in cost order, those whose samples
        # kept the margin, for the certified search.
        reached = np.isfinite(length) & (lowest >= margin) & (extent <= longest[target])
        if found >= 0:
            trial = [found]
        else:
            trial = [int(k) for k in order if reached[k]][: s.refine]
        for k in trial:
            j = int(target[k])
            via = (float(points[j, 0]), float(points[j, 1]), float(psi[k]))
            certified = bool(bound[k] >= margin)
            if not certified and not certify(
                basis, self.terms, float(theta0[k]), coefficients[k], via, self._map, margin
            ):
                continue
            grid_k = lattice.grids[int(grid[k])]
            exact = _exact_fit(grid_k, basis, self.terms, coefficients[k], start, via)
            segment = Segment(
                via=via,
                theta0=float(theta0[k]),
                coefficients=exact,
                null=tuple(float(v) for v in z[k]),
                length=float(length[k]),
                top_speed=float(fastest[k]),
                handover=0.0,
                bound=float(bound[k]) if certified else margin,
                final=bool(np.hypot(*(points[j] - goal)) < 1e-9),
                progress=float(along[j]),
                seconds=0.0,
            )
            if segment.final and self.goal_theta is not None and s.exact_goal_heading:
                segment = self._at_goal_heading(segment, heading, start, margin)
            return _with_handover(segment, grid_k, s.handover)
        return None

    def _at_goal_heading(
        self, segment: Segment, heading: float, start: FloatArray, margin: float
    ) -> Segment:
        """``segment`` (the last, on the lattice) re-fitted at the exact ``theta0`` of the goal's
        heading by the least change of ``C``, if the certified search certifies it; else as is."""
        assert self.goal_theta is not None and isinstance(self.basis, Basis)
        theta0 = _wrap(heading - self.goal_theta)
        via = (segment.via[0], segment.via[1], heading - theta0)
        grid = headings(self.basis, self.terms, theta0)
        refit = _exact_fit(grid, self.basis, self.terms, segment.coefficients, start, via)
        if not certify(self.basis, self.terms, theta0, refit, via, self._map, margin):
            return segment
        w = np.abs(grid.velocity @ refit)
        length = float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(grid.s)))
        return Segment(
            **{
                **segment.__dict__,
                "via": via,
                "theta0": theta0,
                "coefficients": refit,
                "length": length,
                "top_speed": float(w.max()),
                "bound": margin,
            }
        )

    def _offsets(self, heading: float, rel: FloatArray, final: bool) -> list[float]:
        """The ``theta0`` values tried for one target: those near the direct relation first,
        then the general grid; for the last segment of a goal with a heading, that heading's."""
        if final and self.goal_theta is not None:
            theta0 = _wrap(heading - self.goal_theta)
            return [theta0] if abs(theta0) >= self.settings.smallest_theta0 else []
        # Bearing of the target less the heading: the direct segment has theta0 ~ 4 offset
        # (start at y / x = (3/4) theta0 in the via-pose's frame, heading theta0 against it).
        bearing = math.atan2(-rel[1], -rel[0])
        offset = _wrap(heading - bearing)
        smallest = self.settings.smallest_theta0
        out: list[float] = []
        for factor in self.settings.direct_factors:
            value = 4.0 * offset * factor
            if abs(value) < smallest:
                value = math.copysign(smallest, value if value else 1.0)
            if abs(value) <= math.pi:
                out.append(value)
        if abs(offset) < smallest and out:  # none when every factor's value is beyond pi
            out.append(-out[0])
        out += [sign * t for t in self.settings.theta0_grid for sign in (1.0, -1.0)]
        return out


def _exact_fit(
    grid: Headings,
    basis: Basis,
    terms: int,
    coefficients: FloatArray,
    start: FloatArray,
    via: tuple[float, float, float],
) -> FloatArray:
    """``coefficients`` corrected so that ``G(theta0) C = X0`` holds to rounding: the screening's
    pseudo-inverse is refined by the package's stable minimum-norm solve of the residual (a
    change of the order of rounding, which the certificate's margin covers)."""
    qx, qy, psi = via
    c, s = math.cos(psi), math.sin(psi)
    rel = start - np.array([qx, qy])
    local = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
    g0 = basis.position_matrix(grid.theta0, terms)
    residual = local - g0 @ coefficients
    return np.asarray(coefficients + minimum_norm_solution(g0, residual).coefficients)


def _with_handover(segment: Segment, grid: Headings, handover: float) -> Segment:
    """``segment`` with the ``|theta|`` at which its remaining predicted path is ``handover`` m
    (or half its length): the hand-over rule; 0 for the last segment."""
    if segment.final:
        return segment
    w = np.abs(grid.velocity @ segment.coefficients)
    pieces = 0.5 * (w[1:] + w[:-1]) * np.diff(grid.s)
    left = np.concatenate([np.cumsum(pieces[::-1])[::-1], [0.0]])  # path left after theta_k
    target = min(handover, 0.5 * segment.length)
    k = int(np.argmax(left <= target))
    return Segment(**{**segment.__dict__, "handover": float(abs(grid.theta[k]))})


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)
