"""The Bessel controllers on the paper's exponential timing, ``theta' = a theta`` (eq. 3): the
benchmark runs them only when named, to compare the timings in one run (the controllers'
default is the time-optimal timing, :mod:`besselnav.controllers.timed`; docs/timing.md)."""

from __future__ import annotations

from typing import Any

from ...controllers.planned import PlannedBessel
from ...controllers.sensed import SensedBessel


class PlannedExponential(PlannedBessel):
    """``bessel-planned-exponential``: ``bessel-planned`` on the paper's exponential timing."""

    name = "bessel-planned-exponential"

    def __init__(self, **gains: Any) -> None:
        super().__init__(timing="exponential", **gains)


class GuardedExponential(SensedBessel):
    """``bessel-guarded-exponential``: ``bessel-guarded`` on the paper's exponential timing."""

    name = "bessel-guarded-exponential"

    def __init__(self, **gains: Any) -> None:
        super().__init__(timing="exponential", **gains)
