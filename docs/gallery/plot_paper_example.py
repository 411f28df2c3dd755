"""
The paper's example: exact and small-angle controllers
=======================================================

The example of the paper: the robot starts at ``(1.5, -5)`` m heading 2 rad, the goal is the
origin, and one circular avoidance region lies across the path. The exact controller (Bessel
basis, eq. 3), computed in closed form, meets the region, switches by eq. (6) (the forward speed
multiplied by ``beta = -5``), reverses and converges (the paper's Fig. 5). The small-angle
controller of Corollary 2, whose motion only the ode engine can show, switches too but stops
short of the goal (the paper's Fig. 4): from a start heading of 2 rad its polynomial model is far
from its motion.
"""

import matplotlib.pyplot as plt

import besselnav as bn
from besselnav.plots.trajectory import plot_path

exact = bn.simulate(bn.paper_scenario())
approx = bn.simulate(bn.paper_scenario(basis="small-angle", engine="ode"))

fig, axes = plt.subplots(1, 2, figsize=(9, 5.4))
for ax, result, name in zip(
    axes, (exact, approx), ("exact (Fig. 5)", "small-angle (Fig. 4)"), strict=True
):
    plot_path(result, ax)
    ax.set_title(
        f"{name}\n{result.status}, {result.final_distance:.2g} m from the goal", fontsize=10
    )
fig.subplots_adjust(bottom=0.2, wspace=0.25)

for result in (exact, approx):
    print(
        f"{result.basis:12s} {result.status:10s} switches {result.switches}, "
        f"final distance {result.final_distance:.3g} m"
    )
