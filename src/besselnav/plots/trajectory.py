"""Figures of a run: the path with its regions, and the inputs and clearance over time.

The figure modules (:mod:`besselnav.plots`) are the only ones that import matplotlib; nothing in
the numerical core does.  The plane itself (window, regions, axes, markers) is
:mod:`.plane`'s.  Figures are built on
:class:`matplotlib.figure.Figure` directly, without pyplot's global state, so they work in any
backend and leak nothing between calls.

Figures are as cheap to draw as the runs are to compute: no layout engine (each figure places its
axes in figure fractions, sized to the path's shape so that no wide gap opens beside it), one
collection for all circles of a scenario however many, and few text labels (tick labels are the
costliest artists to render).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

from ..result import SimulationResult
from .hardware import plot_wheel_speeds
from .plane import (
    Window,
    direction_arrows,
    draw_regions,
    path_scale,
    plane_axes,
    plot_window,
    pose_arrow,
    region_bounds,
    region_handle,
    switch_handle,
)
from .style import (
    END_COLOUR,
    GOAL_COLOUR,
    GRID_COLOUR,
    LEGEND_FONT,
    PATH_COLOUR,
    REGION_COLOUR,
    START_COLOUR,
    TITLE_FONT,
    Z_MARKER,
    Z_PATH,
    figure_options,
    mark_switches,
)

#: An inset of the regions is drawn when the switched-at regions span less than this fraction
#: of the window: a far excursion would otherwise shrink them to a dot.
INSET_BELOW = 0.04
#: Inches under a plane axes for its x label and its legend.
LEGEND_SPACE = 1.25

__all__ = [
    "plot_path",
    "plot_timeseries",
    "run_figure",
    "time_axis",
    "timeseries_figure",
    "trajectory_figure",
]


def _inset_box(result: SimulationResult, window: Window) -> Window | None:
    """The box an inset should show, or None: the switched-at regions and their switches, when
    a far excursion makes them small in ``window`` (the goal inside a region runs out hundreds
    of metres)."""
    if not result.events:
        return None
    hit = sorted({e.obstacle for e in result.events})
    rx, ry = region_bounds([result.scenario.regions[k] for k in hit])
    if not rx:
        return None  # only walls were hit: unbounded, nothing to zoom on
    goal = result.scenario.goal
    xs = [*rx, goal.x, *(e.x for e in result.events)]
    ys = [*ry, goal.y, *(e.y for e in result.events)]
    span = max(max(xs) - min(xs), max(ys) - min(ys))
    if span >= INSET_BELOW * max(window[1] - window[0], window[3] - window[2]):
        return None
    mid_x, mid_y, half = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys)), 0.75 * span
    return (mid_x - half, mid_x + half, mid_y - half, mid_y + half)


#: Corners of an axes: how far right and up (0 or 1) each lies.
_CORNERS = {
    "lower left": (0, 0),
    "lower right": (1, 0),
    "upper left": (0, 1),
    "upper right": (1, 1),
}


def _corner(name: str, w: float, h: float) -> tuple[float, float]:
    """Lower-left point (axes fraction) of a ``w`` x ``h`` box in corner ``name``, 3 % in."""
    right, up = _CORNERS[name]
    return (0.97 - w if right else 0.03, 0.97 - h if up else 0.03)


def _visits(result: SimulationResult, window: Window, w: float, h: float) -> dict[str, int]:
    """Path samples in a ``w`` x ``h`` box (axes fractions) in each corner of the axes."""
    fx = (result.x - window[0]) / (window[1] - window[0])
    fy = (result.y - window[2]) / (window[3] - window[2])
    visits = {}
    for name in _CORNERS:
        cx, cy = _corner(name, w, h)
        inside = (fx > cx) & (fx < cx + w) & (fy > cy) & (fy < cy + h)
        visits[name] = int(np.count_nonzero(inside))
    return visits


def plot_path(result: SimulationResult, ax: Axes) -> None:
    """The path in the plane: regions, start and goal poses, direction of travel, switch points,
    where a run stopped short, equal axes; an inset of the regions when the path runs far out."""
    scenario = result.scenario
    window = plot_window(result)
    plane_axes(ax, window)
    # Regions are drawn over the limits as widened to the box, so that a wall's or a polygon's
    # margin reaches the edges of the axes.
    (x_min, x_max), (y_min, y_max) = ax.get_xlim(), ax.get_ylim()
    draw_regions(ax, scenario.regions, (x_min, x_max, y_min, y_max))
    handles: list[Any] = []
    if scenario.regions:
        handles.append(region_handle())
    handles += _draw_run(ax, result, path_scale(result), labelled=True)
    box = _inset_box(result, window)
    fig = ax.get_figure(root=True)
    size = fig.get_size_inches() if fig is not None else np.ones(2)
    place = ax.get_position()
    w_in, h_in = place.width * size[0], place.height * size[1]
    if box is not None:
        # A square inset, half the axes' shorter side, in the corner the path visits least.
        limits = (ax.get_xlim(), ax.get_ylim())
        shown = (limits[0][0], limits[0][1], limits[1][0], limits[1][1])
        side = 0.5 * min(w_in, h_in)
        w, h = side / w_in, side / h_in
        quiet = sorted(_visits(result, shown, w, h).items(), key=lambda item: item[1])
        corner = _corner(quiet[0][0], w, h)
        inset = ax.inset_axes((corner[0], corner[1], w, h))
        draw_regions(inset, scenario.regions, box)
        _draw_run(inset, result, box[1] - box[0], labelled=False)
        inset.set_xlim(box[0], box[1])
        inset.set_ylim(box[2], box[3])
        inset.set_aspect("equal", adjustable="box")
        # No tick labels: they would run into the main axes'; the title gives the scale.
        inset.set_xticks([])
        inset.set_yticks([])
        inset.set_title(f"near the goal, {box[1] - box[0]:.2g} m across", fontsize=7, pad=2)
        ax.add_patch(
            Rectangle(
                (box[0], box[2]),
                box[1] - box[0],
                box[3] - box[2],
                fill=False,
                edgecolor="grey",
                lw=0.8,
                zorder=Z_MARKER,
            )
        )
    # Under the axes, where it covers nothing (inside, it hid the start of narrow paths); the
    # figures leave LEGEND_SPACE inches for it there.
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.5 / h_in),
        ncol=3 if w_in > 5.5 else 2,
        fontsize=LEGEND_FONT,
        frameon=False,
        columnspacing=1.2,
    )


def _draw_run(ax: Axes, result: SimulationResult, scale: float, labelled: bool) -> list[Any]:
    """Path, direction arrows, start and goal poses, switches and a short end on ``ax``; returns
    the legend handles."""
    scenario = result.scenario
    (path,) = ax.plot(result.x, result.y, color=PATH_COLOUR, lw=1.5, label="path", zorder=Z_PATH)
    direction_arrows(ax, result.x, result.y)
    arrow = 0.07 * scale
    start, goal = scenario.start, scenario.goal
    pose_arrow(ax, start.x, start.y, start.theta, arrow, color=START_COLOUR)
    (start_mark,) = ax.plot(
        start.x, start.y, "o", color=START_COLOUR, label="start", zorder=Z_MARKER
    )
    pose_arrow(ax, goal.x, goal.y, goal.theta, arrow, color=GOAL_COLOUR)
    (goal_mark,) = ax.plot(
        goal.x, goal.y, "*", color=GOAL_COLOUR, ms=12, label="goal", zorder=Z_MARKER
    )
    handles: list[Any] = [path, start_mark, goal_mark]
    if result.events:
        (switches,) = ax.plot(
            [e.x for e in result.events],
            [e.y for e in result.events],
            "x",
            color=REGION_COLOUR,
            ms=9 if labelled else 6,
            mew=2,
            label=f"switch ({result.switches})",
            zorder=Z_MARKER,
        )
        handles.append(switches)
    if result.status != "converged":
        (end,) = ax.plot(
            result.final_x,
            result.final_y,
            "s",
            mfc="none",
            mec=END_COLOUR,
            mew=2,
            ms=9,
            label=f"end: {result.status}, {result.final_distance:.2g} m short",
            zorder=Z_MARKER,
        )
        handles.append(end)
    return handles


def early_action(result: SimulationResult, share: float = 0.9, within: float = 0.3) -> bool:
    """Whether the robot travels ``share`` of its path within the first ``within`` of the run.

    The usual case: the heading decays as ``theta0 e^(a t)``, so the approach, the switches and
    the turn to the goal fill the first fifth of a run or so (up to 30 % here, with switches) and
    the rest is the creep to ``theta_stop``.  Not so in a Zeno-like trap, whose bounces speed up
    towards the end.
    """
    step = np.hypot(np.diff(result.x), np.diff(result.y))
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    if travelled[-1] <= 0.0 or result.t[-1] <= 0.0:
        return False
    reached = result.t[int(np.searchsorted(travelled, share * travelled[-1]))]
    return bool(reached <= within * result.t[-1])


def time_axis(ax: Axes, t: np.ndarray[Any, Any], log: bool = True) -> str:
    """Make ``ax``'s x axis a time axis, logarithmic from the first sample after the start to the
    last when ``log`` (see :func:`early_action`); returns its label.

    On a log axis tick labels are plain numbers: mathtext's ``10^n`` labels cost more to render
    than the rest of the axes.
    """
    if not log:
        ax.set_xlim(float(t[0]), float(max(t[-1], t[0] + 1e-9)))
        return "t [s]"
    positive = t[t > 0]
    ax.set_xscale("log", nonpositive="mask")
    if len(positive):
        ax.set_xlim(float(positive.min()), float(max(positive.max(), 1.0001 * positive.min())))
    ax.xaxis.set_major_locator(LogLocator(base=10.0, numticks=12))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    # No minor ticks: each tick is four artists, and on four shared log axes the minor ones were
    # the costliest part of the figure; the decades, labelled, are enough to read the time.
    ax.xaxis.set_minor_locator(NullLocator())
    return "t [s], log scale"


def plot_timeseries(result: SimulationResult, axes: Sequence[Axes]) -> None:
    """``u1``, ``u2``, ``theta`` and clearance against time, switch instants marked; log time
    when the action is early (:func:`early_action`).

    Given three axes, ``u2`` is left out and named in the heading's label: for the ideal
    engines it is ``a theta`` exactly (see :func:`turn_rate_is_a_theta`).  The sample at
    ``t = 0`` has no place on a log axis; the start values are those of the first drawn sample to
    within ``a t`` of it.
    """
    a = result.scenario.controller.a
    series = [
        readable("u1", result.u1, "m/s"),
        readable("u2", result.u2, "rad/s"),
        (result.theta, "θ [rad]"),
        (result.clearance, "clearance [m]"),
    ]
    if len(axes) == 3:
        series = [series[0], (result.theta, f"θ [rad]\n(u2 = {a:g} θ)"), series[3]]
    switch_times = [event.t for event in result.events]
    log = early_action(result)
    for ax, (values, label) in zip(axes, series, strict=True):
        ax.plot(result.t, values, lw=1.2, color=PATH_COLOUR)
        mark_switches(ax, switch_times)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
        time_label = time_axis(ax, result.t, log)
    if switch_times:
        axes[0].legend(handles=[switch_handle(len(switch_times))], loc="best", fontsize=LEGEND_FONT)
    axes[-1].axhline(0.0, color="black", lw=0.8)
    axes[-1].set_xlabel(time_label)


#: Prefixes a speed is shown with, so that its axis needs no offset ("1e-3" under the title).
_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"))


def readable(
    name: str, values: np.ndarray[Any, Any], unit: str
) -> tuple[np.ndarray[Any, Any], str]:
    """``values`` (in ``unit``) and their axis label, in the unit with a prefix (m, µ) that puts
    their largest magnitude at 0.1 or more: the paper's forward speeds, a few mm/s, read
    ``u1 [mm/s]`` with plain tick labels."""
    finite = np.abs(values[np.isfinite(values)])
    peak = float(finite.max()) if finite.size else 0.0
    # The largest unit that shows the peak as 0.1 or more; no prefix for a zero series.
    fitting = [(s, p) for s, p in _PREFIXES if peak >= 0.1 * s] or [_PREFIXES[-1]]
    scale, prefix = fitting[0] if peak > 0.0 else _PREFIXES[0]
    return values / scale, f"{name} [{prefix}{unit}]"


def turn_rate_is_a_theta(result: SimulationResult) -> bool:
    """Whether the run's ``u2`` is ``a theta`` at every sample (eq. 3; not so for a robot whose
    heading is measured, or whose wheels saturate)."""
    a = result.scenario.controller.a
    return bool(np.allclose(result.u2, a * result.theta, rtol=1e-12, atol=0.0))


def _title(result: SimulationResult) -> str:
    return (
        f"{result.scenario.name}: basis {result.basis}, {result.engine} engine, "
        f"{result.status}, {result.switches} switches, "
        f"final distance {result.final_distance:.3g} m"
    )


def _plane_size(
    result: SimulationResult, max_width: float, max_height: float, min_side: float = 2.5
) -> tuple[float, float]:
    """Width and height (in) of a plane axes showing the run's window at equal scales: as large
    as fits in ``max_width`` x ``max_height``, neither side below ``min_side`` (a longer window
    then widens its limits in the other direction)."""
    window = plot_window(result)
    aspect = (window[1] - window[0]) / (window[3] - window[2])
    if aspect >= max_width / max_height:
        return max_width, max(max_width / aspect, min_side)
    return max(max_height * aspect, min_side), max_height


def pin_labels(axes: Sequence[Axes], left: float = 0.55, below: float = 0.3) -> None:
    """Put the axis labels ``left`` and ``below`` inches off each axes.

    Left where they are, matplotlib measures every tick label at each draw to place them (and
    ``align_ylabels`` measures the neighbours' too): a fifth of the figure's cost.  Tick labels
    here are short, so a fixed place suits them all and lines the labels up.
    """
    for ax in axes:
        fig = ax.get_figure(root=True)
        if fig is None:
            continue
        width, height = fig.get_size_inches()
        box = ax.get_position()
        ax.yaxis.set_label_coords(-left / (box.width * width), 0.5)
        ax.xaxis.set_label_coords(0.5, -below / (box.height * height))


def _place(fig: Figure, left: float, bottom: float, width: float, height: float) -> Axes:
    """An axes at a position given in inches from the figure's lower left corner."""
    w, h = fig.get_size_inches()
    return fig.add_axes((left / w, bottom / h, width / w, height / h))


def _stack(
    fig: Figure, left: float, bottom: float, width: float, height: float, panels: int
) -> list[Axes]:
    """``panels`` axes one above the other, to share a time axis (see :func:`thin_time_axes`)."""
    gap = 0.22  # room for a panel's offset text ("1e-3") under the panel above
    each = (height - gap * (panels - 1)) / panels
    return [
        _place(fig, left, bottom + (panels - 1 - k) * (each + gap), width, each)
        for k in range(panels)
    ]


def thin_time_axes(axes: Sequence[Axes]) -> None:
    """Time ticks on the lowest of stacked panels only; the panels above get its grid lines.

    The panels are not matplotlib-shared (sharing would share the tick locator too): a static
    figure needs only equal limits, which :func:`time_axis` gives each.  Tick objects were the
    costliest artists of the figure (four lines and two texts each); one line collection per
    panel draws the same vertical grid.
    """
    lowest = axes[-1]
    low, high = lowest.get_xlim()
    ticks = [
        float(v)
        for v in lowest.xaxis.get_major_locator().tick_values(low, high)
        if low <= v <= high
    ]
    for ax in axes[:-1]:
        ax.xaxis.set_major_locator(NullLocator())
        ax.xaxis.set_minor_locator(NullLocator())
        ax.vlines(
            ticks,
            0.0,
            1.0,
            transform=ax.get_xaxis_transform(),
            colors=[GRID_COLOUR],
            alpha=0.3,
            lw=0.8,
            zorder=0.5,
        )


def trajectory_figure(result: SimulationResult) -> Figure:
    """The path in the plane (``trajectory.png``): regions, start and goal poses, the path and its
    switches (:func:`plot_path`), sized to the path, with the run's status in the title.
    """
    width, height = _plane_size(result, 9.0, 7.0, min_side=4.0)
    total = height + LEGEND_SPACE + 0.5
    # Wide enough for the title; a narrow path is centred.
    across = max(width + 1.2, 7.5)
    fig = Figure(figsize=(across, total), **figure_options())
    plane = _place(fig, 0.9 + 0.5 * (across - width - 1.2), LEGEND_SPACE, width, height)
    plot_path(result, plane)
    pin_labels([plane], left=0.45)
    fig.suptitle(_title(result), fontsize=TITLE_FONT, y=1 - 0.12 / total)
    return fig


def timeseries_figure(result: SimulationResult) -> Figure:
    """``u1``, ``u2``, ``theta``, clearance and, with a drive, the wheel speeds against time."""
    panels = 4 if result.scenario.drive is None else 5
    height = 1.6 * panels
    fig = Figure(figsize=(9, height + 1.0), **figure_options())
    axes = _stack(fig, 1.0, 0.55, 7.8, height, panels)
    plot_timeseries(result, axes[:4])
    if panels == 5:
        plot_wheel_speeds(result, axes[4])
        axes[3].set_xlabel("")
        axes[4].set_xlabel(time_axis(axes[4], result.t, early_action(result)))
    thin_time_axes(axes)
    pin_labels(axes, left=0.75)
    fig.suptitle(_title(result), fontsize=TITLE_FONT, y=1 - 0.1 / (height + 1.0))
    return fig


def run_figure(result: SimulationResult, title: str, note: str | None = None) -> Figure:
    """A figure with the path on the left and the time series on the right.

    The figure's width follows the path's shape, so the time panels sit beside the path without
    an empty band between them.  ``u2`` gets no panel of its own when it is ``a theta``: a fifth
    axes would cost a fifth of the figure's drawing time and show the heading again.  ``note``,
    if given, is a line at the foot of the figure (the paper's figures say there that their
    region is besselnav's choice).
    """
    column = 5.9
    width, height = _plane_size(result, 7.5, column - LEGEND_SPACE + 0.55)
    series = 5.6
    foot = 0.0 if note is None else 0.3  # inches under everything for the note
    total = column + 1.0 + foot
    fig = Figure(figsize=(0.8 + width + 1.15 + series + 0.2, total), **figure_options())
    room = column + 0.55 - LEGEND_SPACE  # the plane's part of the column above its legend
    bottom = foot + LEGEND_SPACE + 0.5 * (room - height)
    plot_path(result, _place(fig, 0.8, bottom, width, height))
    panels = 3 if turn_rate_is_a_theta(result) else 4
    axes = _stack(fig, 0.8 + width + 1.15, foot + 0.55, series, column, panels)
    plot_timeseries(result, axes)
    thin_time_axes(axes)
    pin_labels(fig.axes[:1], left=0.45)
    pin_labels(axes, left=0.75)
    fig.suptitle(
        f"{title}: basis {result.basis}, {result.engine} engine, {result.status}, "
        f"final distance {result.final_distance:.3g} m",
        fontsize=TITLE_FONT + 1,
        y=1 - 0.12 / total,
    )
    if note is not None:
        fig.text(
            0.5,
            0.08 / total,
            note,
            ha="center",
            va="bottom",
            fontsize=LEGEND_FONT,
            style="italic",
            color="#555555",
        )
    return fig
