"""How a run goes through the loop: :class:`LoopSettings`, validated once, and when a command
acts under a latency (:func:`delay_samples`).

The settings say what the loop of :mod:`.run` does at each sample (the endings it asks, how it
checks the arcs for a collision, which rows it keeps, whether it guards double precision's range,
when a command acts); apart from the loop so that what builds a run (the engines, the benchmark,
the command line) reads them, and their rules, without the loop's state.

**Compute time as a deadline.**  Every call's time is kept; a call longer than the period has
missed its deadline (:attr:`.result.LoopResult.deadline_misses`).  With ``latency`` None (the
default) each command acts at once, from its own sample, whatever it cost.  With a latency
(``"measured"``: the call's own time ``c``; a number: that many seconds, for reproducible runs),
the command computed from sample ``k``'s readings acts only from the first sample boundary at or
after it is ready, sample ``k + ceil(c / T)`` (:func:`delay_samples`): a robot's base takes new
set-points at its sample ticks, so a command ready between two ticks waits for the next one.  A
call within the period therefore acts one sample late; one of 1.3 periods two samples late.  Until
then the command in force before it is held (the robot at rest before the first one), carried out
by the plant sample by sample as any command (limits, motion, the collision check of every arc);
the controller, busy, is called again only at the sample its command acts, with that sample's
readings (the sensors read every sample).  A latency of 0 gives the runs of None.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

from .. import _validation as check
from .endings import Ending
from .footprint import Rectangle

#: The lowest clearance of an immediate check is reported to this, m (the benchmark's).
REPORT_TOLERANCE = 1e-4
#: Below this share of a period a compute time counts as a whole number of periods: a fixed
#: latency of exactly ``n`` periods, written in seconds, acts ``n`` samples late despite rounding.
DELAY_ROUNDING = 1e-9

#: What ``LoopSettings.latency`` takes: None (commands act at once), ``"measured"`` (each call's
#: own time) or a fixed time, s.
Latency = float | Literal["measured"] | None


def check_latency(latency: object) -> Latency:
    """``latency`` if it is None, ``"measured"`` or a finite number of seconds >= 0 (a float);
    otherwise a :class:`besselnav._validation.ParameterError` naming ``latency``."""
    if latency is None or latency == "measured":
        return latency
    if isinstance(latency, bool) or not isinstance(latency, int | float):
        raise check.ParameterError(
            "latency", f"must be 'measured', 'none' or a time in seconds, got {latency!r}"
        )
    if not math.isfinite(latency) or latency < 0.0:
        raise check.ParameterError(
            "latency", f"must be a finite time >= 0 s (or 'measured', 'none'), got {latency!r}"
        )
    return float(latency)


def delay_samples(compute: float, period: float) -> int:
    """Samples after its own at which a command that took ``compute`` s acts, for the period
    ``period`` s: ``ceil(compute / period)``, the first sample boundary at or after it is ready
    (module docstring); 0 for an instant computation."""
    return max(0, math.ceil(compute / period - DELAY_ROUNDING))


@dataclass(frozen=True)
class LoopSettings:
    """How a run goes through the loop.

    Parameters
    ----------
    rate : float
        Control rate, Hz.
    endings : sequence of Ending
        Asked in order at the top of every sample (:mod:`.endings`).
    collision : {"deferred", "immediate"}
        How the arcs are checked (:mod:`.collision`).
    depth_tolerance : float
        m: an entry shallower than this may go unseen between samples; the deferred check
        resolves the lowest clearance to it too.
    report_tolerance : float
        m: the immediate check resolves the lowest clearance to this.
    stop_on_collision : bool
        End the run ``collision`` at the arc that entered a region (immediate check only).
    record_every : int
        Keep every this-many-th sample's row (and the rows at switches, with ``event_rows``).
    event_rows : bool
        At a sample where the controller's ``segment_index`` changes, keep the row before the change
        too (the same time twice, with the speeds before and after).
    guard_range : bool
        End ``precision_lost`` on the last state in range when the state leaves it.
    latency : None, "measured" or float
        When a command acts (module docstring): None, at once; ``"measured"``, after the call's
        measured time; a float, after that many seconds (>= 0) whatever the call took.
    clock : callable
        The clock that times the controller's calls, ns (an integer); a test injects its own.
    footprint : Rectangle, optional
        The robot's body (:mod:`.footprint`): the collision check judges it at the true pose
        against the regions less ``task.robot_radius``.  None (the default): the robot is the
        point among the regions as given (a disc of the radius they were grown by).
    """

    rate: float
    endings: Sequence[Ending] = ()
    collision: Literal["deferred", "immediate"] = "immediate"
    depth_tolerance: float = 1e-9
    report_tolerance: float = REPORT_TOLERANCE
    stop_on_collision: bool = False
    record_every: int = 1
    event_rows: bool = False
    guard_range: bool = False
    latency: Latency = None
    clock: Callable[[], int] = field(default=time.perf_counter_ns, repr=False, compare=False)
    footprint: Rectangle | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "latency", check_latency(self.latency))

    @property
    def period(self) -> float:
        """The control period ``1 / rate``, s."""
        return 1.0 / self.rate
