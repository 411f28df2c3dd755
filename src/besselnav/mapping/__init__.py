"""Maps a robot builds from what it senses: the rolling costmap of its laser scans
(:mod:`.costmap`).

Below the avoidance parts and the controllers, which read them; above the numerical core.
"""

from .costmap import CostmapSettings, RollingCostmap

__all__ = ["CostmapSettings", "RollingCostmap"]
