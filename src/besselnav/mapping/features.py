"""Circles and segments fitted to a laser scan's clusters: the regions the closed-form planner
certifies against, each grown by its fit's uncertainty.

A scan's returns, in the frame of the robot's pose estimate, are split into **clusters** where
two neighbouring beams' returns are far apart (:func:`clusters`): beams ``i`` and ``i + 1``, both
returning, stay together while ``|p_(i+1) - p_i| <= r sin(dphi) / sin(lambda - dphi) + k sqrt(2)
sigma``, with ``r`` the nearer of their ranges, ``dphi`` the beam spacing, ``lambda`` the least
incidence angle of a surface still taken as one (``break_angle``, 10 degrees) and ``k sqrt(2)
sigma`` the noise of the difference of two ranges (``break_sigmas`` ``k = 3``): Borges and
Aldon's adaptive breakpoint detector.  A beam without a return between them splits them too.

Each cluster is explained by **features**, tried in this order on a run of consecutive returns
(:func:`explain`), the whole cluster first:

1. a **circle** (:func:`.fits.circle_through`: Kasa's fit, then Gauss-Newton) when its residuals
   pass the chi-square test of the range noise (``sum res^2 <= sigma^2 chi2_(n-3)`` at the
   false-alarm rate ``false_alarm``), its radius is at most ``max_radius``, its centre lies
   beyond the returns as the scanner sees them (a concave arc is not a cylinder's), and its
   uncertainty ``sigmas * spread`` (:attr:`.fits.CircleFit.spread`) is at most ``max_growth``;
2. else, for a run whose returns all lie within ``cover_radius`` of their mean (a thin
   cylinder's few returns), one **cover** circle about the mean (:func:`cover_circle`);
3. else a **segment** (:func:`.fits.line_through`, total least squares) when its residuals pass
   the test with ``n - 2`` degrees of freedom and its uncertainty across the line at its ends,
   ``sigmas`` standard deviations, is at most ``max_growth``;
4. else the run is **split** (each part sharing the split return, tried again): at the deepest
   concave corner, an interior maximum of the range (smoothed over 5 returns), where two convex
   bodies meet, else at the return farthest from the chord of its ends (split-and-merge's
   iterative end-point fit); a run of fewer than ``2 min_points - 1`` returns that no feature
   explains is left unexplained.

Then neighbouring runs explained by the same kind are **merged** where one feature of that kind
explains their union.  A run of returns left unexplained (too short to fit), if all lie within
``cover_radius`` of their mean, gets a cover circle too; the others keep their return circles
(the caller's).

Each feature is grown so that it covers the disc of radius ``robot_radius + return_sigmas sigma``
about every return it explains (the disc the return circles of :mod:`besselnav.loop.scan_map`
have) and the true obstacle within ``sigmas`` standard deviations of the fit:

* a circle of centre ``c`` and radius ``R`` becomes ``Circle(c, R + robot_radius + g)`` with ``g
  = max(sigmas spread, return_sigmas sigma + max_i (|p_i - c| - R))``;
* a segment, with ``w = max(sigmas across_sd(end), return_sigmas sigma + max_i |res_i|)``
  (``across_sd`` the line's standard deviation across it, at the farther end), becomes the band
  of half-width ``robot_radius + w`` about the line between the returns' least and greatest
  coordinates along it, closed by discs of that radius at its ends: a chain of circles
  (:func:`chain`, the default: the planner's compiled screening reads circles, while a polygon
  costs numpy's evaluation and, in the planner's canonical map, a test against every circle at
  every addition) reaching ``bulge`` beyond it, or a rectangle along the line lengthened by
  ``w`` at each end, of half-width ``w``, as a :class:`besselnav.core.obstacles.Polygon` with
  margin ``robot_radius``.

So a return ``p_i`` lies ``return_sigmas sigma`` inside the feature before its growth by the
robot's radius, and the disc about it inside the grown feature: the covering guarantee, which
keeps the planner's certificate against the features as honest as against the returns.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import spatial, stats

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.lidar import Scan
from ..core.obstacles import Circle, Polygon, Region
from .fits import CircleFit, LineFit, circle_through, line_through

#: The least range noise (m) the tests assume: an exact scanner's returns still carry rounding.
NOISE_FLOOR = 1e-4
CONTEXT = False

Kind = Literal["circle", "segment", "cover"]


@dataclass(frozen=True, slots=True)
class FeatureSettings:
    """How a scan's returns become features (module docstring).

    Parameters
    ----------
    noise : float
        The range noise's standard deviation, m, ``>= 0`` (the fits take at least
        :data:`NOISE_FLOOR`).
    robot_radius : float
        m, ``>= 0``: every feature is grown by it.
    return_sigmas : float
        The disc about each return that its feature covers has radius ``robot_radius +
        return_sigmas noise`` (:data:`besselnav.loop.scan_map.NOISE_SIGMAS`'s 2).
    sigmas : float
        Standard deviations of a fit's uncertainty added to its feature (3).
    break_angle : float
        Degrees in ``(0, 90)``: the adaptive breakpoint's ``lambda``.
    break_sigmas : float
        The breakpoint's noise allowance, in standard deviations of a range difference.
    min_points : int
        Returns a feature needs, ``>= 4``.
    max_radius : float
        m: a fitted circle larger than this is not taken as one (a wall's gentle curve).
    max_growth : float
        m: a circle whose ``sigmas * spread`` exceeds this is not taken (too short an arc), nor
        a segment, nor a chain continued, whose line is that uncertain across at its ends.
    false_alarm : float
        In ``(0, 1)``: the chance that the residuals' chi-square test refuses a true fit.
    segment_shape : {"circles", "polygon"}
        A segment as a chain of circles (:func:`chain`; the planner's compiled screening reads
        circles) or as one rectangle with the robot's radius as margin.
    bulge : float
        m, ``> 0``: how far a segment's chain of circles may reach beyond its band.
    cover_radius : float
        m, ``> 0``: a run of at least two returns no circle or segment explains, all within
        this of their mean, gets one circle about it (:func:`cover_circle`) rather than one
        circle each (a thin cylinder's few returns).
    """

    noise: float = 0.01
    robot_radius: float = 0.2
    return_sigmas: float = 2.0
    sigmas: float = 3.0
    break_angle: float = 10.0
    break_sigmas: float = 3.0
    min_points: int = 5
    max_radius: float = 1.0
    max_growth: float = 0.08
    false_alarm: float = 1e-3
    segment_shape: Literal["circles", "polygon"] = "circles"
    bulge: float = 0.02
    cover_radius: float = 0.05

    def __post_init__(self) -> None:
        for name in ("noise", "robot_radius", "return_sigmas", "sigmas", "break_sigmas"):
            object.__setattr__(self, name, check.non_negative(name, getattr(self, name)))
        if self.segment_shape not in ("circles", "polygon"):
            raise check.ParameterError(
                "segment_shape", f"must be 'circles' or 'polygon', got {self.segment_shape!r}"
            )
        for name in ("max_radius", "max_growth", "bulge", "cover_radius"):
            object.__setattr__(self, name, check.positive(name, getattr(self, name)))
        angle = check.finite("break_angle", self.break_angle)
        if not 0.0 < angle < 90.0:
            raise check.ParameterError("break_angle", f"must be in (0, 90) degrees, got {angle}")
        object.__setattr__(
            self, "min_points", check.integer_at_least("min_points", self.min_points, 4)
        )
        rate = check.finite("false_alarm", self.false_alarm)
        if not 0.0 < rate < 1.0:
            raise check.ParameterError("false_alarm", f"must be in (0, 1), got {rate}")

    @property
    def sigma(self) -> float:
        """The range noise the fits assume, m."""
        return max(self.noise, NOISE_FLOOR)

    @property
    def return_grow(self) -> float:
        """Radius (m) of the disc about each return that its feature covers."""
        return self.robot_radius + self.return_sigmas * self.noise


@dataclass(frozen=True, eq=False)
class Feature:
    """One feature: its ``kind``, the grown ``regions`` to plan around (one circle, or a
    segment's rectangle or chain of circles), the ``fit`` and the indices ``explains (m,)`` of
    the cluster's points it covers."""

    kind: Kind
    regions: tuple[Region, ...]
    fit: CircleFit | LineFit | None
    explains: NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class ScanFeatures:
    """A scan's features and the returns none explains: ``points (n, 2)`` (m, every return),
    ``features`` and ``unexplained (u,)`` indices into ``points``."""

    points: FloatArray
    features: tuple[Feature, ...]
    unexplained: NDArray[np.int64]


def clusters(
    points: FloatArray, ranges: FloatArray, beams: NDArray[np.int64], step: float,
    settings: FeatureSettings,
) -> list[NDArray[np.int64]]:  # fmt: skip
    """The clusters (module docstring) of returns ``points (n, 2)`` (m) read at ``ranges (n,)``
    (m) by beams ``beams (n,)`` (increasing indices) ``step`` rad apart: index arrays into
    ``points``, in beam order."""
    n = len(points)
    if n == 0:
        return []
    lam = math.radians(settings.break_angle)
    reach = math.sin(step) / math.sin(lam - step) if step < lam else math.inf
    gap = np.hypot(*np.diff(points, axis=0).T)
    nearer = np.minimum(ranges[1:], ranges[:-1])
    allowed = nearer * reach + settings.break_sigmas * math.sqrt(2.0) * settings.sigma
    breaks = np.flatnonzero((gap > allowed) | (np.diff(beams) != 1)) + 1
    return [np.asarray(part, dtype=np.int64) for part in np.split(np.arange(n), breaks)]


@functools.lru_cache(maxsize=4096)
def _chi2_bound(dof: int, false_alarm: float) -> float:
    """The chi-square quantile of ``dof`` degrees of freedom exceeded with ``false_alarm``."""
    return float(stats.chi2.isf(false_alarm, dof))


def circle_feature(
    points: FloatArray, origin: tuple[float, float], settings: FeatureSettings
) -> tuple[tuple[Region, ...], CircleFit] | None:
    """The grown circle (module docstring) that explains ``points (n, 2)`` (m) seen from
    ``origin`` (the scanner, m), with its fit; None if no circle does."""
    n = len(points)
    sigma = settings.sigma
    if n < settings.min_points:
        return None
    # Kasa's radius (biased low by the noise only) well above the largest is a wall's curve.
    fit = circle_through(points, sigma, largest=2.0 * settings.max_radius)
    if fit is None or fit.radius > settings.max_radius:
        return None
    residual = fit.residual
    if float(residual @ residual) > sigma * sigma * _chi2_bound(n - 3, settings.false_alarm):
        return None
    mean = points.mean(axis=0)
    view = mean - np.asarray(origin)
    if float(np.dot(np.asarray(fit.centre) - mean, view)) <= 0.0:
        return None  # the centre on the scanner's side: a concave arc
    uncertainty = settings.sigmas * fit.spread
    if uncertainty > settings.max_growth:
        return None
    grow = max(uncertainty, settings.return_sigmas * settings.noise + float(residual.max()))
    region = Circle(fit.centre[0], fit.centre[1], fit.radius + settings.robot_radius + grow)
    return (region,), fit


def segment_feature(
    points: FloatArray, settings: FeatureSettings
) -> tuple[tuple[Region, ...], LineFit] | None:
    """The grown segment (module docstring: its chain of circles, or a rectangle with the
    robot's radius as margin) that explains ``points (n, 2)`` (m), with its fit; None if no line
    does."""
    n = len(points)
    sigma = settings.sigma
    if n < settings.min_points:
        return None
    fit = line_through(points, sigma)
    if fit is None:
        return None
    residual = fit.residual
    if float(residual @ residual) > sigma * sigma * _chi2_bound(n - 2, settings.false_alarm):
        return None
    lo, hi = float(fit.along.min()), float(fit.along.max())
    uncertainty = settings.sigmas * max(fit.across_sd(lo), fit.across_sd(hi))
    if uncertainty > settings.max_growth:
        return None  # too short a stretch to tell its line
    width = max(
        uncertainty, settings.return_sigmas * settings.noise + float(np.abs(residual).max())
    )
    u = np.asarray(fit.direction)
    c = np.asarray(fit.centroid)
    if settings.segment_shape == "circles":
        return chain(c + lo * u, c + hi * u, settings.robot_radius + width, settings.bulge), fit
    v = np.array([-u[1], u[0]])
    a, b = c + (lo - width) * u, c + (hi + width) * u
    corners = np.array([a - width * v, b - width * v, b + width * v, a + width * v])
    return (Polygon(corners, settings.robot_radius),), fit


def chain(
    start: FloatArray, end: FloatArray, half_width: float, bulge: float
) -> tuple[Circle, ...]:
    """Circles of radius ``half_width + bulge`` (m) centred from ``start`` to ``end`` (m, both
    included) at most ``2 sqrt((half_width + bulge)^2 - half_width^2)`` apart: their union holds
    the band of ``half_width`` about the segment between them (two neighbours' boundaries cross
    at that distance from it) and the disc of ``half_width`` about each end, and reaches beyond
    the band by ``bulge`` at most."""
    radius = half_width + bulge
    spacing = 2.0 * math.sqrt(radius * radius - half_width * half_width)
    length = float(math.hypot(*(end - start)))
    count = max(1, math.ceil(length / spacing))
    out = []
    for i in range(count + 1):
        x, y = (float(v) for v in start + (end - start) * (i / count))
        out.append(Circle(x, y, radius))
    return tuple(out)


def explain(
    points: FloatArray, origin: tuple[float, float], settings: FeatureSettings
) -> list[Feature]:
    """The features (module docstring: circle, else segment, else split; then merged) of one
    cluster's ``points (n, 2)`` (m, in beam order) seen from ``origin`` (m); each feature's
    ``explains`` indexes ``points``."""
    runs: list[tuple[Kind, int, int, tuple[Region, ...], CircleFit | LineFit | None]] = []
    pending = [(0, len(points))]
    while pending:
        lo, hi = pending.pop()
        fitted = _fit_run(points[lo:hi], origin, settings)
        if fitted is not None:
            runs.append((fitted[0], lo, hi, fitted[1], fitted[2]))
            continue
        if hi - lo < 2 * settings.min_points - 1:
            continue  # no split leaves two parts a feature could explain
        k = _split_at(points[lo:hi], origin, settings.min_points) + lo
        pending += [(k, hi), (lo, k + 1)]
    runs.sort(key=lambda run: run[1])
    merged: list[tuple[Kind, int, int, tuple[Region, ...], CircleFit | LineFit | None]] = []
    for run in runs:
        if merged and merged[-1][0] == run[0] != "cover" and merged[-1][2] >= run[1]:
            last = merged[-1]
            union = _fit_run(points[last[1] : run[2]], origin, settings, only=run[0])
            if union is not None:
                merged[-1] = (run[0], last[1], run[2], union[1], union[2])
                continue
        merged.append(run)
    return [
        Feature(kind, regions, fit, np.arange(lo, hi, dtype=np.int64))
        for kind, lo, hi, regions, fit in merged
    ]


def _split_at(points: FloatArray, origin: tuple[float, float], least: int) -> int:
    """Where a run that no feature explains is split (an index into ``points (n, 2)``, with at
    least ``least - 1`` points before it and ``least - 1`` after): the deepest concave corner,
    the interior maximum of the range (smoothed over 5 returns, so that the noise makes none),
    where two convex bodies meet; else the return farthest from the chord of the ends."""
    n = len(points)
    lo, hi = least - 1, n - least
    ranges = np.hypot(points[:, 0] - origin[0], points[:, 1] - origin[1])
    smooth = np.convolve(ranges, np.full(5, 0.2), mode="same")
    inner = smooth[lo : hi + 1]
    k = lo + int(np.argmax(inner))
    if lo < k < hi and smooth[k] > smooth[2] and smooth[k] > smooth[n - 3]:
        return k
    chord = points[-1] - points[0]
    offset = points - points[0]
    length = math.hypot(*chord)
    if length > 0.0:
        distance = np.abs(chord[0] * offset[:, 1] - chord[1] * offset[:, 0]) / length
    else:
        distance = np.hypot(offset[:, 0], offset[:, 1])
    return min(max(int(np.argmax(distance[1:-1])) + 1, lo), hi)


def _fit_run(
    points: FloatArray,
    origin: tuple[float, float],
    settings: FeatureSettings,
    only: Kind | None = None,
) -> tuple[Kind, tuple[Region, ...], CircleFit | LineFit | None] | None:
    if only in (None, "circle"):
        circle = circle_feature(points, origin, settings)
        if circle is not None:
            return "circle", circle[0], circle[1]
    if only is None:
        # A run this small is held by one circle about it at least as tightly as by a
        # segment's chain (two circles at least).
        cover = cover_circle(points, settings)
        if cover is not None:
            return "cover", (cover,), None
    if only in (None, "segment"):
        segment = segment_feature(points, settings)
        if segment is not None:
            return "segment", segment[0], segment[1]
    return None


def scan_points(
    scan: Scan, pose: tuple[float, float, float], within: float = math.inf
) -> tuple[FloatArray, FloatArray, NDArray[np.int64], tuple[float, float]]:
    """The returns of ``scan`` within ``within`` (m) of the scanner, in the frame where the
    robot's pose is ``pose`` (m, m, rad): points ``(n, 2)`` (m), ranges ``(n,)`` (m), beam
    indices ``(n,)`` and the scanner's position (m)."""
    x, y, theta = pose
    mx, my = scan.offset
    c, s = math.cos(theta), math.sin(theta)
    origin = (x + c * mx - s * my, y + s * mx + c * my)
    beams = np.flatnonzero(scan.returns() & (scan.ranges <= within)).astype(np.int64)
    r = scan.ranges[beams]
    a = theta + scan.angles[beams]
    points = np.stack([origin[0] + r * np.cos(a), origin[1] + r * np.sin(a)], axis=-1)
    return points, r, beams, origin


def scan_features(
    scan: Scan,
    pose: tuple[float, float, float],
    settings: FeatureSettings,
    within: float = math.inf,
    skip: NDArray[np.bool_] | None = None,
) -> ScanFeatures:
    """The features of ``scan`` (its returns within ``within`` m, at the pose estimate ``pose``)
    and the returns none explains.  The returns ``skip`` holds (a mask over the returns, in
    :func:`scan_points`' order: those the caller's map already covers) are left out before the
    clustering but for the ``min_points - 1`` on either side of a return not skipped, so that
    a run of skipped beams splits a cluster as a beam without a return does, and the features
    are fitted to the new returns with their neighbours (a feature may then explain only
    skipped returns: the caller drops it)."""
    points, ranges, beams, origin = scan_points(scan, pose, within)
    step = float(scan.angles[1] - scan.angles[0]) if len(scan.angles) > 1 else 2.0 * math.pi
    if skip is None:
        keep = np.arange(len(points))
    else:
        # The returns not skipped, each with ``min_points - 1`` neighbours either side for
        # context: the new end of a wall seen before is fitted with the wall's last returns.
        fresh = (~skip).astype(np.float64)
        reach = np.ones(2 * settings.min_points - 1)
        keep = (
            np.flatnonzero(np.convolve(fresh, reach, mode="same") > 0.0)
            if CONTEXT
            else np.flatnonzero(~skip)
        )
    found: list[Feature] = []
    unexplained: list[NDArray[np.int64]] = []
    for part in clusters(points[keep], ranges[keep], beams[keep], abs(step), settings):
        cluster = keep[part]
        explained = np.zeros(len(cluster), dtype=bool)
        for feature in explain(points[cluster], origin, settings):
            explained[feature.explains] = True
            found.append(
                Feature(feature.kind, feature.regions, feature.fit, cluster[feature.explains])
            )
        for run in _runs(np.flatnonzero(~explained)):
            part = cluster[run]
            cover = cover_circle(points[part], settings) if len(part) > 1 else None
            if cover is None:
                unexplained.append(part)
            else:
                found.append(Feature("cover", (cover,), None, part))
    rest = np.concatenate(unexplained) if unexplained else np.zeros(0, dtype=np.int64)
    return ScanFeatures(points, tuple(found), rest.astype(np.int64))


def cover_circle(points: FloatArray, settings: FeatureSettings) -> Circle | None:
    """The circle about the mean of ``points (n, 2)`` (m) that holds the disc of
    :attr:`FeatureSettings.return_grow` about each (radius: the farthest point's distance plus
    that), if the farthest lies within ``cover_radius`` of the mean; else None."""
    mean = points.mean(axis=0)
    reach = float(np.hypot(*(points - mean).T).max())
    if reach > settings.cover_radius:
        return None
    return Circle(float(mean[0]), float(mean[1]), reach + settings.return_grow)


def _runs(index: NDArray[np.int64]) -> list[NDArray[np.int64]]:
    """``index`` (increasing) split where it steps by more than 1."""
    if not len(index):
        return []
    return np.split(index, np.flatnonzero(np.diff(index) != 1) + 1)


@dataclass
class _Chain:
    """A segment's chain of circles on a grid along its line: circle ``k`` centred at ``origin +
    k spacing direction`` with radius ``radii[k]``; ``width`` (m) the band's half-width beyond
    the robot's radius its circles hold, and the first fit's ``offset_sd`` and ``angle_sd``
    about ``origin``."""

    origin: FloatArray
    direction: FloatArray
    spacing: float
    width: float
    offset_sd: float
    angle_sd: float
    radii: dict[int, float]


class SegmentChains:
    """The map's segments as chains of circles on fixed grids along their lines, so that a wall
    seen again, or further along, adds circles only where its chain had none (or smaller ones):
    no copies pile up.

    A new segment (its returns and :class:`.fits.LineFit`) continues a chain when its returns
    lie ``return_sigmas`` sigma inside the chain's band (its ``width``) about the chain's line,
    within ``ceil(return_grow / spacing) + 1`` grid steps of its circles, where the chain's
    line is known to ``max_growth`` (its first fit's ``sigmas`` standard deviations across);
    else it starts a chain (through its own fit, the grid's spacing set by the ``bulge``:
    :func:`chain`).  Either way the grid's circles from the cell of the new returns' least
    coordinate along the line to that of their greatest are made at least ``sqrt(h^2 +
    spacing^2 / 4)`` in radius, ``h = robot_radius + w`` with ``w`` at least the chain's
    ``width``, the fit's ``sigmas`` standard deviations across the line at the returns' farthest
    and ``return_sigmas sigma`` beyond the farthest return from it.  Two neighbours then hold
    the band ``|across| <= h`` between them, and the end circles (centred at or beyond the
    returns' extremes) hold what the discs about the returns reach past them: a point of such a
    disc beyond the end circle's centre lies within ``w - return_sigmas sigma + return_grow = h``
    of it.  So the disc of ``return_grow`` about every new return lies in the chain.
    """

    def __init__(self, settings: FeatureSettings) -> None:
        self.settings = settings
        self.chains: list[_Chain] = []

    def add(self, points: FloatArray, fit: LineFit) -> list[Circle]:
        """The circles (new or larger) that hold the segment of ``points (n, 2)`` (m) fitted by
        ``fit`` (class docstring)."""
        s = self.settings
        u_new = np.asarray(fit.direction)
        extended = self.extend(points)
        if extended is not None:
            return extended
        origin = np.asarray(fit.centroid)
        along = fit.along
        lo, hi = float(along.min()), float(along.max())
        uncertainty = s.sigmas * max(fit.across_sd(lo), fit.across_sd(hi))
        width = max(uncertainty, s.return_sigmas * s.noise + float(np.abs(fit.residual).max()))
        half = s.robot_radius + width
        radius = half + s.bulge
        spacing = 2.0 * math.sqrt(radius * radius - half * half)
        chain = _Chain(origin, u_new, spacing, width, fit.offset_sd, fit.angle_sd, {})
        self.chains.append(chain)
        return self._place(chain, along, fit.residual)

    def extend(self, points: FloatArray) -> list[Circle] | None:
        """The circles (new or larger) that hold ``points (n, 2)`` (m) on the first chain whose
        band holds them (class docstring) within ``ceil(return_grow / spacing) + 1`` grid steps
        of its circles along it; None if no chain does."""
        s = self.settings
        for chain in self.chains:
            u = chain.direction
            rel = points - chain.origin
            across = rel @ np.array([-u[1], u[0]])
            if float(np.abs(across).max()) + s.return_sigmas * s.noise > chain.width:
                continue
            along = rel @ u
            far = float(np.abs(along).max())
            if s.sigmas * math.hypot(chain.offset_sd, far * chain.angle_sd) > s.max_growth:
                continue  # its line is not known well enough that far out
            # Continued only next to its circles: a line through a row of cylinders is no wall
            # beyond what was fitted.
            reach = (math.ceil(s.return_grow / chain.spacing) + 1) * chain.spacing
            if along.min() > chain.spacing * max(chain.radii) + reach:
                continue
            if along.max() < chain.spacing * min(chain.radii) - reach:
                continue
            return self._place(chain, along, across)
        return None

    def holds(self, points: FloatArray, depth: float) -> NDArray[np.bool_]:
        """Whether the disc of ``depth`` (m) about each of ``points (n, 2)`` (m) lies in a chain,
        shape ``(n,)``: between circles ``k`` and ``k + 1`` of radius at least ``r``, spacing
        ``d`` apart, the union holds the band ``|across| <= sqrt(r^2 - d^2 / 4)``; a point is
        held where its band, less ``depth``, reaches its ``|across|`` in its cell and in the
        ``ceil(depth / d)`` cells either side (where the disc may reach)."""
        out = np.zeros(len(points), dtype=bool)
        for chain in self.chains:
            if not len(points) or out.all():
                break
            u, d = chain.direction, chain.spacing
            rel = points - chain.origin
            across = np.abs(rel @ np.array([-u[1], u[0]]))
            cell = np.floor((rel @ u) / d).astype(np.int64)
            first, last = min(chain.radii), max(chain.radii)
            radii = np.zeros(last - first + 1)
            for k, r in chain.radii.items():
                radii[k - first] = r
            # A cell's band: the smaller of its two circles' radii.
            band = np.sqrt(np.maximum(np.minimum(radii[:-1], radii[1:]) ** 2 - 0.25 * d * d, 0))
            m = math.ceil(depth / d)
            index = cell - first
            held = (index - m >= 0) & (index + m < len(band))
            if not held.any():
                continue
            safe = np.clip(index, 0, max(len(band) - 1, 0))
            least = np.full(len(points), np.inf)
            for shift in range(-m, m + 1):
                least = np.minimum(least, band[np.clip(safe + shift, 0, len(band) - 1)])
            out |= held & (across + depth <= least)
        return out

    def _place(self, chain: _Chain, along: FloatArray, across: FloatArray) -> list[Circle]:
        s = self.settings
        far = float(np.abs(along).max())
        uncertainty = s.sigmas * math.hypot(chain.offset_sd, far * chain.angle_sd)
        width = max(
            chain.width, uncertainty, s.return_sigmas * s.noise + float(np.abs(across).max())
        )
        chain.width = width
        half = s.robot_radius + width
        radius = math.sqrt(half * half + 0.25 * chain.spacing * chain.spacing)
        d = chain.spacing
        lo, hi = float(along.min()), float(along.max())
        first, last = math.floor(lo / d), math.ceil(hi / d)
        out = []
        for k in range(first, last + 1):
            if chain.radii.get(k, 0.0) >= radius:
                continue
            chain.radii[k] = radius
            out.append(self._circle(chain, k * d, radius))
        # Past the band's ends, the end circles hold what the discs about the returns reach
        # beyond them: a point q of the disc about a return p, with p before the end circle's
        # centre c and q past it along the line, has |q - c| <= |p_across| + return_grow <= h.
        return out

    @staticmethod
    def _circle(chain: _Chain, along: float, radius: float) -> Circle:
        x, y = (float(v) for v in chain.origin + along * chain.direction)
        return Circle(x, y, radius)


class FeatureCover:
    """What the map of features already covers: whether each of a scan's returns has the disc of
    ``depth`` (m) about it inside one of the features added (:meth:`covered`).  Circles are
    looked up in a k-d tree of their centres (rebuilt after additions); the segments, few, are
    tested directly."""

    def __init__(self) -> None:
        self._centres: list[tuple[float, float]] = []
        self._radii: list[float] = []
        self._polygons: list[Polygon] = []
        self._boxes = np.zeros((0, 4))
        self._tree: spatial.cKDTree | None = None
        self._radius_array = np.zeros(0)

    def __len__(self) -> int:
        return len(self._radii) + len(self._polygons)

    def add(self, regions: list[Region]) -> None:
        """Add features' grown regions (circles and polygons; other regions are ignored)."""
        for region in regions:
            if isinstance(region, Circle):
                self._centres.append((region.x, region.y))
                self._radii.append(region.radius)
                self._tree = None
            elif isinstance(region, Polygon):
                self._polygons.append(region)
                lo, hi = region.vertices.min(axis=0), region.vertices.max(axis=0)
                box = [lo[0] - region.margin, lo[1] - region.margin]
                box += [hi[0] + region.margin, hi[1] + region.margin]
                self._boxes = np.vstack([self._boxes, box])

    def covered(self, points: FloatArray, depth: float) -> NDArray[np.bool_]:
        """Whether the disc of radius ``depth`` (m) about each of ``points (n, 2)`` (m) lies
        inside one feature (a circle within its radius less ``depth`` of the point's...: the
        point at least ``depth`` inside it), shape ``(n,)``."""
        out = np.zeros(len(points), dtype=bool)
        if not len(points):
            return out
        if self._radii:
            if self._tree is None:
                self._tree = spatial.cKDTree(np.asarray(self._centres))
                self._radius_array = np.asarray(self._radii)
            reach = float(self._radius_array.max()) - depth
            if reach > 0.0:
                # The nearest few centres decide; one missed makes a return uncovered, which
                # only adds a feature (safe).
                distance, index = self._tree.query(points, k=4, distance_upper_bound=reach)
                valid = index < len(self._radii)
                radii = np.where(
                    valid, self._radius_array[np.minimum(index, len(self._radii) - 1)], 0.0
                )
                out |= np.any(valid & (distance <= radii - depth), axis=1)
        if self._polygons:
            # Only the points within a polygon's bounding box can be inside it.
            b = self._boxes
            x, y = points[:, 0, None], points[:, 1, None]
            boxed = (x >= b[:, 0]) & (x <= b[:, 2]) & (y >= b[:, 1]) & (y <= b[:, 3])
            for j in np.flatnonzero(boxed.any(axis=0)).tolist():
                rest = boxed[:, j] & ~out
                if rest.any():
                    out[rest] = self._polygons[j].clearance(points[rest]) <= -depth
        return out


__all__ = [
    "NOISE_FLOOR",
    "Feature",
    "FeatureCover",
    "FeatureSettings",
    "ScanFeatures",
    "SegmentChains",
    "circle_feature",
    "clusters",
    "explain",
    "scan_features",
    "scan_points",
    "segment_feature",
]
