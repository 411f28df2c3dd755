"""Figures for the hardware: wheel speeds over time, and the sample-rate study.

Like :mod:`besselnav.plots.trajectory` this module imports matplotlib and is loaded only when a
figure is asked for; both take their colours from :mod:`besselnav.plots.style`.  Figures are built
on :class:`matplotlib.figure.Figure` directly, without pyplot.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..core.basis import FloatArray
from ..engines import ENGINES
from ..result import SimulationResult
from ..studies.rate_study import RateStudy
from .style import (
    END_COLOUR,
    LEGEND_FONT,
    LIMIT_COLOUR,
    PATH_COLOUR,
    REGION_COLOUR,
    SECONDARY_COLOUR,
    START_COLOUR,
    TITLE_FONT,
    Z_MARKER,
    figure_options,
    mark_switches,
)

#: The left and right wheels' colours.
LEFT_COLOUR = PATH_COLOUR
RIGHT_COLOUR = SECONDARY_COLOUR


def wheel_speeds(result: SimulationResult) -> tuple[FloatArray, FloatArray]:
    """Wheel speeds (rad/s) at the result's samples.

    The sampled engine records the speeds it applied; for the ideal engines they are the speeds
    the drive would need for the commanded ``(u1, u2)`` (which may exceed its limits).

    Raises
    ------
    ValueError
        When the scenario has no drive.
    """
    drive = result.scenario.drive
    if drive is None:
        raise ValueError("wheel speeds: the scenario has no [robot.drive]")
    if result.wheel_left is not None and result.wheel_right is not None:
        return result.wheel_left, result.wheel_right
    return drive.wheel_speeds(result.u1, result.u2)


def plot_wheel_speeds(result: SimulationResult, ax: Axes) -> None:
    """Both wheel speeds against time, with the drive's speed limit drawn and switches marked."""
    drive = result.scenario.drive
    if drive is None:
        raise ValueError("wheel speeds: the scenario has no [robot.drive]")
    left, right = wheel_speeds(result)
    # A narrow track makes both wheels turn alike: the left one is drawn wide and pale under
    # the right one, so that neither hides the other.
    ax.plot(result.t, left, lw=3.0, alpha=0.45, color=LEFT_COLOUR, label="left")
    ax.plot(result.t, right, lw=1.2, color=RIGHT_COLOUR, label="right")
    limit = drive.max_wheel_speed
    fastest = float(max(np.max(np.abs(left)), np.max(np.abs(right))))
    if math.isfinite(limit) and limit <= 3.0 * fastest:
        for sign in (1.0, -1.0):
            ax.axhline(
                sign * limit,
                color=LIMIT_COLOUR,
                ls=":",
                lw=1.0,
                label="limit" if sign > 0 else None,
            )
    elif math.isfinite(limit):
        # Drawn to scale, a far-off limit would flatten the speeds into a line: say it instead,
        # in the legend, which keeps clear of the curves.
        ax.plot(
            [],
            [],
            " ",
            label=f"limit \u00b1{limit:g} rad/s, off scale "
            f"(the fastest wheel reaches {100 * fastest / limit:.2g} % of it)",
        )
    mark_switches(ax, [event.t for event in result.events])
    # An engine that applies the drive shows the wheels as driven; the others, what they need.
    needed = "" if ENGINES[result.engine].sampled else " (needed)"
    ax.set_ylabel(f"wheels{needed} [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def rate_study_figure(study: RateStudy) -> Figure:
    """Penetration and final error against the sample rate, log-log.

    Left: the penetration depth with the distance travelled in one sample period next to each
    switch (the bound it should respect, without sensor error).  Right: the final distance to
    the goal and the deviation from the ideal controller's final position.  Each panel's two
    curves often coincide (the ideal run ends on the goal, so distance and deviation agree), so
    the first is drawn wide and pale under the second, which has open markers.  Runs that did not
    converge are ringed and named in the legend.
    """
    rates = study.rates
    fig = Figure(figsize=(12, 5), **figure_options())
    width, height = fig.get_size_inches()
    depth_ax = fig.add_axes((0.85 / width, 0.6 / height, 4.9 / width, 3.75 / height))
    error_ax = fig.add_axes((6.85 / width, 0.6 / height, 4.9 / width, 3.75 / height))

    penetration = study.column("penetration")
    step = study.column("contact_step")
    _loglog(depth_ax, rates, penetration, "o-", REGION_COLOUR, "penetration", under=True)
    _loglog(depth_ax, rates, step, "s--", LIMIT_COLOUR, "travel in one period at the switch")
    depth_ax.set_ylabel("depth into the region [m]")
    depth_ax.set_title("penetration", fontsize=TITLE_FONT)

    final = study.column("final_distance")
    _loglog(error_ax, rates, final, "o-", PATH_COLOUR, "to the goal", under=True)
    _loglog(
        error_ax,
        rates,
        study.column("final_deviation"),
        "^-",
        START_COLOUR,
        "from the ideal controller's end",
    )
    tolerance = study.scenario.goal.tolerance
    error_ax.axhline(tolerance, color=LIMIT_COLOUR, ls=":", lw=1.0, label="goal tolerance")
    # The ideal run's own final distance is usually far below the rest: named, not drawn.
    error_ax.plot(
        [],
        [],
        " ",
        label=f"ideal ({study.reference.engine}): {study.reference.final_distance:.2g} m",
    )
    error_ax.set_ylabel("final distance [m]")
    error_ax.set_title("final error", fontsize=TITLE_FONT)

    short = [k for k, point in enumerate(study.points) if point.status != "converged"]
    for ax, values in ((depth_ax, penetration), (error_ax, final)):
        if short:
            shown = [k for k in short if np.isfinite(values[k]) and values[k] > 0.0]
            statuses = sorted({study.points[k].status for k in short})
            ax.plot(
                rates[shown],
                values[shown],
                "o",
                ms=14,
                mfc="none",
                mec=END_COLOUR,
                mew=1.5,
                zorder=Z_MARKER,
                label=f"run ended {' / '.join(statuses)} at "
                + ", ".join(f"{rates[k]:g}" for k in short)
                + " Hz",
            )
        ax.set_xlabel("controller rate [Hz]")
        ax.grid(True, which="both", alpha=0.3)
    for ax in (depth_ax, error_ax):
        ax.legend(loc="best", fontsize=LEGEND_FONT)
    fig.suptitle(
        f"{study.scenario.name}: sampled engine against the sample rate "
        f"({len(rates)} rates, {rates.min():g} to {rates.max():g} Hz)",
        fontsize=TITLE_FONT,
        y=1 - 0.12 / height,
    )
    return fig


def _loglog(
    ax: Axes,
    x: FloatArray,
    y: FloatArray,
    style: str,
    colour: str,
    label: str,
    under: bool = False,
) -> None:
    """Plot ``y`` against ``x`` on log axes; zeros, which have no place there, are counted in the
    label (all zeros: a linear y axis).  ``under``: wide and pale, for a curve another may hide."""
    positive = np.isfinite(y) & (y > 0.0)
    zeros = int(np.count_nonzero(y == 0.0))
    if zeros:
        label = f"{label} (0 at {zeros} rate{'s' if zeros > 1 else ''})"
    look: dict[str, Any] = (
        {"lw": 4.0, "alpha": 0.4, "ms": 9}
        if under
        else {"lw": 1.2, "ms": 5, "mfc": "white", "mew": 1.2, "zorder": 2.5}
    )
    ax.set_xscale("log")
    if positive.any():
        ax.plot(x[positive], y[positive], style, color=colour, label=label, **look)
        ax.set_yscale("log")
    else:
        ax.plot(x, y, style, color=colour, label=label, **look)
