"""A map built from distance readings alone: what a distance-only robot can know of its world.

A distance-only robot (``bessel-guarded``) knows its start pose, its heading, the ``(v, omega)``
it applied (so, by integrating them, its position: odometry) and at every sample one distance
reading ``r_i``, the clearance of its position ``p_i`` to the nearest region.  Two things follow
from the readings without any map:

* every reading certifies a **free disk** ``B(p_i, r_i)``: no region reaches into it;
* while one region is the nearest, its readings determine it.  For a circle of centre ``c`` and
  radius ``R``, ``r_i = |p_i - c| - R``; squared, ``2 p_i . c + 2 r_i R - k = |p_i|^2 - r_i^2``
  with ``k = |c|^2 - R^2``, linear in ``(c, R, k)`` (the algebraic fit, 4 readings at least),
  then refined by Gauss-Newton on ``|p_i - c| - R - r_i``.  For a wall (a half-plane),
  ``r_i = n . p_i - b`` with ``|n| = 1``, linear in ``p_i``.  For other shapes the circle is a
  local osculating estimate.

:func:`fit_circle` and :func:`fit_wall` fit one window of readings; :class:`SensedMap` keeps the
robot's history, tries windows ending at the latest reading, and keeps the estimates that explain
their window (root-mean-square residual within ``tolerance``), are well conditioned, and enter no
free disk of the history.  Which region is nearest changes along the path; a window that spans
such a change is explained by no single circle or wall and is refused (the readings of the bench
are exact to rounding, so the residual test is sharp; with noisy readings ``tolerance`` must be
raised to the noise level, and the estimates get as uncertain as :func:`fit_circle`'s ``spread``
says).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.obstacles import Circle, Region, Wall
from ..mapping.fits import refine_circle


@dataclass(frozen=True)
class CircleEstimate:
    """A circle fitted to readings.

    ``rms`` is the root-mean-square residual of the readings (m); ``spread`` the standard
    deviation of the centre and radius (m, the largest of the three) that a reading noise of
    ``noise`` m would give, from the fit's Jacobian (``noise sqrt(max diag (J^T J)^-1)``).
    """

    x: float
    y: float
    radius: float
    rms: float
    spread: float

    def region(self, grow: float) -> Circle:
        """The estimate as a region, grown by ``grow`` m."""
        return Circle(self.x, self.y, self.radius + grow)

    def clearance(self, points: ArrayLike) -> FloatArray:
        """``|p - centre| - radius`` (m) for points ``(..., 2)`` (m), shape ``(...)``; negative
        inside."""
        p = np.asarray(points, dtype=np.float64)
        return np.asarray(np.hypot(p[..., 0] - self.x, p[..., 1] - self.y) - self.radius)


@dataclass(frozen=True)
class WallEstimate:
    """A wall (half-plane) fitted to readings: ``clearance = dot(normal, p - point)``."""

    point: tuple[float, float]
    normal: tuple[float, float]
    rms: float
    spread: float

    def region(self, grow: float) -> Wall:
        """The estimate as a region, grown by ``grow`` m (the wall's margin)."""
        return Wall(self.point, self.normal, grow)

    def clearance(self, points: ArrayLike) -> FloatArray:
        """``dot(normal, p - point)`` (m) for points ``(..., 2)`` (m), shape ``(...)``; negative
        behind."""
        p = np.asarray(points, dtype=np.float64) - np.asarray(self.point)
        return np.asarray(p @ np.asarray(self.normal))


Estimate = CircleEstimate | WallEstimate


def fit_circle(
    points: ArrayLike, readings: ArrayLike, noise: float = 1e-6
) -> CircleEstimate | None:
    """The circle whose clearance best matches ``readings`` (m) at ``points`` (m, shape
    ``(n, 2)``), least squares; None if the readings do not determine one (fewer than 4, a
    singular algebraic system, a radius not above zero).  ``noise`` (m) scales ``spread``."""
    p = np.asarray(points, dtype=np.float64)
    r = np.asarray(readings, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(r) != len(p) or len(r) < 4:
        return None
    origin = p.mean(axis=0)
    q = p - origin  # centred, for the conditioning of the algebraic system
    system = np.column_stack([2.0 * q, 2.0 * r, -np.ones(len(r))])
    rhs = np.einsum("ij,ij->i", q, q) - r * r
    if np.linalg.matrix_rank(system, tol=1e-10 * np.abs(system).max()) < 4:
        return None
    params, *_ = np.linalg.lstsq(system, rhs, rcond=None)
    return _refine(q, r, origin, params[:2].copy(), float(params[2]), noise)


def fit_circle_pair(
    points: ArrayLike, readings: ArrayLike, noise: float = 1e-6
) -> list[CircleEstimate]:
    """Both circles that readings along a nearly straight stretch allow: from a line, a circle
    and its mirror image across it give the same readings.  In the frame of the points'
    principal line (``s`` along, ``t`` across), ``(r + R)^2 = (s - a)^2 + b^2`` is linear in
    ``(a, R, R^2 - a^2 - b^2)``; each of ``(a, +b)`` and ``(a, -b)`` then starts the full
    refinement.  Where the path curves enough, the mirror's residual tells them apart."""
    p = np.asarray(points, dtype=np.float64)
    r = np.asarray(readings, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(r) != len(p) or len(r) < 4:
        return []
    origin = p.mean(axis=0)
    q = p - origin
    _, _, axes = np.linalg.svd(q, full_matrices=False)
    along, across = axes[0], np.array([-axes[0][1], axes[0][0]])
    s = q @ along
    system = np.column_stack([2.0 * s, 2.0 * r, np.ones(len(r))])
    if np.linalg.matrix_rank(system, tol=1e-10 * np.abs(system).max()) < 3:
        return []
    (a, radius, k), *_ = np.linalg.lstsq(system, s * s - r * r, rcond=None)
    b = math.sqrt(max(0.0, radius * radius - a * a - k))
    found = []
    for side in (1.0, -1.0):
        centre = a * along + side * b * across
        estimate = _refine(q, r, origin, centre, float(radius), noise)
        if estimate is not None:
            found.append(estimate)
    return found


def _refine(
    q: FloatArray,
    r: FloatArray,
    origin: FloatArray,
    centre: FloatArray,
    radius: float,
    noise: float,
) -> CircleEstimate | None:
    """Gauss-Newton on ``|q_i - c| - R - r_i`` from ``(centre, radius)`` (``q`` the points
    less ``origin``; :func:`besselnav.mapping.fits.refine_circle`); the estimate in world
    coordinates, or None."""
    found = refine_circle(q, r, centre, radius)
    if found is None:
        return None
    centre, radius, residual, jacobian = found
    if not radius > 0.0:
        return None
    spread = _spread(jacobian, noise)
    x, y = (float(v) for v in centre + origin)
    rms = float(np.sqrt(np.mean(residual * residual)))
    return CircleEstimate(x, y, radius, rms, spread)


def fit_wall(points: ArrayLike, readings: ArrayLike, noise: float = 1e-6) -> WallEstimate | None:
    """The half-plane whose clearance ``dot(n, p) - b`` best matches ``readings`` at ``points``
    (linear least squares, then ``n`` normalised); None if fewer than 3 readings, points on one
    line (the fit is then not determined) or a gradient far from unit length (not a wall)."""
    p = np.asarray(points, dtype=np.float64)
    r = np.asarray(readings, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(r) != len(p) or len(r) < 3:
        return None
    origin = p.mean(axis=0)
    system = np.column_stack([p - origin, np.ones(len(r))])
    if np.linalg.matrix_rank(system, tol=1e-10 * max(1.0, np.abs(system).max())) < 3:
        return None
    params, *_ = np.linalg.lstsq(system, r, rcond=None)
    gradient = params[:2]
    length = float(np.hypot(*gradient))
    if abs(length - 1.0) > 0.05:
        return None
    normal = gradient / length
    # The line where the clearance is zero, through the foot of the centroid.
    offset = float(params[2])  # clearance at the centroid
    point = origin - offset * normal
    residual = (p - point) @ normal - r
    spread = _spread(system, noise)
    rms = float(np.sqrt(np.mean(residual * residual)))
    return WallEstimate(
        (float(point[0]), float(point[1])), (float(normal[0]), float(normal[1])), rms, spread
    )


def _spread(jacobian: FloatArray, noise: float) -> float:
    """``noise`` times the largest standard deviation of the parameters of a least-squares fit
    with this Jacobian (inf where it is singular)."""
    normal = jacobian.T @ jacobian
    try:
        covariance = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        return math.inf
    diagonal = np.diag(covariance)
    if not np.all(np.isfinite(diagonal)) or np.any(diagonal < 0.0):
        return math.inf
    return float(noise * math.sqrt(float(diagonal.max())))


@dataclass
class SensedMap:
    """The robot's readings along its odometry, and the regions estimated from them.

    Parameters
    ----------
    tolerance : float
        m: the largest root-mean-square residual of a window that an estimate explains.
    noise : float
        m: the reading noise assumed for ``spread`` (the bench's readings are exact to rounding).
    max_spread : float
        m: an estimate whose ``spread`` exceeds this is not kept (ill-conditioned window).
    windows : tuple of int
        Window lengths (samples no estimate explains, ending at the latest reading) tried,
        shortest first; the longest that a model explains is kept.
    min_travel : float
        m: the least path length a window must span (a robot at rest learns nothing new).
    wall_travel : float
        m: the least path length of a window fitted to a wall.
    lookback : int
        Samples back from the latest among which the windows' samples are taken.
    free_slack : float
        m: how far an estimate may reach into a free disk of the history (rounding).
    """

    tolerance: float = 1e-8
    noise: float = 1e-6
    max_spread: float = 0.02
    windows: tuple[int, ...] = (5, 8, 12, 18, 27, 40)
    min_travel: float = 0.05
    wall_travel: float = 0.3
    lookback: int = 200
    free_slack: float = 1e-6
    points: list[tuple[float, float]] = field(default_factory=list)
    readings: list[float] = field(default_factory=list)
    estimates: list[Estimate] = field(default_factory=list)
    #: Windows fitted, and estimates refused by the free-disk test (for tests and reports).
    fits: int = 0
    refused: int = 0

    def __post_init__(self) -> None:
        self.tolerance = check.positive("tolerance", self.tolerance)
        self.noise = check.positive("noise", self.noise)

    def record(self, point: tuple[float, float], reading: float) -> None:
        """One sample: the odometry position (m) and the distance reading there (m)."""
        if math.isfinite(reading):
            self.points.append(point)
            self.readings.append(reading)

    def explained(self, point: ArrayLike, reading: float, slack: float) -> bool:
        """Whether some estimate gives ``reading`` at ``point`` within ``slack`` m: the nearest
        region is one the map already has."""
        return any(abs(float(e.clearance(point)) - reading) <= slack for e in self.estimates)

    def estimate(self) -> Estimate | None:
        """Fit windows ending at the latest reading; the new estimate kept, if any (one the map
        has already, within the estimates' spread and ``tolerance``, is not new)."""
        points, readings = self._unexplained()
        n = len(readings)
        best: Estimate | None = None
        for size in self.windows:
            if size > n:
                break
            p, r = points[n - size :], readings[n - size :]
            steps = np.diff(p, axis=0)
            travel = float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))
            if travel < self.min_travel:
                continue
            self.fits += 1
            found: Estimate | None = fit_circle(p, r, self.noise)
            if found is None or found.rms > self.tolerance or found.spread > self.max_spread:
                # A wall only from a long enough stretch: over a short one a circle's curvature
                # hides below the tolerance, and a wrong wall (a half-plane) closes the way.
                found = fit_wall(p, r, self.noise) if travel >= self.wall_travel else None
            if found is None or found.rms > self.tolerance or found.spread > self.max_spread:
                if best is not None:
                    break  # a longer window reaches past the region's stretch
                continue
            best = found
        if best is None:
            return None
        if not self._outside_free_disks(best):
            self.refused += 1
            return None
        for known in self.estimates:
            if _same(known, best, self.tolerance):
                return None
        self.estimates.append(best)
        return best

    def estimate_at_contact(self) -> list[Estimate]:
        """At a contact that no estimate explains and :meth:`estimate` could not fit (a path
        too straight: a reflex drives back along the way it came), both circles of
        :func:`fit_circle_pair` that explain the longest window possible and enter no free
        disk: the true one among them.  The new ones are kept and returned."""
        points, readings = self._unexplained()
        n = len(readings)
        for size in reversed(self.windows):
            if size > n:
                continue
            p, r = points[n - size :], readings[n - size :]
            steps = np.diff(p, axis=0)
            if float(np.sum(np.hypot(steps[:, 0], steps[:, 1]))) < self.min_travel:
                continue
            found = [
                e
                for e in fit_circle_pair(p, r, self.noise)
                if e.rms <= self.tolerance and self._outside_free_disks(e)
            ]
            if not found:
                continue
            new: list[Estimate] = [
                e for e in found if not any(_same(k, e, self.tolerance) for k in self.estimates)
            ]
            self.estimates.extend(new)
            return new
        return []

    def _unexplained(self) -> tuple[FloatArray, FloatArray]:
        """The samples among the last ``lookback`` that no estimate explains (within ten times
        ``tolerance``), oldest first; none if the latest is explained.  A reading that a known
        region explains says nothing of another, so the windows are taken from these only (they
        need not be consecutive: the nearest region may alternate between two)."""
        p = np.asarray(self.points[-self.lookback :], dtype=np.float64).reshape(-1, 2)
        r = np.asarray(self.readings[-self.lookback :], dtype=np.float64)
        keep = np.ones(len(r), dtype=bool)
        for estimate in self.estimates:
            keep &= np.abs(estimate.clearance(p) - r) > 10.0 * self.tolerance
        if len(r) == 0 or not keep[-1]:
            return np.zeros((0, 2)), np.zeros(0)
        return p[keep], r[keep]

    def _outside_free_disks(self, estimate: Estimate) -> bool:
        p = np.asarray(self.points)
        r = np.asarray(self.readings)
        return bool(np.all(estimate.clearance(p) >= r - self.free_slack - estimate.spread))


def _same(a: Estimate, b: Estimate, tolerance: float) -> bool:
    slack = 10.0 * tolerance + 3.0 * (a.spread + b.spread)
    if isinstance(a, CircleEstimate) and isinstance(b, CircleEstimate):
        return math.hypot(a.x - b.x, a.y - b.y) <= slack and abs(a.radius - b.radius) <= slack
    if isinstance(a, WallEstimate) and isinstance(b, WallEstimate):
        offset = float(np.dot(np.subtract(b.point, a.point), a.normal))
        return float(np.dot(a.normal, b.normal)) >= 1.0 - slack and abs(offset) <= slack
    return False


def regions_of(estimates: list[Estimate], grow: float, most: float) -> tuple[Region, ...]:
    """The estimates as regions to plan around, each grown by ``grow`` m plus three times its
    ``spread`` (at most ``most`` m: an ill-conditioned estimate from exact readings is still
    close; its spread says how much reading noise would move it)."""
    return tuple(e.region(grow + min(3.0 * e.spread, most)) for e in estimates)
