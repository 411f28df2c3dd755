"""The tables of a scenario file, read and checked key by key (:mod:`.scenario_file` reads the
file): the keys each sub-table takes, the reader whose errors carry the file name and key path,
and the readers of ``[robot.drive]``, ``[sensors.*]`` and ``[disturbances]``.
"""

from __future__ import annotations

import difflib
import functools
import inspect
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from functools import partial
from typing import Any, TypeVar

from .._validation import ParameterError
from ..core.disturbances import Disturbances, Kick, RandomKicks, Slip
from ..core.drive import DifferentialDrive
from ..core.lidar import LaserScanner
from ..core.obstacles import SHAPES, Region
from ..core.odometry import OdometryNoise
from ..core.sensors import DistanceSensor, HeadingSensor, PositionSensor, Sensors

T = TypeVar("T")


class ScenarioError(ValueError):
    """A scenario file that cannot be read: ``"<file>: <key path>: <problem>"``."""


# Sub-tables of the hardware (docs/hardware.md): (required keys, optional keys).
_DRIVE_KEYS = ({"wheel_diameter", "track_width"}, {"max_wheel_speed", "max_wheel_acceleration"})
LIMIT_KEYS: tuple[set[str], set[str]] = (
    set(),
    {"max_speed", "max_turn_rate", "max_acceleration", "max_turn_acceleration"},
)
PLANT_KEYS: tuple[set[str], set[str]] = (
    set(),
    {"name", "robot", "friction", "timestep", "position"},
)
_SENSOR_KEYS: dict[str, tuple[set[str], set[str]]] = {
    "distance": (set(), {"noise", "bias", "max_range", "dropout", "hysteresis"}),
    "heading": (set(), {"noise", "bias", "filter", "process_noise"}),
    "position": (set(), {"noise", "rate", "drift"}),
    "lidar": (
        set(),
        {
            "field_of_view",
            "beams",
            "max_range",
            "noise",
            "dropout",
            "no_return",
            "rate",
            "offset",
            "yaw",
        },
    ),
    "odometry": (set(), {"translation", "rotation", "turn", "scale"}),
}
_DISTURBANCE_KEYS: dict[str, tuple[set[str], set[str]]] = {
    "slip": (set(), {"noise", "bias"}),
    "kicks": ({"t"}, {"dx", "dy", "dtheta"}),
    "random_kicks": (set(), {"rate", "position", "heading"}),
}
# Names the core uses in its errors, and the scenario keys they come from.
CORE_NAMES = {
    "start": "robot",
    "start.theta": "robot.theta",
    "start.x": "robot.x",
    "start.y": "robot.y",
    "a": "controller.a",
    "terms": "controller.terms",
    "engine": "simulation.engine",
    "theta": "robot.theta",
    "rate": "simulation.rate",
    "feedback": "controller.feedback",
    "avoidance": "controller.avoidance",
    "timing": "controller.timing",
    "basis": "controller.basis",
    "regions": "obstacles",
    "limits": "robot.limits",
    "plant.position": "robot.plant.position",
    "refit_tolerance": "controller.refit_tolerance",
    "position_sensor.noise": "sensors.position.noise",
    "position_sensor.rate": "sensors.position.rate",
    "position_sensor.drift": "sensors.position.drift",
}


#: How a key of a table is read, by key: ``read(table, key, where)`` (numbers otherwise).
_Kinds = dict[str, Callable[[Mapping[str, Any], str, str], Any]]


def _of_kind(reader: Reader, kind: type) -> Callable[[Mapping[str, Any], str, str], Any]:
    """A key read as ``kind`` (``reader.get``), for :data:`_Kinds`."""
    return lambda table, key, where: reader.get(table, key, kind, where)


def hardware(
    reader: Reader, robot: Mapping[str, Any], sensors: Mapping[str, Any]
) -> tuple[DifferentialDrive | None, Sensors]:
    """``[robot.drive]`` and the ``[sensors.*]`` tables, each optional."""
    drive = _built(reader, robot, "robot", "drive", _DRIVE_KEYS, DifferentialDrive)
    text = _of_kind(reader, str)

    def table(name: str, make: Callable[..., T], kinds: _Kinds | None = None) -> T | None:
        return _built(reader, sensors, "sensors", name, _SENSOR_KEYS[name], make, kinds)

    lidar_kinds: _Kinds = {
        "no_return": text,
        "beams": _of_kind(reader, int),
        "offset": lambda table, key, where: reader.pair(table[key], f"{where}.{key}"),
    }
    return drive, Sensors(
        table("distance", DistanceSensor) or DistanceSensor(),
        table("heading", HeadingSensor, {"filter": text}) or HeadingSensor(),
        table("position", PositionSensor),
        table("lidar", LaserScanner, lidar_kinds),
        table("odometry", OdometryNoise),
    )


def _built(
    reader: Reader,
    parent: Mapping[str, Any],
    where: str,
    name: str,
    keys: tuple[set[str], set[str]],
    make: Callable[..., T],
    kinds: _Kinds | None = None,
) -> T | None:
    """The table ``where.name`` (its ``keys``: required, optional) built by ``make`` from its
    keys, read as numbers unless ``kinds`` says otherwise; None when it is absent."""
    table = subtable(reader, parent, where, name, *keys)
    if table is None:
        return None
    at = _join(where, name)
    kinds = kinds or {}
    args = {k: kinds[k](table, k, at) if k in kinds else reader.number(table, k, at) for k in table}
    return reader.build(partial(make, **args), at)


def disturbances_table(reader: Reader, table: Mapping[str, Any]) -> Disturbances:
    """``[disturbances]``: ``drift``, ``[disturbances.slip]``, ``[[disturbances.kicks]]`` and
    ``[disturbances.random_kicks]``, each optional."""
    where = "disturbances"
    drift = reader.pair(table["drift"], f"{where}.drift") if "drift" in table else (0.0, 0.0)
    slip = _built(reader, table, where, "slip", _DISTURBANCE_KEYS["slip"], Slip)
    random_kicks = _built(
        reader, table, where, "random_kicks", _DISTURBANCE_KEYS["random_kicks"], RandomKicks
    )
    kicks: list[Kick] = []
    entries = table.get("kicks", [])
    if not isinstance(entries, list):
        raise reader.error(f"{where}.kicks", f"must be an array of tables, got {_kind(entries)}")
    for index, entry in enumerate(entries):
        at = f"{where}.kicks[{index}]"
        if not isinstance(entry, dict):
            raise reader.error(at, f"must be a table, got {_kind(entry)}")
        reader.keys(at, entry, *_DISTURBANCE_KEYS["kicks"])
        args = {k: reader.number(entry, k, at) for k in entry}
        kicks.append(reader.build(partial(Kick, **args), at))
    return reader.build(partial(Disturbances, slip, kicks, random_kicks, drift), where)


def subtable(
    reader: Reader,
    parent: Mapping[str, Any],
    where: str,
    name: str,
    required: set[str],
    optional: set[str],
) -> dict[str, Any] | None:
    """The table ``where.name`` checked key by key, or None when it is absent."""
    if name not in parent:
        return None
    table = parent[name]
    if not isinstance(table, dict):
        raise reader.error(_join(where, name), f"must be a table, got {_kind(table)}")
    reader.keys(_join(where, name), table, required, optional)
    return table


class Reader:
    """Type and key checks with errors that carry the file name and key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, key_path: str, problem: str) -> ScenarioError:
        """The error ``"<file>: <key path>: <problem>"``, to raise."""
        return ScenarioError(f"{self.source}: {key_path}: {problem}")

    def keys(
        self,
        where: str,
        table: Mapping[str, Any],
        required: AbstractSet[str],
        optional: AbstractSet[str],
    ) -> None:
        """Refuse a key of ``table`` (at ``where``) that is not allowed, with the closest known
        one, and a required key that is missing."""
        allowed = required | optional
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, sorted(allowed), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                known = ", ".join(sorted(allowed))
                raise self.error(_join(where, key), f"unknown key{hint}; known keys: {known}")
        for key in sorted(required):
            if key not in table:
                raise self.error(_join(where, key), "missing (required)")

    def table(
        self, data: Mapping[str, Any], name: str, required: set[str], optional: set[str]
    ) -> dict[str, Any]:
        """The top-level table ``name`` checked key by key (``{}`` when it is absent and has no
        required key)."""
        if name not in data:
            if required:
                raise self.error(name, "missing table (required)")
            return {}
        table = data[name]
        if not isinstance(table, dict):
            raise self.error(name, f"must be a table, got {_kind(table)}")
        self.keys(name, table, required, optional)
        return table

    def get(self, table: Mapping[str, Any], key: str, kind: type[T], where: str) -> T:
        """``table[key]`` if it is of ``kind`` (a boolean is not an integer), else the error."""
        value = table[key]
        if (kind is int and isinstance(value, bool)) or not isinstance(value, kind):
            raise self.error(_join(where, key), f"must be {_KIND_NAMES[kind]}, got {_kind(value)}")
        return value

    def number(self, table: Mapping[str, Any], key: str, where: str) -> float:
        """``table[key]`` as a float, if it is a number within double range."""
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(_join(where, key), f"must be a number, got {_kind(value)}")
        try:
            return float(value)
        except OverflowError:  # an integer beyond double range (TOML integers are unbounded)
            raise self.error(
                _join(where, key),
                f"must be a number within double range (about 1.8e308), got {len(str(value))} "
                "digits",
            ) from None

    def pair(self, value: Any, key_path: str) -> tuple[float, float]:
        """``value`` as a pair ``(x, y)`` of floats, if it is a list of two numbers."""
        if (
            not isinstance(value, list)
            or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)
        ):
            raise self.error(key_path, f"must be a pair [x, y] of numbers, got {value!r}")
        return float(value[0]), float(value[1])

    def build(self, make: Callable[[], T], where: str) -> T:
        """Construct a core object, renaming its parameter errors to the file's key paths."""
        try:
            return make()
        except ParameterError as error:
            name = CORE_NAMES.get(error.parameter, error.parameter)
            if where and not name.startswith(where.split("[")[0]):
                name = _join(where, name.split(".")[-1])
            raise self.error(name, error.requirement) from None

    def obstacles(self, entries: Any) -> list[Region]:
        """The ``[[obstacles]]`` array as regions, each by its ``shape``'s class and keys."""
        if not isinstance(entries, list):
            raise self.error("obstacles", f"must be an array of tables, got {_kind(entries)}")
        regions: list[Region] = []
        for index, entry in enumerate(entries):
            where = f"obstacles[{index}]"
            if not isinstance(entry, dict):
                raise self.error(where, f"must be a table, got {_kind(entry)}")
            if "shape" not in entry:
                raise self.error(f"{where}.shape", f"missing (one of {', '.join(SHAPES)})")
            shape = self.get(entry, "shape", str, where)
            if shape not in SHAPES:
                close = difflib.get_close_matches(shape, list(SHAPES), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise self.error(
                    f"{where}.shape", f"unknown shape {shape!r}{hint}; known: {', '.join(SHAPES)}"
                )
            cls = SHAPES[shape]
            required, optional = _parameter_keys(cls)
            self.keys(where, entry, required | {"shape"}, optional)
            regions.append(self.build(partial(self._region, entry, cls, where), where))
        return regions

    def _region(self, entry: dict[str, Any], cls: type[Region], where: str) -> Region:
        """``cls(**parameters)``, each read from ``entry`` as its ``PARAMETERS`` kind says."""
        values: dict[str, Any] = {}
        for name, kind in cls.PARAMETERS.items():
            if name not in entry:
                continue
            if kind == "number":
                values[name] = self.number(entry, name, where)
            elif kind == "point":
                values[name] = self.pair(entry[name], f"{where}.{name}")
            else:
                points = entry[name]
                if not isinstance(points, list):
                    raise self.error(f"{where}.{name}", "must be a list of [x, y] pairs")
                values[name] = [self.pair(v, f"{where}.{name}[{k}]") for k, v in enumerate(points)]
        return cls(**values)


@functools.cache
def _parameter_keys(cls: type[Region]) -> tuple[frozenset[str], frozenset[str]]:
    """The required and the optional keys of a shape: optional where the constructor has a
    default (once per class: a file may hold thousands of regions)."""
    signature = inspect.signature(cls)
    optional = {
        name
        for name in cls.PARAMETERS
        if name in signature.parameters
        and signature.parameters[name].default is not inspect.Parameter.empty
    }
    return frozenset(cls.PARAMETERS) - optional, frozenset(optional)


_KIND_NAMES: dict[type, str] = {int: "an integer", str: "a string", float: "a number"}


def _kind(value: Any) -> str:
    names = {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "an array",
        dict: "a table",
    }
    return names.get(type(value), type(value).__name__)


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key
