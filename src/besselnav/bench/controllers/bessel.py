"""``bessel``: the paper's controller and switching law as a per-sample controller.

It runs as the sampled engine (:mod:`besselnav.engines.sampled`) runs it, with distance-only
sensing: it sees its heading and the distance reading, never its position.

* **Reset.**  In the goal's frame (:class:`besselnav.core.frames.Goal`) it fits ``C(0)`` to the
  start pose (:meth:`besselnav.BesselController.fit`): ``G(theta0) C = X0`` (eq. 1).
* **Each sample** ``k``: the contact rule of the sampled engine
  (:class:`besselnav.avoidance.contact.ContactRule`, ideal sensor, no hysteresis) judges the
  reading: the first contact switches by eq. (6) (Theorem 1, Corollary 1) at the sensed heading,
  contacts are ignored while the reversal is carried out, a contact still approaching switches
  again, and switches faster than the samples end the run ``zeno``.  A switch whose ``C`` double
  precision cannot resolve ends it ``precision_lost`` (the engines' test), and a switch beyond
  ``max_switches`` ends it ``max_switches``.  Then it commands eq. (3), ``(u1, u2) = (H(theta) C, a
  theta)``.
* **Margin.**  A sampled robot sees the boundary only after crossing it, and then needs to brake
  before the reversed command takes effect: switching at the inflated regions' boundary would
  make every contact a collision.  So the law avoids the regions grown by ``contact_margin``
  (the paper's ``delta`` is the designer's choice): the reading it judges is
  ``reading - contact_margin``.  The default is one period's travel at the speed limit,
  ``max_speed T`` (0.1 m with the default limits): the least margin whose band no approach can
  cross between two samples.  It does not cover the braking distance (``max_speed^2 / (2
  a_max)``, 0.5 m), so a fast contact can still end in a collision; the grid below found the
  larger margins worse all the same.
* **End.**  At ``|theta - theta_goal| <= theta_stop`` it ends the run ``stopped``; the loop judges
  success by the distance, which it checks first.

Goal heading.  ``case.goal_theta`` (taken within pi of the start heading), or if None the rule:
``theta_goal = theta_start -+ offset`` (``offset`` = 1.5 rad), the sign whose first segment
``X(theta), theta0 -> 0``, is the shorter path (the more direct), from the closed form alone.

Time scale.  The path is a function of ``theta`` alone (``a`` sets how fast it is travelled), so
``a`` is chosen per case from the first segment: ``|u1| = |a| |w(theta)|`` with
``w = (H/a)(theta) C`` (eq. 3), so ``a = -min(max_speed / max|w|, max_turn_rate / |theta0|,
rate / 2)`` over ``theta`` in ``(0, theta0]`` makes the first segment respect the speed and turn
limits; the last term keeps ``1 + a T >= 1/2`` under zero-order hold.  After a switch the speed
is ``|beta|`` times larger; the loop then scales ``v`` and ``omega`` together, which keeps the
path.

Gains: ``N = 3`` terms and ``beta = -5`` (the paper's example, not tuned).  ``offset = 1.5`` rad
and ``contact_margin = max_speed T`` (0.1 m at the default limits) by the procedure of
:mod:`besselnav.bench.tuning` (30 held-out cases of each suite, seed 0, success share first,
then the median time of the successes), the same as the baselines': offsets 0.5, 1, 1.5, 2,
2.5, 3 rad x margins 0.1, 0.3, 0.6 m gave success shares
0.017 0.000 0.000 / 0.033 0.000 0.000 / 0.033 0.017 0.000 / 0.017 0.017 0.000 /
0.017 0.017 0.000 / 0.017 0.017 0.000: 2 of 60 at best, at 1 and at 1.5 rad with 0.1 m, the
median time choosing 1.5 rad (12.7 s against 18.4 s); none at a margin of 0.6 m.
"""

from __future__ import annotations

import math

import numpy as np

from ... import _validation as check
from ...avoidance.boundary import BoundaryRule, Rule
from ...controllers.fitted import SPEED_SLACK, FittedBessel
from ...core.basis import FloatArray
from ...core.controller import BesselController
from ..sensing import Readings
from .base import DISTANCE_ONLY, Task

#: Headings at which the first segment's speed and length are evaluated, per unit of log|theta|.
_GRID_PER_E = 200


class BesselNav(FittedBessel):
    """Bessel's controller with the sampled engine's contact rule (see the module docstring):
    :class:`besselnav.controllers.fitted.FittedBessel` with the benchmark's rules for its goal
    heading, its gain and its contact margin.

    Parameters
    ----------
    beta : float
        Forward-speed factor of eq. (6), < 0.
    terms : int
        ``N``, >= 3.
    offset : float
        Start heading offset (rad, > 0) of the goal-heading rule, for cases without a goal heading.
    a : float or None
        Fixed heading gain (1/s, < 0), or None for the per-case rule.
    contact_margin : float or None
        How far (m, >= 0) outside the regions the law switches; None for ``max_speed T``.
    theta_stop : float
        The run ends when ``|theta - theta_goal|`` reaches this, rad.
    max_switches : int
    depth_tolerance : float
        m, as in :class:`besselnav.SimulationSettings` (the ``precision_lost`` test).
    """

    name = "bessel"
    sensors = DISTANCE_ONLY

    def __init__(
        self,
        beta: float = -5.0,
        terms: int = 3,
        offset: float = 1.5,
        a: float | None = None,
        contact_margin: float | None = None,
        theta_stop: float = 1e-4,
        max_switches: int = 200,
        depth_tolerance: float = 1e-9,
    ) -> None:
        self.beta = check.negative("beta", beta)
        self.terms = check.integer_at_least("terms", terms, 3)
        self.offset = check.positive("offset", offset)
        self.fixed_a = None if a is None else check.negative("a", a)
        self.fixed_margin = (
            None if contact_margin is None else check.non_negative("contact_margin", contact_margin)
        )
        self.max_switches = check.integer_at_least("max_switches", max_switches, 0)
        self.depth_tolerance = check.positive("depth_tolerance", depth_tolerance)
        super().__init__(
            BesselController(a=-1.0, beta=beta, terms=terms),
            self._paper_rule,
            theta_stop=check.positive("theta_stop", theta_stop),
            stops=True,
        )
        self.over_speed, self.max_speed = 0, math.inf

    def _paper_rule(self, controller: BesselController, task: Task) -> Rule:
        return self.boundary_rule(controller)

    def boundary_rule(self, controller: BesselController) -> Rule:
        """What happens at a contact: the paper's rule."""
        return BoundaryRule(controller, self.max_switches, self.depth_tolerance)

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task``: the over-speed count cleared, the contact margin
        ``max_speed T`` (m; the task's speed limit and period) unless one was fixed, the path model
        back as the controller, then :meth:`besselnav.controllers.fitted.FittedBessel.reset` (the
        goal heading, the start fit, the gain of :meth:`time_scale`).

        Parameters
        ----------
        task : Task
            The run's start, goal, limits and rate.
        """
        self.over_speed, self.max_speed = 0, task.limits.max_speed
        if self.fixed_margin is None:
            self.margin = task.limits.max_speed * task.period
        else:
            self.margin = self.fixed_margin
        self.controller = self.path_model
        super().reset(task)

    def goal_heading(self, task: Task) -> float:
        """``task.goal_theta`` within pi of the start heading, or the offset rule's: the start
        heading -+ ``offset``, the sign whose first segment is the shorter path."""
        theta = task.start[2]
        if task.goal_theta is not None:
            return theta - _wrap(theta - task.goal_theta)
        best: tuple[float, float] | None = None
        for goal_theta in (theta - self.offset, theta + self.offset):
            from ...core.frames import Goal

            goal = Goal(task.goal[0], task.goal[1], goal_theta)
            local = goal.to_goal_frame(np.array([task.start[0], task.start[1]]))
            c = self.path_model.fit(float(local[0]), float(local[1]), theta - goal_theta)
            length, _ = first_segment(self.path_model, theta - goal_theta, c, self.theta_stop)
            if best is None or length < best[0]:
                best = (length, goal_theta)
        assert best is not None
        return best[1]

    def time_scale(self, task: Task, theta0: float, coefficients: FloatArray) -> BesselController:
        """``a = -min(max_speed / max|w|, max_turn_rate / |theta0|, rate / 2)`` over the first
        segment (module docstring), unless fixed."""
        a = self.fixed_a
        if a is None:
            _, top_speed = first_segment(self.path_model, theta0, coefficients, self.theta_stop)
            limits = task.limits
            a = -min(
                limits.max_speed / top_speed, limits.max_turn_rate / abs(theta0), task.rate / 2
            )
        return BesselController(a=-1.0 if a is None else a, beta=self.beta, terms=self.terms)

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The command ``(u1, u2)`` (m/s, rad/s) of
        :meth:`besselnav.controllers.fitted.FittedBessel.compute_command`, counting the samples
        whose ``|u1|`` exceeds the task's speed limit (the loop scales such a command down along its
        path).

        Parameters
        ----------
        readings : Readings
            The sample's readings, with its distance reading (m).

        Returns
        -------
        tuple of float
            ``(u1, u2)``: forward speed, m/s, and turn rate, rad/s.
        """
        u1, u2 = super().compute_command(readings)
        if abs(u1) > self.max_speed * (1.0 + SPEED_SLACK):
            self.over_speed += 1  # the loop scales (v, omega) down, keeping the path
        return u1, u2

    def counters(self) -> dict[str, int]:
        """Switches, and samples whose commanded speed exceeded the speed limit."""
        return {"switches": len(self.switches), "over_speed": self.over_speed}


def first_segment(
    shape: BesselController, theta0: float, c: FloatArray, theta_stop: float
) -> tuple[float, float]:
    """Length (m) and largest ``|w| = |u1 / a|`` (m) of the path ``X(theta)``, ``theta`` from
    ``theta0`` to ``theta_stop`` (sign of ``theta0``): ``|dX/d log|theta|| = |w|`` (eq. 3)."""
    s = np.linspace(math.log(abs(theta0)), math.log(theta_stop), 1 + _GRID_PER_E * 12)
    theta = math.copysign(1.0, theta0) * np.exp(s)
    w = np.abs(shape.forward_speed(theta, c) / shape.a)
    length = float(np.sum(0.5 * (w[1:] + w[:-1]) * -np.diff(s)))
    return length, float(np.max(w))


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)
