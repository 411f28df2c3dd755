"""Moved: the lowest clearance between samples is :mod:`besselnav.loop.collision` (the old name
warns)."""

from .._moved import moved

__getattr__ = moved(__name__, "besselnav.loop.collision")
