"""Moved: ``bessel-planned`` is :class:`besselnav.controllers.planned.PlannedBessel` (the old
names warn)."""

from ..._moved import moved

__getattr__ = moved(
    __name__, {"BesselPlanned": "besselnav.bench.controllers"}, rest="besselnav.controllers.planned"
)
