"""Moved: the paper's boundary rule is :mod:`besselnav.avoidance.boundary`, ``rule_for`` is
:func:`besselnav.engines.modes.rule_for` (the old names warn)."""

from typing import Any

from .._moved import moved

_from_avoidance = moved(__name__, "besselnav.avoidance.boundary")
_from_modes = moved(__name__, "besselnav.engines.modes", ["rule_for"])


def __getattr__(name: str) -> Any:
    return _from_modes(name) if name == "rule_for" else _from_avoidance(name)
