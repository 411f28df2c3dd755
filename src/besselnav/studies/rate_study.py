"""How the sample rate matters: penetration and final error of the sampled engine against the rate.

A hardware designer choosing a controller rate needs two curves: how deep the robot enters an
avoidance region before its distance sensor sees the contact (about one sample period's travel),
and how far from the goal it ends (the zero-order hold's first-order error).  :func:`study_rate`
runs the scenario with the sampled engine at each rate, and once with the ideal continuous-time
controller (the analytic engine, or the ode engine for a basis that does not model its motion)
as the reference.

This module is numerical only; the figure is in :mod:`besselnav.plots.hardware`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as check
from ..engines import simulate
from ..engines.modes import AVOIDANCE
from ..loop.limits import BodyLimits
from ..result import SimulationResult
from ..scenario import Scenario

#: Rates of a study unless given, Hz: 1 to 1000 in steps of about 2 and 2.5.
DEFAULT_RATES = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)

#: Columns of the study's CSV, in order.
CSV_COLUMNS = (
    "rate",
    "status",
    "steps",
    "switches",
    "penetration",
    "contact_step",
    "final_distance",
    "final_deviation",
    "saturated_fraction",
)


@dataclass(frozen=True, slots=True)
class RatePoint:
    """The sampled engine at one rate.

    Attributes
    ----------
    rate : float
        Hz.
    status : str
        The run's status (see :class:`besselnav.result.SimulationResult`).
    steps, switches : int
        Controller steps taken and switches made.
    penetration : float
        Deepest entry into any region, m (0 without regions).
    contact_step : float
        Largest distance travelled in one sample period next to a switch, m: ``T`` times the
        larger ``|u1|`` applied in the periods before and after it (0 without switches).  The
        bound the penetration should stay below, plus the distance sensor's error.
    final_distance : float
        Final distance to the goal, m.
    final_deviation : float
        Distance between the final positions of this run and of the ideal controller, m.
    saturated_fraction : float or None
        Fraction of steps with a wheel limit active (None without a drive).
    """

    rate: float
    status: str
    steps: int
    switches: int
    penetration: float
    contact_step: float
    final_distance: float
    final_deviation: float
    saturated_fraction: float | None

    def to_dict(self) -> dict[str, Any]:
        """The point's values under the names of :data:`CSV_COLUMNS` (SI units)."""
        return {name: getattr(self, name) for name in CSV_COLUMNS}


@dataclass(frozen=True, slots=True)
class RateStudy:
    """The sampled engine over a range of rates, and the ideal controller it approximates."""

    scenario: Scenario
    reference: SimulationResult
    points: tuple[RatePoint, ...]

    @property
    def rates(self) -> np.ndarray[Any, np.dtype[np.float64]]:
        """The points' rates, Hz, shape ``(n,)``."""
        return np.array([p.rate for p in self.points])

    def column(self, name: str) -> np.ndarray[Any, np.dtype[np.float64]]:
        """One numerical attribute of every point, in rate order (None as nan)."""
        values = [getattr(p, name) for p in self.points]
        return np.array([math.nan if v is None else v for v in values], dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """The study as JSON-ready data (SI units)."""
        reference = self.reference
        return {
            "reference": {
                "engine": reference.engine,
                "status": reference.status,
                "switches": reference.switches,
                "final": {"x": reference.final_x, "y": reference.final_y},
                "final_distance": reference.final_distance,
                "penetration": reference.penetration,
            },
            "rates": [point.to_dict() for point in self.points],
        }

    def csv_rows(self) -> list[list[str]]:
        """Rows of the study's CSV (header first), numbers at full precision."""

        def cell(value: Any) -> str:
            if value is None:
                return ""
            return value if isinstance(value, str) else repr(value)

        return [list(CSV_COLUMNS)] + [
            [cell(getattr(point, name)) for name in CSV_COLUMNS] for point in self.points
        ]


def contact_step(result: SimulationResult) -> float:
    """Largest distance travelled in one period next to a switch (see :class:`RatePoint`), m.

    At each switch the result holds two rows at the same time: the ``u1`` applied over the period
    before and the one applied over the period after.
    """
    rate = result.scenario.settings.rate
    change = np.flatnonzero(np.diff(result.segment))
    if not change.size:
        return 0.0
    speeds = np.maximum(np.abs(result.u1[change]), np.abs(result.u1[change + 1]))
    return float(np.max(speeds)) / rate


def study_rate(
    scenario: Scenario,
    rates: Sequence[float] = DEFAULT_RATES,
    progress: Callable[[float], None] | None = None,
    stage: Callable[[str], None] | None = None,
) -> RateStudy:
    """Run ``scenario`` with the sampled engine at each of ``rates`` (Hz) and the ideal engine.

    Parameters
    ----------
    scenario : Scenario
        Its drive and sensors apply to the sampled runs; its own engine setting is ignored.
    rates : sequence of float
        Controller rates, Hz, each > 0 and > ``|a|``; duplicates are run once.
    progress : callable, optional
        Called with the fraction of the study done (0 to 1), during and after each run.
    stage : callable, optional
        Called with a description of each run as it starts (``"sampled run at 50 Hz"``).

    Returns
    -------
    RateStudy
        One point per rate (penetration, final error, steps, switches) and the ideal run.

    Raises
    ------
    ParameterError
        For a rate out of range, or a mode the ideal engines do not run, before anything is
        run.
    """
    if not len(rates):
        raise check.ParameterError("rates", "must name at least one rate")
    checked = sorted({check.positive("rates", rate) for rate in rates})
    a = scenario.controller.a
    if checked[0] <= -a:
        raise check.ParameterError("rates", f"must all be > |a| = {-a:g} Hz, got {checked[0]:g}")
    # Work grows with the rate: progress counts each run by its rate (the ideal run as the
    # slowest rate's), and moves within a run too, since the fastest take most of the time.
    weights = np.array([checked[0], *checked]) / (checked[0] + sum(checked))
    done = 0.0

    def part(weight: float) -> Callable[[float], None] | None:
        report = progress
        if report is None:
            return None
        return lambda fraction: report(min(1.0, done + weight * fraction))

    ideal = "analytic" if scenario.controller.basis.models_motion else "ode"
    engines = AVOIDANCE[scenario.avoidance].engines if scenario.avoidance in AVOIDANCE else None
    if engines is not None and ideal not in engines:
        raise check.ParameterError(
            "avoidance",
            f"the rate study compares sampled runs with the ideal controller's ({ideal} engine), "
            f"which avoidance {scenario.avoidance!r} does not have",
        )
    if stage is not None:
        stage(f"ideal run ({ideal})")
    # The ideal controller: the body's limits belong to the sampled robot.
    unlimited = dataclasses.replace(scenario, limits=BodyLimits())
    reference = simulate(unlimited, engine=ideal, progress=part(float(weights[0])))
    done += float(weights[0])
    points = []
    for rate, weight in zip(checked, weights[1:], strict=True):
        if stage is not None:
            stage(f"sampled run at {rate:g} Hz")
        run = simulate(
            scenario.replace_settings(engine="sampled", rate=rate), progress=part(float(weight))
        )
        points.append(
            RatePoint(
                rate=rate,
                status=run.status,
                steps=int(run.steps or 0),
                switches=run.switches,
                penetration=run.penetration,
                contact_step=contact_step(run),
                final_distance=run.final_distance,
                final_deviation=math.hypot(
                    run.final_x - reference.final_x, run.final_y - reference.final_y
                ),
                saturated_fraction=run.saturated_fraction,
            )
        )
        done += float(weight)
        if progress is not None:
            progress(min(1.0, done))
    return RateStudy(scenario, reference, tuple(points))
