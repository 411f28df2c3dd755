"""Scenario files: TOML read with the standard library, checked key by key, never evaluated.

The format is documented in ``docs/scenarios.md``.  Every problem is reported as a
:class:`ScenarioError` whose message names the file and the key path, e.g.
``paper.toml: obstacles[1].radius: must be > 0``; unknown keys get a "did you mean ...?".
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Mapping
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # tomllib is new in 3.11; tomli is the package it was taken from, with the same API
    import tomli as tomllib

from .._moved import moved
from ..core.controller import BesselController
from ..core.feedback import Feedback
from ..core.frames import Goal, Pose
from ..engines import ENGINES, check
from ..loop.limits import BodyLimits
from ..physics.robots import PlantSettings
from ..scenario import Scenario, SimulationSettings
from .scenario_tables import (
    CORE_NAMES,
    LIMIT_KEYS,
    PLANT_KEYS,
    Reader,
    ScenarioError,
    disturbances_table,
    hardware,
    subtable,
)

#: The scenario file format's ``version`` this reader takes.
FORMAT_VERSION = 1

_TABLES: dict[str, tuple[set[str], set[str]]] = {
    # table: (required keys, optional keys)
    "robot": ({"x", "y", "theta"}, {"drive", "limits", "plant"}),
    "goal": (set(), {"x", "y", "theta", "tolerance"}),
    "controller": (
        set(),
        {"a", "beta", "terms", "basis", "feedback", "refit_tolerance", "avoidance", "timing"},
    ),
    "simulation": (set(), {setting.name for setting in dataclasses.fields(SimulationSettings)}),
    "sensors": (set(), {"distance", "heading", "position", "lidar", "odometry"}),
    "disturbances": (set(), {"drift", "slip", "kicks", "random_kicks"}),
}
_TOP_LEVEL = (
    {"version", "robot"},
    {"name", "goal", "controller", "obstacles", "simulation", "sensors", "disturbances"},
)


def file_key(parameter: str) -> str | None:
    """The scenario file's key path of a library parameter's name (``avoidance`` is
    ``controller.avoidance``, ``sensors.heading`` is itself); None for a name that is not a
    scenario's (a study's ``rates``)."""
    if parameter in CORE_NAMES:
        return CORE_NAMES[parameter]
    if parameter.split(".")[0].split("[")[0] in _TOP_LEVEL[0] | _TOP_LEVEL[1]:
        return parameter
    return None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or Path
        A TOML file of the schema in ``docs/scenarios.md``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the file and the key path of the first problem found.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise ScenarioError(
            f"{path}: not a text file in UTF-8 (byte {error.start}: {error.reason})"
        ) from None
    return loads_scenario(text, source=str(path), default_name=path.stem)


def loads_scenario(text: str, source: str, default_name: str) -> Scenario:
    """Read and validate a scenario file's text (see :func:`load_scenario`); ``source`` begins
    every message (``besselnav explore`` gives the name of the file a browser uploaded)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{source}: not valid TOML: {error}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: not valid TOML: arrays or tables nested too deep") from None
    return parse_scenario(data, source=source, default_name=default_name)


def parse_scenario(data: Mapping[str, Any], source: str, default_name: str) -> Scenario:
    """Build a :class:`Scenario` from the tables of a scenario file (see :func:`load_scenario`)."""
    reader = Reader(source)
    reader.keys("", data, *_TOP_LEVEL)
    version = reader.get(data, "version", int, "")
    if version != FORMAT_VERSION:
        raise reader.error("version", f"must be {FORMAT_VERSION}, got {version!r}")
    tables = {
        name: reader.table(data, name, required, optional)
        for name, (required, optional) in _TABLES.items()
    }
    robot, goal, controller, simulation = (
        tables["robot"],
        tables["goal"],
        tables["controller"],
        tables["simulation"],
    )
    number = reader.number
    start = reader.build(
        lambda: Pose(*(number(robot, k, "robot") for k in ("x", "y", "theta"))), "robot"
    )
    goal_pose = reader.build(lambda: Goal(**{k: number(goal, k, "goal") for k in goal}), "goal")
    controller_args: dict[str, Any] = {
        k: number(controller, k, "controller") for k in ("a", "beta") if k in controller
    }
    if "terms" in controller:
        controller_args["terms"] = reader.get(controller, "terms", int, "controller")
    if "basis" in controller:
        controller_args["basis"] = reader.get(controller, "basis", str, "controller")
    bessel = reader.build(lambda: BesselController(**controller_args), "controller")
    feedback_args: dict[str, Any] = {}
    if "feedback" in controller:
        feedback_args["mode"] = reader.get(controller, "feedback", str, "controller")
    if "refit_tolerance" in controller:
        feedback_args["tolerance"] = number(controller, "refit_tolerance", "controller")
    feedback = reader.build(lambda: Feedback(**feedback_args), "controller")
    avoidance = (
        reader.get(controller, "avoidance", str, "controller")
        if "avoidance" in controller
        else "paper"
    )
    timing = (
        reader.get(controller, "timing", str, "controller")
        if "timing" in controller
        else "exponential"
    )
    settings_args: dict[str, Any] = {}
    for key in simulation:
        kind: type = {"engine": str, "max_switches": int, "samples": int, "seed": int}.get(
            key, float
        )
        settings_args[key] = (
            number(simulation, key, "simulation")
            if kind is float
            else reader.get(simulation, key, kind, "simulation")
        )
    settings = reader.build(lambda: SimulationSettings(**settings_args), "simulation")
    if settings.engine not in ENGINES:
        known = ", ".join(repr(e) for e in ENGINES)
        raise reader.error("simulation.engine", f"must be one of {known}, got {settings.engine!r}")
    regions = tuple(reader.obstacles(data.get("obstacles", [])))
    name = reader.get(data, "name", str, "") if "name" in data else default_name
    drive, sensors = hardware(reader, robot, tables["sensors"])
    limits = BodyLimits()
    table = subtable(reader, robot, "robot", "limits", *LIMIT_KEYS)
    if table is not None:
        limit_args = {k: reader.number(table, k, "robot.limits") for k in table}
        limits = reader.build(partial(BodyLimits, **limit_args), "robot.limits")
    plant = PlantSettings()
    table = subtable(reader, robot, "robot", "plant", *PLANT_KEYS)
    if table is not None:
        plant_args: dict[str, Any] = {
            k: reader.get(table, k, str, "robot.plant")
            if k in ("name", "robot", "position")
            else reader.number(table, k, "robot.plant")
            for k in table
        }
        plant = reader.build(partial(PlantSettings, **plant_args), "robot.plant")
    disturbances = disturbances_table(reader, tables["disturbances"])
    scenario = reader.build(
        lambda: Scenario(
            start,
            bessel,
            regions,
            goal_pose,
            settings,
            name,
            drive,
            sensors,
            disturbances,
            feedback,
            avoidance,
            limits,
            plant,
            timing,
        ),
        "",
    )
    # What its engine and its avoidance mode need of it (besselnav.engines.check).
    return reader.build(lambda: check(scenario), "")


__all__ = [
    "FORMAT_VERSION",
    "ScenarioError",
    "file_key",
    "load_scenario",
    "loads_scenario",
    "parse_scenario",
]


if not TYPE_CHECKING:  # moved with the table readers
    __getattr__ = moved(__name__, {"T": "besselnav.io.scenario_tables"})
