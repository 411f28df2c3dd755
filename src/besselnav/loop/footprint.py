"""The robot's body for the collision check: a rectangle about the robot's reference point.

A point robot among regions grown by its radius is a disc.  A rectangle (:class:`Rectangle`, a
Jackal's 0.508 x 0.430 m by default, :data:`JACKAL`) touches an obstacle with its corners first
when it turns beside one, which a disc of its half-width misses and a disc of its half-diagonal
overstates.  With a footprint the loop (:class:`besselnav.loop.LoopSettings`'s ``footprint``)
judges the footprint at the true pose against the obstacles themselves, the regions less
``task.robot_radius`` (the radius the regions were grown by); what the controllers sense and plan
with is unchanged.

:meth:`Rectangle.clearance` is the distance between the footprint and the nearest obstacle, m,
negative where they overlap:

* a circle ``(c, r)``: the rectangle's signed distance at ``c`` less ``r`` (exact);
* a wall (a half-plane grown by its margin): the lowest of the wall's clearances at the four
  corners (exact: a convex body's nearest point to a half-plane is a vertex);
* a polygon grown by ``m``: the lowest of the polygon's signed clearance at the four corners and
  the rectangle's signed distance at the polygon's vertices, less ``m``.  Two disjoint polygons'
  nearest points include a vertex of one of them, so this is their distance when they are apart;
  it is negative once a vertex of either is inside the other, as it is from the first contact of
  a motion into a polygon on (an overlap with no vertex inside, edges crossing, comes later).

Each term is the signed distance between a fixed point and a moving body, or a moving point and a
fixed body; the footprint's points move at most ``|v| + reach |omega|`` (``reach`` the
half-diagonal), so the clearance is Lipschitz in time with that constant, which the collision
check's search between samples (:func:`besselnav.loop.collision.lowest_on_arcs`) takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.obstacles import Polygon, RegionSet, Wall


@dataclass(frozen=True)
class Rectangle:
    """A rectangular footprint centred on the robot's reference point, its length along the
    heading.

    Parameters
    ----------
    length : float
        Along the heading, m, ``> 0``.
    width : float
        Across it, m, ``> 0``.
    """

    length: float = 0.508
    width: float = 0.430

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", check.positive("footprint.length", self.length))
        object.__setattr__(self, "width", check.positive("footprint.width", self.width))

    @property
    def reach(self) -> float:
        """The farthest point of the footprint from the reference point (the half-diagonal), m:
        the radius of the disc that holds it."""
        return math.hypot(0.5 * self.length, 0.5 * self.width)

    @property
    def inscribed(self) -> float:
        """The radius of the largest disc about the reference point within it, m."""
        return 0.5 * min(self.length, self.width)

    def describe(self) -> str:
        """One line for people."""
        return f"rectangle {self.length:g} x {self.width:g} m"

    def to_dict(self) -> dict[str, float | str]:
        """``{"shape": "rectangle", "length": m, "width": m}``."""
        return {"shape": "rectangle", "length": self.length, "width": self.width}

    @classmethod
    def parse(cls, text: str) -> Rectangle | None:
        """The footprint of ``--footprint``: ``disc`` (None: the disc of the robot's radius),
        ``rectangle`` (a Jackal's) or ``rectangle:LxW`` (m).

        Raises
        ------
        ParameterError
            Naming ``footprint`` for any other text or a size that is not a number ``> 0``.
        """
        shape, colon, size = text.strip().partition(":")
        if shape == "disc" and not colon:
            return None
        if shape != "rectangle":
            raise check.ParameterError(
                "footprint", f"must be disc, rectangle or rectangle:LxW, got {text!r}"
            )
        if not colon:
            return cls()
        length, times, width = size.partition("x")
        if not times:
            raise check.ParameterError("footprint", f"give the size as LxW in m, got {size!r}")
        values = []
        for name, value in (("length", length), ("width", width)):
            try:
                number = float(value)
            except ValueError:
                number = math.nan
            if not (math.isfinite(number) and number > 0.0):
                raise check.ParameterError(
                    "footprint", f"the {name} must be a number > 0 (m), got {value!r}"
                )
            values.append(number)
        return cls(*values)

    # -- geometry ---------------------------------------------------------------------------------

    def corners(self, x: FloatArray, y: FloatArray, theta: FloatArray) -> FloatArray:
        """The four corners at poses ``(x, y, theta)`` (each of shape ``(n,)``), ``(n, 4, 2)``."""
        hl, hw = 0.5 * self.length, 0.5 * self.width
        local = np.array([(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)])
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        return np.stack(
            (
                x[:, None] + c * local[:, 0] - s * local[:, 1],
                y[:, None] + s * local[:, 0] + c * local[:, 1],
            ),
            axis=-1,
        )

    def signed_distance(
        self, points: FloatArray, x: FloatArray, y: FloatArray, theta: FloatArray
    ) -> FloatArray:
        """The footprint's signed distance at ``points`` (shape ``(m, 2)``, m) for each pose
        ``(x, y, theta)`` (shape ``(n,)``): shape ``(n, m)``, negative inside."""
        dx = points[None, :, 0] - x[:, None]
        dy = points[None, :, 1] - y[:, None]
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        along = np.abs(c * dx + s * dy) - 0.5 * self.length
        across = np.abs(c * dy - s * dx) - 0.5 * self.width
        outside = np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0))
        return np.asarray(outside + np.minimum(np.maximum(along, across), 0.0))

    def clearance(
        self, obstacles: RegionSet, x: FloatArray, y: FloatArray, theta: FloatArray
    ) -> FloatArray:
        """The footprint's clearance from ``obstacles`` at poses ``(x, y, theta)`` (each shape
        ``(n,)``), m, shape ``(n,)``; +inf without obstacles (module docstring).

        Raises
        ------
        ParameterError
            Naming ``footprint`` for a region that is not a circle, a polygon or a wall.
        """
        x, y, theta = (np.ravel(np.asarray(a, dtype=np.float64)) for a in (x, y, theta))
        best = np.full(x.shape, np.inf)
        # The set's circles come packed in arrays, the other shapes one by one.
        if len(obstacles.radii):
            distance = self.signed_distance(obstacles.centres, x, y, theta) - obstacles.radii
            best = np.min(distance, axis=1)
        corners = None
        for region in obstacles.others:
            if corners is None:
                corners = self.corners(x, y, theta)
            if isinstance(region, Wall):
                best = np.minimum(best, np.min(region.clearance(corners), axis=1))
            elif isinstance(region, Polygon):
                inside = np.min(region.clearance(corners), axis=1)
                around = np.min(self.signed_distance(region.vertices, x, y, theta), axis=1)
                best = np.minimum(best, np.minimum(inside, around - region.margin))
            else:
                raise check.ParameterError(
                    "footprint",
                    f"a rectangle's clearance is known from circles, polygons and walls, not "
                    f"from {region.describe()}",
                )
        return np.asarray(best)
