"""What happens when the robot reaches a region's boundary: one decision, for every engine and
controller.

:class:`BoundaryRule` is the paper's rule (Theorem 1): at a hit, switch by eq. (6), unless the run
must end there, and then with which status: ``max_switches`` when the switches allowed are used up,
``precision_lost`` when the hit's place or the closed form after the switch is no longer resolved to
the depth tolerance.  The hybrid loop (:mod:`besselnav.engines.hybrid`, for the analytic and ode
engines) and the sampled engine (:mod:`.sampled`) ask it; the batch kernel (:mod:`.batch.hybrid`)
compiles the same two tests, :func:`.rules.before_switch` and
:func:`.rules.after_switch`, so the three decide alike (``tests/test_kernel_parity.py``).

*When* a sampled robot is at a boundary (a distance reading, with hysteresis and braking) is the
contact rule's question (:mod:`.contact`); *what then* is this one's.  A new avoidance strategy
is a new rule with this interface (:class:`Rule`), named in :data:`besselnav.engines.AVOIDANCE`;
:func:`besselnav.engines.modes.rule_for` builds the one a scenario's ``avoidance`` names
(``"paper"``: this one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.rules import (
    STATUS_NAMES,
    SWITCH,
    after_switch,
    before_switch,
    hit_rounding,
    position_rounding,
)
from ..core.switching import Solution


@dataclass(frozen=True, slots=True)
class Outcome:
    """What a boundary hit leads to: eq. (6)'s solution, or the status that ends the run there
    (``solution`` None)."""

    solution: Solution | None
    status: str | None = None


class Rule(Protocol):
    """What the engines ask at a boundary hit: :class:`BoundaryRule`'s two methods."""

    def at_hit(
        self, theta: float, coefficients: FloatArray, switches: int, hit_uncertainty: float = 0.0
    ) -> Outcome:
        """The outcome of a hit at heading ``theta`` (rad, goal frame) with coefficients
        ``coefficients`` (shape ``(N,)``) after ``switches`` switches, ``hit_uncertainty`` (m)
        the hit's own (:meth:`BoundaryRule.at_hit`)."""
        ...

    def root_uncertainty(self, theta: float, coefficients: FloatArray) -> float:
        """How far (m) the place of a polished root at ``theta`` (rad) is unknown
        (:meth:`BoundaryRule.root_uncertainty`)."""
        ...


@dataclass(frozen=True, slots=True)
class BoundaryRule:
    """The paper's switching at a boundary, with the guards every engine applies.

    Parameters
    ----------
    controller : BesselController
        Its switching law (eq. 6) and ``beta``.
    max_switches : int
        Switches allowed; the hit after the last one ends the run ``max_switches``.
    depth_tolerance : float
        m: how deep a hit the engines certify (:class:`besselnav.SimulationSettings`).
    """

    controller: BesselController
    max_switches: int
    depth_tolerance: float

    def at_hit(
        self, theta: float, coefficients: FloatArray, switches: int, hit_uncertainty: float = 0.0
    ) -> Outcome:
        """The outcome of a hit at heading ``theta`` (goal frame) with coefficients ``C``, after
        ``switches`` switches; ``hit_uncertainty`` (m) as :func:`.rules.before_switch` takes it.

        Raises :class:`besselnav.core.switching.SingularSwitchError` where ``[G; H]`` lost rank.
        """
        depth = self.depth_tolerance
        code = before_switch(switches, self.max_switches, hit_uncertainty, depth)
        if code != SWITCH:
            return Outcome(None, STATUS_NAMES[code])
        solution = self.controller.switch_solution(theta, coefficients)  # eq. (6)
        rounding = closed_form_rounding(self.controller, theta, solution.coefficients)
        code = after_switch(rounding, depth)
        if code != SWITCH:
            return Outcome(None, STATUS_NAMES[code])
        return Outcome(solution)

    def root_uncertainty(self, theta: float, coefficients: FloatArray) -> float:
        """How far (m) the place of a polished root at ``theta`` is unknown
        (:func:`.rules.hit_rounding`): the ``hit_uncertainty`` of an exact engine's hit."""
        controller = self.controller
        row = controller.basis.velocity_row(np.array([theta]), controller.terms)[0]
        return hit_rounding(float(row @ coefficients), controller.beta, math.log(abs(theta)))


def closed_form_rounding(
    controller: BesselController, theta: float, coefficients: FloatArray
) -> float:
    """Rounding error (m) to expect in ``X = G(theta) C`` (:func:`.rules.position_rounding`).

    Once that approaches the depth tolerance no hit can be certified, and a hit found at that
    level would be noise.  Along a segment it is largest where the segment starts.
    """
    terms = np.abs(controller.basis.position_matrix(theta, controller.terms)) @ np.abs(coefficients)
    return position_rounding(float(np.max(terms)))
