"""Moved: the guarded rule is :mod:`besselnav.avoidance.guarded` (the old name warns)."""

from .._moved import moved

__getattr__ = moved(__name__, "besselnav.avoidance.guarded")
