"""The disturbance study's figure: final error against each disturbance's size, log-log.

One panel per kind of disturbance (:mod:`besselnav.studies.disturbance`), one line per variant
(feedback, heading filter): the median over the seeds, with the band from the smallest to the
largest final error.  Like the other figure modules this one imports matplotlib and is loaded
only when a figure is asked for.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..studies.disturbance import KINDS, DisturbanceStudy, StudyPoint
from .style import (
    END_COLOUR,
    GOAL_COLOUR,
    LEGEND_FONT,
    LIMIT_COLOUR,
    PATH_COLOUR,
    SECONDARY_COLOUR,
    START_COLOUR,
    TITLE_FONT,
    Z_MARKER,
    figure_options,
)

#: A colour per variant, in the study's order (open loop, re-fit, then the filtered pairs).
VARIANT_COLOURS = (PATH_COLOUR, SECONDARY_COLOUR, START_COLOUR, END_COLOUR, "#8c564b", "#e377c2")
#: The statuses a sampled run ends with normally: anything else is marked on the figure.
NORMAL_ENDS = ("converged", "stopped")
#: The mark of a point where some seed ended otherwise: a square around the median's dot, so
#: that it is not one more circle beside the filled ones of the medians.
ODD_MARK: dict[str, Any] = {"marker": "s", "ls": "none", "ms": 12, "mfc": "none", "mew": 1.5}


def disturbance_figure(study: DisturbanceStudy) -> Figure:
    """Final distance to the goal against the size of each disturbance, one panel per kind.

    Each variant's median over the seeds is a line with markers, its smallest-to-largest spread a
    band of the same colour, and its undisturbed median a dashed line.  For a kick and a drift
    the dash-dotted line is the displacement the open loop carries to the end (the kick itself;
    the drift speed times the undisturbed run's time).  A point where some seed ended otherwise
    than converged or stopped (zeno, max_switches, ...) is ringed.
    """
    kinds = study.kinds
    columns = 1 if len(kinds) == 1 else 2
    rows = math.ceil(len(kinds) / columns)
    # Room above the panels for the legend, unless the grid has a spare place for it.
    above = 0.7 if rows * columns > len(kinds) else 1.25
    width, height = 5.6 * columns + 0.4, 3.7 * rows + 0.25 + above
    fig = Figure(figsize=(width, height), **figure_options())
    axes = fig.subplots(rows, columns, squeeze=False)
    fig.subplots_adjust(
        left=0.85 / width,
        right=1 - 0.2 / width,
        bottom=0.55 / height,
        top=1 - above / height,
        wspace=0.28,
        hspace=0.38,
    )
    points = study.points()
    baselines = {point.variant: point for point in study.baselines()}
    end_time = study.kick_time * 2.0
    for ax, kind in zip(axes.flat, kinds, strict=False):
        sizes = np.array(study.sizes[kind])
        for number, variant in enumerate(study.variants):
            colour = VARIANT_COLOURS[number % len(VARIANT_COLOURS)]
            mine = [p for p in points if p.kind == kind and p.variant == variant]
            # Variants often coincide (no re-fit triggered): each is drawn wider than the next,
            # so that a later line never hides an earlier one.
            under = len(study.variants) - 1 - number
            _variant_line(ax, sizes, mine, colour, variant.label, under)
            base = baselines.get(variant)
            if base is not None and base.median > 0.0:
                ax.axhline(base.median, color=colour, ls="--", lw=0.9 + 1.0 * under, alpha=0.8)
        if kind in ("kick", "drift"):
            carried = sizes if kind == "kick" else sizes * end_time
            # On top: the open loop's line usually lies on it, which is the point.
            ax.plot(sizes, carried, "-.", color=LIMIT_COLOUR, lw=0.9, alpha=0.7, zorder=3.0)
        tolerance = study.scenario.goal.tolerance
        ax.axhline(tolerance, color=GOAL_COLOUR, ls=":", lw=0.9)
        info = KINDS[kind]
        unit = f" [{info.unit}]" if info.unit else ""
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"{info.size}{unit}")
        ax.set_ylabel("final distance to the goal [m]")
        ax.set_title(kind, fontsize=TITLE_FONT)
        ax.grid(True, which="both", alpha=0.3)
    spare = list(axes.flat)[len(kinds) :]
    for ax in spare:
        ax.axis("off")
    # The legend in the grid's spare place (three kinds on a 2 x 2 grid), else above the panels.
    _legend(fig, axes.flat[0], study, spare[0] if spare else None)
    seeds = len(study.seeds)
    fig.suptitle(
        f"{study.scenario.name}: final error against disturbance size "
        f"(sampled engine, {study.scenario.settings.rate:g} Hz, {seeds} seed"
        f"{'s' if seeds > 1 else ''} per point; band: min to max)",
        fontsize=TITLE_FONT,
        y=1 - 0.12 / height,
    )
    return fig


def _variant_line(
    ax: Axes, sizes: np.ndarray, points: list[StudyPoint], colour: str, label: str, under: int
) -> None:
    median = np.array([p.median for p in points])
    low = np.array([p.minimum for p in points])
    high = np.array([p.maximum for p in points])
    shown = np.isfinite(median) & (median > 0.0)
    ax.fill_between(sizes, np.where(low > 0.0, low, np.nan), high, color=colour, alpha=0.18, lw=0.0)
    ax.plot(
        sizes[shown],
        median[shown],
        "o-",
        color=colour,
        lw=1.3 + 1.6 * under,
        ms=4.5 + 2.5 * under,
        alpha=1.0 if not under else 0.75,
        label=label,
        zorder=2.0 + 0.1 / (1 + under),
    )
    odd = [k for k, p in enumerate(points) if set(p.statuses) - set(NORMAL_ENDS)]
    if odd:
        ax.plot(sizes[odd], median[odd], zorder=Z_MARKER, **{**ODD_MARK, "mec": colour})


def _legend(fig: Figure, ax: Axes, study: DisturbanceStudy, place: Axes | None) -> None:
    """One legend for every panel, in ``place`` (a spare place of the grid) or above the
    panels: the variants and what the other lines are."""
    shown, labels = ax.get_legend_handles_labels()
    handles: list[Artist] = list(shown)
    extras: list[Artist] = [
        ax.plot([], [], "--", color=LIMIT_COLOUR, lw=0.9)[0],
        ax.plot([], [], ":", color=GOAL_COLOUR, lw=0.9)[0],
        ax.plot([], [], "-.", color=LIMIT_COLOUR, lw=0.9, alpha=0.7)[0],
        ax.plot([], [], **{**ODD_MARK, "mec": LIMIT_COLOUR})[0],
    ]
    texts = [
        "undisturbed (median, variant's colour)",
        f"goal tolerance {study.scenario.goal.tolerance:g} m",
        "kick / drift x time carried to the end",
        "some seed ended neither converged nor stopped (study.md: statuses)",
    ]
    sensor = study.position_sensor
    rate = f" at {sensor.rate:g} Hz" if sensor.rate is not None else ""
    handles.append(ax.plot([], [], " ")[0])
    labels.append(
        f"re-fit: position noise {sensor.noise:g} m{rate}, tolerance {study.refit_tolerance:g} m"
    )
    if place is not None:
        place.legend(
            handles + extras, labels + texts, loc="center", fontsize=LEGEND_FONT + 1, frameon=False
        )
        return
    fig.legend(
        handles + extras,
        labels + texts,
        loc="upper center",
        ncol=3,
        fontsize=LEGEND_FONT,
        frameon=False,
        bbox_to_anchor=(0.5, 1 - 0.3 / fig.get_size_inches()[1]),
    )
