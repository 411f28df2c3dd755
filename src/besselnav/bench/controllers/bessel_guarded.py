"""Moved: ``bessel-guarded`` is :class:`besselnav.controllers.sensed.SensedBessel` (the old
names warn)."""

from typing import Any

from ..._moved import moved

_sensed = moved(__name__, "besselnav.controllers.sensed")
_named = moved(__name__, "besselnav.bench.controllers", ["BesselGuarded"])


def __getattr__(name: str) -> Any:
    return _named(name) if name == "BesselGuarded" else _sensed(name)
