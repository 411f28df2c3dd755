"""The world's regions as MuJoCo's static geometry, added to a robot's model.

Every obstacle is a vertical prism :data:`HEIGHT` tall standing on the ground, in one static body
(:data:`OBSTACLES`; ``contype`` 2, ``conaffinity`` 1: it touches the robot's geoms and nothing
else):

* a :class:`~besselnav.core.obstacles.Circle` is a cylinder of its radius;
* a :class:`~besselnav.core.polygon.Polygon` grown by its margin ``m`` (the polygon's Minkowski
  sum with a disc of radius ``m``: a rounded shape) is exact, as a union of convex pieces (MuJoCo
  collides a mesh as its convex hull): the polygon's triangles (ear clipping, :func:`triangles`)
  as prisms, and, when ``m > 0``, for each edge a box from the edge to ``m`` beyond it and for
  each vertex a cylinder of radius ``m``.  The polygon with the edges' stadia is the Minkowski
  sum; each stadium is its edge's box, the half-box inside the polygon (already covered) and the
  two end discs;
* a :class:`~besselnav.core.obstacles.Wall` (a half-plane behind a line, grown by its margin) is
  a box :data:`WALL_LENGTH` long and :data:`WALL_THICKNESS` thick whose front face lies on the
  grown line.

The benchmark's regions are inflated by the robot's radius for its point robot; the body of a
physics robot meets the obstacles themselves: :func:`besselnav.core.obstacles.shrunk` takes the
inflation back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _validation as check
from ..core.obstacles import Circle, Polygon, Region, Wall, shrunk

#: Height of every obstacle, m (above every robot's top).
HEIGHT = 1.0
#: A wall's length along its line, m (a wall is infinite; the worlds are tens of metres).
WALL_LENGTH = 1000.0
#: A wall's thickness behind its face, m.
WALL_THICKNESS = 0.2
#: The static body that holds the obstacles' geoms.
OBSTACLES = "obstacles"
#: Obstacles' geom group (what the laser's rays see: :mod:`.laser`).
OBSTACLE_GROUP = 1
#: Obstacles' collision class (they touch the robot's class 1, not one another).
OBSTACLE_CONTYPE = 2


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


def triangles(vertices: np.ndarray[Any, Any]) -> list[np.ndarray[Any, Any]]:
    """A simple polygon's triangles by ear clipping, each ``(3, 2)`` and counter-clockwise."""
    points = np.asarray(vertices, dtype=np.float64)
    if _area(points) < 0.0:
        points = points[::-1]

    def cross(o: np.ndarray[Any, Any], a: np.ndarray[Any, Any], b: np.ndarray[Any, Any]) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    left = list(range(len(points)))
    out = []
    while len(left) > 3:
        n = len(left)
        for i in range(n):
            corner = (left[i - 1], left[i], left[(i + 1) % n])
            a, b, c = (points[j] for j in corner)
            if cross(a, b, c) <= 0.0:  # a reflex (or flat) corner is no ear
                continue
            if any(
                cross(a, b, points[j]) >= 0.0
                and cross(b, c, points[j]) >= 0.0
                and cross(c, a, points[j]) >= 0.0
                for j in left
                if j not in corner
            ):
                continue
            out.append(np.array([a, b, c]))
            del left[i]
            break
        else:  # rounding left no ear (a sliver of a polygon): the rest as a fan
            break
    rest = [points[j] for j in left]
    out.extend(np.array([rest[0], rest[k], rest[k + 1]]) for k in range(1, len(rest) - 1))
    return out


def _area(points: np.ndarray[Any, Any]) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_geoms(vertices: np.ndarray[Any, Any], margin: float) -> list[dict[str, Any]]:
    """The prisms, boxes and cylinders of a polygon grown by ``margin`` (module docstring)."""
    points = np.asarray(vertices, dtype=np.float64)
    if _area(points) < 0.0:
        points = points[::-1]
    geoms: list[dict[str, Any]] = [
        {"type": "mesh", "triangle": triangle} for triangle in triangles(points)
    ]
    if margin <= 0.0:
        return geoms
    for a, b in zip(points, np.roll(points, -1, axis=0), strict=True):
        dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
        length = math.hypot(dx, dy)
        if length == 0.0:
            continue
        # Counter-clockwise: the outward normal is (dy, -dx) / length; the box spans the edge
        # and the margin beyond it.
        nx, ny = dy / length, -dx / length
        cx = 0.5 * float(a[0] + b[0]) + nx * 0.5 * margin
        cy = 0.5 * float(a[1] + b[1]) + ny * 0.5 * margin
        geoms.append(_box(cx, cy, math.atan2(dy, dx), 0.5 * length, 0.5 * margin))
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
    """Add ``regions`` to the MuJoCo model ``spec`` (a ``mujoco.MjSpec``), as the geoms of a
    static body :data:`OBSTACLES` (a body without joints, welded to the world: its geoms never
    collide with the ground, the world's); the index in ``regions`` of each geom added, by the
    geom's name."""
    import mujoco

    body = spec.worldbody.add_body(name=OBSTACLES)
    kinds = {
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "mesh": mujoco.mjtGeom.mjGEOM_MESH,
    }
    owners = {}
    for index, region in enumerate(regions):
        for number, geom in enumerate(region_geoms(region)):
            name = f"obstacle_{index}_{number}"
            if geom["type"] == "mesh":
                # A triangle's prism, from the ground to HEIGHT (a mesh collides as its convex
                # hull: a triangle's prism is its own).
                triangle = geom.pop("triangle")
                prism = [[float(x), float(y), z] for z in (0.0, HEIGHT) for x, y in triangle]
                spec.add_mesh(name=name, uservert=np.ravel(prism).tolist())
                geom["meshname"] = name
            body.add_geom(
                name=name,
                type=kinds[geom.pop("type")],
                contype=OBSTACLE_CONTYPE,
                group=OBSTACLE_GROUP,
                conaffinity=1,
                rgba=[0.6, 0.3, 0.3, 1.0],
                **geom,
            )
            owners[name] = index
    return owners


__all__ = [
    "HEIGHT",
    "OBSTACLES",
    "OBSTACLE_GROUP",
    "add_obstacles",
    "polygon_geoms",
    "region_geoms",
    "shrunk",
    "triangles",
]
