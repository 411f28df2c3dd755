"""
The robot as hardware: the sampled engine against the closed form
=================================================================

``engine = "sampled"`` runs the controller as a robot's computer would: at a sample rate with
zero-order hold, through a differential drive with speed and acceleration limits, the unicycle
moving exactly on an arc between samples. On the paper's robot (``examples/paper-diffdrive``)
the final error is first order in the sample period while the drive's limits do not act: halving
the period halves the error.
"""

from importlib.resources import files

import matplotlib.pyplot as plt

import besselnav as bn

robot = bn.load_scenario(
    files("besselnav") / "examples" / "paper-diffdrive.toml"
)  # ships with besselnav
ideal = bn.simulate(robot.replace_settings(engine="analytic"))
rates = (5.0, 10.0, 20.0, 50.0)
runs = [bn.simulate(robot.replace_settings(rate=rate)) for rate in rates]

fig, (path, error) = plt.subplots(1, 2, figsize=(10, 4.5))
# Near the goal, in millimetres: the sampled runs end where the period's error leaves them.
path.plot(1e3 * ideal.x, 1e3 * ideal.y, color="black", lw=2.5, label="closed form")
for rate, run in zip(rates, runs, strict=True):
    path.plot(1e3 * run.x, 1e3 * run.y, lw=1, label=f"sampled, {rate:g} Hz")
    path.plot(1e3 * run.x[-1], 1e3 * run.y[-1], "o", color=path.lines[-1].get_color())
path.plot(0.0, 0.0, "k*", markersize=12, label="goal")
path.set_xlim(-1.0, 1.0)
path.set_ylim(-1.0, 1.0)
path.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0])
path.set_aspect("equal")
path.set_xlabel("x [mm]")
path.set_ylabel("y [mm]")
path.legend(fontsize=8, loc="upper left")
path.set_title("the last millimetre: where each run ends")
error.loglog(rates, [run.final_distance for run in runs], "o-")
error.set_xticks(rates, [f"{rate:g}" for rate in rates])
error.minorticks_off()
error.set_yticks([5e-5, 1e-4, 2e-4, 5e-4], ["5e-5", "1e-4", "2e-4", "5e-4"])
error.set_xlabel("sample rate [Hz]")
error.set_ylabel("final distance to the goal [m]")
error.set_title("the final error, first order in the period")
fig.tight_layout()

for rate, run in zip(rates, runs, strict=True):
    print(f"{rate:5.0f} Hz: {run.status}, final distance {run.final_distance:.3e} m")
