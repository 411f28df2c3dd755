"""The README's figure: the paper's example (its Fig. 5) and the planned mode through clutter.

Usage (from the repository root)::

    python docs/figures/readme_figure.py [--out docs/figures/readme.png]

Left, the paper's example as the paper draws it in Fig. 5: Bessel's controller with the exact
basis (analytic engine) meets the avoidance region, switches once by eq. (6), reverses and
converges to the goal. Right, ``examples/planned-clutter.toml`` under the planned avoidance mode
(docs/avoidance.md): certified closed-form segments along a route between five circles, no
switch. Each panel is drawn by :func:`besselnav.plots.trajectory.plot_path`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, never a window
import matplotlib.pyplot as plt

import besselnav as bn
from besselnav.io.scenario_file import load_scenario
from besselnav.plots.trajectory import plot_path

ROOT = Path(__file__).resolve().parent.parent.parent


def draw(out: Path) -> None:
    """Run both scenarios and write the two-panel figure to ``out`` (PNG, 110 dpi)."""
    paper = bn.simulate(bn.paper_scenario())
    planned = bn.simulate(load_scenario(ROOT / "examples" / "planned-clutter.toml"))
    fig, axes = plt.subplots(1, 2, figsize=(9, 5.4))
    titles = (
        "The paper's example (its Fig. 5): one switch, then the goal",
        "planned-clutter: certified segments between five circles",
    )
    for ax, result, title in zip(axes, (paper, planned), titles, strict=True):
        plot_path(result, ax)
        ax.set_title(
            f"{title}\n{result.status}, {result.switches} switch{'es' * (result.switches != 1)}, "
            f"{result.path_length:.2f} m, {result.final_distance:.1e} m from the goal",
            fontsize=9,
        )
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.2, top=0.88, wspace=0.2)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "readme.png")
    args = parser.parse_args()
    draw(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
