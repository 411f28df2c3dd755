"""The figure of a replay (``besselnav replay``): the recorded path over the map, and the
commands the controller would have sent against those the robot was sent, over time."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..core.obstacles import Region
from .plane import draw_regions, plane_axes
from .style import (
    GOAL_COLOUR,
    LEGEND_FONT,
    PATH_COLOUR,
    SECONDARY_COLOUR,
    START_COLOUR,
    TITLE_FONT,
    Z_MARKER,
    Z_PATH,
    figure_options,
)

FloatArray = np.ndarray[Any, np.dtype[np.float64]]


def replay_figure(
    t: FloatArray,
    pose: FloatArray,
    commands: FloatArray,
    recorded: FloatArray | None,
    regions: Sequence[Region],
    goal: tuple[float, float] | None,
    title: str,
) -> Figure:
    """The replay's figure.

    Parameters
    ----------
    t : ndarray, shape (k,)
        Times of the replayed commands, s.
    pose : ndarray, shape (n, 3)
        The recorded poses (m, m, rad), ``n >= k``.
    commands : ndarray, shape (k, 2)
        The replayed ``(v, omega)``, m/s and rad/s.
    recorded : ndarray, shape (k, 2), or None
        The commands recorded at the same times (nan where none yet), or None.
    regions : sequence of Region
        The map, drawn under the path.
    goal : (x, y) or None
    title : str
    """
    fig = Figure(figsize=(11.0, 4.6), **figure_options())
    plane = fig.add_axes((0.06, 0.12, 0.38, 0.78))
    speed = fig.add_axes((0.54, 0.56, 0.43, 0.34))
    turn = fig.add_axes((0.54, 0.12, 0.43, 0.34), sharex=speed)
    x, y = pose[:, 0], pose[:, 1]
    xs, ys = [*x.tolist()], [*y.tolist()]
    if goal is not None:
        xs.append(goal[0])
        ys.append(goal[1])
    pad = 0.08 * max(np.ptp(xs), np.ptp(ys), 1.0)
    window = (min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad)
    plane_axes(plane, window)
    draw_regions(plane, list(regions), window)
    shown = len(t)
    if shown < len(x):
        # The controller ended the replay itself: the rest of the recorded path, faint.
        plane.plot(x, y, color=PATH_COLOUR, lw=1.0, alpha=0.35, zorder=Z_PATH, label="recorded")
        plane.plot(x[:shown], y[:shown], color=PATH_COLOUR, lw=1.8, zorder=Z_PATH, label="replayed")
        plane.plot(x[shown - 1 : shown], y[shown - 1 : shown], "x", color=SECONDARY_COLOUR,
                   ms=9, mew=2, zorder=Z_MARKER, label="replay ended")  # fmt: skip
    else:
        plane.plot(x, y, color=PATH_COLOUR, lw=1.5, zorder=Z_PATH, label="recorded path")
    plane.plot(x[:1], y[:1], "o", color=START_COLOUR, zorder=Z_MARKER, label="start")
    if goal is not None:
        plane.plot(*goal, "*", ms=12, color=GOAL_COLOUR, zorder=Z_MARKER, label="goal")
    plane.legend(fontsize=LEGEND_FONT, loc="best")
    plane.set_title(title, fontsize=TITLE_FONT)
    for ax, column, label in ((speed, 0, "v [m/s]"), (turn, 1, "omega [rad/s]")):
        if recorded is not None:
            ax.step(
                t, recorded[:, column], where="post", color=PATH_COLOUR, lw=1.4, label="recorded"
            )
        ax.step(
            t,
            commands[:, column],
            where="post",
            color=SECONDARY_COLOUR,
            lw=1.0,
            ls="--" if recorded is not None else "-",
            label="replayed",
        )
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    speed.legend(fontsize=LEGEND_FONT, loc="best")
    speed.set_title("commands: recorded and replayed", fontsize=TITLE_FONT)
    speed.tick_params(labelbottom=False)
    turn.set_xlabel("t [s]")
    return fig


__all__ = ["replay_figure"]
