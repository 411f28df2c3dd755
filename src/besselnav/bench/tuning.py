"""How the baselines' gains were chosen: one small grid each, on small random-circle worlds.

The procedure, run once (``python -m besselnav.bench.tuning``), never per case:

1. :func:`tuning_cases` draws ``count`` worlds from a seeded generator: a 10 m x 8 m area with
   3 to 8 circles of (inflated) radius 0.25 to 0.7 m between ``x = 1.5`` and ``x = 6.5``, a start
   at ``x = 0`` with a random heading and a goal at ``x = 8``, both at least 0.3 m clear (worlds
   that fail are redrawn).  These are the benchmark's random-circle worlds in miniature, made
   here, not the suite the runner builds.
2. Every candidate of :data:`GRIDS` runs every case under the default :class:`Limits` with a
   time limit of 40 s.
3. The candidate with the highest share of ``success`` wins; ties go to the lower median time of
   the successes, then to the lower mean time.

The chosen values are the defaults of the controllers' gain classes; the numbers found are in
their docstrings.
"""

from __future__ import annotations

import math
import statistics
import sys
from collections.abc import Callable, Iterable
from functools import partial

import numpy as np

from ..core.obstacles import Circle
from .controllers import (
    BarrierGains,
    BesselNav,
    Controller,
    DynamicWindow,
    PolarCBF,
    WindowSettings,
)
from .loop import run_case
from .world import Case, Limits, World


def _cbf(gamma: float, weight: float, ahead: float = 0.1) -> Controller:
    barrier = BarrierGains(look_ahead=ahead, margin=ahead + 0.02, gamma=gamma, turn_weight=weight)
    return PolarCBF(barrier=barrier)


def _dwa(alpha: float, beta: float, gamma: float, horizon: float) -> Controller:
    return DynamicWindow(WindowSettings(alpha=alpha, beta=beta, gamma=gamma, horizon=horizon))


def _bessel(offset: float, margin: float) -> Controller:
    return BesselNav(offset=offset, contact_margin=margin)


Candidates = list[tuple[str, Callable[[], Controller]]]

_CBF_GRID: Candidates = [
    (f"gamma={g} w={w} l=0.1", partial(_cbf, g, w))
    for g in (1.0, 2.0, 5.0)
    for w in (0.02, 0.1, 0.5)
]
# Then a look-ahead of 0.3 m (more steering authority, l omega) with the best weight of those nine.
_CBF_GRID += [(f"gamma={g} w=0.02 l=0.3", partial(_cbf, g, 0.02, 0.3)) for g in (1.0, 2.0, 5.0)]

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
}


def tuning_cases(seed: int = 0, count: int = 12) -> list[Case]:
    """The worlds of step 1 of the module's procedure."""
    rng = np.random.default_rng(seed)
    cases: list[Case] = []
    while len(cases) < count:
        circles = tuple(
            Circle(
                float(rng.uniform(1.5, 6.5)),
                float(rng.uniform(-3.0, 3.0)),
                float(rng.uniform(0.25, 0.7)),
            )
            for _ in range(int(rng.integers(3, 9)))
        )
        world = World(circles, (-1.0, 9.0, -4.0, 4.0), name=f"tuning-{len(cases)}")
        start = (0.0, float(rng.uniform(-2.0, 2.0)), float(rng.uniform(-math.pi, math.pi)))
        goal = (8.0, float(rng.uniform(-2.0, 2.0)))
        clear = world.clearance(np.array([start[:2], goal]))
        if np.all(clear >= 0.3):
            cases.append(Case("tuning", len(cases), world, start, goal))
    return cases


def score(
    factory: Callable[[], Controller], cases: Iterable[Case], limits: Limits
) -> tuple[float, float, float]:
    """Share of successes, median and mean time of the successes (s; inf if none)."""
    records = [run_case(factory(), case, limits) for case in cases]
    times = [r.time for r in records if r.success]
    share = len(times) / len(records)
    if not times:
        return share, math.inf, math.inf
    return share, statistics.median(times), statistics.fmean(times)


def main(names: list[str], only: str = "") -> None:  # pragma: no cover - run by hand, once
    """Print ``name, candidate, success share, median time, mean time`` for every candidate of
    the grids ``names`` (all if empty) whose label contains ``only``."""
    cases = tuning_cases()
    limits = Limits(time_limit=40.0)
    for name in names or list(GRIDS):
        for label, factory in GRIDS[name]:
            if only and only not in label:
                continue
            share, median, mean = score(factory, cases, limits)
            sys.stdout.write(f"{name}\t{label}\t{share:.3f}\t{median:.2f}\t{mean:.3f}\n")
            sys.stdout.flush()


if __name__ == "__main__":  # pragma: no cover
    arguments = sys.argv[1:]
    only = arguments.pop(arguments.index("--only") + 1) if "--only" in arguments else ""
    main([a for a in arguments if a != "--only"], only)
