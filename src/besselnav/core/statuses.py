"""Every status a run can end with, spelled once.

Two kinds of run end with a status, and each kind reports a subset of this one vocabulary:

* a **simulation** (:func:`besselnav.simulate`, every engine, ``SimulationResult.status``):
  :data:`STATUS_NAMES`, in an order the batch kernel relies on (a status's number is its index);
* a **benchmark run** (:func:`besselnav.bench.loop.run_case`, ``bench.json``):
  :data:`BENCH_STATUSES`, the benchmark's four outcomes and the endings of Bessel's controllers.

:data:`MEANINGS` says what each status means; ``docs/statuses.md`` is the table for users.
"""

from __future__ import annotations

#: What each status means, one line each.
MEANINGS: dict[str, str] = {
    "converged": "theta_stop reached within the goal tolerance",
    "stopped": "theta_stop reached farther than the goal tolerance from the goal",
    "max_switches": "a boundary hit after the last switch allowed (max_switches)",
    "precision_lost": (
        "double precision no longer resolves the path to the depth tolerance (after many "
        "switches, or a state leaving double precision's range); the run ends at the last "
        "switch it could resolve"
    ),
    "singular": "a switch where [G; H] lost rank (batch engine)",
    "rejected": "a start the scenario refuses (batch engine)",
    "time_limit": "the sampled engine's time ran out: ten times the ideal controller's time",
    "zeno": (
        "the sampled robot's contacts came faster than its samples resolve them; it stopped "
        "rather than drive on into the region"
    ),
    "cascade": "the guarded reflex found its switches in a cascade it could not break",
    "stuck": (
        "no certified segment from the robot's pose (planned modes), or, in the benchmark, no "
        "progress towards the goal for stuck_time"
    ),
    "success": "the benchmark's goal reached: within goal_tolerance of the goal position",
    "collision": "the benchmark's robot entered a region (its clearance fell below zero)",
    "timeout": "the benchmark's time limit reached before the goal",
}

#: Every status a simulation can end with; its number (what the batch kernel returns) is its index.
STATUS_NAMES = (
    "converged",
    "stopped",
    "max_switches",
    "precision_lost",
    "singular",
    "rejected",
    "time_limit",
    "zeno",
    "cascade",
    "stuck",
)
(
    CONVERGED,
    STOPPED,
    MAX_SWITCHES,
    PRECISION_LOST,
    SINGULAR,
    REJECTED,
    TIME_LIMIT,
    ZENO,
    CASCADE,
    STUCK,
) = range(len(STATUS_NAMES))
#: The statuses a batch run can report (``BatchResult.status`` indexes them, ``sweep.json``
#: counts them): all but the sampled engine's own.
BATCH_STATUS_NAMES = STATUS_NAMES[:TIME_LIMIT]

#: Every status a benchmark run can end with: its four outcomes, then the endings of Bessel's
#: controllers (``stopped``: the heading reached ``theta_stop`` away from the goal).
BENCH_STATUSES = (
    "success",
    "collision",
    "timeout",
    "stuck",
    "zeno",
    "precision_lost",
    "max_switches",
    "stopped",
    "cascade",
)
#: The benchmark's summary columns: these outcomes, and ``other`` for every other status.
BENCH_OUTCOMES = ("success", "collision", "timeout", "stuck")

__all__ = [
    "BATCH_STATUS_NAMES",
    "BENCH_OUTCOMES",
    "BENCH_STATUSES",
    "MEANINGS",
    "STATUS_NAMES",
]
