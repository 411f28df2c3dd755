"""Moved to :mod:`besselnav.loop.collision` (the loop's continuous collision check)."""

from ..loop.collision import LowestClearance, lowest_on_arcs

__all__ = ["LowestClearance", "lowest_on_arcs"]
