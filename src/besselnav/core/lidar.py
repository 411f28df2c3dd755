"""A 2D laser scanner: exact ray casting against every region shape, and the scanner's model.

What a robot in an unknown space has is a planar laser scanner (the standard navigation
benchmarks give their robot one and nothing else), not the distance to the nearest region.
:func:`cast` gives the exact distance along each beam to the first region it meets (the regions
are the obstacles: a beam stops at the first point of a region, so what stands behind it is not
seen); :class:`LaserScanner` adds what a real scanner does to it: a field of view and a number of
beams, a range beyond which a beam has no return, Gaussian range noise, dropped beams, a rate and
where it is mounted on the robot.

The shapes, each hit solved in closed form:

* a circle: the smaller root of ``|o + t u - c|^2 = r^2`` (:mod:`._ray_kernel`, compiled, which
  visits only the beams within the circle's angular width);
* a polygon grown by its margin ``m``: the union of its edges offset by ``+-m`` and discs of
  radius ``m`` at its vertices holds the grown polygon's boundary, and every point of it is in
  the grown polygon, so the nearest hit on that union is the first point of the region (``m =
  0``: the edges themselves);
* a wall, the half-plane behind a line grown by its margin: ``t = s / -(n . u)`` for a beam
  starting at clearance ``s`` and closing in on it.

A beam that starts inside or on a region reads 0: the scanner is touching or inside an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validation as check
from .basis import FloatArray
from .obstacles import Polygon, Region, RegionSet, Wall

NoReturn = Literal["inf", "range"]

#: The stream of :class:`besselnav.core.sensors.SampleNoise`-like draws of the scanner (its own
#: generator per scan: 720 beams a scan do not fit the one-draw-per-sample streams).
LIDAR_STREAM = 20


@dataclass(frozen=True, slots=True)
class LaserScanner:
    """A planar laser scanner as mounted on the robot.

    The defaults are those of the scanners mobile robots of the standard benchmarks carry (a
    270-degree field of view, a quarter of a degree between beams, 30 m of range, as Hokuyo's
    UTM-30LX and SICK's LMS1xx) with a range noise of 1 cm, the order of the standard deviation
    those data sheets state at a few metres.

    Parameters
    ----------
    field_of_view : float
        Degrees, in ``(0, 360]``, centred on the scanner's forward direction.
    beams : int
        Number of beams, ``>= 1``, evenly spaced: over the field of view from one edge to the
        other (below 360 degrees), or ``360 / beams`` degrees apart from straight behind (360).
    max_range : float
        Metres, ``> 0``: a beam that meets nothing closer has no return.
    noise : float
        Standard deviation of the Gaussian range error, m, ``>= 0``.
    dropout : float
        Probability in ``[0, 1]`` that a beam has no return at all.
    no_return : {"inf", "range"}
        What a beam with no return reads: ``+inf`` (ROS's convention for "nothing in range") or
        ``max_range``.
    rate : float or None
        Scans per second, ``> 0``; None (default): one every control sample.  A slower scanner
        gives a new scan when ``floor(k rate / control_rate)`` steps up (and at ``k = 0``).
    offset : (x, y)
        Where the scanner sits in the robot's frame, m (x forward, y to the left).
    yaw : float
        Its forward direction relative to the robot's, degrees.
    """

    field_of_view: float = 270.0
    beams: int = 720
    max_range: float = 30.0
    noise: float = 0.01
    dropout: float = 0.0
    no_return: NoReturn = "inf"
    rate: float | None = None
    offset: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0

    def __post_init__(self) -> None:
        fov = check.finite("lidar.field_of_view", self.field_of_view)
        if not 0.0 < fov <= 360.0:
            raise check.ParameterError("lidar.field_of_view", f"must be in (0, 360], got {fov}")
        object.__setattr__(self, "field_of_view", fov)
        object.__setattr__(self, "beams", check.integer_at_least("lidar.beams", self.beams, 1))
        object.__setattr__(self, "max_range", check.positive("lidar.max_range", self.max_range))
        object.__setattr__(self, "noise", check.non_negative("lidar.noise", self.noise))
        dropout = check.finite("lidar.dropout", self.dropout)
        if not 0.0 <= dropout <= 1.0:
            raise check.ParameterError("lidar.dropout", f"must be in [0, 1], got {dropout}")
        object.__setattr__(self, "dropout", dropout)
        if self.no_return not in ("inf", "range"):
            raise check.ParameterError(
                "lidar.no_return", f"must be 'inf' or 'range', got {self.no_return!r}"
            )
        if self.rate is not None:
            object.__setattr__(self, "rate", check.positive("lidar.rate", self.rate))
        object.__setattr__(self, "offset", check.finite_pair("lidar.offset", self.offset))
        object.__setattr__(self, "yaw", check.finite("lidar.yaw", self.yaw))

    @property
    def step(self) -> float:
        """Angle between neighbouring beams, rad (``2 pi`` for a single beam)."""
        fov = math.radians(self.field_of_view)
        if self.beams == 1:
            return 2.0 * math.pi
        if self.field_of_view == 360.0:
            return fov / self.beams
        return fov / (self.beams - 1)

    @property
    def first(self) -> float:
        """Angle of the first beam in the robot's frame, rad (the mounting yaw included)."""
        yaw = math.radians(self.yaw)
        if self.beams == 1:
            return yaw
        if self.field_of_view == 360.0:
            return yaw - math.pi
        return yaw - 0.5 * math.radians(self.field_of_view)

    def angles(self) -> FloatArray:
        """The beams' angles in the robot's frame, rad, shape ``(beams,)``."""
        return self.first + self.step * np.arange(self.beams, dtype=np.float64)

    def origin(self, x: float, y: float, theta: float) -> tuple[float, float]:
        """Where the scanner is, m, on a robot at pose ``(x, y, theta)``."""
        mx, my = self.offset
        c, s = math.cos(theta), math.sin(theta)
        return x + c * mx - s * my, y + s * mx + c * my

    def true_ranges(self, world: RegionSet, x: float, y: float, theta: float) -> FloatArray:
        """The exact distance (m) along each beam to the first region, ``+inf`` beyond
        ``max_range``, for a robot at ``(x, y, theta)`` (m, m, rad)."""
        ox, oy = self.origin(x, y, theta)
        return cast(world, ox, oy, theta + self.first, self.step, self.beams, self.max_range)

    def read(self, ranges: FloatArray, normal: FloatArray, uniform: FloatArray) -> FloatArray:
        """What the scanner reports for the exact ``ranges`` (m, from :meth:`true_ranges`), with
        one standard normal and one uniform ``[0, 1)`` draw per beam: the range plus noise
        (never below 0), and the no-return value for a beam beyond range or dropped."""
        reading = ranges + self.noise * normal if self.noise else ranges.copy()
        np.maximum(reading, 0.0, out=reading)
        lost = ~(reading <= self.max_range)  # beyond range; also nan, if ever
        if self.dropout:
            lost |= uniform < self.dropout
        reading[lost] = math.inf if self.no_return == "inf" else self.max_range
        return reading

    def draws(self, seed: int, k: int) -> tuple[FloatArray, FloatArray]:
        """The standard normal and uniform draws of scan ``k``: from a generator seeded by
        ``(seed, LIDAR_STREAM, k)``, so a scan depends only on the seed and its sample."""
        sequence = np.random.SeedSequence(seed, spawn_key=(LIDAR_STREAM, k))
        generator = np.random.Generator(np.random.PCG64(sequence))
        return generator.standard_normal(self.beams), generator.random(self.beams)

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[sensors.lidar]`` table (angles in degrees; ``rate``
        only when set)."""
        data: dict[str, Any] = {
            "field_of_view": self.field_of_view,
            "beams": self.beams,
            "max_range": self.max_range,
            "noise": self.noise,
            "dropout": self.dropout,
            "no_return": self.no_return,
            "offset": list(self.offset),
            "yaw": self.yaw,
        }
        if self.rate is not None:
            data["rate"] = self.rate
        return data


@dataclass(frozen=True, eq=False)
class Scan:
    """One scan as the robot gets it.

    Parameters
    ----------
    k : int
        The control sample it was taken at.
    angles : ndarray, shape (beams,)
        Each beam's angle in the robot's frame, rad.
    ranges : ndarray, shape (beams,)
        What each beam read, m (``inf``, or ``max_range``, for no return).
    offset : (x, y)
        The scanner's position in the robot's frame, m.
    max_range : float
        m.
    """

    k: int
    angles: FloatArray
    ranges: FloatArray
    offset: tuple[float, float]
    max_range: float

    def returns(self) -> np.ndarray[Any, Any]:
        """Which beams have a return (finite, below ``max_range``)."""
        return np.asarray(self.ranges < self.max_range, dtype=bool)

    def points(self, x: float, y: float, theta: float) -> FloatArray:
        """The returns as points in the frame in which the robot's pose is ``(x, y, theta)``,
        shape ``(returns, 2)``, m."""
        hit = self.returns()
        mx, my = self.offset
        c, s = math.cos(theta), math.sin(theta)
        ox, oy = x + c * mx - s * my, y + s * mx + c * my
        a = theta + self.angles[hit]
        r = self.ranges[hit]
        return np.stack([ox + r * np.cos(a), oy + r * np.sin(a)], axis=-1)


def cast(
    world: RegionSet | tuple[Region, ...],
    ox: float,
    oy: float,
    first: float,
    step: float,
    beams: int,
    reach: float = math.inf,
) -> FloatArray:
    """Exact distance (m) from ``(ox, oy)`` along each of ``beams`` beams at angles ``first + i
    step`` (rad, world frame) to the first region of ``world`` it meets; ``+inf`` where it meets
    none within ``reach`` (m); 0 on every beam when the origin is inside or on a region."""
    regions = world if isinstance(world, RegionSet) else RegionSet(tuple(world))
    angle = first + step * np.arange(beams, dtype=np.float64)
    cos_beam, sin_beam = np.cos(angle), np.sin(angle)
    out = np.full(beams, np.inf)
    if len(regions.radii):
        from ._ray_kernel import first_circle_hits  # numba: only when there are circles

        inside = first_circle_hits(
            ox, oy, first, step, cos_beam, sin_beam, regions.centres, regions.radii, reach, out
        )
        if inside:
            return np.zeros(beams)
    origin = np.array([ox, oy])
    for region in regions.others:
        clearance = float(region.clearance(origin))
        if clearance <= 0.0:
            return np.zeros(beams)
        if clearance > reach:
            continue
        if isinstance(region, Wall):
            _wall_hits(region, clearance, cos_beam, sin_beam, out)
        elif isinstance(region, Polygon):
            _polygon_hits(region, ox, oy, cos_beam, sin_beam, out)
        else:
            raise TypeError(f"no ray casting for {type(region).__name__}")
    out[out > reach] = np.inf
    return out


def _wall_hits(
    wall: Wall, clearance: float, cos_beam: FloatArray, sin_beam: FloatArray, out: FloatArray
) -> None:
    nx, ny = wall.normal
    closing = -(cos_beam * nx + sin_beam * ny)  # rate the clearance falls along the beam
    with np.errstate(divide="ignore"):
        t = np.where(closing > 0.0, clearance / closing, np.inf)
    np.minimum(out, t, out=out)


def _polygon_hits(
    polygon: Polygon,
    ox: float,
    oy: float,
    cos_beam: FloatArray,
    sin_beam: FloatArray,
    out: FloatArray,
) -> None:
    vertices = polygon.vertices
    margin = polygon.margin
    starts, ends = vertices, np.roll(vertices, -1, axis=0)
    edges = ends - starts
    length = np.hypot(edges[:, 0], edges[:, 1])
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=-1) / length[:, None]
    offsets = (0.0,) if margin == 0.0 else (margin, -margin)
    for shift in offsets:
        for a, e in zip(starts + shift * normals, edges, strict=True):
            _segment_hits(a, e, ox, oy, cos_beam, sin_beam, out)
    if margin > 0.0:
        for vx, vy in vertices:
            _disc_hits(float(vx), float(vy), margin, ox, oy, cos_beam, sin_beam, out)


def _segment_hits(
    a: FloatArray,
    e: FloatArray,
    ox: float,
    oy: float,
    cos_beam: FloatArray,
    sin_beam: FloatArray,
    out: FloatArray,
) -> None:
    # o + t u = a + s e: Cramer's rule with the 2D cross product; parallel beams never cross it
    # (a beam along an edge meets the edge's end, which the neighbouring edge also holds).
    px, py = a[0] - ox, a[1] - oy
    ex, ey = e[0], e[1]
    denom = cos_beam * ey - sin_beam * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (px * ey - py * ex) / denom
        s = (px * sin_beam - py * cos_beam) / denom
    hit = (denom != 0.0) & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
    np.minimum(out, np.where(hit, t, np.inf), out=out)


def _disc_hits(
    cx: float,
    cy: float,
    r: float,
    ox: float,
    oy: float,
    cos_beam: FloatArray,
    sin_beam: FloatArray,
    out: FloatArray,
) -> None:
    dx, dy = cx - ox, cy - oy
    c = dx * dx + dy * dy - r * r
    b = cos_beam * dx + sin_beam * dy
    disc = b * b - c
    hit = (b > 0.0) & (disc >= 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = c / (b + np.sqrt(np.where(hit, disc, 0.0)))
    np.minimum(out, np.where(hit, t, np.inf), out=out)


__all__ = ["LIDAR_STREAM", "LaserScanner", "NoReturn", "Scan", "cast"]
