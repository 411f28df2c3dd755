"""When a run through the loop ends, other than by its controller: one small rule each.

The loop asks a run's endings, in their order, at the top of every sample; the first that
answers ends the run with its status (:mod:`besselnav.core.statuses`).  The benchmark ends at the
goal position (:class:`GoalReached`), at its time limit (:class:`TimeLimit`, ``timeout``) or when
the robot makes no progress (:class:`Stuck`); the sampled engine when the true heading has settled
at the goal's (:class:`HeadingSettled`) or at ten times the ideal controller's time
(``time_limit``).  A new ending is one class with ``reset`` and ``check``.
"""

from __future__ import annotations

import math
from typing import Protocol

from .plants import Plant


class RunState(Protocol):
    """What an ending reads of a run (:class:`besselnav.loop.LoopRun`)."""

    @property
    def k(self) -> int:
        """The sample the run is at."""
        ...

    @property
    def period(self) -> float:
        """s."""
        ...

    @property
    def plant(self) -> Plant:
        """The robot's true state."""
        ...

    @property
    def controller(self) -> object:
        """The run's controller (:class:`HeadingSettled` asks whether it is ``final``)."""
        ...


class Ending(Protocol):
    """One rule that may end a run at the top of a sample."""

    def reset(self) -> None:
        """Prepare for a new run."""
        ...

    def check(self, run: RunState) -> str | None:
        """The status the run ends with at its current sample, or None."""
        ...


class GoalReached:
    """``success`` within ``tolerance`` (m) of the goal position ``goal`` (the heading is not
    judged)."""

    def __init__(self, goal: tuple[float, float], tolerance: float) -> None:
        self.goal, self.tolerance = goal, tolerance

    def reset(self) -> None:
        """Nothing to clear."""

    def check(self, run: RunState) -> str | None:
        """``"success"`` if the plant's true position is within ``tolerance`` of the goal, else
        None."""
        plant = run.plant
        distance = math.hypot(self.goal[0] - plant.x, self.goal[1] - plant.y)
        return "success" if distance <= self.tolerance else None


class TimeLimit:
    """``status`` once ``steps`` samples have been taken."""

    def __init__(self, steps: int, status: str = "timeout") -> None:
        self.steps, self.status = steps, status

    def reset(self) -> None:
        """Nothing to clear."""

    def check(self, run: RunState) -> str | None:
        """``status`` once the run is at sample ``steps`` or later, else None."""
        return self.status if run.k >= self.steps else None


class Stuck:
    """``stuck`` when the distance to ``goal`` has not fallen by ``progress`` (m) for ``time``
    (s).  A controller with no admissible command stops and is counted here once it stays
    stopped, not as a status of its own."""

    def __init__(self, goal: tuple[float, float], time: float, progress: float) -> None:
        self.goal, self.time, self.progress = goal, time, progress
        self.reset()

    def reset(self) -> None:
        """Forget the distance and the sample progress was last measured from."""
        self.anchor_distance, self.anchor_k = math.inf, 0

    def check(self, run: RunState) -> str | None:
        """``"stuck"`` once ``time`` (s) has passed since the distance to the goal last fell by
        ``progress`` (m) (measured from sample 0), else None."""
        plant = run.plant
        distance = math.hypot(self.goal[0] - plant.x, self.goal[1] - plant.y)
        if run.k == 0:
            self.anchor_distance, self.anchor_k = distance, 0
        elif distance <= self.anchor_distance - self.progress:
            self.anchor_distance, self.anchor_k = distance, run.k
        elif (run.k - self.anchor_k) * run.period >= self.time:
            return "stuck"
        return None


class HeadingSettled:
    """At the first sample where the true ``|theta - goal_theta| <= theta_stop`` while the
    controller drives its last segment (``controller.final``, True if it has none): ``converged``
    within ``tolerance`` (m) of the goal position, else ``stopped``."""

    def __init__(
        self, goal: tuple[float, float], goal_theta: float, theta_stop: float, tolerance: float
    ) -> None:
        self.goal, self.goal_theta = goal, goal_theta
        self.theta_stop, self.tolerance = theta_stop, tolerance

    def reset(self) -> None:
        """Nothing to clear."""

    def check(self, run: RunState) -> str | None:
        """``"converged"`` or ``"stopped"`` at the first settled sample (the class), else None."""
        plant = run.plant
        if abs(plant.theta - self.goal_theta) > self.theta_stop:
            return None
        if not getattr(run.controller, "final", True):
            return None
        distance = math.hypot(plant.x - self.goal[0], plant.y - self.goal[1])
        return "converged" if distance <= self.tolerance else "stopped"


__all__ = ["Ending", "GoalReached", "HeadingSettled", "Stuck", "TimeLimit"]
