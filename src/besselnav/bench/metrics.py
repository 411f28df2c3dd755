"""How the benchmark scores a run's time, as its users compare it.

* ``time_ratio``: the time to goal over the optimal time ``t_opt = L / v_max``, ``L`` the case's
  shortest collision-free path (``besselnav.bench.shortest``) and ``v_max`` the robot's speed
  limit: 1 would be the shortest path driven at full speed all the way.
* ``score``: the BARN Challenge's navigation score (ICRA BARN Challenge, since 2024),
  ``success x t_opt / clip(t, 2 t_opt, 8 t_opt)``: 0 for a failed run, 0.5 (its largest value)
  for a success within twice the optimal time, falling to 0.125 at eight times it and beyond.
* 95 % intervals: Wilson's for a success rate, the bootstrap's (percentile) for a median; and
  :func:`paired`, the medians over the cases every compared controller solved.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import binomtest, bootstrap, wilcoxon

__all__ = [
    "CONFIDENCE",
    "PAIRED_SUCCESS",
    "REFERENCE",
    "RESAMPLES",
    "SCORE_BEST",
    "SIGNIFICANCE",
    "finite",
    "holm",
    "mean",
    "median",
    "median_interval",
    "optimal_time",
    "paired",
    "score",
    "success_interval",
    "time_ratio",
]

# scipy 1.15 named the bootstrap's generator ``rng`` (``random_state`` before, since deprecated).
_SEED_KEYWORD = "rng" if "rng" in inspect.signature(bootstrap).parameters else "random_state"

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


#: The confidence of every interval the benchmark reports.
CONFIDENCE = 0.95
#: Bootstrap resamples per interval of a median.
RESAMPLES = 2000


def success_interval(successes: int, runs: int) -> tuple[float, float] | None:
    """The Wilson score interval (95 %) of a success rate: ``successes`` of ``runs``; None
    without runs (scipy's ``binomtest``)."""
    if runs == 0:
        return None
    interval = binomtest(successes, runs).proportion_ci(CONFIDENCE, method="wilson")
    return float(interval.low), float(interval.high)


def median_interval(values: Sequence[float | None], seed: int = 0) -> tuple[float, float] | None:
    """The bootstrap percentile interval (95 %, :data:`RESAMPLES` resamples, seeded) of the
    median of ``values``; None for fewer than two values (scipy's ``bootstrap``)."""
    data = np.asarray(finite(values), dtype=float)
    if data.size < 2:
        return None
    if np.all(data == data[0]):  # no spread: bootstrap's interval would be degenerate (nan)
        return float(data[0]), float(data[0])
    result = bootstrap(
        (data,),
        np.median,
        n_resamples=RESAMPLES,
        confidence_level=CONFIDENCE,
        method="percentile",
        **{_SEED_KEYWORD: np.random.default_rng(seed)},
    )
    interval = result.confidence_interval
    return float(interval.low), float(interval.high)


#: The controller the others are tested against in the paired table, where it is compared.
REFERENCE = "bessel-planned"
#: The family-wise significance level of those tests (Holm's correction).
SIGNIFICANCE = 0.05

#: A controller solving less than this share of a suite's cases is left out of its paired table
#: (with it, the table would hold only the few cases it solved).
PAIRED_SUCCESS = 0.5


def paired(runs: list[dict[str, Any]], controllers: Sequence[str], seed: int = 0) -> dict[str, Any]:
    """The medians and means over the cases *every* compared controller solved, per suite:
    ``{suite: {"cases": n, "left_out": [name, ...], "controllers": {name: {"path_ratio_median",
    "path_ratio_ci", "time_ratio_median", "time_ratio_ci", "score_mean"}}}}``.  The compared
    controllers are those of ``controllers`` that solved at least :data:`PAIRED_SUCCESS` of the
    suite's cases.  A controller that solves only the easy cases is compared there on the cases
    the others solved too (the medians of the summary are over each controller's own
    successes)."""
    out: dict[str, Any] = {}
    for suite in dict.fromkeys(r["suite"] for r in runs):
        by_case: dict[int, dict[str, dict[str, Any]]] = {}
        for run in runs:
            if run["suite"] == suite and run["controller"] in controllers:
                by_case.setdefault(run["case"], {})[run["controller"]] = run

        def share(name: str, cases: dict[int, dict[str, dict[str, Any]]] = by_case) -> float:
            mine = [c[name] for c in cases.values() if name in c]
            return float(sum(r["status"] == "success" for r in mine)) / max(1, len(mine))

        compared = [name for name in controllers if share(name) >= PAIRED_SUCCESS]
        solved = sorted(
            case
            for case, mine in by_case.items()
            if all(name in mine and mine[name]["status"] == "success" for name in compared)
        )
        rows: dict[str, Any] = {}
        for name in compared:
            mine = [by_case[case][name] for case in solved]
            path = [r.get("path_ratio") for r in mine]
            time = [r.get("time_ratio") for r in mine]
            rows[name] = {
                "path_ratio_median": median(path),
                "path_ratio_ci": median_interval(path, seed),
                "time_ratio_median": median(time),
                "time_ratio_ci": median_interval(time, seed),
                "score_mean": mean([r.get("score") for r in mine]),
            }
        reference = REFERENCE if REFERENCE in compared else (compared[0] if compared else None)
        if reference is not None:
            _against(rows, by_case, solved, reference)
        left_out = [name for name in controllers if name not in compared]
        out[suite] = {
            "cases": len(solved),
            "left_out": left_out,
            "reference": reference,
            "controllers": rows,
        }
    return out


def _against(
    rows: dict[str, Any],
    by_case: dict[int, dict[str, dict[str, Any]]],
    solved: list[int],
    reference: str,
) -> None:
    """Each compared controller against ``reference``, case by case: the Wilcoxon signed-rank
    test of their time ratios over the cases all solved, and the exact McNemar test of their
    successes over the cases both ran (a binomial test of the cases only one of them solved);
    two-sided p-values, and whether each is significant at :data:`SIGNIFICANCE` after Holm's
    correction over the suite's comparisons."""
    tests: list[tuple[str, str, float]] = []
    for name, row in rows.items():
        row["time_ratio_p"] = row["success_p"] = None
        if name == reference:
            continue
        ours = np.array([by_case[c][name]["time_ratio"] for c in solved], dtype=float)
        theirs = np.array([by_case[c][reference]["time_ratio"] for c in solved], dtype=float)
        if ours.size and np.any(ours != theirs):
            row["time_ratio_p"] = float(wilcoxon(ours, theirs).pvalue)
            tests.append((name, "time_ratio", row["time_ratio_p"]))
        both = [c for c, runs in by_case.items() if name in runs and reference in runs]
        ours_ok = [by_case[c][name]["status"] == "success" for c in both]
        theirs_ok = [by_case[c][reference]["status"] == "success" for c in both]
        only_ours = sum(a and not b for a, b in zip(ours_ok, theirs_ok, strict=True))
        only_theirs = sum(b and not a for a, b in zip(ours_ok, theirs_ok, strict=True))
        if only_ours + only_theirs:
            row["success_p"] = float(binomtest(only_ours, only_ours + only_theirs).pvalue)
            tests.append((name, "success", row["success_p"]))
    significant = holm([p for _, _, p in tests], SIGNIFICANCE)
    for row in rows.values():
        row["time_ratio_significant"] = row["success_significant"] = False
    for (name, what, _), flag in zip(tests, significant, strict=True):
        rows[name][f"{what}_significant"] = flag


def holm(p_values: Sequence[float], level: float = 0.05) -> list[bool]:
    """Holm's step-down correction: which of the ``p_values`` are significant at ``level``
    with the family-wise error rate held to it."""
    order = sorted(range(len(p_values)), key=lambda k: p_values[k])
    out = [False] * len(p_values)
    for rank, k in enumerate(order):
        if p_values[k] > level / (len(p_values) - rank):
            break
        out[k] = True
    return out


def finite(values: Sequence[float | None]) -> list[float]:
    """The values that are numbers and finite (a run without one, e.g. a failed run's ratio,
    gives None)."""
    return [v for v in values if v is not None and math.isfinite(v)]


def median(values: Sequence[float | None]) -> float | None:
    """The median of the finite ``values``; None if there are none."""
    kept = finite(values)
    return float(np.median(kept)) if kept else None


def mean(values: Sequence[float | None]) -> float | None:
    """The mean of the finite ``values``; None if there are none."""
    kept = finite(values)
    return float(np.mean(kept)) if kept else None
