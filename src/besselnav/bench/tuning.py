"""How the controllers' gains were chosen: one protocol for every controller with gains.

The procedure, run once (``python -m besselnav.bench.tuning [NAME ...] > log``), never per case:

1. **Cases.**  :func:`tuning_cases` builds cases ``0 .. TUNING_CASES - 1`` (30) of **each** suite
   of :data:`TUNING_SUITES` (``random-circles`` and ``cylinder-course``: 60 cases) exactly as the
   runner builds them (:mod:`.suites`, default :class:`Limits`), but with the tuning seed
   :data:`TUNING_SEED` (0), not the reporting seed 1 of ``docs/benchmark.md``: the worlds the
   gains were chosen on are held out from the reported results.  Case ``i`` of either suite takes
   its density ``i mod 3``, so each suite gives 10 cases at each of its three densities.
2. **Runs.**  Every candidate of :data:`GRIDS` runs every case through the benchmark's own loop
   (:func:`.loop.run_case`) under the default :class:`Limits` (the benchmark's defaults, time limit
   100 s included) with the oracle's sensing, spread over ``workers`` processes (2).
3. **Choice.**  The candidate with the highest share of ``success`` over the 60 cases wins; ties
   go to the lower median time of the successes, then to the lower mean time, then to the earlier
   candidate in the grid's order (:func:`choose`).

Every controller with gains is tuned by the same rule on the same cases: the paper's controller
(its goal-heading offset and contact margin), ``bessel-guarded`` (its detection range and contact
margin), ``bessel-planned`` (its planner's margin and route margin), the pose law ``polar`` (its
three gains, each triple meeting Astolfi's strong stability condition), ``polar-cbf``, ``dwa``,
the two MPPI controllers, ``rpp`` and ``dwa-planned``, each on a small grid round its published or
former values.  ``bessel-lidar`` is not tuned: it runs only on the laser scanner, which this
protocol (the oracle's sensing) does not run, and its constants are stated in its module.
The chosen values are the defaults of the benchmark's controllers; every candidate's score is in
``docs/benchmark.md``, and the run's log in ``docs/tuning/``.
"""

from __future__ import annotations

import math
import statistics
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import cache, partial

from ..controllers.planned import PlannedBessel
from ..controllers.sensed import SensedBessel
from ..planning.planner import PlannerSettings
from .controllers import (
    BarrierGains,
    BesselNav,
    Controller,
    DwaPlanned,
    DynamicWindow,
    Mppi,
    MppiPlanned,
    MppiSettings,
    Polar,
    PolarCBF,
    PolarGains,
    RegulatedPurePursuit,
    RppSettings,
    WindowSettings,
)
from .controllers.mppi_critics import CriticSettings
from .loop import run_case
from .suites import cylinder_course, random_circles
from .world import Case, Limits

#: The seed of the tuning cases: not the reporting seed (1), so they are held out from the results.
TUNING_SEED = 0
#: How many cases of each suite (indices 0, 1, ...: a third at each of its densities).
TUNING_CASES = 30
#: The suites the cases are drawn from, each with its case builder.
TUNING_SUITES: dict[str, Callable[[int, int, Limits], Case]] = {
    "random-circles": random_circles,
    "cylinder-course": cylinder_course,
}


def _cbf(gamma: float, weight: float, ahead: float = 0.1) -> Controller:
    barrier = BarrierGains(look_ahead=ahead, margin=ahead + 0.02, gamma=gamma, turn_weight=weight)
    return PolarCBF(barrier=barrier)


def _dwa(alpha: float, beta: float, gamma: float, horizon: float) -> Controller:
    return DynamicWindow(WindowSettings(alpha=alpha, beta=beta, gamma=gamma, horizon=horizon))


def _bessel(offset: float, margin: float) -> Controller:
    return BesselNav(offset=offset, contact_margin=margin)


def _guarded(detect_range: float, contact_margin: float) -> Controller:
    return SensedBessel(detect_range=detect_range, contact_margin=contact_margin)


def _planned(margin: float, route_margin: float) -> Controller:
    return PlannedBessel(settings=PlannerSettings(margin=margin, route_margin=route_margin))


def _polar(k_rho: float, k_alpha: float, k_beta: float) -> Controller:
    return Polar(PolarGains(k_rho=k_rho, k_alpha=k_alpha, k_beta=k_beta))


def _mppi(planned: bool, temperature: float, cost_weight: float) -> Controller:
    settings = MppiSettings(
        temperature=temperature, critics=CriticSettings(cost_weight=cost_weight)
    )
    return MppiPlanned(settings) if planned else Mppi(settings)


def _rpp(lookahead_time: float, max_lookahead: float) -> Controller:
    return RegulatedPurePursuit(
        RppSettings(lookahead_time=lookahead_time, max_lookahead_dist=max_lookahead)
    )


def _dwa_planned(alpha: float, beta: float, gamma: float) -> Controller:
    return DwaPlanned(WindowSettings(alpha=alpha, beta=beta, gamma=gamma))


Candidates = list[tuple[str, Callable[[], Controller]]]

_CBF_GRID: Candidates = [
    (f"gamma={g} w={w} l=0.1", partial(_cbf, g, w))
    for g in (1.0, 2.0, 5.0)
    for w in (0.02, 0.1, 0.5)
]
# And a look-ahead of 0.3 m (more steering authority, l omega) at the smallest weight.
_CBF_GRID += [(f"gamma={g} w=0.02 l=0.3", partial(_cbf, g, 0.02, 0.3)) for g in (1.0, 2.0, 5.0)]

#: MPPI's grid round nav2's temperature 0.3 and cost critic weight 3.81 (both MPPI controllers).
_MPPI_POINTS = ((0.15, 3.81), (0.3, 3.81), (0.6, 3.81), (0.3, 7.62))

#: name -> list of (label, factory)
GRIDS: dict[str, Candidates] = {
    "polar-cbf": _CBF_GRID,
    "dwa": [
        (f"alpha={a} beta={b} gamma={c} horizon={h}", partial(_dwa, a, b, c, h))
        for a, b, c in ((0.8, 0.1, 0.1), (0.6, 0.2, 0.2), (0.4, 0.3, 0.3))
        for h in (1.5, 3.0)
    ],
    "bessel": [
        (f"offset={o} margin={m}", partial(_bessel, o, m))
        for o in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
        for m in (0.1, 0.3, 0.6)
    ],
    # Round its former 2 m and a contact margin of a quarter of the planner's 0.04 m margin.
    "bessel-guarded": [
        (f"detect_range={d} contact_margin={m}", partial(_guarded, d, m))
        for d in (1.0, 2.0, 3.0)
        for m in (0.01, 0.02)
    ],
    # Round the planner's 0.04 m margin and 0.1 m route margin.
    "bessel-planned": [
        (f"margin={m} route_margin={r}", partial(_planned, m, r))
        for m in (0.02, 0.04, 0.08)
        for r in (0.1, 0.2)
    ],
    # The textbook triple first, then slower, faster and with a stronger final turn; each meets
    # Astolfi's strong condition k_alpha + 5/3 k_beta - 2/pi k_rho > 0.
    "polar": [
        (f"k_rho={r} k_alpha={a} k_beta={b}", partial(_polar, r, a, b))
        for r, a, b in ((3.0, 8.0, -1.5), (1.0, 3.0, -0.5), (5.0, 12.0, -2.0), (3.0, 8.0, -3.0))
    ],
    "mppi": [
        (f"temperature={t} cost_weight={w}", partial(_mppi, False, t, w)) for t, w in _MPPI_POINTS
    ],
    "mppi-planned": [
        (f"temperature={t} cost_weight={w}", partial(_mppi, True, t, w)) for t, w in _MPPI_POINTS
    ],
    # Round nav2's lookahead_time 1.5 s and max_lookahead_dist 0.9 m (min 0.3 m).
    "rpp": [
        (f"lookahead_time={t} max_lookahead={m}", partial(_rpp, t, m))
        for t in (0.75, 1.5)
        for m in (0.6, 0.9, 1.8)
    ],
    # dwa's weightings at its 1.5 s horizon.
    "dwa-planned": [
        (f"alpha={a} beta={b} gamma={c}", partial(_dwa_planned, a, b, c))
        for a, b, c in ((0.8, 0.1, 0.1), (0.6, 0.2, 0.2), (0.4, 0.3, 0.3))
    ],
}

Score = tuple[float, float, float]


@cache
def _case(suite: str, index: int, seed: int) -> Case:
    return TUNING_SUITES[suite](index, seed, Limits())


def tuning_tasks(count: int = TUNING_CASES) -> list[tuple[str, int]]:
    """``(suite, index)`` of every tuning case, suite by suite."""
    return [(suite, i) for suite in TUNING_SUITES for i in range(count)]


def tuning_cases(count: int = TUNING_CASES, seed: int = TUNING_SEED) -> list[Case]:
    """Step 1 of the module's procedure: cases ``0`` to ``count - 1`` of each suite of
    :data:`TUNING_SUITES` at ``seed``, as the runner builds them under the default limits."""
    return [_case(suite, i, seed) for suite, i in tuning_tasks(count)]


def score_records(outcomes: Iterable[tuple[bool, float]]) -> Score:
    """Share of successes, median and mean time of the successes (s; inf if none), from
    ``(success, time)`` pairs."""
    outcomes = list(outcomes)
    times = [t for ok, t in outcomes if ok]
    share = len(times) / len(outcomes)
    if not times:
        return share, math.inf, math.inf
    return share, statistics.median(times), statistics.fmean(times)


def score(factory: Callable[[], Controller], cases: Iterable[Case], limits: Limits) -> Score:
    """The score of one candidate on ``cases``, in this process."""
    records = [run_case(factory(), case, limits) for case in cases]
    return score_records((r.success, r.time) for r in records)


def choose(scores: Sequence[Score]) -> int:
    """Step 3: the index of the winner: highest success share, then lowest median time of the
    successes, then lowest mean time, then the first."""
    return min(range(len(scores)), key=lambda i: (-scores[i][0], scores[i][1], scores[i][2], i))


def _run_one(name: str, candidate: int, task: tuple[str, int], seed: int) -> tuple[bool, float]:
    record = run_case(GRIDS[name][candidate][1](), _case(*task, seed), Limits())
    return record.success, record.time


def _write(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def tune(
    names: Sequence[str] = (),
    count: int = TUNING_CASES,
    seed: int = TUNING_SEED,
    workers: int = 2,
    out: Callable[[str], object] | None = None,
) -> dict[str, list[tuple[str, Score]]]:
    """Run the procedure for the grids ``names`` (all if empty): every candidate's score, and a
    line ``name, candidate, success share, median time, mean time`` written for each."""
    out = out or _write
    chosen = list(names) or list(GRIDS)
    tasks = tuning_tasks(count)
    jobs = [(name, k, t) for name in chosen for k in range(len(GRIDS[name])) for t in tasks]
    table: dict[str, list[tuple[str, Score]]] = {name: [] for name in chosen}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = pool.map(
            _run_one,
            [j[0] for j in jobs],
            [j[1] for j in jobs],
            [j[2] for j in jobs],
            [seed] * len(jobs),
            chunksize=max(1, len(tasks) // 8),
        )
        for name in chosen:  # pool.map yields in the order of the jobs: one candidate at a time
            for label, _ in GRIDS[name]:
                s = score_records(next(results) for _ in tasks)
                table[name].append((label, s))
                out(f"{name}\t{label}\t{s[0]:.3f}\t{s[1]:.2f}\t{s[2]:.3f}\n")
            best = choose([s for _, s in table[name]])
            out(f"{name}\tCHOSEN\t{table[name][best][0]}\n")
    return table


if __name__ == "__main__":  # pragma: no cover - run by hand, once
    tune(sys.argv[1:])
