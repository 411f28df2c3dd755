"""The paper's example under both timings, exponential and time-optimal (``docs/timing.md``).

Usage (from the repository root)::

    python tools/timing_figure.py [--out docs/figures/timing-paper.png]

The segment: the paper's example, ``X(0) = [1.5, -5]``, ``theta(0) = 2``, N = 3, its first
segment to the goal (no obstacle), under the benchmark's limits (2 m/s, 3 rad/s, 4 m/s^2,
8 rad/s^2).  Rows: ``u1(t)``, ``u2(t)``, ``theta(t)`` and the share of each limit used; left
column the first 5 s on a linear time axis, right column the whole runs on a logarithmic one.
The exponential timing is ``u2 = a theta`` with the one ``a`` that keeps the segment within
the limits (:func:`besselnav.core.timing.exponential_gain`); the time-optimal one is
:func:`besselnav.core.timing.time_optimal` from rest to rest.  Prints both travel times.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from besselnav.core.basis import BESSEL
from besselnav.core.controller import BesselController
from besselnav.core.timing import (
    TimingLimits,
    exponential_gain,
    exponential_time,
    slope_series,
    time_optimal,
)
from besselnav.plots.style import LIMIT_COLOUR, PATH_COLOUR, SECONDARY_COLOUR, figure_options

ROOT = Path(__file__).resolve().parent.parent
LIMITS = TimingLimits(2.0, 3.0, 4.0, 8.0)
STOP = 1e-4  # rad: the benchmark's theta_stop, where the exponential run is ended
SHARES = ("speed", "turn rate", "acceleration", "turn acceleration")
SHARE_COLOURS = ("#1f77b4", "#2ca02c", "#d62728", "#9467bd")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs/figures/timing-paper.png")
    args = parser.parse_args()

    theta0 = 2.0
    c = BesselController(a=-1.0, terms=3).fit(1.5, -5.0, theta0)
    optimal = time_optimal(BESSEL, 3, c, theta0, 0.0, LIMITS)
    a = exponential_gain(BESSEL, 3, c, theta0, 0.0, LIMITS)
    series = slope_series(BESSEL, 3, c, theta0, 0.0)
    arrival = exponential_time(a, theta0, STOP)

    # Time-optimal: commands from the schedule; accelerations from the table's intervals.
    t_opt = np.concatenate((np.linspace(0.0, optimal.total_time, 4000), [optimal.total_time]))
    u1_opt, u2_opt = optimal.commands_at_time(t_opt)
    theta_opt = optimal.theta_at(t_opt)
    usage = optimal.limit_usage()
    t_mid = 0.5 * (optimal.times[:-1] + optimal.times[1:])

    # Exponential: theta = theta0 exp(a t), u2 = a theta, u1 = a w, w = theta f (eq. 3).
    t_exp = np.concatenate(([0.0], np.geomspace(1e-3, arrival, 4000)))
    theta_exp = theta0 * np.exp(a * t_exp)
    f, fp = series(theta_exp), series.deriv()(theta_exp)
    u1_exp, u2_exp = a * theta_exp * f, a * theta_exp
    dw = theta_exp * f + theta_exp**2 * fp  # dw/ds, s = log|theta|
    exp_shares = {
        "speed": np.abs(u1_exp) / LIMITS.max_speed,
        "turn rate": np.abs(u2_exp) / LIMITS.max_turn_rate,
        "acceleration": np.abs(a**2 * dw) / LIMITS.max_acceleration,
        "turn acceleration": np.abs(a**2 * theta_exp) / LIMITS.max_turn_acceleration,
    }

    fig, axes = plt.subplots(4, 2, figsize=(11, 11), sharex="col", **figure_options())
    opt_label = f"time-optimal: {optimal.total_time:.2f} s to the goal, at rest"
    exp_label = f"exponential, a = {a:.4f} 1/s: {arrival:.0f} s to theta = {STOP:g} rad"
    for column in (0, 1):
        u1_ax, u2_ax, theta_ax, share_ax = axes[:, column]
        for ax, values, bound in (
            (u1_ax, (u1_opt, u1_exp), LIMITS.max_speed),
            (u2_ax, (u2_opt, u2_exp), LIMITS.max_turn_rate),
            (theta_ax, (theta_opt, theta_exp), None),
        ):
            ax.plot(t_opt, values[0], color=PATH_COLOUR, lw=1.4, label=opt_label)
            ax.plot(t_exp, values[1], color=SECONDARY_COLOUR, lw=1.4, label=exp_label)
            if bound is not None:
                for level in (-bound, bound):
                    ax.axhline(level, color=LIMIT_COLOUR, ls=":", lw=0.9)
            ax.grid(alpha=0.3)
        for name, colour in zip(SHARES, SHARE_COLOURS, strict=True):
            share_ax.plot(t_mid, usage[name], color=colour, lw=1.3, label=name)
            share_ax.plot(t_exp, exp_shares[name], color=colour, lw=1.0, ls="--")
        share_ax.set_ylim(0.0, 1.08)
        share_ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("u1, forward speed (m/s)")
    axes[1, 0].set_ylabel("u2 = theta', turn rate (rad/s)")
    axes[2, 0].set_ylabel("theta, heading to the goal's (rad)")
    axes[3, 0].set_ylabel("share of each limit used")
    axes[3, 0].set_xlim(0.0, 5.0)
    axes[3, 0].set_xlabel("t (s)")
    axes[3, 1].set_xscale("log")
    axes[3, 1].set_xlim(1e-2, 1.5 * arrival)
    axes[3, 1].set_xlabel("t (s), logarithmic")
    axes[0, 0].set_title("the first 5 s", fontsize=9)
    axes[0, 1].set_title("the whole runs", fontsize=9)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=9, bbox_to_anchor=(0.5, 0.965))
    handles, labels = axes[3, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        [f"{label} share" for label in labels],
        loc="lower center",
        ncol=4,
        fontsize=9,
        title="bottom row: solid time-optimal, dashed exponential",
        title_fontsize=9,
    )
    fig.suptitle(
        "Paper's example (X0 = [1.5, -5], theta0 = 2, N = 3) to the goal, limits 2 m/s, "
        "3 rad/s, 4 m/s^2, 8 rad/s^2 (dotted)",
        fontsize=10,
        y=0.995,
    )
    fig.subplots_adjust(left=0.09, right=0.98, top=0.905, bottom=0.125, hspace=0.12, wspace=0.18)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    print(f"time-optimal: {optimal.total_time:.4f} s from rest at theta = 2 to rest at the goal")
    print(f"exponential: a = {a:.6f} 1/s, {arrival:.2f} s to |theta| = {STOP:g} rad")


if __name__ == "__main__":
    main()
