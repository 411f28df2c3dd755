"""The controllers of the benchmark, one module each, behind one protocol (:mod:`.base`).

:data:`CONTROLLERS` maps each name to its class; :func:`make_controller` builds one by name with
its documented default gains.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable

from ... import _validation as check
from ...controllers.lidar import LidarBessel
from ...controllers.planned import PlannedBessel
from ...controllers.sensed import SensedBessel
from .base import Controller, Pose3
from .bessel import BesselNav
from .dwa import DynamicWindow, WindowSettings
from .dwa_planned import DwaPlanned, PathCritics
from .mppi import Mppi, MppiPlanned, MppiSettings
from .polar import Polar, PolarGains, polar_law
from .polar_cbf import BarrierGains, PolarCBF
from .rpp import RegulatedPurePursuit, RppSettings
from .variants import GuardedExponential, PlannedExponential

#: ``bessel-planned``: the library's :class:`besselnav.controllers.planned.PlannedBessel` under
#: the benchmark's name for it.
BesselPlanned = PlannedBessel
#: ``bessel-guarded``: :class:`besselnav.controllers.sensed.SensedBessel`.
BesselGuarded = SensedBessel

#: Name -> factory (each with its default gains).
CONTROLLERS: dict[str, Callable[[], Controller]] = {
    "bessel": BesselNav,
    "bessel-guarded": BesselGuarded,
    "bessel-planned": BesselPlanned,
    "bessel-lidar": LidarBessel,
    "polar": Polar,
    "polar-cbf": PolarCBF,
    "dwa": DynamicWindow,
    "mppi": Mppi,
    "mppi-planned": MppiPlanned,
    "rpp": RegulatedPurePursuit,
    "dwa-planned": DwaPlanned,
    "bessel-planned-exponential": PlannedExponential,
    "bessel-guarded-exponential": GuardedExponential,
}


def make_controller(name: str) -> Controller:
    """A fresh controller called ``name`` (one of :data:`CONTROLLERS`), with its default gains."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(CONTROLLERS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        known = ", ".join(CONTROLLERS)
        raise check.ParameterError(
            "controller", f"unknown controller {name!r}{hint}; known: {known}"
        ) from None
    return factory()


__all__ = [
    "CONTROLLERS",
    "BarrierGains",
    "BesselGuarded",
    "BesselNav",
    "BesselPlanned",
    "Controller",
    "DwaPlanned",
    "DynamicWindow",
    "GuardedExponential",
    "LidarBessel",
    "Mppi",
    "MppiPlanned",
    "MppiSettings",
    "PathCritics",
    "PlannedExponential",
    "Polar",
    "PolarCBF",
    "PolarGains",
    "Pose3",
    "RegulatedPurePursuit",
    "RppSettings",
    "WindowSettings",
    "make_controller",
    "polar_law",
]
