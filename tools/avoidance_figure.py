"""The trap examples under the ``paper`` and ``guarded`` avoidance modes (``docs/avoidance.md``).

Usage (from the repository root)::

    python tools/avoidance_figure.py [--out docs/figures/avoidance-traps.png]

Each panel is one run of the analytic engine, drawn by :func:`besselnav.plots.trajectory.plot_path`
(regions, path, switch points, an inset near the goal), titled with the mode, the status, the
number of switches and the largest forward speed after a switch.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import matplotlib.pyplot as plt

import besselnav as bn
from besselnav.io.scenario_file import load_scenario
from besselnav.plots.trajectory import plot_path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ("zeno-trap", "two-circles")
MODES = ("paper", "guarded")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs/figures/avoidance-traps.png")
    args = parser.parse_args()
    fig, axes = plt.subplots(len(EXAMPLES), len(MODES), figsize=(10, 11.5))
    for row, name in enumerate(EXAMPLES):
        scenario = load_scenario(ROOT / "examples" / f"{name}.toml")
        for column, mode in enumerate(MODES):
            result = bn.simulate(dataclasses.replace(scenario, avoidance=mode))
            ax = axes[row, column]
            plot_path(result, ax)
            fastest = max((abs(e.u1_after) for e in result.events), default=0.0)
            ax.set_title(
                f"{name}, avoidance = {mode!r}\n{result.status}, {result.switches} switches, "
                f"largest |u1| after a switch {fastest:.3g} m/s",
                fontsize=9,
            )
    fig.subplots_adjust(hspace=0.55, wspace=0.3, bottom=0.1, top=0.94)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
