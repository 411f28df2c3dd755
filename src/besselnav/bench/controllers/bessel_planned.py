"""Moved: ``bessel-planned`` is :class:`besselnav.controllers.planned.PlannedBessel` (the old
names warn)."""

from typing import Any

from ..._moved import moved

_planned = moved(__name__, "besselnav.controllers.planned")
_named = moved(__name__, "besselnav.bench.controllers", ["BesselPlanned"])


def __getattr__(name: str) -> Any:
    return _named(name) if name == "BesselPlanned" else _planned(name)
