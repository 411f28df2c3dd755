"""
The switching law: what eq. (6) does to the commands
=====================================================

When the robot reaches the avoidance region's boundary, the coefficients ``C`` are solved again
(eq. 6) so that the position is continuous and the forward speed ``u1`` is multiplied by
``beta < 0``: the robot reverses. The heading is not touched: ``u2 = a theta`` decays the same
way before and after the switch, so ``theta(t) = theta0 exp(a t)`` throughout.

The clearance (distance to the region's boundary, negative inside) touches zero at the switch
and stays positive after it.
"""

import matplotlib.pyplot as plt
import numpy as np

import besselnav as bn

result = bn.simulate(bn.paper_scenario())
(switch,) = result.events
print(f"switch at theta = {switch.theta:.5f} rad, t = {switch.t:.0f} s")
print(
    f"u1 before {switch.u1_before:.4g} m/s, after {switch.u1_after:.4g} m/s, "
    f"ratio {switch.u1_after / switch.u1_before:.6g} (beta = {result.scenario.controller.beta})"
)

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
hours = result.t / 3600.0
axes[0].plot(hours, 1e3 * result.u1)
axes[0].set_ylabel("u1 [mm/s]")
axes[1].plot(hours, result.theta, label="theta")
theta0 = result.theta[0]
axes[1].plot(
    hours, theta0 * np.exp(result.scenario.controller.a * result.t), "--", label="theta0 exp(a t)"
)
axes[1].set_ylabel("heading [rad]")
axes[1].legend()
axes[2].plot(hours, result.clearance)
axes[2].axhline(0.0, color="grey", lw=0.8)
axes[2].set_ylabel("clearance [m]")
axes[2].set_xlabel("t [h]")
for ax in axes:
    ax.axvline(switch.t / 3600.0, color="tab:red", lw=0.8)
fig.suptitle("The paper's example: the switch (red) reverses u1, not the heading")
