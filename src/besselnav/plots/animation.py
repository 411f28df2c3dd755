"""An animated GIF of a run: robot body and heading, trail, regions, a cue at each switch.

Frames are spaced evenly along the path's *length*, not its time: with ``theta`` decaying
exponentially the robot spends most of its time creeping near the goal, and time-spaced frames
would show little else.  The time of each frame is printed above the scene and the legend sits
below it, so that neither covers the robot.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch
from PIL import Image

from ..result import SimulationResult
from .plane import draw_regions, plane_axes, plot_window, region_handle
from .style import (
    GOAL_COLOUR,
    LEGEND_FONT,
    PATH_COLOUR,
    REGION_COLOUR,
    SECONDARY_COLOUR,
    START_COLOUR,
    Z_MARKER,
)

#: How many frames after a switch its cue stays visible.
CUE_FRAMES = 8


def frame_indices(result: SimulationResult, frames: int) -> np.ndarray:
    """Sample indices spaced evenly in distance travelled (always including both ends)."""
    step = np.hypot(np.diff(result.x), np.diff(result.y))
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    if travelled[-1] == 0.0:
        return np.linspace(0, len(result.t) - 1, frames).round().astype(int)
    targets = np.linspace(0.0, travelled[-1], frames)
    return np.minimum(np.searchsorted(travelled, targets), len(result.t) - 1)


def write_gif(
    result: SimulationResult,
    path: Path,
    frames: int = 120,
    frame_ms: int = 60,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Render the run to an animated GIF at ``path``; ``progress`` gets the fraction done."""
    window = plot_window(result)
    size = max(window[1] - window[0], window[3] - window[2])
    # Inches: a strip above the scene for the clock, the scene, a strip below for the legend.
    width, height, scene = 6.0, 7.0, 5.0
    fig = Figure(figsize=(width, height), dpi=80)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.85 / width, 1.25 / height, scene / width, scene / height))
    draw_regions(ax, result.scenario.regions, window)
    goal = result.scenario.goal
    ax.plot(goal.x, goal.y, "*", color=GOAL_COLOUR, ms=12, zorder=Z_MARKER)
    ax.plot(result.x[0], result.y[0], "o", color=START_COLOUR, zorder=Z_MARKER)
    plane_axes(ax, window)
    # Moving artists are drawn over a cached background (blitting): the regions' contours are
    # the costly part of a frame and never change.
    (trail,) = ax.plot([], [], color=PATH_COLOUR, lw=1.5, animated=True)
    body = PolygonPatch(
        np.zeros((3, 2)), closed=True, facecolor=SECONDARY_COLOUR, edgecolor="black", animated=True
    )
    ax.add_patch(body)
    cue = CirclePatch((0, 0), 0.0, fill=False, edgecolor=REGION_COLOUR, lw=2.5, animated=True)
    ax.add_patch(cue)
    handles = [
        *([region_handle()] if result.scenario.regions else []),
        Line2D([], [], color=PATH_COLOUR, lw=1.5, label="path so far"),
        Line2D(
            [], [], marker=">", ls="none", mfc=SECONDARY_COLOUR, mec="black", ms=9, label="robot"
        ),
        Line2D([], [], marker="o", ls="none", color=START_COLOUR, label="start"),
        Line2D([], [], marker="*", ls="none", color=GOAL_COLOUR, ms=12, label="goal"),
        Line2D(
            [],
            [],
            marker="o",
            ls="none",
            mfc="none",
            mec=REGION_COLOUR,
            mew=2,
            ms=10,
            label="switch (u1 x beta)",
        ),
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.01),
        ncol=3,
        fontsize=LEGEND_FONT,
        frameon=False,
    )
    fig.text(
        0.5,
        1 - 0.2 / height,
        f"{result.scenario.name}: {result.status}, {result.switches} switches",
        ha="center",
        va="top",
        fontsize=10,
    )
    label = fig.text(
        0.5,
        1 - 0.5 / height,
        "",
        ha="center",
        va="top",
        fontsize=9,
        family="monospace",
        animated=True,
    )
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    switch_samples = np.flatnonzero(np.diff(result.segment)) + 1
    indices = frame_indices(result, frames)
    shape = np.array([[1.0, 0.0], [-0.6, 0.5], [-0.6, -0.5]]) * 0.035 * size

    images: list[Image.Image] = []
    for number, k in enumerate(indices):
        trail.set_data(result.x[: k + 1], result.y[: k + 1])
        c, s = np.cos(result.theta[k]), np.sin(result.theta[k])
        body.set_xy(shape @ np.array([[c, s], [-s, c]]) + [result.x[k], result.y[k]])
        done = int(np.searchsorted(switch_samples, k, side="right"))
        text = f"t = {result.t[k]:10.1f} s   switches {done}/{result.switches}"
        recent = [
            j
            for j, sample in enumerate(switch_samples[:done])
            if number - int(np.searchsorted(indices, sample)) < CUE_FRAMES
        ]
        cue.set_visible(bool(recent))
        if recent:
            event = result.events[recent[-1]]
            age = number - int(np.searchsorted(indices, switch_samples[recent[-1]]))
            cue.center = (event.x, event.y)
            cue.set_radius(0.03 * size * (1 + age))
            text += f"   SWITCH {recent[-1] + 1}: u1 x {result.scenario.controller.beta:g}"
        label.set_text(text)
        canvas.restore_region(background)
        for artist in (trail, body, cue):
            ax.draw_artist(artist)
        fig.draw_artist(label)
        frame = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
        images.append(frame.convert("RGB").quantize(colors=64))
        if progress is not None:
            progress((number + 1) / len(indices))
    images[0].save(
        path, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0
    )
