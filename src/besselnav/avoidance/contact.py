"""When a sampled robot at a region's boundary switches by eq. (6), and when it must stop instead.

The paper's law switches when the robot reaches a boundary, ``phi(X) = 0`` (eq. 4, Theorem 1).
A robot's computer sees the boundary only through distance readings taken once a sample, so it
needs a rule for what a reading at or below zero (a *contact*) means.  :class:`ContactRule` is
that rule, in one place: the sampled engine asks it at every sample, and the per-step loop that
the tests hold the engine to writes the same rule out independently.

The rule, for readings ``r_k`` (``<= 0`` is a contact; ``nan`` is no reading, ``+inf`` is out of
range) and the sensor's hysteresis ``h >= 0``:

1. **First contact.**  The rule starts *armed*.  An armed contact switches: the robot came to the
   boundary from outside.  The switch disarms it.
2. **Braking.**  A switch reverses the commanded forward speed ``u1``, but wheels with an
   acceleration limit need some samples to reverse it.  Until the applied speed has left the sign
   it had before the switch (or the command itself has returned to that sign), contacts are
   ignored: another switch would only send the command back into the region.  The lowest reading
   of the contact so far is its *floor*; the reading when the reversal takes effect starts the
   *peak*.
3. **Still approaching.**  After that, a contact whose reading has not risen above the peak since
   the reversal, less ``h``, means the robot is moving into the region again (after a cusp of its
   path, say), and it switches again; otherwise the reading raises the peak.  A reading above
   ``h`` re-arms the rule: the robot has left.
4. **Zeno.**  If such a contact comes at the first sample after a reversal took effect (the
   reversal did not take the robot out at all), or below the contact's floor less ``h`` (the
   switches let it sink deeper), the switches come faster than the sample rate resolves them:
   the robot must stop, and the run ends ``zeno``.  With ``|beta| < 1`` the ideal switching law
   has exactly such an accumulation of switches (a Zeno point: the analytic engine finds the switch
   headings converging).

So the robot never drives on into a region: every sample in contact after the reversal either
rises above the peak or switches, and it can sink below its first contact only by one sample's
travel before it stops.  The hysteresis is for noise: a reading that falls within ``h`` of its
peak, or crosses the boundary within ``h`` after leaving, is taken for noise and switches nothing
(the default is five standard deviations of the sensor's noise, 0 without noise).  A missing
reading neither switches, re-arms nor moves the peak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core.basis import FloatArray

Decision = Literal["switch", "zeno"] | None


@dataclass
class ContactRule:
    """The state of the contact rule of this module, for one run.

    Parameters
    ----------
    hysteresis : float
        The distance sensor's hysteresis ``h``, m, ``>= 0``.
    """

    hysteresis: float
    #: True until the first switch, and again once a reading above the hysteresis came after one.
    armed: bool = True
    #: While a switch's reversal has not taken effect: the sign of the speed before it; else 0.
    braking: float = 0.0
    #: Highest reading since the last reversal took effect, m.
    peak: float = -math.inf
    #: Lowest reading of the current contact, m.
    floor: float = math.inf
    #: The sample at which the last reversal took effect.
    reversed_at: int = -2

    def decide(self, k: int, reading: float) -> Decision:
        """What the reading ``reading`` (m) at sample ``k`` calls for: a switch, a stop, or nothing.

        Call :meth:`switched` after carrying out a switch, and :meth:`applied` once the sample's
        speed is known.
        """
        if self.braking:
            if not math.isnan(reading):
                self.floor, self.peak = min(self.floor, reading), reading
            return None
        if not self.armed and reading > self.hysteresis:
            self.armed = True
        if not reading <= 0.0:  # no contact; nan (no reading) compares False
            if not self.armed and not math.isnan(reading):
                self.peak = max(self.peak, reading)
            return None
        if self.armed:
            self.floor = reading
            return "switch"
        if reading > self.peak - self.hysteresis:
            self.peak = max(self.peak, reading)
            return None
        if k == self.reversed_at + 1 or reading < self.floor - self.hysteresis:
            return "zeno"
        return "switch"

    def switched(self, reading: float, speed_before: float) -> None:
        """Note a switch at a sample with reading ``reading``; ``speed_before`` is the applied
        forward speed (m/s) until then, whose sign the switch reverses."""
        self.armed = False
        self.braking = math.copysign(1.0, speed_before)
        self.floor = min(self.floor, reading)
        self.peak = reading

    def applied(self, k: int, speed: float, command: float) -> bool:
        """Note the forward speed applied at sample ``k`` and the commanded one (m/s); returns
        whether a switch's reversal is still waiting to take effect."""
        if self.braking and (
            math.copysign(1.0, speed) != self.braking or speed == 0.0 or command * self.braking > 0
        ):
            self.braking = 0.0
            self.reversed_at = k
        return bool(self.braking)

    # -- many samples at once (the sampled engine's chunks) ------------------------------------

    def first_decision(self, readings: FloatArray) -> tuple[int, int]:
        """For readings of consecutive samples in which nothing else happens (not braking):
        the index of the first that calls for a switch or a stop (``len(readings)`` if none),
        and the index of the first that re-arms the rule (``len(readings)`` if none, -1 if armed).
        """
        n = len(readings)
        if self.braking:
            raise RuntimeError("contact rule: a reversal is under way; take samples one by one")
        with np.errstate(invalid="ignore"):
            contact = readings <= 0.0  # nan compares False
            rearm_at = -1
            if not self.armed:
                far = readings > self.hysteresis
                rearm_at = int(np.argmax(far)) if far.any() else n
                # Before re-arming, a contact counts only below the running peak less h (fmax: a
                # missing reading leaves the peak alone).
                peak = np.fmax.accumulate(np.concatenate([[self.peak], readings[:-1]]))
                again = contact & (readings <= peak - self.hysteresis)
                contact[: rearm_at + 1] = again[: rearm_at + 1]
        first = int(np.argmax(contact)) if contact.any() else n
        return first, rearm_at

    def advance(self, readings: FloatArray, rearm_at: int) -> None:
        """Take readings that :meth:`first_decision` found call for nothing (``rearm_at`` as it
        returned, for these readings' start)."""
        if self.armed:
            return
        if rearm_at < len(readings):
            self.armed = True
        elif len(readings):
            self.peak = float(np.fmax.reduce(readings, initial=self.peak))
