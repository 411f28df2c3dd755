"""Moved: the map built from distance readings is :mod:`besselnav.avoidance.sensed_map` (the
old name warns)."""

from .._moved import moved

__getattr__ = moved(__name__, "besselnav.avoidance.sensed_map")
