"""The figure of a sweep: number of switches and final distance over the start positions."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import BoundaryNorm, Colormap, LogNorm, Normalize
from matplotlib.figure import Figure

from .plotting import draw_regions
from .segment_kernel import REJECTED
from .sweep import Sweep


def sweep_figure(sweep: Sweep) -> Figure:
    """Two maps over the start positions, regions drawn to scale, goal marked."""
    result, window = sweep.result, tuple(sweep.settings["window"])
    fig = Figure(figsize=(13, 6), layout="constrained")
    valid = result.status != REJECTED
    # Switches are counts: one colour per count, ticks on the integers.
    most = int(result.switches[valid].max()) if valid.any() else 0
    counts = BoundaryNorm(np.arange(-0.5, most + 1.5), most + 1)
    panels: list[tuple[str, np.ndarray[Any, Any], Normalize | None, str | Colormap]] = [
        (
            "switches (white: start refused)",
            result.switches.astype(float),
            counts,
            colormaps["viridis"].resampled(most + 1),
        ),
        (
            "final distance to the goal [m]",
            result.final_distance,
            LogNorm(
                vmin=max(np.nanmin(result.final_distance[valid]), 1e-16),
                vmax=max(np.nanmax(result.final_distance[valid]), 1e-15),
            )
            if valid.any()
            else None,
            "magma",
        ),
    ]
    grid = sweep.settings.get("grid")
    for k, (label, values, norm, cmap) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1)
        shown = np.where(valid, values, np.nan)
        image: Any
        if grid is not None:
            nx, ny = grid
            image = ax.pcolormesh(
                result.x.reshape(ny, nx),
                result.y.reshape(ny, nx),
                shown.reshape(ny, nx),
                shading="nearest",
                cmap=cmap,
                norm=norm,
            )
        else:
            image = ax.scatter(result.x, result.y, c=shown, s=6, cmap=cmap, norm=norm)
        draw_regions(ax, sweep.scenario.regions, window)
        goal = sweep.scenario.goal
        ax.plot(goal.x, goal.y, "*", color="white", mec="black", ms=14)
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("start x [m]")
        ax.set_ylabel("start y [m]")
        ax.set_title(label)
        bar = fig.colorbar(image, ax=ax, shrink=0.8)
        if norm is counts and most <= 20:
            bar.set_ticks(range(most + 1))
    mode = (
        f"grid {grid[0]} x {grid[1]}, heading {sweep.settings['theta']:g} rad"
        if grid
        else f"{sweep.settings['random']} random poses, seed {sweep.settings['seed']}"
    )
    fig.suptitle(f"{sweep.scenario.name}: {mode}; {len(result.x)} cases in {sweep.seconds:.2f} s")
    return fig
