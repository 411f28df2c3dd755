"""Figures of a run: the path with its regions, and the inputs and clearance over time.

This is the only module that imports matplotlib, and nothing in the numerical core imports it.
Figures are built on :class:`matplotlib.figure.Figure` directly, without pyplot's global state,
so they work in any backend and leak nothing between calls.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch

from .obstacles import Circle, Region
from .result import SimulationResult

_REGION_STYLE: dict[str, Any] = {"facecolor": "#d62728", "alpha": 0.25, "edgecolor": "#d62728"}


def draw_region(ax: Axes, region: Region) -> None:
    """Draw one avoidance region to scale."""
    if isinstance(region, Circle):
        ax.add_patch(CirclePatch((region.x, region.y), region.radius, **_REGION_STYLE))
    else:  # pragma: no cover - every region type in the package is handled above
        raise TypeError(f"cannot draw region {region!r}")


def _arrow(ax: Axes, x: float, y: float, theta: float, length: float, **style: Any) -> None:
    ax.annotate(
        "",
        xy=(x + length * np.cos(theta), y + length * np.sin(theta)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "lw": 1.8, **style},
    )


def plot_path(result: SimulationResult, ax: Axes) -> None:
    """The path in the plane: regions, start and goal poses, switch points, equal axes."""
    scenario = result.scenario
    for region in scenario.regions:
        draw_region(ax, region)
    ax.plot(result.x, result.y, color="#1f77b4", lw=1.5, label="path")
    span = max(np.ptp(result.x), np.ptp(result.y), 1e-3)
    start, goal = scenario.start, scenario.goal
    _arrow(ax, start.x, start.y, start.theta, 0.08 * span, color="#2ca02c")
    ax.plot(start.x, start.y, "o", color="#2ca02c", label="start")
    _arrow(ax, goal.x, goal.y, goal.theta, 0.08 * span, color="black")
    ax.plot(goal.x, goal.y, "*", color="black", ms=12, label="goal")
    if result.events:
        ax.plot(
            [e.x for e in result.events],
            [e.y for e in result.events],
            "x",
            color="#d62728",
            ms=9,
            mew=2,
            label=f"switch ({result.switches})",
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def plot_timeseries(result: SimulationResult, axes: list[Axes]) -> None:
    """``u1``, ``u2``, ``theta`` and clearance against time, switch instants marked."""
    series = [
        (result.u1, "u1 [m/s]"),
        (result.u2, "u2 [rad/s]"),
        (result.theta, "theta [rad]"),
        (result.clearance, "clearance [m]"),
    ]
    for ax, (values, label) in zip(axes, series, strict=True):
        ax.plot(result.t, values, lw=1.2)
        for event in result.events:
            ax.axvline(event.t, color="#d62728", ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].axhline(0.0, color="black", lw=0.8)
    axes[-1].set_xlabel("t [s]")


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
