"""The plane a path is drawn on: its window, the regions to scale, the axes, pose markers.

Shared by every figure that shows the plane (:mod:`.trajectory`, :mod:`besselnav.plots.sweep`,
:mod:`besselnav.plots.comparison`, :mod:`besselnav.plots.bench`).  Regions are drawn by what the
:class:`Region` protocol gives: circles as one collection (a figure of 10,000 circles would take
minutes patch by patch), any other shape as the set where its clearance is negative, with its
``outline`` on top.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..core.obstacles import Circle, Region
from ..result import SimulationResult
from .style import PATH_COLOUR, REGION_ALPHA, REGION_COLOUR, Z_MARKER, Z_PATH, Z_REGION

Window = tuple[float, float, float, float]
#: Arrows showing the direction of travel along a path.
DIRECTION_ARROWS = 9


def region_bounds(regions: Sequence[Region]) -> tuple[list[float], list[float]]:
    """x and y extremes of the bounded regions (walls have none)."""
    boxes = np.array([b for b in (r.bounds() for r in regions) if b is not None]).reshape(-1, 4)
    if not len(boxes):
        return [], []
    xs = [float(boxes[:, 0].min()), float(boxes[:, 1].max())]
    ys = [float(boxes[:, 2].min()), float(boxes[:, 3].max())]
    return xs, ys


def plot_window(result: SimulationResult, pad: float = 0.08) -> Window:
    """``(x_min, x_max, y_min, y_max)`` holding the path, the goal and every bounded region."""
    rx, ry = region_bounds(result.scenario.regions)
    xs = [float(result.x.min()), float(result.x.max()), result.scenario.goal.x, *rx]
    ys = [float(result.y.min()), float(result.y.max()), result.scenario.goal.y, *ry]
    x_min, x_max, y_min, y_max = min(xs), max(xs), min(ys), max(ys)
    span = max(x_max - x_min, y_max - y_min, 1e-3)
    return (x_min - pad * span, x_max + pad * span, y_min - pad * span, y_max + pad * span)


def path_scale(result: SimulationResult) -> float:
    """Size of the path and the goal, m: what start and goal markers are sized to.

    Not the window's: with thousands of regions around it, the window may be far larger.
    """
    xs = [float(result.x.min()), float(result.x.max()), result.scenario.goal.x]
    ys = [float(result.y.min()), float(result.y.max()), result.scenario.goal.y]
    return max(max(xs) - min(xs), max(ys) - min(ys), 1e-3)


def region_handle() -> Patch:
    """Legend entry of the avoidance regions."""
    return Patch(
        facecolor=(*_rgb(REGION_COLOUR), REGION_ALPHA),
        edgecolor=REGION_COLOUR,
        label="avoidance region",
    )


def switch_handle(count: int | None = None) -> Line2D:
    """Legend entry of the switch instants on a time axis."""
    label = "switch" if count is None else f"switch ({count})"
    return Line2D([], [], color=REGION_COLOUR, ls="--", lw=0.8, label=label)


def _rgb(colour: str) -> tuple[float, float, float]:
    return tuple(int(colour[k : k + 2], 16) / 255 for k in (1, 3, 5))  # type: ignore[return-value]


def draw_regions(
    ax: Axes, regions: Sequence[Region], window: Window, zorder: float = Z_REGION
) -> None:
    """Draw avoidance regions to scale: the shape itself, and its margin where it has one.

    All circles are one collection, whatever their number (one patch each made a figure of
    10,000 circles take minutes).  Other regions are drawn as the set where their clearance is
    negative, evaluated on one grid over ``window`` for all of them, so margins show exactly as
    the engines see them.
    """
    circles = np.array(
        [(r.x, r.y, r.radius) for r in regions if isinstance(r, Circle)], dtype=float
    ).reshape(-1, 3)
    if len(circles):
        ax.add_collection(
            EllipseCollection(
                2 * circles[:, 2],
                2 * circles[:, 2],
                np.zeros(len(circles)),
                units="xy",
                offsets=circles[:, :2],
                offset_transform=ax.transData,
                facecolors=[(*_rgb(REGION_COLOUR), REGION_ALPHA)],
                edgecolors=[REGION_COLOUR],
                linewidths=1.0,
                zorder=zorder,
            ),
            autolim=False,
        )
    others = [r for r in regions if not isinstance(r, Circle)]
    if not others:
        return
    x_min, x_max, y_min, y_max = window
    grid_x, grid_y = np.meshgrid(np.linspace(x_min, x_max, 301), np.linspace(y_min, y_max, 301))
    points = np.stack([grid_x, grid_y], axis=-1)
    lowest = np.min([r.clearance(points) for r in others], axis=0)
    inside = (lowest < 0).astype(float)
    if inside.any():
        ax.contourf(
            grid_x,
            grid_y,
            inside,
            levels=[0.5, 1.5],
            colors=[REGION_COLOUR],
            alpha=REGION_ALPHA,
            zorder=zorder,
        )
        ax.contour(
            grid_x,
            grid_y,
            inside,
            levels=[0.5],
            colors=[REGION_COLOUR],
            linewidths=0.8,
            zorder=zorder,
        )
    # Each shape within its margin: polygons filled darker, walls as their line.
    reach = 2 * max(x_max - x_min, y_max - y_min)
    outlines = [o for o in (r.outline(reach) for r in others) if o is not None]
    closed = [o for o in outlines if len(o) > 2 and np.array_equal(o[0], o[-1])]
    lines = [o for o in outlines if not (len(o) > 2 and np.array_equal(o[0], o[-1]))]
    if closed:
        ax.add_collection(
            PolyCollection(
                closed,
                closed=True,
                facecolors=[(*_rgb(REGION_COLOUR), 0.5)],
                edgecolors=[REGION_COLOUR],
                zorder=zorder,
            ),
            autolim=False,
        )
    if lines:
        ax.add_collection(
            LineCollection(lines, colors=[REGION_COLOUR], linewidths=2.0, zorder=zorder),
            autolim=False,
        )


def plane_axes(ax: Axes, window: Window) -> None:
    """Limits, equal scales, labels and grid of an axes showing the plane.

    The window is widened to the shape of the axes' box, so equal scales need not shrink the
    box: a shrunk box opens the empty gap beside the path that the figures' layout avoids.
    """
    fig = ax.get_figure(root=True)
    if fig is not None:
        width, height = fig.get_size_inches()
        box = ax.get_position()
        window = fit_window(window, (box.width * width) / (box.height * height))
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)


def fit_window(window: Window, aspect: float) -> Window:
    """``window`` widened in x or in y, about its centre, to the width/height ratio ``aspect``."""
    x_min, x_max, y_min, y_max = window
    dx, dy = x_max - x_min, y_max - y_min
    if dx < aspect * dy:
        grow = 0.5 * (aspect * dy - dx)
        return (x_min - grow, x_max + grow, y_min, y_max)
    grow = 0.5 * (dx / aspect - dy)
    return (x_min, x_max, y_min - grow, y_max + grow)


def pose_arrow(ax: Axes, x: float, y: float, theta: float, length: float, **style: Any) -> None:
    """An arrow of ``length`` (data units, m) from ``(x, y)`` along the heading ``theta`` (rad);
    ``style`` goes to matplotlib's ``arrowprops``.
    """
    ax.annotate(
        "",
        xy=(x + length * np.cos(theta), y + length * np.sin(theta)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "lw": 1.8, **style},
        zorder=Z_MARKER,
    )


def direction_arrows(
    ax: Axes, x: np.ndarray[Any, Any], y: np.ndarray[Any, Any], count: int = DIRECTION_ARROWS
) -> None:
    """Arrowheads at equal distances along the path, pointing the way it is travelled.

    Paths cross themselves (every switch reverses the robot), so the line alone does not say
    which way it goes.  One quiver, sized in inches, so the heads look alike at every scale.
    """
    step = np.hypot(np.diff(x), np.diff(y))
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    if travelled[-1] <= 0.0 or len(x) < 2:
        return
    targets = (np.arange(count) + 0.5) / count * travelled[-1]
    at = np.clip(np.searchsorted(travelled, targets), 1, len(x) - 1) - 1
    at = at[step[at] > 0.0]
    if not len(at):
        return
    ux, uy = np.diff(x)[at] / step[at], np.diff(y)[at] / step[at]
    ax.quiver(
        0.5 * (x[at] + x[at + 1]),
        0.5 * (y[at] + y[at + 1]),
        ux,
        uy,
        angles="xy",
        pivot="mid",
        scale_units="inches",
        scale=1 / 0.13,
        width=0.006,
        headwidth=4.5,
        headlength=5,
        headaxislength=4.5,
        color=PATH_COLOUR,
        zorder=Z_PATH,
    )
