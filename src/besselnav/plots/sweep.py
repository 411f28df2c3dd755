"""The figure of a sweep: number of switches and final distance over the start positions.

Both maps are images: the starts are binned onto a raster over the window (a grid sweep's own
grid, or square bins for random starts), so drawing costs the same for 2,000 starts as for
2,000,000.  A scatter of 200,000 markers took longer to draw than the kernel took to run them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, LogNorm, Normalize, to_rgba
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..core.rules import REJECTED
from ..studies.sweep import Sweep
from .plane import draw_regions, region_handle
from .style import (
    GOAL_COLOUR,
    LEGEND_FONT,
    REFUSED_COLOUR,
    TITLE_FONT,
    Z_IMAGE,
    Z_MARKER,
    Z_REFUSED,
    figure_options,
)

#: Random starts per bin aimed at, and the raster's side within these bounds (bins).
STARTS_PER_BIN = 10
MIN_BINS, MAX_BINS = 20, 300

IntArray = np.ndarray[Any, np.dtype[np.intp]]
FloatArray = np.ndarray[Any, np.dtype[np.float64]]


def _bins(sweep: Sweep) -> tuple[int, int, IntArray, tuple[float, float, float, float]]:
    """Raster size ``(nx, ny)``, each start's bin (flat index) and the raster's extent."""
    result = sweep.result
    x_min, x_max, y_min, y_max = (float(v) for v in sweep.settings["window"])
    grid = sweep.settings.get("grid")
    if grid is not None:
        # The grid's own points are the pixel centres.
        nx, ny = int(grid[0]), int(grid[1])
        dx = (x_max - x_min) / max(nx - 1, 1)
        dy = (y_max - y_min) / max(ny - 1, 1)
        extent = (x_min - dx / 2, x_max + dx / 2, y_min - dy / 2, y_max + dy / 2)
    else:
        nx = ny = int(np.clip(np.sqrt(len(result.x) / STARTS_PER_BIN), MIN_BINS, MAX_BINS))
        extent = (x_min, x_max, y_min, y_max)
    ix = ((result.x - extent[0]) / (extent[1] - extent[0]) * nx).astype(np.intp)
    iy = ((result.y - extent[2]) / (extent[3] - extent[2]) * ny).astype(np.intp)
    flat = np.clip(iy, 0, ny - 1) * nx + np.clip(ix, 0, nx - 1)
    return nx, ny, flat, extent


def binned_maps(sweep: Sweep) -> dict[str, FloatArray]:
    """The sweep as rasters of shape ``(ny, nx)``, row 0 at the bottom.

    ``"switches"``: the most common number of switches among the bin's accepted starts;
    ``"final_distance"``: the geometric mean of their final distances (m, the maps are log);
    ``"refused"``: the fraction of the bin's starts that were refused.  NaN where a bin holds no
    accepted start (``"refused"``: no start at all).
    """
    result = sweep.result
    nx, ny, flat, _ = _bins(sweep)
    cells = nx * ny
    valid = result.status != REJECTED
    every = np.bincount(flat, minlength=cells)
    accepted = np.bincount(flat[valid], minlength=cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        refused = np.where(every > 0, 1.0 - accepted / every, np.nan)
        switches = result.switches[valid].astype(np.intp)
        most = int(switches.max()) if len(switches) else 0
        tally = np.bincount(flat[valid] * (most + 1) + switches, minlength=cells * (most + 1))
        mode = np.argmax(tally.reshape(cells, most + 1), axis=1).astype(float)
        distance = np.maximum(result.final_distance[valid], 1e-300)
        log_sum = np.bincount(flat[valid], weights=np.log10(distance), minlength=cells)
        mean = 10.0 ** (log_sum / accepted)
    empty = accepted == 0
    mode[empty] = np.nan
    mean[empty] = np.nan
    return {
        "switches": mode.reshape(ny, nx),
        "final_distance": mean.reshape(ny, nx),
        "refused": refused.reshape(ny, nx),
    }


def sweep_figure(sweep: Sweep) -> Figure:
    """Two maps over the start positions, regions drawn to scale, refused starts over them, the
    goal on top."""
    result, window = sweep.result, tuple(float(v) for v in sweep.settings["window"])
    maps = binned_maps(sweep)
    _, _, _, extent = _bins(sweep)
    valid = result.status != REJECTED
    most = int(result.switches[valid].max()) if valid.any() else 0
    # Switches are counts: one colour per count, ticks on the integers.
    counts = BoundaryNorm(np.arange(-0.5, most + 1.5), most + 1)
    distances = maps["final_distance"][np.isfinite(maps["final_distance"])]
    log_norm = (
        LogNorm(vmin=max(float(distances.min()), 1e-16), vmax=max(float(distances.max()), 1e-15))
        if len(distances)
        else None
    )
    binned = sweep.settings.get("grid") is None
    per_bin = (" most common per bin", " geometric mean per bin") if binned else ("", "")
    panels: list[tuple[str, FloatArray, Normalize | None, Any]] = [
        (
            f"switches{per_bin[0]}",
            maps["switches"],
            counts,
            colormaps["viridis"].resampled(most + 1),
        ),
        (f"final distance to the goal [m]{per_bin[1]}", maps["final_distance"], log_norm, "magma"),
    ]
    fig = Figure(figsize=(13.2, 6.2), **figure_options())
    width, height = fig.get_size_inches()
    for k, (label, values, norm, cmap) in enumerate(panels):
        left = 0.8 + k * 6.3
        ax = fig.add_axes((left / width, 0.6 / height, 4.8 / width, 5.0 / height))
        cax = fig.add_axes(((left + 4.95) / width, 0.6 / height, 0.15 / width, 5.0 / height))
        image = ax.imshow(
            values,
            origin="lower",
            extent=extent,
            cmap=cmap,
            norm=norm,
            interpolation="nearest",
            zorder=Z_IMAGE,
        )
        handles = _overlay(ax, sweep, maps["refused"], extent, window)
        bar = fig.colorbar(image, cax=cax)
        if norm is counts and most <= 20:
            bar.set_ticks(range(most + 1))
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("start x [m]")
        ax.set_ylabel("start y [m]")
        ax.set_title(label, fontsize=TITLE_FONT)
        if k == 0:
            ax.legend(handles=handles, loc="upper left", fontsize=LEGEND_FONT)
    grid = sweep.settings.get("grid")
    mode = (
        f"grid {grid[0]} x {grid[1]}, heading {sweep.settings['theta']:g} rad"
        if grid
        else f"{sweep.settings['random']} random poses, seed {sweep.settings['seed']}"
    )
    fig.suptitle(
        f"{sweep.scenario.name}: {mode}; {len(result.x)} cases in {sweep.seconds:.2f} s",
        y=1 - 0.15 / height,
    )
    return fig


def _overlay(
    ax: Axes,
    sweep: Sweep,
    refused: FloatArray,
    extent: tuple[float, float, float, float],
    window: tuple[float, ...],
) -> list[Any]:
    """Regions over the map, refused starts over the regions, the goal over everything; returns
    the legend handles."""
    regions = sweep.scenario.regions
    draw_regions(ax, regions, (window[0], window[1], window[2], window[3]))
    handles: list[Any] = [region_handle()] if regions else []
    shown = np.nan_to_num(refused) >= 0.5
    if shown.any():
        rgba = np.zeros((*refused.shape, 4))
        rgba[shown] = to_rgba(REFUSED_COLOUR, 0.9)
        ax.imshow(rgba, origin="lower", extent=extent, interpolation="nearest", zorder=Z_REFUSED)
        handles.append(Patch(color=REFUSED_COLOUR, alpha=0.9, label="start refused"))
    goal = sweep.scenario.goal
    (mark,) = ax.plot(
        goal.x, goal.y, "*", color="white", mec=GOAL_COLOUR, ms=14, label="goal", zorder=Z_MARKER
    )
    handles.append(mark)
    return handles


__all__ = ["binned_maps", "sweep_figure"]
