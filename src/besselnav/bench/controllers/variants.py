"""The Bessel controllers on the time-optimal timing (:mod:`besselnav.controllers.timed`): the
benchmark runs them only when named, to compare the timings in one run (the controllers' default
is the paper's exponential timing, ``theta' = a theta``, eq. 3; docs/timing.md says why)."""

from __future__ import annotations

from typing import Any

from ...controllers.planned import PlannedBessel
from ...controllers.sensed import SensedBessel


class PlannedTimeOptimal(PlannedBessel):
    """``bessel-planned-time-optimal``: ``bessel-planned`` on the time-optimal timing."""

    name = "bessel-planned-time-optimal"

    def __init__(self, **gains: Any) -> None:
        super().__init__(timing="time-optimal", **gains)


class GuardedTimeOptimal(SensedBessel):
    """``bessel-guarded-time-optimal``: ``bessel-guarded`` on the time-optimal timing."""

    name = "bessel-guarded-time-optimal"

    def __init__(self, **gains: Any) -> None:
        super().__init__(timing="time-optimal", **gains)
