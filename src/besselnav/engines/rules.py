"""Moved: the rules every engine follows is :mod:`besselnav.core.rules` (the old name warns)."""

from .._moved import moved

__getattr__ = moved(__name__, "besselnav.core.rules")
