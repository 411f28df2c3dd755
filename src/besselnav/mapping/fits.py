"""Least-squares fits of circles and lines, with their covariance: what the maps from scans and
from distance readings fit to what they sense.

:func:`refine_circle` is Gauss-Newton on ``|q_i - c| - R - r_i`` (``r_i`` a distance reading at
``q_i``, or 0 for a point on the circle itself), shared by
:mod:`besselnav.avoidance.sensed_map` (distance readings) and :mod:`.features` (laser returns).
:func:`circle_through` fits a circle to points on it (Kasa's algebraic fit, then
:func:`refine_circle`), :func:`line_through` a line (total least squares); both give the fit's
covariance for a stated noise of the points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.basis import FloatArray

#: Gauss-Newton iterations after the algebraic fit (it converges quadratically from there).
NEWTON_STEPS = 8


def refine_circle(
    q: FloatArray, r: FloatArray, centre: FloatArray, radius: float, normal: bool = False
) -> tuple[FloatArray, float, FloatArray, FloatArray] | None:
    """Gauss-Newton on ``|q_i - c| - R - r_i`` from ``(centre, radius)``.

    Parameters
    ----------
    q : ndarray, shape (n, 2)
        Points, m (centred by the caller, for conditioning).
    r : ndarray, shape (n,)
        Readings, m: the clearance of each point to the circle (0 for points on it).
    centre : ndarray, shape (2,)
        The start's centre, m, in ``q``'s frame (updated in place).
    radius : float
        The start's radius, m.
    normal : bool
        Solve each step's least squares by its 3 x 3 normal equations (several times faster
        than the SVD of ``numpy.linalg.lstsq``, and as accurate on points centred near the
        circle: the Jacobian's columns are unit-scaled); else by ``lstsq``.

    Returns
    -------
    tuple or None
        ``(centre (2,), radius, residual (n,), jacobian (n, 3))`` at the solution (the
        Jacobian of the residual in ``(c_x, c_y, R)``), or None where a point reaches the centre
        during the iterations or the residual is not finite.
    """
    jacobian = np.empty((len(r), 3))
    for _ in range(NEWTON_STEPS):
        offset = q - centre
        distance = np.hypot(offset[:, 0], offset[:, 1])
        if not np.all(distance > 0.0):
            return None
        residual = distance - radius - r
        jacobian[:, :2] = -offset / distance[:, None]
        jacobian[:, 2] = -1.0
        if normal:
            try:
                step = np.linalg.solve(jacobian.T @ jacobian, -(jacobian.T @ residual))
            except np.linalg.LinAlgError:
                return None
        else:
            step, *_ = np.linalg.lstsq(jacobian, -residual, rcond=None)
        centre += step[:2]
        radius += float(step[2])
        if float(np.max(np.abs(step))) < 1e-14 * (1.0 + abs(radius)):
            break
    offset = q - centre
    distance = np.hypot(offset[:, 0], offset[:, 1])
    residual = distance - radius - r
    if not np.all(np.isfinite(residual)):
        return None
    jacobian[:, :2] = -offset / distance[:, None]
    jacobian[:, 2] = -1.0
    return centre, radius, residual, jacobian


def covariance(jacobian: FloatArray, noise: float) -> FloatArray | None:
    """``noise^2 (J^T J)^-1``: the covariance of a least-squares fit's parameters whose residuals
    have independent errors of standard deviation ``noise`` (m); None where it is singular."""
    normal = jacobian.T @ jacobian
    try:
        inverse = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(inverse)) or np.any(np.diag(inverse) < 0.0):
        return None
    return np.asarray(noise * noise * inverse)


@dataclass(frozen=True, slots=True)
class CircleFit:
    """A circle fitted to points on its boundary.

    ``centre`` (m), ``radius`` (m), ``residual (n,)``: each point's ``|p - c| - R`` (m),
    ``covariance (3, 3)`` of ``(c_x, c_y, R)`` (m^2) for the stated noise of the points.
    """

    centre: tuple[float, float]
    radius: float
    residual: FloatArray
    covariance: FloatArray

    @property
    def spread(self) -> float:
        """The largest standard deviation (m) of the distance by which the true circle reaches
        beyond the fitted one in a direction ``u``: ``u . dc + dR`` has variance ``u^T S_cc u
        + 2 u^T S_cR + S_RR``, its largest over the unit circle found on 360 directions and
        raised by 1 % (the variance is smooth in the angle: between two samples a degree apart
        it rises by less than that share of its range)."""
        angle = np.linspace(0.0, 2.0 * math.pi, 360, endpoint=False)
        u = np.stack([np.cos(angle), np.sin(angle), np.ones_like(angle)], axis=-1)
        variance = np.einsum("ki,ij,kj->k", u, self.covariance, u)
        return 1.01 * math.sqrt(max(float(variance.max()), 0.0))


def circle_through(points: FloatArray, noise: float, largest: float = math.inf) -> CircleFit | None:
    """The circle nearest (least squares of ``|p_i - c| - R``) to ``points (n, 2)`` (m), each off
    it by independent errors of ``noise`` (m); None for fewer than 4 points, points on a line
    (Kasa's system singular), an algebraic radius above ``largest`` (m; not refined) or a
    degenerate refinement.

    Kasa's algebraic fit (``x^2 + y^2 = 2 a x + 2 b y + k``, linear) starts Gauss-Newton
    (:func:`refine_circle` with zero readings)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 4:
        return None
    origin = p.mean(axis=0)
    q = p - origin
    system = np.column_stack([2.0 * q, np.ones(len(q))])
    scale = float(np.abs(system).max())
    if scale == 0.0 or np.linalg.matrix_rank(system, tol=1e-10 * scale) < 3:
        return None
    (a, b, k), *_ = np.linalg.lstsq(system, np.einsum("ij,ij->i", q, q), rcond=None)
    squared = k + a * a + b * b
    if not 0.0 < squared <= largest * largest:
        return None
    found = refine_circle(q, np.zeros(len(q)), np.array([a, b]), math.sqrt(squared), normal=True)
    if found is None:
        return None
    centre, radius, residual, jacobian = found
    spread = covariance(jacobian, noise)
    if spread is None or not radius > 0.0:
        return None
    x, y = (float(v) for v in centre + origin)
    return CircleFit((x, y), float(radius), residual, spread)


@dataclass(frozen=True, slots=True)
class LineFit:
    """A line fitted to points: through ``centroid`` (m) along the unit ``direction``; ``along
    (n,)`` each point's coordinate along it from the centroid (m), ``residual (n,)`` its signed
    distance across (m); ``offset_sd`` (m) and ``angle_sd`` (rad): the standard deviations of the
    line's offset at the centroid and of its direction, for the stated noise of the points."""

    centroid: tuple[float, float]
    direction: tuple[float, float]
    along: FloatArray
    residual: FloatArray
    offset_sd: float
    angle_sd: float

    def across_sd(self, s: float) -> float:
        """Standard deviation (m) of the line's position across it at ``s`` (m) along it."""
        return math.hypot(self.offset_sd, s * self.angle_sd)


def line_through(points: FloatArray, noise: float) -> LineFit | None:
    """The line nearest (total least squares: the principal axis) to ``points (n, 2)`` (m), each
    off it by independent errors of ``noise`` (m) across it; None for fewer than 2 distinct
    points.  Offset and direction are uncorrelated at the centroid: ``sd = noise / sqrt(n)`` and
    ``noise / sqrt(sum s_i^2)``."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        return None
    centroid = p.mean(axis=0)
    q = p - centroid
    _, values, axes = np.linalg.svd(q, full_matrices=False)
    if not values[0] > 0.0:
        return None
    direction = axes[0]
    normal = np.array([-direction[1], direction[0]])
    along, residual = q @ direction, q @ normal
    spread = float(np.sum(along * along))
    return LineFit(
        (float(centroid[0]), float(centroid[1])),
        (float(direction[0]), float(direction[1])),
        along,
        residual,
        noise / math.sqrt(len(p)),
        noise / math.sqrt(spread),
    )


__all__ = [
    "NEWTON_STEPS",
    "CircleFit",
    "LineFit",
    "circle_through",
    "covariance",
    "line_through",
    "refine_circle",
]
