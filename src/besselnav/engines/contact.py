"""Moved: the contact rule is :mod:`besselnav.avoidance.contact` (the old name warns)."""

from .._moved import moved

__getattr__ = moved(__name__, "besselnav.avoidance.contact")
