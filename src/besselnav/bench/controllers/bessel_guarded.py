"""Moved: ``bessel-guarded`` is :class:`besselnav.controllers.sensed.SensedBessel`, its
free-space reading :mod:`besselnav.controllers.free_space` (the old names warn)."""

from ..._moved import moved

__getattr__ = moved(
    __name__,
    {
        "BesselGuarded": "besselnav.bench.controllers",
        "LOOKAHEAD": "besselnav.controllers.free_space",
    },
    rest="besselnav.controllers.sensed",
)
