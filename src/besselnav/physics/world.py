"""The world's regions as MuJoCo's static geometry, added to a robot's model.

Every obstacle is a vertical prism :data:`HEIGHT` tall standing on the ground, in the world body
(``contype`` 2, ``conaffinity`` 1: it touches the robot's geoms and nothing else):

* a :class:`~besselnav.core.obstacles.Circle` is a cylinder of its radius;
* a :class:`~besselnav.core.obstacles.Polygon` grown by its margin ``m`` (the polygon's Minkowski
  sum with a disc of radius ``m``: a rounded shape) is the union of, for each edge, a box along
  the edge whose outer face lies ``m`` beyond it (and whose inner face ``max(m, BAND)`` inside it),
  and, for each vertex, a cylinder of radius ``m``.  The union of the edges' stadia is exactly the
  boundary grown by ``m``, and its outer surface the rounded polygon's: the shape is exact outside
  the polygon, and the polygon's interior is left hollow beyond a band at least :data:`BAND`
  thick.  A robot cannot cross that band between two physics steps (at 2 m/s and 2 ms it moves
  4 mm), and a run ends at its first contact, so the hollow is never reached;
* a :class:`~besselnav.core.obstacles.Wall` (a half-plane behind a line, grown by its margin) is
  a box :data:`WALL_LENGTH` long and :data:`WALL_THICKNESS` thick whose front face lies on the
  grown line.

The benchmark's regions are inflated by the robot's radius for its point robot; the body of a
physics robot meets the obstacles themselves: :func:`shrunk` takes the inflation back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _validation as check
from ..core.obstacles import Circle, Polygon, Region, Wall

#: Height of every obstacle, m (above every robot's top).
HEIGHT = 1.0
#: Smallest thickness of a polygon's band inside its outline, m.
BAND = 0.02
#: A wall's length along its line, m (a wall is infinite; the worlds are tens of metres).
WALL_LENGTH = 1000.0
#: A wall's thickness behind its face, m.
WALL_THICKNESS = 0.2
#: Obstacles' collision class (they touch the robot's class 1, not one another).
OBSTACLE_CONTYPE = 2


def shrunk(region: Region, by: float) -> Region:
    """``region`` shrunk by ``by`` (m): the obstacle a region inflated by ``by`` came from.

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


def _cylinder(x: float, y: float, radius: float) -> dict[str, Any]:
    return {"type": "cylinder", "size": [radius, 0.5 * HEIGHT, 0.0], "pos": [x, y, 0.5 * HEIGHT]}


def _box(
    x: float, y: float, heading: float, half_length: float, half_width: float
) -> dict[str, Any]:
    return {
        "type": "box",
        "size": [half_length, half_width, 0.5 * HEIGHT],
        "pos": [x, y, 0.5 * HEIGHT],
        "quat": [math.cos(0.5 * heading), 0.0, 0.0, math.sin(0.5 * heading)],
    }


def polygon_geoms(vertices: np.ndarray[Any, Any], margin: float) -> list[dict[str, Any]]:
    """The boxes and cylinders of a polygon grown by ``margin`` (module docstring)."""
    points = np.asarray(vertices, dtype=np.float64)
    x, y = points[:, 0], points[:, 1]
    # Counter-clockwise: the outward normal of edge (a, b) is (dy, -dx) / |b - a|.
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if area < 0.0:
        points = points[::-1]
    half_width = 0.5 * (margin + max(margin, BAND))
    geoms = []
    for a, b in zip(points, np.roll(points, -1, axis=0), strict=True):
        dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
        length = math.hypot(dx, dy)
        if length == 0.0:
            continue
        nx, ny = dy / length, -dx / length
        # The box's mid-plane: the outer face at +margin, the inner one at -max(margin, BAND).
        offset = margin - half_width
        cx = 0.5 * float(a[0] + b[0]) + nx * offset
        cy = 0.5 * float(a[1] + b[1]) + ny * offset
        geoms.append(_box(cx, cy, math.atan2(dy, dx), 0.5 * length, half_width))
    if margin > 0.0:
        geoms.extend(_cylinder(float(px), float(py), margin) for px, py in points)
    return geoms


def region_geoms(region: Region) -> list[dict[str, Any]]:
    """The static geoms (as :meth:`mujoco.MjsBody.add_geom`'s keywords) of one region."""
    if isinstance(region, Circle):
        return [_cylinder(region.x, region.y, region.radius)]
    if isinstance(region, Polygon):
        return polygon_geoms(region.vertices, region.margin)
    if isinstance(region, Wall):
        (px, py), (nx, ny) = region.point, region.normal
        # The face on the grown line, the box behind it (against the normal).
        depth = region.margin - 0.5 * WALL_THICKNESS
        heading = math.atan2(nx, -ny)  # along the line
        return [
            _box(px + nx * depth, py + ny * depth, heading, 0.5 * WALL_LENGTH, 0.5 * WALL_THICKNESS)
        ]
    raise check.ParameterError("regions", f"no physical obstacle for {region.describe()}")


def add_obstacles(spec: Any, regions: Sequence[Region]) -> dict[str, int]:
    """Add ``regions`` to the world body of the MuJoCo model ``spec`` (a ``mujoco.MjSpec``);
    the index in ``regions`` of each geom added, by the geom's name."""
    import mujoco

    kinds = {"cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER, "box": mujoco.mjtGeom.mjGEOM_BOX}
    owners = {}
    for index, region in enumerate(regions):
        for number, geom in enumerate(region_geoms(region)):
            name = f"obstacle_{index}_{number}"
            spec.worldbody.add_geom(
                name=name,
                type=kinds[geom.pop("type")],
                contype=OBSTACLE_CONTYPE,
                conaffinity=1,
                rgba=[0.6, 0.3, 0.3, 1.0],
                **geom,
            )
            owners[name] = index
    return owners


__all__ = ["BAND", "HEIGHT", "add_obstacles", "polygon_geoms", "region_geoms", "shrunk"]
