"""An animated GIF of a run: robot body and heading, trail, regions, a cue at each switch.

Frames are spaced evenly along the path's *length*, not its time: with ``theta`` decaying
exponentially the robot spends most of its time creeping near the goal, and time-spaced frames
would show little else.  The time of each frame is printed on it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch
from PIL import Image

from .plotting import (
    PATH_COLOUR,
    REGION_COLOUR,
    START_COLOUR,
    draw_regions,
    plane_axes,
    plot_window,
)
from .result import SimulationResult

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
    fig = Figure(figsize=(6, 6), dpi=80, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_regions(ax, result.scenario.regions, window)
    goal = result.scenario.goal
    ax.plot(goal.x, goal.y, "*", color="black", ms=12)
    ax.plot(result.x[0], result.y[0], "o", color=START_COLOUR)
    plane_axes(ax, window)
    # Moving artists are drawn over a cached background (blitting): the regions' contours are
    # the costly part of a frame and never change.
    (trail,) = ax.plot([], [], color=PATH_COLOUR, lw=1.5, animated=True)
    body = PolygonPatch(
        np.zeros((3, 2)), closed=True, facecolor="#ff7f0e", edgecolor="black", animated=True
    )
    ax.add_patch(body)
    cue = CirclePatch((0, 0), 0.0, fill=False, edgecolor=REGION_COLOUR, lw=2.5, animated=True)
    ax.add_patch(cue)
    label = ax.text(
        0.02,
        0.98,
        "",
        transform=ax.transAxes,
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
        text = f"t = {result.t[k]:10.1f} s\nswitches {done}/{result.switches}"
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
            text += f"\nSWITCH {recent[-1] + 1}: u1 x {result.scenario.controller.beta:g}"
        label.set_text(text)
        canvas.restore_region(background)
        for artist in (trail, body, cue, label):
            ax.draw_artist(artist)
        frame = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
        images.append(frame.convert("RGB").quantize(colors=64))
        if progress is not None:
            progress((number + 1) / len(indices))
    images[0].save(
        path, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0
    )
