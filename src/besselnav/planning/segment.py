"""One planned segment: a start fit chosen from its family of solutions and certified clear.

A segment drives the robot from its pose towards a *via-pose* ``(q, psi)`` with the controller
of eqs. (1) and (3): in the via-pose's frame the path is ``X(theta) = G(theta) C``, ``theta``
(the heading less ``psi``) from ``theta0`` to 0.  The start fit ``G(theta0) C = X0`` (eq. 1) is
2 equations in ``N`` unknowns: its solutions are

    C = P X0 + Z z,    P the minimum-norm solution operator (Corollary 1),

``Z`` an ``N x (N-2)`` basis of the null space of ``G(theta0)`` and ``z`` free.  The minimum-norm
fit alone leaves the higher columns almost unused (they scale like ``theta^(2i+1)``), so the
family is searched in the coordinates ``z`` of the null space of ``G(theta0)`` with its columns
equilibrated (each column of ``G(theta0)`` scaled to unit length): ``z`` is then in metres, the
size of the displacement it can make at the start's heading.

**Candidates.**  For each start heading offset ``theta0`` of a grid (the via heading is then
``psi = heading - theta0``), each target ``q`` and each ``z`` of a grid, the path is evaluated
at once on a grid of headings (one matrix product per ``theta0``).

**Certificate.**  The clearance is 1-Lipschitz and ``|dX/dtheta|`` is bounded on
``|theta| <= |theta_k|`` by the basis's :meth:`~besselnav.core.basis.Basis.slope_bound` ``L_k``,
so between grid headings ``theta_k, theta_(k+1)`` the clearance stays above
``(d_k + d_(k+1) - L_k |theta_k - theta_(k+1)|) / 2`` (the bound of :mod:`besselnav.core.hits`);
beyond the last heading ``theta_M`` the path stays within ``L_M |theta_M|`` of ``X(theta_M)``.  A
candidate whose bound is at least the margin everywhere is *certified*: for the kinematic model
(eq. 2) its whole path, from ``theta0`` to the via-pose, keeps that clearance from every region.
A candidate that the grid bound cannot decide but whose samples keep the margin is decided by
:func:`besselnav.core.hits.first_hit` (the certified bisection the engines use).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..core.basis import Basis, FloatArray
from ..core.hits import ResolutionError, first_hit
from ..core.obstacles import Region, RegionSet, Wall

#: Grid of the screening, in ``s = log(theta0 / theta)``: ``s_k = S (k / (M - 1))^2``, dense
#: where the path moves most (it travels like ``theta^3``).
SCREEN_POINTS = 72
#: ``S``: the grid ends at ``|theta| = |theta0| e^-S``, where the path has converged to within
#: ``(e^-S)^3`` of its size.
SCREEN_SPAN = 7.0
#: Depth of the refined search (m): a certificate at margin ``m`` guarantees ``m - this``.
REFINE_DEPTH = 1e-9


@dataclass(frozen=True)
class Headings:
    """The grid of headings of one ``theta0``, with ``G`` and ``H / a`` on it.

    ``theta`` (shape ``(M,)``) runs from ``theta0`` towards 0; ``position`` is ``G`` (``(M, 2,
    N)``), ``velocity`` ``H / a`` (``(M, N)``); ``fit`` is the minimum-norm operator ``P`` (``(N,
    2)``, ``C = P X0``) and ``null`` the null-space basis ``Z`` (``(N, N - 2)``).
    """

    theta0: float
    theta: FloatArray
    s: FloatArray
    position: FloatArray
    velocity: FloatArray
    fit: FloatArray
    null: FloatArray
    slope: FloatArray


def headings(basis: Basis, terms: int, theta0: float) -> Headings:
    """The screening grid of ``theta0`` (rad, non-zero) and the family of its start fit."""
    return headings_many(basis, terms, [theta0])[0]


def headings_many(basis: Basis, terms: int, theta0s: list[float]) -> list[Headings]:
    """:func:`headings` of several ``theta0`` at once (one evaluation of the ``J_n``)."""
    k = np.arange(SCREEN_POINTS, dtype=np.float64)
    s = SCREEN_SPAN * (k / (SCREEN_POINTS - 1)) ** 2
    theta = np.asarray(theta0s, dtype=np.float64)[:, None] * np.exp(-s)[None, :]  # (T, M)
    g, h = basis.position_and_velocity(theta, terms)  # type: ignore[attr-defined]
    g0 = g[:, 0]  # (T, 2, N)
    scale = 1.0 / np.linalg.norm(g0, axis=1)  # equilibrate the columns (theta^(2i+1) sizes)
    _, _, vt = np.linalg.svd(g0 * scale[:, None, :])
    null = scale[:, :, None] * vt[:, 2:].transpose(0, 2, 1)  # G(theta0) @ null = 0
    # Minimum-norm operator: C = P X0 solves G C = X0 with the least |C| (Corollary 1).
    fit = np.linalg.pinv(g0)
    # slope_bound is linear in |C|: its value for each unit C, at each grid heading, (T, M, N).
    unit = np.eye(terms)[None, None, :, :]
    slope = np.asarray(basis.slope_bound(unit, np.abs(theta)[:, :, None]), dtype=np.float64)
    return [
        Headings(float(t0), theta[i], s, g[i], h[i], fit[i], null[i], slope[i])
        for i, t0 in enumerate(theta0s)
    ]


@dataclass(frozen=True)
class PackedMap:
    """A map as the compiled screening reads it: circles ``centres (n, 2)``, ``radii (n,)``,
    walls ``(w, 3)`` rows ``(n_x, n_y, offset)`` (clearance ``dot(n, p) - offset``) and the other
    regions, whose clearance numpy adds afterwards."""

    regions: RegionSet
    centres: FloatArray
    radii: FloatArray
    walls: FloatArray
    others: tuple[Region, ...]

    @classmethod
    def of(cls, regions: RegionSet) -> PackedMap:
        """``regions`` packed: its circles, its walls as rows ``(n_x, n_y, dot(n, point) +
        margin)`` and its other regions kept as they are."""
        walls = [r for r in regions.others if isinstance(r, Wall)]
        rows = np.array(
            [[*w.normal, float(np.dot(w.normal, w.point)) + w.margin] for w in walls],
            dtype=np.float64,
        ).reshape(-1, 3)
        others = tuple(r for r in regions.others if not isinstance(r, Wall))
        return cls(regions, regions.centres, regions.radii, rows, others)

    def within(self, start: FloatArray, end: FloatArray, length: float) -> NDArray[np.bool_]:
        """Which circles ``(n,)`` a path from ``start`` to ``end`` no longer than ``length`` (m)
        can meet.

        A point ``p`` of such a path has ``|p - start| + |p - end| <= length``; a circle whose
        every point has that sum above ``length`` (``|c - start| + |c - end| - 2 r > length``)
        is not met.  The caller passes ``length`` plus twice the margin, so that the circles
        left out keep the margin from any such path too.
        """
        d = (
            np.hypot(self.centres[:, 0] - start[0], self.centres[:, 1] - start[1])
            + np.hypot(self.centres[:, 0] - end[0], self.centres[:, 1] - end[1])
            - 2.0 * self.radii
        )
        return np.asarray(d <= length)


@dataclass(frozen=True)
class Candidates:
    """Paths of many ``C`` of one ``theta0``: ``coefficients (K, N)``, world points ``(M, K,
    2)``, lengths ``(K,)``, largest ``|w|`` ``(K,)`` and the certified lower bound of the
    clearance along each path ``(K,)`` (m), with the lowest sampled clearance ``(K,)``."""

    coefficients: FloatArray
    points: FloatArray
    length: FloatArray
    top_speed: FloatArray
    bound: FloatArray
    lowest: FloatArray


@dataclass(frozen=True)
class Lattice:
    """The screening grids of a fixed lattice of ``theta0`` values, stacked for the compiled
    screening: ``values (L,)`` (``2 * per_sign``, log-spaced magnitudes from ``smallest`` to
    ``pi``, each sign), ``grids`` their :class:`Headings` and the stacked arrays ``position (L,
    M, 2, N)``, ``velocity (L, M, N)``, ``slope (L, M, N)``, ``top (L, M)``, ``fit (L, N, 2)``,
    ``null (L, N, N - 2)``, and the steps ``ds (M - 1,)`` in ``log |theta|``.  Built once per
    planner, so that no plan evaluates a ``J_n``."""

    values: FloatArray
    grids: tuple[Headings, ...]
    position: FloatArray
    velocity: FloatArray
    slope: FloatArray
    top: FloatArray
    fit: FloatArray
    null: FloatArray
    ds: FloatArray

    @classmethod
    def build(cls, basis: Basis, terms: int, smallest: float, per_sign: int) -> Lattice:
        """The lattice of ``per_sign`` magnitudes of ``theta0`` (rad), log-spaced from
        ``smallest`` to ``pi``, of each sign, with the screening grids of ``basis`` at ``terms``
        terms for each (:func:`headings_many`)."""
        magnitudes = np.geomspace(smallest, math.pi, per_sign)
        values = np.concatenate([magnitudes, -magnitudes])
        grids = tuple(headings_many(basis, terms, [float(v) for v in values]))
        return cls(
            values,
            grids,
            np.ascontiguousarray(np.stack([g.position for g in grids])),
            np.ascontiguousarray(np.stack([g.velocity for g in grids])),
            np.ascontiguousarray(np.stack([g.slope for g in grids])),
            np.ascontiguousarray(np.stack([np.abs(g.theta) for g in grids])),
            np.stack([g.fit for g in grids]),
            np.stack([g.null for g in grids]),
            np.diff(grids[0].s),
        )

    def nearest(self, theta0: float) -> int:
        """Index of the lattice value nearest to ``theta0`` in ``log |theta0|``, same sign
        (clipped to the lattice's range)."""
        half = len(self.values) // 2
        low, high = math.log(self.values[0]), math.log(self.values[half - 1])
        step = (high - low) / (half - 1)
        i = round((math.log(max(abs(theta0), 1e-300)) - low) / step)
        i = min(max(i, 0), half - 1)
        return i if theta0 > 0 else i + half


def evaluate(
    lattice: Lattice,
    coefficients: FloatArray,
    grid: NDArray[np.int64],
    psi: FloatArray,
    origins: FloatArray,
    target: NDArray[np.int64],
    start: FloatArray,
    packed: PackedMap,
    seen: NDArray[np.bool_],
    margin: float,
    order: NDArray[np.int64],
    longest: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:
    """Lowest sampled clearance, certified bound, length, largest ``|w|`` and extent (an upper
    bound of ``|p - start| + |p - q|`` on the path, see :mod:`._kernel`; each ``(K,)``, m) of
    the paths ``X = G C`` of candidates ``coefficients (K, N)`` on lattice grids ``grid (K,)``
    in the frames of via-poses at ``origins (K, 2)`` (world) with headings ``psi (K,)`` (rad),
    testing the circles of ``seen[target]``, in ``order`` until the first certified one
    (whose index is returned last, -1 if none; see :func:`._kernel.screen`).  A candidate whose
    samples come within ``margin`` of a region, or that was not reached, has bound ``-inf`` and
    length ``inf`` (compiled, with early exit).  Regions other than circles and walls are
    checked by numpy for the candidates the kernel reached, which may undo its choice: the
    screening then goes on from the next candidate in ``order``."""
    from ._kernel import screen

    rotation = np.ascontiguousarray(np.stack([np.cos(psi), np.sin(psi)], axis=1))
    counts = seen.sum(axis=1)
    seen_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    seen_index = np.nonzero(seen)[1].astype(np.int64)  # row-major: target by target
    order = np.ascontiguousarray(order, dtype=np.int64)
    coefficients, origins = np.ascontiguousarray(coefficients), np.ascontiguousarray(origins)
    longest = np.ascontiguousarray(longest)
    others = RegionSet(packed.others) if packed.others else None
    lowest = bound = length = fastest = extent = np.empty(0)
    while True:
        # The kernel stops at the first candidate it certifies against circles and walls; when
        # the other regions undo that choice, it screens on from the next candidate in order.
        part = screen(
            lattice.position, lattice.velocity, lattice.slope, lattice.top,
            lattice.ds, coefficients, grid, rotation, origins, target,
            (float(start[0]), float(start[1])), packed.centres, packed.radii, seen_start,
            seen_index, packed.walls, margin, order, longest,
        )  # fmt: skip
        if not lowest.size:
            lowest, bound, length, fastest, extent = part[:5]
        else:  # keep what earlier screenings found for the candidates this one did not reach
            # Every candidate this screening processed has its lowest sample set, kept or
            # dropped (a bound or a length would miss those dropped at a circle).
            reached = part[0] > -np.inf
            merged = (lowest, bound, length, fastest, extent)
            for mine, theirs in zip(merged, part[:5], strict=True):
                mine[reached] = theirs[reached]
        found = part[5]
        if others is None:
            return lowest, bound, length, fastest, extent, found
        checked = np.isfinite(part[2])  # reached by this screening and clear of its regions
        for g in np.unique(grid[checked]):
            alive = np.flatnonzero(checked & (grid == g))
            other = evaluate_numpy(
                lattice.grids[int(g)], coefficients[alive], origins[alive], float(psi[alive[0]]),
                others,
            )  # fmt: skip
            lowest[alive] = np.minimum(lowest[alive], other.lowest)
            bound[alive] = np.minimum(bound[alive], other.bound)
            dropped = alive[other.lowest < margin]
            length[dropped], bound[dropped] = np.inf, -np.inf
        if found < 0 or bound[found] >= margin:
            return lowest, bound, length, fastest, extent, found
        order = order[int(np.flatnonzero(order == found)[0]) + 1 :]
        if not order.size:
            return lowest, bound, length, fastest, extent, -1


def evaluate_numpy(
    grid: Headings,
    coefficients: FloatArray,
    origin: FloatArray,
    psi: float,
    regions: RegionSet,
) -> Candidates:
    """Evaluate paths ``X = G C`` for coefficients ``(K, N)`` in the frame of via-poses at
    ``origin`` (``(K, 2)``, world) and heading ``psi`` (rad), against ``regions``: every sample
    of every candidate (the compiled screening's twin)."""
    m, _, n = grid.position.shape
    local = (grid.position.reshape(2 * m, n) @ coefficients.T).reshape(m, 2, -1)
    local = local.transpose(0, 2, 1)
    c, s = math.cos(psi), math.sin(psi)
    world = np.empty_like(local)
    world[..., 0] = c * local[..., 0] - s * local[..., 1] + origin[None, :, 0]
    world[..., 1] = s * local[..., 0] + c * local[..., 1] + origin[None, :, 1]
    d = regions.clearance(world)  # (M, K)
    w = np.abs(grid.velocity @ coefficients.T)  # |dX/ds|, (M, K)
    length = np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(grid.s)[:, None], axis=0)
    top = np.abs(grid.theta)
    # |dX/dtheta| <= L(|theta_k|) on [theta_(k+1), theta_k]; the tail within L(theta_M) theta_M.
    slope = grid.slope @ np.abs(coefficients).T  # (M, K)
    slack = slope[:-1] * (top[:-1] - top[1:])[:, None]
    interval = 0.5 * (d[1:] + d[:-1] - slack)
    tail = d[-1] - slope[-1] * top[-1]
    bound = np.minimum(interval.min(axis=0), tail)
    return Candidates(coefficients, world, length, w.max(axis=0), bound, d.min(axis=0))


def certify(
    basis: Basis,
    terms: int,
    theta0: float,
    coefficients: FloatArray,
    via: tuple[float, float, float],
    regions: RegionSet,
    margin: float,
) -> bool:
    """Whether the path of ``coefficients`` from ``theta0`` to the via-pose keeps ``margin`` (m)
    from every region, by the certified search (:func:`besselnav.core.hits.first_hit`).

    A path the search cannot resolve (:class:`besselnav.core.hits.ResolutionError`: a start
    already within the margin, a path too fast for floating point) is not certified."""
    qx, qy, psi = via
    c, s = math.cos(psi), math.sin(psi)

    def clearance(theta: FloatArray) -> FloatArray:
        local = basis.position_matrix(theta, terms) @ coefficients
        x = qx + c * local[..., 0] - s * local[..., 1]
        y = qy + s * local[..., 0] + c * local[..., 1]
        return np.asarray(regions.clearance(np.stack([x, y], axis=-1)) - margin)

    def speed_bound(a: FloatArray, b: FloatArray) -> FloatArray:
        return basis.slope_bound(coefficients, np.maximum(np.abs(a), np.abs(b)))

    end = theta0 * math.exp(-SCREEN_SPAN)
    grid = theta0 * np.exp(-np.linspace(0.0, SCREEN_SPAN, 8 * SCREEN_POINTS))
    try:
        if first_hit(clearance, speed_bound, grid, REFINE_DEPTH) is not None:
            return False
    except ResolutionError:
        return False
    tail = float(basis.slope_bound(coefficients, abs(end))) * abs(end)
    return float(clearance(np.array([end]))[0]) - tail >= -REFINE_DEPTH
