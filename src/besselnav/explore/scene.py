"""What ``besselnav explore``'s page sends and receives: a scene in, a run out, both JSON.

A scene is a scenario file's tables written as JSON (``docs/scenarios.md``): the page holds the
same ``robot``, ``goal``, ``controller``, ``obstacles`` and ``simulation`` tables a TOML file does,
and the server reads them with the scenario file's own reader
(:func:`besselnav.io.scenario_file.parse_scenario`), so a scene is refused exactly where a file
would be, with the same message (its source named ``request``).  Saving writes the scenario's
:meth:`~besselnav.scenario.Scenario.to_dict` as TOML, which the other commands read.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import tomli_w

from ..engines import simulate
from ..io.scenario_file import ScenarioError, loads_scenario, parse_scenario
from ..result import SimulationResult
from ..scenario import Scenario, goal_warnings

#: How a request's scene is named in its messages (``request: obstacles[0].radius: ...``).
SOURCE = "request"


class SceneError(ValueError):
    """A request the server refuses: its body is not a scene (HTTP 400), with the message."""


def read_json(body: bytes) -> dict[str, Any]:
    """The JSON object of a request's body, or a :class:`SceneError` saying what is wrong.

    JSON's grammar has no ``NaN`` or ``Infinity``; Python's reader would accept them, so they are
    refused here, like any other text that is not JSON.
    """
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as error:
        raise SceneError(
            f"{SOURCE}: not JSON in UTF-8 (byte {error.start}: {error.reason})"
        ) from None
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise SceneError(f"{SOURCE}: not valid JSON: {error}") from None
    except RecursionError:
        raise SceneError(f"{SOURCE}: not valid JSON: arrays or objects nested too deep") from None
    if not isinstance(data, dict):
        raise SceneError(
            f"{SOURCE}: must be a JSON object holding a scenario file's tables, got "
            f"{type(data).__name__}"
        )
    return data


def _refuse_constant(name: str) -> float:
    raise SceneError(f"{SOURCE}: not valid JSON: {name} is not a number JSON allows")


def parse_scene(data: dict[str, Any]) -> Scenario:
    """The scenario of a scene's tables, checked as a scenario file is (:class:`SceneError`)."""
    try:
        return parse_scenario(data, source=SOURCE, default_name="explore")
    except ScenarioError as error:
        raise SceneError(str(error)) from None
    except RecursionError:  # tables nested beyond what the reader walks
        raise SceneError(f"{SOURCE}: tables nested too deep") from None


def parse_file(text: str, filename: str) -> Scenario:
    """The scenario of a scenario file's text uploaded by the page (:class:`SceneError`)."""
    name = filename.rsplit("/", 1)[-1] or "uploaded.toml"
    stem = name[: -len(".toml")] if name.endswith(".toml") else name
    try:
        return loads_scenario(text, source=name, default_name=stem)
    except ScenarioError as error:
        raise SceneError(str(error)) from None


def scenario_toml(scenario: Scenario) -> str:
    """The scenario as a scenario file: TOML that :func:`besselnav.load_scenario` reads back.

    Floats are written as Python's shortest round-tripping decimal, so the file holds the same
    doubles as the scene.
    """
    return tomli_w.dumps(scenario.to_dict())


def run(scenario: Scenario, progress: Any = None) -> SimulationResult:
    """The run the page shows: :func:`besselnav.simulate` on the scenario, nothing else."""
    return simulate(scenario, progress=progress)


def result_json(result: SimulationResult) -> dict[str, Any]:
    """What the page draws of a run: its summary, every sample, the switches, the plan.

    Infinite values (a clearance without regions) are ``null``: JSON has no infinity.

    Returns
    -------
    dict
        ``summary`` (:meth:`SimulationResult.to_dict`), ``samples`` (``t``, ``x``, ``y``,
        ``theta``, ``u1``, ``u2``, ``clearance``, each a list of shape (n,), SI units, and
        ``segment``, the piece of each sample), ``events`` (the switches, each with its time,
        position and heading), ``planned`` (the planned segments, or null) and ``warnings``
        (:func:`besselnav.scenario.goal_warnings`).
    """
    summary = result.to_dict()
    samples = {
        name: _finite_list(getattr(result, name))
        for name in ("t", "x", "y", "theta", "u1", "u2", "clearance")
    }
    samples["segment"] = [int(k) for k in result.segment]
    return {
        "summary": _finite_tree(summary),
        "samples": samples,
        "events": [event.to_dict() for event in result.events],
        "planned": _finite_tree(result.planned),
        "warnings": goal_warnings(result.scenario),
    }


def _finite_list(values: np.ndarray[Any, Any]) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values.tolist()]


def _finite_tree(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None, so that it is JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_tree(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_tree(v) for v in value]
    return value
