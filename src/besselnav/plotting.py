"""Figures of a run: the path with its regions, and the inputs and clearance over time.

This module and :mod:`besselnav.animation` are the only ones that import matplotlib; nothing in
the numerical core does.  Figures are built on :class:`matplotlib.figure.Figure` directly, without
pyplot's global state, so they work in any backend and leak nothing between calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch

from .obstacles import Circle, Polygon, Region, Wall
from .result import SimulationResult

REGION_COLOUR = "#d62728"
PATH_COLOUR = "#1f77b4"
START_COLOUR = "#2ca02c"
Window = tuple[float, float, float, float]


def plot_window(result: SimulationResult, pad: float = 0.08) -> Window:
    """``(x_min, x_max, y_min, y_max)`` holding the path, the goal and every bounded region."""
    xs = [result.x.min(), result.x.max(), result.scenario.goal.x]
    ys = [result.y.min(), result.y.max(), result.scenario.goal.y]
    for region in result.scenario.regions:
        if isinstance(region, Circle):
            xs += [region.x - region.radius, region.x + region.radius]
            ys += [region.y - region.radius, region.y + region.radius]
        elif isinstance(region, Polygon):
            xs += [
                region.vertices[:, 0].min() - region.margin,
                region.vertices[:, 0].max() + region.margin,
            ]
            ys += [
                region.vertices[:, 1].min() - region.margin,
                region.vertices[:, 1].max() + region.margin,
            ]
    x_min, x_max, y_min, y_max = min(xs), max(xs), min(ys), max(ys)
    span = max(x_max - x_min, y_max - y_min, 1e-3)
    return (x_min - pad * span, x_max + pad * span, y_min - pad * span, y_max + pad * span)


def draw_regions(ax: Axes, regions: Sequence[Region], window: Window) -> None:
    """Draw avoidance regions to scale: the shape itself, and its margin where it has one.

    Circles are exact patches.  Other regions are drawn as the set where their clearance is
    negative, evaluated on a grid over ``window``, so margins show exactly as the engines see them.
    """
    x_min, x_max, y_min, y_max = window
    grid_x, grid_y = np.meshgrid(np.linspace(x_min, x_max, 401), np.linspace(y_min, y_max, 401))
    points = np.stack([grid_x, grid_y], axis=-1)
    for region in regions:
        if isinstance(region, Circle):  # exact as a patch: no grid needed
            centre = (region.x, region.y)
            ax.add_patch(CirclePatch(centre, region.radius, facecolor=REGION_COLOUR, alpha=0.22))
            ax.add_patch(
                CirclePatch(
                    (region.x, region.y), region.radius, fill=False, edgecolor=REGION_COLOUR, lw=1.0
                )
            )
            continue
        inside = (region.clearance(points) < 0).astype(float)
        ax.contourf(grid_x, grid_y, inside, levels=[0.5, 1.5], colors=[REGION_COLOUR], alpha=0.22)
        ax.contour(grid_x, grid_y, inside, levels=[0.5], colors=[REGION_COLOUR], linewidths=0.8)
        if isinstance(region, Polygon):
            ax.add_patch(
                PolygonPatch(
                    region.vertices,
                    closed=True,
                    facecolor=REGION_COLOUR,
                    alpha=0.5,
                    edgecolor=REGION_COLOUR,
                )
            )
        elif isinstance(region, Wall):
            # The wall's line itself, across the window.
            (px, py), (nx, ny) = region.point, region.normal
            reach = 2 * max(x_max - x_min, y_max - y_min)
            ax.plot(
                [px - ny * reach, px + ny * reach],
                [py + nx * reach, py - nx * reach],
                color=REGION_COLOUR,
                lw=2.0,
            )


def plane_axes(ax: Axes, window: Window) -> None:
    """Limits, equal scales, labels and grid of an axes showing the plane."""
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)


def pose_arrow(ax: Axes, x: float, y: float, theta: float, length: float, **style: Any) -> None:
    ax.annotate(
        "",
        xy=(x + length * np.cos(theta), y + length * np.sin(theta)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "lw": 1.8, **style},
    )


def plot_path(result: SimulationResult, ax: Axes) -> None:
    """The path in the plane: regions, start and goal poses, switch points, equal axes."""
    scenario = result.scenario
    window = plot_window(result)
    draw_regions(ax, scenario.regions, window)
    ax.plot(result.x, result.y, color=PATH_COLOUR, lw=1.5, label="path")
    arrow = 0.07 * max(window[1] - window[0], window[3] - window[2])
    start, goal = scenario.start, scenario.goal
    pose_arrow(ax, start.x, start.y, start.theta, arrow, color=START_COLOUR)
    ax.plot(start.x, start.y, "o", color=START_COLOUR, label="start")
    pose_arrow(ax, goal.x, goal.y, goal.theta, arrow, color="black")
    ax.plot(goal.x, goal.y, "*", color="black", ms=12, label="goal")
    if result.events:
        ax.plot(
            [e.x for e in result.events],
            [e.y for e in result.events],
            "x",
            color=REGION_COLOUR,
            ms=9,
            mew=2,
            label=f"switch ({result.switches})",
        )
    plane_axes(ax, window)
    ax.legend(loc="best", fontsize=8)


def plot_timeseries(result: SimulationResult, axes: Sequence[Axes]) -> None:
    """``u1``, ``u2``, ``theta`` and clearance against time, switch instants marked."""
    series = [
        (result.u1, "u1 [m/s]"),
        (result.u2, "u2 [rad/s]"),
        (result.theta, "theta [rad]"),
        (result.clearance, "clearance [m]"),
    ]
    for ax, (values, label) in zip(axes, series, strict=True):
        ax.plot(result.t, values, lw=1.2, color=PATH_COLOUR)
        for event in result.events:
            ax.axvline(event.t, color=REGION_COLOUR, ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].axhline(0.0, color="black", lw=0.8)
    axes[-1].set_xlabel("t [s]")


def _title(result: SimulationResult) -> str:
    return (
        f"{result.scenario.name}: basis {result.basis}, {result.engine} engine, "
        f"{result.status}, {result.switches} switches, "
        f"final distance {result.final_distance:.3g} m"
    )


def trajectory_figure(result: SimulationResult) -> Figure:
    fig = Figure(figsize=(7.5, 7), layout="constrained")
    plot_path(result, fig.add_subplot())
    fig.suptitle(_title(result), fontsize=10)
    return fig


def timeseries_figure(result: SimulationResult) -> Figure:
    """``u1``, ``u2``, ``theta``, clearance and, with a drive, the wheel speeds against time."""
    panels = 4 if result.scenario.drive is None else 5
    fig = Figure(figsize=(9, 8 if panels == 4 else 9.5), layout="constrained")
    first = fig.add_subplot(panels, 1, 1)
    axes = [first, *(fig.add_subplot(panels, 1, k, sharex=first) for k in range(2, panels + 1))]
    plot_timeseries(result, axes[:4])
    if panels == 5:
        from .hardware_plots import plot_wheel_speeds  # imports this module: load it late

        plot_wheel_speeds(result, axes[4])
        axes[3].set_xlabel("")
        axes[4].set_xlabel("t [s]")
    fig.suptitle(_title(result), fontsize=10)
    return fig


def run_figure(result: SimulationResult, title: str) -> Figure:
    """A figure with the path on the left and the four time series on the right."""
    fig = Figure(figsize=(13, 7), layout="constrained")
    grid = fig.add_gridspec(4, 2, width_ratios=(1.1, 1.0))
    plot_path(result, fig.add_subplot(grid[:, 0]))
    first = fig.add_subplot(grid[0, 1])
    rest = [fig.add_subplot(grid[k, 1], sharex=first) for k in range(1, 4)]
    plot_timeseries(result, [first, *rest])
    fig.suptitle(
        f"{title}: basis {result.basis}, {result.engine} engine, {result.status}, "
        f"final distance {result.final_distance:.3g} m"
    )
    return fig
