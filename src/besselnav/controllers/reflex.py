"""The reflex at a contact: when a distance reading is a contact, and what the switching law of
eq. (6) makes of it (the contact -> zeno -> boundary rule -> switched sequence, written once).

:class:`ContactReflex` joins the contact rule (:class:`besselnav.avoidance.contact.ContactRule`: a
first contact from outside switches, contacts are ignored while the wheels carry out a switch's
reversal, a contact still approaching after it switches again, switches faster than the samples
end the run ``zeno``) and a boundary rule (:class:`besselnav.avoidance.boundary.BoundaryRule`, the
paper's eq. 6 with the engines' guards, or :class:`besselnav.avoidance.guarded.GuardedRule`, its
speed cap and cascade breaker): every Bessel controller of the package asks it at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..avoidance.boundary import Rule
from ..avoidance.contact import ContactRule, Decision
from ..core.basis import FloatArray
from ..core.switching import Solution

__all__ = ["ContactReflex", "Reaction", "Rule"]


@dataclass(frozen=True, slots=True)
class Reaction:
    """What a reading calls for: nothing (both None), a switch to ``solution`` (eq. 6), or the
    end of the run with status ``ending`` (``zeno``, ``max_switches``, ``precision_lost``, ...)."""

    solution: Solution | None = None
    ending: str | None = None


#: The reaction that changes nothing: no new coefficients, no end of the run.
NOTHING = Reaction()


class ContactReflex:
    """The contact rule and the boundary rule of one run (module docstring).

    Parameters
    ----------
    rule : Rule
        What happens at a contact that switches.
    hysteresis : float
        The contact rule's hysteresis, m.
    """

    def __init__(self, rule: Rule, hysteresis: float = 0.0) -> None:
        self.rule = rule
        self.contact = ContactRule(hysteresis)

    def judge(
        self,
        k: int,
        reading: float,
        theta: float,
        coefficients: FloatArray,
        switches: int,
        applied_speed: float,
    ) -> Reaction:
        """What the reading ``reading`` (m, already less any margin) at sample ``k`` calls for,
        at goal-frame heading ``theta`` with coefficients ``coefficients`` after ``switches``
        switches; ``applied_speed`` is the forward speed the robot moved at over the last period
        (m/s), whose sign a switch reverses: :meth:`decide`, then :meth:`switch`."""
        decision = self.decide(k, reading)
        if decision is None:
            return NOTHING
        if decision == "zeno":
            return Reaction(ending="zeno")  # the switches came faster than the samples
        return self.switch(reading, theta, coefficients, switches, applied_speed)

    def decide(self, k: int, reading: float) -> Decision:
        """The contact rule's decision on the reading ``reading`` at sample ``k``."""
        return self.contact.decide(k, reading)  # avoidance/contact.py

    def switch(
        self,
        reading: float,
        theta: float,
        coefficients: FloatArray,
        switches: int,
        applied_speed: float,
    ) -> Reaction:
        """At a contact that switches: eq. (6) at the measured heading (no root to polish:
        uncertainty 0), or the end of the run."""
        outcome = self.rule.at_hit(theta, coefficients, switches)
        if outcome.solution is None:
            return Reaction(ending=outcome.status)
        self.contact.switched(reading, applied_speed)
        return Reaction(solution=outcome.solution)

    def forget(self) -> None:
        """Start the contact rule afresh (a new approach: the next contact switches)."""
        self.contact = ContactRule(self.contact.hysteresis)

    def applied(self, k: int, speed: float, command: float) -> bool:
        """Note the forward speed ``speed`` applied at sample ``k`` for the commanded ``command``
        (m/s); whether a switch's reversal is still waiting to take effect."""
        contact = self.contact
        return bool(contact.braking) and contact.applied(k, speed, command)

    @property
    def braking(self) -> bool:
        """Whether a switch's reversal has not yet taken effect."""
        return bool(self.contact.braking)
