"""Gazebo SDF worlds as benchmark worlds: static cylinders become circles, static boxes polygons.

SDF is XML; it is read with ``defusedxml``, which refuses entity tricks (an entity that expands a
billion times, or one that reads a local file).  What is understood, as far as the format allows
without Gazebo's model database:

* ``<model>`` elements with ``<static>true</static>`` (non-static models, such as the robot, are
  skipped and listed), their ``<pose>`` (``x y z roll pitch yaw``, radians unless
  ``degrees="true"``), their ``<link>`` poses and their ``<collision>`` poses and geometries;
  models nested in models, poses composed (only yaw, in the plane);
* ``<include>`` of a model: ``model://NAME``, a relative path or ``file://`` URI, resolved to
  ``NAME/model.sdf`` (or the file its ``model.config`` names) next to the world file or in its
  ``models/`` folder; an included model takes the include's ``<pose>``, ``<name>`` and
  ``<static>``.  The usual ``ground_plane`` and ``sun`` are skipped when they cannot be found;
* geometries: ``cylinder`` (a circle of its radius), ``sphere`` (a circle), ``box`` (the rectangle
  of its x and y size, turned by the yaw), ``plane`` (the ground: skipped).

Refused, with one line naming the file and the model: meshes, heightmaps and other geometries
(their footprint is not known without the mesh), tilted cylinders and boxes (roll or pitch), poses
``relative_to`` another frame than the parent, includes that cannot be resolved, malformed XML,
positions or sizes beyond :data:`REACH` (1e6 m: no world of a robot, and the distances' squares
would overflow), and shapes the regions refuse (a box too thin to have an area).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element

import defusedxml.ElementTree as SafeTree
from defusedxml import DefusedXmlException

from .._validation import ParameterError
from ..core.obstacles import Circle, Polygon, Region

#: Includes that worlds almost always carry and that are no obstacle.
HARMLESS_INCLUDES = ("ground_plane", "sun")
_ANGLE_TOLERANCE = 1e-6
#: Largest position (from the world's origin) and size accepted, m.
REACH = 1e6


class SdfError(ValueError):
    """An SDF file that cannot be read as a world: one line, naming the file."""


@dataclass(frozen=True)
class Pose2:
    """A planar pose ``(x, y, yaw)``: what SDF's 6-D poses keep for a world of upright shapes."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def compose(self, other: Pose2) -> Pose2:
        """``other`` expressed in this pose's frame, in the parent's frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            math.remainder(self.yaw + other.yaw, 2.0 * math.pi),  # finite however deep
        )


@dataclass
class SdfWorld:
    """What a file gave: the regions (not inflated), and what was skipped, by name."""

    regions: list[Region] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def _fail(path: Path, message: str) -> SdfError:
    # One line, whatever the file's names and text hold (a line break kept by a character
    # reference in a name, a pose's text over several lines).
    return SdfError(f"{path}: {' '.join(message.split())}")


def _parse(path: Path) -> Element:
    try:
        root = SafeTree.parse(str(path), forbid_dtd=True).getroot()
    except DefusedXmlException as error:
        raise _fail(path, f"refused: {type(error).__name__} (entities are not allowed)") from None
    except SafeTree.ParseError as error:
        raise _fail(path, f"not well-formed XML: {error}") from None
    except OSError as error:
        raise _fail(path, f"cannot read: {error.strerror or error}") from None
    except (LookupError, ValueError) as error:  # an unknown encoding declared, bytes not in it
        raise _fail(path, f"not readable XML: {error}") from None
    if not isinstance(root, Element):
        raise _fail(path, "not an XML element tree")
    return root


def _pose(path: Path, element: Element, owner: str) -> Pose2:
    pose = element.find("pose")
    if pose is None:
        return Pose2()
    relative = pose.get("relative_to", "")
    if relative not in ("", "__model__"):
        raise _fail(path, f"{owner}: pose relative_to {relative!r} is not supported")
    if pose.get("rotation_format", "euler_rpy") != "euler_rpy":
        raise _fail(path, f"{owner}: only euler_rpy poses are supported")
    try:
        values = [float(v) for v in (pose.text or "").split()]
    except ValueError:
        raise _fail(path, f"{owner}: pose {pose.text!r} is not six numbers") from None
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise _fail(path, f"{owner}: pose {pose.text!r} is not six finite numbers")
    if pose.get("degrees", "false").lower() in ("true", "1"):
        values[3:] = [math.radians(v) for v in values[3:]]
    x, y, _, roll, pitch, yaw = values
    if abs(roll) > _ANGLE_TOLERANCE or abs(pitch) > _ANGLE_TOLERANCE:
        raise _fail(path, f"{owner}: tilted (roll {roll:g}, pitch {pitch:g}): not a planar shape")
    return Pose2(x, y, math.remainder(yaw, 2.0 * math.pi))


def _number(path: Path, element: Element, tag: str, owner: str, count: int = 1) -> list[float]:
    child = element.find(tag)
    try:
        values = [float(v) for v in (child.text or "").split()] if child is not None else []
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) and v > 0 for v in values):
        raise _fail(path, f"{owner}: <{tag}> must hold {count} positive number(s)")
    if max(values) > REACH:
        raise _fail(path, f"{owner}: <{tag}> beyond {REACH:g} m")
    return values


def _is_static(element: Element, inherited: bool) -> bool:
    static = element.find("static")
    if static is None:
        return inherited
    return (static.text or "").strip().lower() in ("true", "1")


def _geometry(path: Path, collision: Element, pose: Pose2, owner: str) -> Region | None:
    geometry = collision.find("geometry")
    shapes = list(geometry) if geometry is not None else []
    if len(shapes) != 1:
        raise _fail(path, f"{owner}: a collision needs exactly one geometry")
    shape = shapes[0]
    if not math.hypot(pose.x, pose.y) <= REACH:  # nan too
        raise _fail(path, f"{owner}: placed beyond {REACH:g} m (its poses composed)")
    try:
        if shape.tag in ("cylinder", "sphere"):
            (radius,) = _number(path, shape, "radius", owner)
            return Circle(pose.x, pose.y, radius)
        if shape.tag == "box":
            sx, sy, _ = _number(path, shape, "size", owner, count=3)
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            corners = [(-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2)]
            return Polygon([(pose.x + c * u - s * v, pose.y + s * u + c * v) for u, v in corners])
    except ParameterError as error:  # e.g. a box too thin for its corners to enclose an area
        raise _fail(path, f"{owner}: <{shape.tag}> is no region: {error}") from None
    if shape.tag == "plane":
        return None
    raise _fail(path, f"{owner}: geometry <{shape.tag}> is not supported (cylinder, box, sphere)")


def _resolve(path: Path, uri: str) -> Path | None:
    try:
        return _find(path, uri)
    except (OSError, ValueError, RuntimeError) as error:  # a name too long, a symlink loop
        raise _fail(path, f"cannot resolve <include> {uri!r}: {error}") from None


def _find(path: Path, uri: str) -> Path | None:
    name = uri.removeprefix("model://").removeprefix("file://")
    for base in (path.parent, path.parent / "models"):
        folder = (base / name).resolve()
        if folder.is_file():
            return folder
        config = folder / "model.config"
        if config.is_file():
            sdf = _parse(config).find("sdf")
            if sdf is not None and sdf.text:
                return folder / sdf.text.strip()
        if (folder / "model.sdf").is_file():
            return folder / "model.sdf"
    return None


def _model(
    path: Path, model: Element, parent: Pose2, static: bool, name: str, world: SdfWorld, depth: int
) -> None:
    if depth > 16:
        raise _fail(path, f"{name}: models nested more than 16 deep")
    static = _is_static(model, static)
    pose = parent.compose(_pose(path, model, name))
    before = len(world.regions)
    for link in model.findall("link"):
        link_pose = pose.compose(_pose(path, link, name))
        for collision in link.findall("collision"):
            region = _geometry(
                path, collision, link_pose.compose(_pose(path, collision, name)), name
            )
            if region is not None and static:
                world.regions.append(region)
                world.names.append(name)
    for child in model.findall("model"):
        _model(path, child, pose, static, f"{name}/{child.get('name', '?')}", world, depth + 1)
    for include in model.findall("include"):
        _include(path, include, pose, static, name, world, depth + 1)
    if not static and len(world.regions) == before:
        world.skipped.append(f"{name} (not static)")


def _include(
    path: Path,
    include: Element,
    parent: Pose2,
    static: bool,
    owner: str,
    world: SdfWorld,
    depth: int,
) -> None:
    uri_element = include.find("uri")
    uri = (uri_element.text or "").strip() if uri_element is not None else ""
    if not uri:
        raise _fail(path, f"{owner}: an <include> without a <uri>")
    name = (include.findtext("name") or uri.rsplit("/", 1)[-1]).strip()
    target = _resolve(path, uri)
    if target is None:
        if uri.rsplit("/", 1)[-1] in HARMLESS_INCLUDES:
            world.skipped.append(f"{name} (include {uri}, not found: no obstacle)")
            return
        raise _fail(
            path, f"cannot resolve <include> {uri!r} (looked next to the file and in models/)"
        )
    root = _parse(target)
    model = root.find("model") if root.tag == "sdf" else root
    if model is None or model.tag != "model":
        raise _fail(target, "an included file must hold a <model>")
    pose = parent.compose(_pose(path, include, name))
    _model(target, model, pose, _is_static(include, _is_static(model, static)), name, world, depth)


def load_sdf(path: str | Path) -> SdfWorld:
    """The static obstacles of the SDF world in ``path`` (see the module docstring).

    Raises
    ------
    SdfError
        One line naming the file (and model) for anything that cannot be represented.
    """
    file = Path(path)
    root = _parse(file)
    if root.tag != "sdf":
        raise _fail(file, f"the root element is <{root.tag}>, not <sdf>")
    worlds = root.findall("world")
    if len(worlds) != 1:
        raise _fail(file, f"expected one <world>, found {len(worlds)}")
    result = SdfWorld()
    for model in worlds[0].findall("model"):
        _model(file, model, Pose2(), False, model.get("name", "?"), result, 0)
    for include in worlds[0].findall("include"):
        _include(file, include, Pose2(), False, "world", result, 0)
    return result


def describe(world: SdfWorld) -> dict[str, Any]:
    """A summary for the benchmark's settings: counts of each kind and what was skipped."""
    circles = sum(isinstance(r, Circle) for r in world.regions)
    return {
        "circles": circles,
        "polygons": len(world.regions) - circles,
        "skipped": list(world.skipped),
    }
