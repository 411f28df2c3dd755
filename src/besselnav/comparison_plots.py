"""The figure of a controller comparison (:mod:`besselnav.comparison`).

Imports matplotlib, so the numerical core never imports this module.  The figure is built on
:class:`matplotlib.figure.Figure` directly, without pyplot's global state.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .comparison import ComparisonResult

#: Colour of each controller, by key.
CONTROLLER_COLOURS = {"bessel": "#1f77b4", "small-angle": "#d62728", "polynomial": "#2ca02c"}
#: Line width and opacity by key: the Bessel and polynomial curves nearly coincide, so the Bessel
#: one is drawn wide and pale underneath.
_WIDTHS = {"bessel": (3.5, 0.45), "small-angle": (1.2, 1.0), "polynomial": (1.2, 1.0)}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_LINESTYLES = ("-", "--", ":", "-.")
#: Final distances below this are drawn at it: a log axis cannot show 0 m.
DISTANCE_FLOOR = 1e-16


def _mark_sqrt2(ax: Axes, label: bool) -> None:
    # Corollary 2 asks for theta << sqrt(2); the line shows where that ceases to hold.
    ax.axvline(
        math.sqrt(2.0),
        color="black",
        lw=1.0,
        ls="--",
        alpha=0.7,
        label="theta = sqrt(2) (Corollary 2: theta << sqrt(2))" if label else None,
    )


def plot_final_distance(result: ComparisonResult, case: str, ax: Axes) -> None:
    """Final distance to the goal (log scale) against start heading, for one case.

    One colour per controller, one line style and marker per start distance; failed runs are left
    out; distances below :data:`DISTANCE_FLOOR` are drawn at it.
    """
    c_index = result.cases.index(case)
    for run in result.controllers:
        colour = CONTROLLER_COLOURS.get(run.key, None)
        for d_index, distance in enumerate(result.distances):
            values = result.final_distance[run.key][c_index, d_index]
            ax.plot(
                result.headings,
                np.maximum(values, DISTANCE_FLOOR),
                color=colour,
                ls=_LINESTYLES[d_index % len(_LINESTYLES)],
                marker=_MARKERS[d_index % len(_MARKERS)],
                ms=6 if run.key == "bessel" else 4,
                lw=_WIDTHS.get(run.key, (1.2, 1.0))[0],
                alpha=_WIDTHS.get(run.key, (1.2, 1.0))[1],
                label=f"{run.key}, start {distance:g} m",
            )
    tolerance = result.settings.get("goal_tolerance")
    if tolerance is not None:
        ax.axhline(float(tolerance), color="grey", lw=0.8, ls=":", label="goal tolerance")
    _mark_sqrt2(ax, label=True)
    ax.set_yscale("log")
    ax.set_xlabel("start heading theta0 [rad]")
    ax.set_ylabel("final distance to goal [m]")
    title = "free space" if case == "free" else "region in the way"
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)


def plot_switches(result: ComparisonResult, case: str, ax: Axes) -> None:
    """Number of switches against start heading, for one case (same styles as the distances)."""
    c_index = result.cases.index(case)
    for run in result.controllers:
        colour = CONTROLLER_COLOURS.get(run.key, None)
        for d_index, distance in enumerate(result.distances):
            counts = result.switches[run.key][c_index, d_index].astype(float)
            counts[counts < 0] = np.nan  # failed runs
            ax.plot(
                result.headings,
                counts,
                color=colour,
                ls=_LINESTYLES[d_index % len(_LINESTYLES)],
                marker=_MARKERS[d_index % len(_MARKERS)],
                ms=6 if run.key == "bessel" else 4,
                lw=_WIDTHS.get(run.key, (1.2, 1.0))[0],
                alpha=_WIDTHS.get(run.key, (1.2, 1.0))[1],
                label=f"{run.key}, start {distance:g} m",
            )
    _mark_sqrt2(ax, label=False)
    ax.set_xlabel("start heading theta0 [rad]")
    ax.set_ylabel(f"switches ({'region' if case == 'region' else case})")
    ax.grid(True, alpha=0.3)


def comparison_figure(result: ComparisonResult) -> Figure:
    """Final distance against start heading, free and with a region, and the switch counts.

    Top: one panel per case (shared log distance axis), ``theta = sqrt(2)`` marked.  Bottom: the
    number of switches with the region in the way (free runs never switch).
    """
    fig = Figure(figsize=(13, 8), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(2.2, 1.0))
    free = fig.add_subplot(grid[0, 0])
    region = fig.add_subplot(grid[0, 1], sharex=free, sharey=free)
    plot_final_distance(result, "free", free)
    plot_final_distance(result, "region", region)
    switches = fig.add_subplot(grid[1, :], sharex=free)
    plot_switches(result, "region", switches)
    handles, labels = free.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=8)
    fig.suptitle(
        "Bessel (analytic), small-angle (ode) and polynomial (analytic) controllers: "
        f"a = {result.settings.get('a')}, beta = {result.settings.get('beta')}, "
        f"N = {result.settings.get('terms')}, region radius {result.region_radius:g} m"
    )
    return fig
