"""Colours, sizes and the few drawing settings every figure of the package shares.

Plain constants and one helper, no matplotlib at import time: the figure modules import this
one, never each other, so that :mod:`besselnav.plots.trajectory` and
:mod:`besselnav.plots.hardware` no longer import one another.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Avoidance regions: outline, and fill at :data:`REGION_ALPHA`.
REGION_COLOUR = "#d62728"
#: The robot's path and the first of the time series.
PATH_COLOUR = "#1f77b4"
#: The start pose.
START_COLOUR = "#2ca02c"
#: Where a run ended short of the goal.
END_COLOUR = "#9467bd"
#: Starts a sweep refused (inside a region), drawn over the region's patch.
REFUSED_COLOUR = "#7f7f7f"
#: The goal pose.
GOAL_COLOUR = "black"
#: Reference lines drawn over the data (a bound, what a disturbance alone would give).
LIMIT_COLOUR = "black"
#: A second colour beside the path's (the robot in the animation, a second series).
SECONDARY_COLOUR = "#ff7f0e"
#: matplotlib's default grid colour, for grid lines drawn as collections.
GRID_COLOUR = "#b0b0b0"

#: Opacity of a region's fill; its outline is opaque.
REGION_ALPHA = 0.22
#: Raster resolution of saved figures, dots per inch.  Text and lines stay crisp at 100 dpi on a
#: screen; every extra dot costs rasterising and PNG compression in each figure.
DPI = 100
#: Font size of legends, points.
LEGEND_FONT = 8
#: Font size of titles, points.
TITLE_FONT = 10

#: Drawing order: data under regions, regions under the refused starts, markers on top.
Z_IMAGE, Z_REGION, Z_REFUSED, Z_PATH, Z_MARKER = 1.0, 2.0, 2.5, 3.0, 5.0


def figure_options() -> dict[str, Any]:
    """Keyword arguments for :class:`matplotlib.figure.Figure` shared by every figure.

    No layout engine: constrained layout draws every figure once more to measure its text, which
    doubled the cost of a save; each figure places its axes itself, in figure fractions.
    """
    return {"dpi": DPI, "layout": None}


def mark_switches(ax: Any, times: Sequence[float]) -> None:
    """Dashed vertical lines at the switch instants on a time axis, one collection for all."""
    if times:
        ax.vlines(
            times,
            0.0,
            1.0,
            transform=ax.get_xaxis_transform(),
            colors=REGION_COLOUR,
            ls="--",
            lw=0.8,
        )
