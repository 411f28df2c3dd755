"""
Avoidance modes in clutter: paper, guarded and planned
======================================================

The same five circles between the start and the goal, under the three avoidance modes of
``[controller] avoidance``: ``"paper"``, the paper's switching law (distance only), bounces off
the first circle and comes back round after a long excursion; ``"guarded"`` caps the speed after
a switch and breaks cascades; ``"planned"`` knows the map and drives closed-form segments
certified clear of every circle, along a route between them, with no switch.
"""

import dataclasses
from importlib.resources import files

import matplotlib.pyplot as plt

import besselnav as bn
from besselnav.plots.trajectory import plot_path

clutter = bn.load_scenario(
    files("besselnav") / "examples" / "planned-clutter.toml"
)  # ships with besselnav

fig, axes = plt.subplots(1, 3, figsize=(12, 5.2))
for ax, mode in zip(axes, ("paper", "guarded", "planned"), strict=True):
    result = bn.simulate(dataclasses.replace(clutter, avoidance=mode))
    plot_path(result, ax)
    ax.set_title(
        f"avoidance = {mode!r}\n{result.status}, {result.switches} "
        f"switch{'es' * (result.switches != 1)}, path {result.path_length:.1f} m",
        fontsize=10,
    )
    print(
        f"{mode:8s} {result.status:10s} switches {result.switches:2d}, "
        f"path {result.path_length:6.2f} m"
    )
fig.subplots_adjust(bottom=0.2, wspace=0.3)
