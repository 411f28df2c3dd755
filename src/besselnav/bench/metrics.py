"""How the benchmark scores a run's time, as its users compare it.

* ``time_ratio``: the time to goal over the optimal time ``t_opt = L / v_max``, ``L`` the case's
  shortest collision-free path (``besselnav.bench.shortest``) and ``v_max`` the robot's speed
  limit: 1 would be the shortest path driven at full speed all the way.
* ``score``: the BARN Challenge's navigation score (ICRA BARN Challenge, since 2024),
  ``success x t_opt / clip(t, 2 t_opt, 8 t_opt)``: 0 for a failed run, 0.5 (its largest value)
  for a success within twice the optimal time, falling to 0.125 at eight times it and beyond.
"""

from __future__ import annotations

import math

__all__ = ["SCORE_BEST", "optimal_time", "score", "time_ratio"]

#: The largest score a run can have (a success within twice the optimal time).
SCORE_BEST = 0.5


def optimal_time(shortest: float, max_speed: float) -> float:
    """``t_opt = shortest / max_speed``, s: the shortest path (m) at the speed limit (m/s); nan
    where either is not a finite positive number (no route, no limit)."""
    if not (0.0 < shortest < math.inf and 0.0 < max_speed < math.inf):
        return math.nan
    return shortest / max_speed


def time_ratio(time: float, shortest: float, max_speed: float) -> float:
    """``time / t_opt``: the time to goal (s) over the optimal time; nan where ``t_opt`` is."""
    return time / optimal_time(shortest, max_speed)


def score(success: bool, time: float, shortest: float, max_speed: float) -> float:
    """The BARN score ``success x t_opt / clip(time, 2 t_opt, 8 t_opt)``, in ``[0, 0.5]``; nan
    where ``t_opt`` is (the case has no route to score against)."""
    best = optimal_time(shortest, max_speed)
    if math.isnan(best):
        return math.nan
    if not success:
        return 0.0
    return best / min(max(time, 2.0 * best), 8.0 * best)
