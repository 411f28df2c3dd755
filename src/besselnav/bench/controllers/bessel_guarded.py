"""``bessel-guarded``: ``bessel`` with the ``guarded`` avoidance mode (engines/guarded.py).

Everything but the decision at a contact and the contact margin is ``bessel``'s (:mod:`.bessel`):
the distance-only sensing, the goal-heading rule, the time scale ``a`` chosen per case so that
the first segment respects the limits, the contact rule, the gains (``N = 3``, ``beta = -5``).

* **At a contact** it asks :class:`besselnav.engines.guarded.GuardedRule` with the benchmark's
  speed limit ``max_speed``, checked at the switch (``|beta| |u1| <= max_speed``, ``|beta|`` at
  least :data:`SWITCH_MIN_BETA`): a cascade of switches is detected from the robot's own switches
  and broken (for ``N = 3`` by the choice of ``beta``), or ends the run ``cascade``.
* **Time scale per segment.**  At the start and after each switch ``a`` is chosen as ``bessel``
  chooses it at the start, from the segment's largest ``|w|``, with a 1 % margin (the grid's
  maximum can miss the true one): ``a = -min(0.99 max_speed / max|w|, max_turn_rate / |theta|,
  rate / 2)``, so that the whole new segment respects the speed and turn limits.  The path, a
  function of ``theta`` alone, does not change, and eq. (6) does not depend on ``a`` (it cancels
  from the speed equation); ``bessel`` leaves this to the loop, which scales ``v`` and ``omega``
  down together whenever the command exceeds the limit.
* **Braking margin.**  ``bessel`` switches at a fixed margin (one period's travel at the speed
  limit) and then needs ``v^2 / (2 a_max)`` to reverse: most of its collisions are that braking
  distance.  This one grows the margin by the braking distance of the *closing speed*
  ``c = (r_(k-1) - r_k) / T`` (the fall of the distance reading over the last period, clipped to
  ``[0, |v|]``: the clearance is 1-Lipschitz): ``margin + c T + c^2 / (2 a_max)``.  It uses only
  the reading and the known acceleration limit; passing a region side on (``c ~ 0``) costs
  nothing.
"""

from __future__ import annotations

import math

from ...core.controller import BesselController
from ...engines.boundary import Rule
from ...engines.guarded import GuardedRule
from ..sensing import Sensing
from ..world import Case, Limits
from .bessel import BesselNav, first_segment

#: Share of the speed limit a segment's time scale aims at.
SPEED_SHARE = 0.99
#: The least |beta| of a switch, a full reversal: with less the new segment turns back into the
#: region within a few samples, which the contact rule stops as ``zeno`` (seen on the suites).
SWITCH_MIN_BETA = 1.0


class BesselGuarded(BesselNav):
    """:class:`.bessel.BesselNav` whose boundary rule is the guarded one (module docstring)."""

    name = "bessel-guarded"

    def reset(self, case: Case, limits: Limits) -> None:
        super().reset(case, limits)
        self.deceleration = limits.max_acceleration
        self.previous_reading = math.inf
        if self.ending is None and self.fixed_a is None:
            self.time_scale(case.start[2] - self.goal.theta)

    def contact_reading(self, sensing: Sensing) -> float:
        reading, previous = sensing.reading, self.previous_reading
        self.previous_reading = reading
        closing = 0.0
        if math.isfinite(reading) and math.isfinite(previous):
            closing = min(max(0.0, (previous - reading) / sensing.period), abs(sensing.applied[0]))
        braking = closing * sensing.period + closing * closing / (2.0 * self.deceleration)
        return reading - self.margin - braking

    def boundary_rule(self, limits: Limits) -> Rule:
        self.limits = limits
        return GuardedRule(
            self.controller,
            self.max_switches,
            self.depth_tolerance,
            limits.max_speed,
            self.theta_stop,
            min_beta=SWITCH_MIN_BETA,
            whole_segment=False,
        )

    def after_switch(self, theta: float) -> None:
        # A new segment: its own time scale (module docstring).
        self.time_scale(theta)

    def time_scale(self, theta: float) -> None:
        """Choose ``a`` for the segment from goal-frame heading ``theta`` on: its largest speed
        :data:`SPEED_SHARE` of the limit (on ``first_segment``'s grid; the share covers the speed
        between grid points), its turn rate within the limit, ``1 + a T >= 1/2``."""
        limits = self.limits
        _, top = first_segment(self.controller, theta, self.coefficients, self.theta_stop)
        a = -min(
            SPEED_SHARE * limits.max_speed / top,
            limits.max_turn_rate / abs(theta),
            limits.rate / 2,
        )
        self.controller = BesselController(a=a, beta=self.beta, terms=self.terms)
        rule = self.boundary
        if isinstance(rule, GuardedRule):
            rule.controller = self.controller
