"""The figure of a controller comparison (:mod:`besselnav.studies.comparison`).

Imports matplotlib, so the numerical core never imports this module.  The figure is built on
:class:`matplotlib.figure.Figure` directly, without pyplot's global state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..studies.comparison import DISTANCE_FLOOR, ComparisonResult
from .style import LEGEND_FONT, TITLE_FONT, Z_MARKER, figure_options

#: Colour of each controller, by key.
CONTROLLER_COLOURS = {"bessel": "#1f77b4", "small-angle": "#d62728", "polynomial": "#2ca02c"}
#: Each controller's line: style, width, opacity, marker size and whether its markers are
#: filled.  The Bessel and polynomial curves nearly coincide, so they differ in every way a
#: reader can see where they overlap: the Bessel one a wide pale solid line with large open
#: markers, the polynomial one a thin dashed line with small filled markers inside them.
_LINES: dict[str, tuple[str, float, float, float, bool]] = {
    "bessel": ("-", 3.2, 0.5, 8.0, False),
    "small-angle": ("-.", 1.2, 1.0, 4.5, True),
    "polynomial": ("--", 1.2, 1.0, 3.5, True),
}
#: One marker per start distance, the same for every controller.
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: Status whose runs are ringed: they ended at the last switch double precision could resolve.
MARKED_STATUS = "precision_lost"
_RING: dict[str, Any] = {
    "marker": "o",
    "ms": 13,
    "mfc": "none",
    "mec": "black",
    "mew": 1.3,
    "ls": "none",
}
_BELOW: dict[str, Any] = {"marker": "v", "ms": 8, "mec": "black", "mew": 0.6, "ls": "none"}


def _mark_sqrt2(ax: Axes, label: bool) -> None:
    # Corollary 2 asks for theta << sqrt(2); the line shows where that ceases to hold.
    ax.axvline(
        math.sqrt(2.0),
        color="black",
        lw=1.0,
        ls=(0, (6, 3)),
        alpha=0.7,
        label="θ = √2 (Corollary 2: θ << √2)" if label else None,
    )


def _style(key: str, d_index: int) -> dict[str, Any]:
    """The line of controller ``key`` from start distance number ``d_index``: the controller
    by colour, line style and marker fill (:data:`_LINES`), the distance by marker shape."""
    style, width, alpha, size, filled = _LINES.get(key, ("-", 1.2, 1.0, 4.5, True))
    colour = CONTROLLER_COLOURS.get(key, "black")
    return {
        "color": colour,
        "ls": style,
        "marker": _MARKERS[d_index % len(_MARKERS)],
        "ms": size,
        "mfc": colour if filled else "none",
        "mec": colour,
        "mew": 1.4 if not filled else 1.0,
        "lw": width,
        "alpha": alpha,
    }


def plot_final_distance(result: ComparisonResult, case: str, ax: Axes) -> None:
    """Final distance to the goal (log scale) against start heading, for one case.

    One colour per controller, one line style and marker per start distance; failed runs are left
    out.  Distances below :data:`DISTANCE_FLOOR` are drawn on it as downward triangles (the floor
    itself is drawn), and runs that ended ``precision_lost`` are ringed.
    """
    c_index = result.cases.index(case)
    for run in result.controllers:
        for d_index, distance in enumerate(result.distances):
            values = result.final_distance[run.key][c_index, d_index]
            style = _style(run.key, d_index)
            ax.plot(
                result.headings,
                np.maximum(values, DISTANCE_FLOOR),
                label=f"{run.key}, start {distance:g} m",
                **style,
            )
            below = values < DISTANCE_FLOOR
            if below.any():
                ax.plot(
                    result.headings[below],
                    np.full(int(below.sum()), DISTANCE_FLOOR),
                    color=style["color"],
                    zorder=Z_MARKER,
                    **_BELOW,
                )
            lost = result.status[run.key][c_index, d_index] == MARKED_STATUS
            if lost.any():
                ax.plot(
                    result.headings[lost],
                    np.maximum(values[lost], DISTANCE_FLOOR),
                    zorder=Z_MARKER,
                    **_RING,
                )
    tolerance = result.settings.get("goal_tolerance")
    if tolerance is not None:
        ax.axhline(float(tolerance), color="grey", lw=0.8, ls=":", label="goal tolerance")
    ax.axhline(DISTANCE_FLOOR, color="grey", lw=0.8, ls="-.", alpha=0.8)
    _mark_sqrt2(ax, label=True)
    ax.set_yscale("log")
    ax.set_xlabel("start heading θ0 [rad]")
    ax.set_ylabel("final distance to goal [m]")
    title = "free space" if case == "free" else "region in the way"
    ax.set_title(title, fontsize=TITLE_FONT)
    ax.grid(True, which="both", alpha=0.3)


def plot_switches(result: ComparisonResult, case: str, ax: Axes) -> None:
    """Number of switches against start heading, for one case (same styles as the distances;
    ``precision_lost`` runs ringed)."""
    c_index = result.cases.index(case)
    for run in result.controllers:
        for d_index, distance in enumerate(result.distances):
            counts = result.switches[run.key][c_index, d_index].astype(float)
            counts[counts < 0] = np.nan  # failed runs
            ax.plot(
                result.headings,
                counts,
                label=f"{run.key}, start {distance:g} m",
                **_style(run.key, d_index),
            )
            lost = result.status[run.key][c_index, d_index] == MARKED_STATUS
            if lost.any():
                ax.plot(result.headings[lost], counts[lost], zorder=Z_MARKER, **_RING)
    _mark_sqrt2(ax, label=False)
    # Switches are counts: ticks on the integers only.
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("start heading θ0 [rad]")
    ax.set_ylabel(f"switches ({'region' if case == 'region' else case})")
    ax.grid(True, alpha=0.3)


def comparison_figure(result: ComparisonResult) -> Figure:
    """Final distance against start heading, free and with a region, and the switch counts.

    Top: one panel per case (shared log distance axis), ``theta = sqrt(2)`` marked.  Bottom: the
    number of switches with the region in the way (free runs never switch).  The legend, right,
    names every line and the marks: rings for ``precision_lost``, triangles for values below the
    floor.
    """
    fig = Figure(figsize=(14, 8), **figure_options())
    width, height = fig.get_size_inches()

    def place(left: float, bottom: float, w: float, h: float) -> Axes:
        return fig.add_axes((left / width, bottom / height, w / width, h / height))

    free = place(0.9, 3.15, 4.4, 4.25)
    region = place(5.75, 3.15, 4.4, 4.25)
    free.sharex(region)
    region.sharey(free)
    plot_final_distance(result, "free", free)
    plot_final_distance(result, "region", region)
    switches = place(0.9, 0.55, 9.25, 1.95)
    switches.sharex(free)
    plot_switches(result, "region", switches)
    handles, labels = free.get_legend_handles_labels()
    handles.append(Line2D([], [], **_RING))
    labels.append(f"{MARKED_STATUS}: ended at the last switch it could resolve")
    handles.append(Line2D([], [], color="grey", **_BELOW))
    labels.append(f"below {DISTANCE_FLOOR:g} m, drawn on the floor (-.)")
    fig.legend(
        handles,
        labels,
        loc="center left",
        bbox_to_anchor=(10.35 / width, 0.5),
        fontsize=LEGEND_FONT,
    )
    fig.suptitle(
        "Bessel (analytic), small-angle (ode) and polynomial (analytic) controllers: "
        f"a = {result.settings.get('a')}, beta = {result.settings.get('beta')}, "
        f"N = {result.settings.get('terms')}, region radius {result.region_radius:g} m",
        y=1 - 0.15 / height,
    )
    return fig
