"""What the loop asks of a controller of the benchmark."""

from __future__ import annotations

import math
from typing import Literal, Protocol

from ..sensing import Sensing
from ..world import Case, Limits

Pose3 = tuple[float, float, float]


class Controller(Protocol):
    """A per-sample controller run by :func:`besselnav.bench.loop.run_case`.

    Attributes
    ----------
    name : str
        The name the benchmark knows it by (``"polar"``, ``"dwa"``, ...).
    senses : {"regions", "distance"}
        ``"regions"``: the true pose and the regions within sensing range;
        ``"distance"``: the heading and the distance reading only (the position is hidden).
    ending : str or None
        None while the controller runs; set by :meth:`command` to the name of its own ending
        (e.g. ``"zeno"``) when it cannot go on, which ends the run with that status.
    """

    name: str
    senses: Literal["regions", "distance"]
    ending: str | None

    def reset(self, case: Case, limits: Limits) -> None:
        """Prepare for a run of ``case`` under ``limits`` (clears every counter)."""
        ...

    def command(self, t: float, pose: Pose3, sensing: Sensing) -> tuple[float, float]:
        """The command ``(v, omega)`` (m/s, rad/s) at time ``t`` (s) and pose ``(x, y, theta)``
        (m, m, rad, world frame; ``x = y = nan`` for a distance-only controller)."""
        ...

    def counters(self) -> dict[str, int]:
        """The controller's own counts for the run so far (e.g. ``{"switches": 2}``)."""
        ...


def wrap(angle: float) -> float:
    """``angle`` (rad) wrapped into ``(-pi, pi]``."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
