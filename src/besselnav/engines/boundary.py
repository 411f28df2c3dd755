"""Moved: the paper's boundary rule is :mod:`besselnav.avoidance.boundary`, ``rule_for`` is
:func:`besselnav.engines.modes.rule_for` (the old names warn)."""

from .._moved import moved

__getattr__ = moved(
    __name__, {"rule_for": "besselnav.engines.modes"}, rest="besselnav.avoidance.boundary"
)
