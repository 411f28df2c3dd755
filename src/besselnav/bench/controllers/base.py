"""What the benchmark asks of a controller: the loop's protocol, and what it is given."""

from __future__ import annotations

import math
from typing import Protocol

from ...loop.protocols import Task
from ...loop.sensors import DISTANCE_ONLY, POSE_AND_REGIONS, Pose3, Readings

__all__ = ["DISTANCE_ONLY", "POSE_AND_REGIONS", "Controller", "Pose3", "Readings", "Task", "wrap"]


class Controller(Protocol):
    """A per-sample controller of the benchmark: :class:`besselnav.loop.Controller`, and whether
    it is given the map.

    Attributes
    ----------
    name : str
        The name the benchmark knows it by (``"polar"``, ``"dwa"``, ...).
    sensors : tuple of str
        The sensors it reads (:func:`besselnav.bench.loop.sensors_for`): ``("pose",
        "surroundings", "distance")`` for the controllers that know their pose and the regions
        within sensing range; ``("heading", "distance")`` for a distance-only controller.
    map_given : bool
        Whether it is given the whole map at the start (``task.regions``).
    ending : str or None
        None while it runs; set by :meth:`compute_command` to the name of its own ending
        (e.g. ``"zeno"``) when it cannot go on, which ends the run with that status.
    """

    @property
    def name(self) -> str:
        """The name the benchmark knows it by."""
        ...

    @property
    def sensors(self) -> tuple[str, ...]:
        """The names of the sensors it reads."""
        ...

    @property
    def map_given(self) -> bool:
        """Whether it is given the whole map at the start (``task.regions``)."""
        ...

    ending: str | None

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task`` (clears every counter)."""
        ...

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The command ``(v, omega)`` (m/s, rad/s) for the sample of ``readings``."""
        ...

    def counters(self) -> dict[str, int]:
        """The controller's own counts for the run so far (e.g. ``{"switches": 2}``)."""
        ...


def wrap(angle: float) -> float:
    """``angle`` (rad) wrapped into ``(-pi, pi]``."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
