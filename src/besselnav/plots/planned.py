"""The figure of a planned run: the map, the route, every segment's certified prediction and the
path the robot drove (``bessel-planned`` on one benchmark case)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..core.basis import BESSEL
from .plane import draw_regions, plane_axes, pose_arrow
from .style import START_COLOUR


def planned_run(case: Any, record: Any, controller: Any, path: Path, title: str = "") -> None:
    """Draw ``record`` (a :class:`besselnav.bench.loop.RunRecord`) of ``controller`` (a
    :class:`besselnav.bench.controllers.BesselPlanned` after the run) on ``case``, to ``path``."""
    x0, x1, y0, y1 = case.world.bounds
    window = (x0, x1, y0, y1)
    height = min(7.0, 6.4 * (y1 - y0) / (x1 - x0) + 0.4)  # a tall window is widened to fit
    figure, ax = plt.subplots(figsize=(6.4, height))
    plane_axes(ax, window)
    draw_regions(ax, case.world.regions, window)
    route = controller.planner.route
    if route is not None:
        ax.plot(*route.points.T, color="0.45", lw=0.8, ls="--", label="route (visibility graph)")
    for i, segment in enumerate(controller.segments):
        theta = segment.theta0 * np.exp(-np.linspace(0.0, 8.0, 400))
        local = BESSEL.position_matrix(theta, len(segment.coefficients)) @ segment.coefficients
        qx, qy, psi = segment.via
        c, s = np.cos(psi), np.sin(psi)
        px = qx + c * local[:, 0] - s * local[:, 1]
        py = qy + s * local[:, 0] + c * local[:, 1]
        label = "certified segments (predicted to the via-pose)" if i == 0 else None
        ax.plot(px, py, color="#9467bd", lw=0.7, alpha=0.45, label=label)
        ax.plot(qx, qy, marker="o", ms=2.5, color="#9467bd", alpha=0.6)
    ax.plot(record.x, record.y, color="black", lw=1.6, label="driven (20 Hz, limits)")
    sx, sy, st = case.start
    ax.plot(sx, sy, marker="o", ms=6, color=START_COLOUR, ls="none", label="start", zorder=6)
    pose_arrow(ax, sx, sy, st, 0.4, color=START_COLOUR)
    ax.plot(*case.goal, marker="*", ms=12, color="#d62728", label="goal", ls="none")
    ax.legend(loc="lower right", fontsize=7, framealpha=0.9)
    ax.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)
