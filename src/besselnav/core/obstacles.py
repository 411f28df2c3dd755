"""Avoidance regions: the constraint ``phi(X, X_obstacle) <= 0`` of eq. (4).

Each region gives a *signed clearance*, the distance from a point to the region's boundary,
positive outside and negative inside; the paper's constraint is ``phi = -clearance``.  The robot
only ever needs this distance (the paper's point: a cheap range sensor suffices).

The clearance must be a true signed distance, hence 1-Lipschitz in the position: the certified
hit search (:mod:`besselnav.core.hits`) relies on ``|clearance(X1) - clearance(X2)| <= |X1 - X2|``.
Circles, polygons grown by a margin and walls (half-planes) all are.

Here are the circle and the wall, the table of the package's own shapes, :func:`shrunk` (the
inverse of growing) and, for the loop, the sensors and the planner, the regions of a world packed
for many points at once (:class:`RegionSet`).  What every region provides, and the table scenario
files read, is :mod:`.region_protocol`; the polygon's geometry is :mod:`.polygon`.  Their names
are given from here as well, where the package and its users import them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from .basis import FloatArray
from .frames import Goal
from .polygon import Polygon
from .region_protocol import (
    SHAPES,
    Bounds,
    ParameterKind,
    R,
    Region,
    Shape,
    register_shape,
)


@dataclass(frozen=True, slots=True)
class Circle(Shape):
    """A disc of radius ``radius`` (the paper's ``delta``, m) centred at ``(x, y)``.

    ``phi(X) = delta - |X - X_obstacle|`` (eq. 4).
    """

    SHAPE: ClassVar[str] = "circle"
    PARAMETERS: ClassVar[Mapping[str, ParameterKind]] = {
        "x": "number",
        "y": "number",
        "radius": "number",
    }

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", check.finite("obstacle.x", self.x))
        object.__setattr__(self, "y", check.finite("obstacle.y", self.y))
        object.__setattr__(self, "radius", check.positive("obstacle.radius", self.radius))

    @property
    def centre(self) -> FloatArray:
        """``(x, y)``, m, shape ``(2,)``."""
        return np.array([self.x, self.y], dtype=np.float64)

    def clearance(self, points: ArrayLike) -> FloatArray:
        """``|X - centre| - radius`` (m) for points ``(..., 2)`` (m), shape ``(...)``; negative
        inside."""
        offset = np.asarray(points, dtype=np.float64) - self.centre
        return np.asarray(np.hypot(offset[..., 0], offset[..., 1]) - self.radius)

    def phi(self, points: ArrayLike) -> FloatArray:
        """The constraint function of eq. (4): ``<= 0`` outside the region."""
        return -self.clearance(points)

    def in_goal_frame(self, goal: Goal) -> Circle:
        """The same disc with its centre in ``goal``'s frame."""
        cx, cy = goal.to_goal_frame(self.centre)
        return Circle(float(cx), float(cy), self.radius)

    def grown(self, by: float) -> Circle:
        """The disc of radius ``radius + by`` (``by`` m).

        Raises
        ------
        ParameterError
            If ``by`` is negative or not finite.
        """
        return Circle(self.x, self.y, self.radius + check.non_negative("by", by))

    def bounds(self) -> Bounds:
        """``(xmin, xmax, ymin, ymax)`` of the disc, m."""
        r = self.radius
        return (self.x - r, self.x + r, self.y - r, self.y + r)

    def describe(self) -> str:
        """One line for people: centre and radius."""
        return f"circle centre ({self.x:g}, {self.y:g}) radius {self.radius:g} m"


@dataclass(frozen=True, slots=True)
class Wall(Shape):
    """The half-plane behind a line, grown by ``margin``: a wall of infinite extent.

    Parameters
    ----------
    point : (x, y)
        A point on the wall's line, m.
    normal : (x, y)
        Direction pointing away from the wall, into free space (any length but zero).
    margin : float
        How far in front of the line the avoidance region extends, m, ``>= 0``.
    """

    SHAPE: ClassVar[str] = "wall"
    PARAMETERS: ClassVar[Mapping[str, ParameterKind]] = {
        "point": "point",
        "normal": "point",
        "margin": "number",
    }

    point: tuple[float, float]
    normal: tuple[float, float]
    margin: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", check.finite_pair("obstacle.point", self.point))
        nx, ny = check.finite_pair("obstacle.normal", self.normal)
        length = float(np.hypot(nx, ny))
        if length == 0.0:
            raise check.ParameterError("obstacle.normal", "must be a non-zero vector")
        object.__setattr__(self, "normal", (nx / length, ny / length))
        object.__setattr__(self, "margin", check.non_negative("obstacle.margin", self.margin))

    def clearance(self, points: ArrayLike) -> FloatArray:
        """The distance (m) of points ``(..., 2)`` (m) in front of the line along ``normal``,
        less ``margin``, shape ``(...)``; negative behind."""
        offset = np.asarray(points, dtype=np.float64) - np.asarray(self.point)
        # Written out, not ``offset @ normal``: a matrix product rounds one point and a batch of
        # them differently (BLAS), and the per-sample loop's clearance of a point must be the
        # batch's to the bit.
        nx, ny = self.normal
        return np.asarray(offset[..., 0] * nx + offset[..., 1] * ny - self.margin)

    def in_goal_frame(self, goal: Goal) -> Wall:
        """The same wall with its point and normal in ``goal``'s frame."""
        px, py = goal.to_goal_frame(np.asarray(self.point))
        # A direction rotates like a point about the origin of the frame change.
        nx, ny = goal.to_goal_frame(np.asarray(self.normal) + goal.position)
        return Wall((float(px), float(py)), (float(nx), float(ny)), self.margin)

    def grown(self, by: float) -> Wall:
        """The same line with ``margin + by`` (``by`` m).

        Raises
        ------
        ParameterError
            If ``by`` is negative or not finite.
        """
        return Wall(self.point, self.normal, self.margin + check.non_negative("by", by))

    def outline(self, reach: float) -> FloatArray:
        """The wall's line from ``reach`` m on one side of ``point`` to ``reach`` m on the other,
        shape ``(2, 2)`` (the margin is not drawn)."""
        (px, py), (nx, ny) = self.point, self.normal
        return np.array([(px - ny * reach, py + nx * reach), (px + ny * reach, py - nx * reach)])

    def describe(self) -> str:
        """One line for people: the point, the normal and the margin."""
        (px, py), (nx, ny) = self.point, self.normal
        return (
            f"wall through ({px:g}, {py:g}) facing ({nx:.3g}, {ny:.3g}), margin {self.margin:g} m"
        )


# The package's own shapes, readable from scenario files, in the order the files' messages list
# them (SHAPES keeps the order of registration).
register_shape(Circle)
register_shape(Polygon)
register_shape(Wall)


def shrunk(region: Region, by: float) -> Region:
    """``region`` shrunk by ``by`` (m): the obstacle a region grown by ``by`` came from (the
    inverse of :meth:`Region.grown`; the benchmark grows its regions by the robot's radius, whose
    name the errors carry).

    Raises ParameterError when the region is not that large (a circle's radius, a polygon's or a
    wall's margin below ``by``).
    """
    if by == 0.0:
        return region
    if isinstance(region, Circle):
        if not region.radius > by:
            raise check.ParameterError(
                "robot_radius", f"{by:g} m is not below the radius of {region.describe()}"
            )
        return Circle(region.x, region.y, region.radius - by)
    if isinstance(region, Polygon):
        if region.margin < by:
            raise check.ParameterError(
                "robot_radius", f"{by:g} m exceeds the margin of {region.describe()}"
            )
        return Polygon(region.vertices, region.margin - by)
    if isinstance(region, Wall):
        if region.margin < by:
            raise check.ParameterError(
                "robot_radius", f"{by:g} m exceeds the margin of {region.describe()}"
            )
        return Wall(region.point, region.normal, region.margin - by)
    raise check.ParameterError("regions", f"no physical obstacle for {region.describe()}")


def circle_clearance(points: ArrayLike, centres: FloatArray, radii: FloatArray) -> FloatArray:
    """Smallest ``|p - c_j| - r_j`` (m) over the circles ``(centres (n, 2), radii (n,))`` for
    points ``(..., 2)``; +inf without circles.

    Compiled, with no ``(points x circles)`` temporaries: worlds of hundreds of circles cost one
    pass over them per point, not one numpy call per circle.
    """
    from ._circle_kernel import nearest_circle  # numba loads only when many circles ask for it

    p = np.asarray(points, dtype=np.float64)
    flat = np.ascontiguousarray(p.reshape(-1, 2))
    out = nearest_circle(flat, np.ascontiguousarray(centres), np.ascontiguousarray(radii))
    return np.asarray(out.reshape(p.shape[:-1]))


@dataclass(frozen=True, eq=False)
class RegionSet:
    """Regions whose smallest clearance is asked for many points at once: circles packed in
    arrays (:func:`circle_clearance`), the other shapes one by one.

    Parameters
    ----------
    regions : tuple of Region
    """

    regions: tuple[Region, ...]
    centres: FloatArray = field(init=False, repr=False)
    radii: FloatArray = field(init=False, repr=False)
    others: tuple[Region, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        circles = [r for r in self.regions if isinstance(r, Circle)]
        centres = np.array([[c.x, c.y] for c in circles], dtype=np.float64).reshape(-1, 2)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "radii", np.array([c.radius for c in circles], dtype=np.float64))
        object.__setattr__(
            self, "others", tuple(r for r in self.regions if not isinstance(r, Circle))
        )

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Smallest signed clearance (m) at points ``(..., 2)`` to any region; +inf if none."""
        p = np.asarray(points, dtype=np.float64)
        if len(self.radii) > _CULL_ABOVE and p.size:
            centres, radii = self._near(p.reshape(-1, 2))
            nearest = circle_clearance(p, centres, radii)
        elif len(self.radii) > 1:
            nearest = circle_clearance(p, self.centres, self.radii)
        elif len(self.radii) == 1:  # one circle: numpy is as fast and needs no compilation
            # The kernel's arithmetic (not hypot's), so that a circle listed once gives the same
            # clearance to the bit as the same circle listed twice.
            dx, dy = p[..., 0] - self.centres[0, 0], p[..., 1] - self.centres[0, 1]
            nearest = np.asarray(np.sqrt(dx * dx + dy * dy) - self.radii[0])
        else:
            nearest = np.full(p.shape[:-1], np.inf)
        for region in self.others:
            nearest = np.minimum(nearest, region.clearance(p))
        return np.asarray(nearest, dtype=np.float64)

    def clearance_at(self, x: float, y: float) -> float:
        """Smallest signed clearance (m) at the one point ``(x, y)``; +inf if none: for a finite
        point, the value :meth:`clearance` gives for it, to the bit, at a per-sample loop's cost
        (no culling, no arrays for the circles; at a non-finite point the two may differ)."""
        count = len(self.radii)
        if count > 1:
            from ._circle_kernel import nearest_circle_at  # numba: only for several circles

            best = float(nearest_circle_at(x, y, self.centres, self.radii))
        elif count == 1:  # as clearance(): the kernel's arithmetic
            dx, dy = x - float(self.centres[0, 0]), y - float(self.centres[0, 1])
            best = math.sqrt(dx * dx + dy * dy) - float(self.radii[0])
        else:
            best = math.inf
        if self.others:
            point = np.array([x, y])
            for region in self.others:
                best = min(best, float(region.clearance(point)))
        return best

    def nearest(self, point: ArrayLike) -> int:
        """Index in ``regions`` of the region nearest to ``point`` (the lowest clearance; the
        first such region on a tie, as :func:`clearances` with ``argmin``)."""
        p = np.asarray(point, dtype=np.float64)
        is_circle = np.array([isinstance(r, Circle) for r in self.regions], dtype=bool)
        values = np.empty(len(self.regions))
        values[is_circle] = (
            np.hypot(p[0] - self.centres[:, 0], p[1] - self.centres[:, 1]) - self.radii
        )
        for i in np.flatnonzero(~is_circle):
            values[i] = float(self.regions[i].clearance(p))
        return int(np.argmin(values))

    def _near(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The circles that can be nearest to some of ``points (m, 2)``: exact culling.

        With ``U`` the clearance of the points' centre ``q`` to the nearest circle and ``h`` the
        half-diagonal of their bounding box, every point ``p`` has a circle within ``U + h``
        (the clearance is 1-Lipschitz), while a circle whose clearance at ``q`` exceeds
        ``U + 2 h`` is farther than ``U + h`` from every ``p``: it is never the nearest.
        """
        low, high = points.min(axis=0), points.max(axis=0)
        centre, half = 0.5 * (low + high), 0.5 * float(np.hypot(*(high - low)))
        at_centre = np.hypot(self.centres[:, 0] - centre[0], self.centres[:, 1] - centre[1])
        at_centre -= self.radii
        keep = at_centre <= float(at_centre.min()) + 2.0 * half
        return self.centres[keep], self.radii[keep]


#: Above this many circles, a clearance evaluation first drops those that cannot be nearest.
_CULL_ABOVE = 16


def clearances(regions: tuple[Region, ...], points: ArrayLike) -> FloatArray:
    """Clearance of ``points (..., 2)`` to each region, shape ``(len(regions), ...)``."""
    pts = np.asarray(points, dtype=np.float64)
    if not regions:
        return np.empty((0, *pts.shape[:-1]))
    return np.stack([region.clearance(pts) for region in regions])


__all__ = [
    "SHAPES",
    "Bounds",
    "Circle",
    "ParameterKind",
    "Polygon",
    "R",
    "Region",
    "RegionSet",
    "Shape",
    "Wall",
    "circle_clearance",
    "clearances",
    "register_shape",
    "shrunk",
]
