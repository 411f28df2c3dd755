"""How far from the goal the robot ends, against the size of each disturbance: open loop and re-fit.

The paper's law (eq. 3, ``u1 = H(theta) C``, ``u2 = a theta``) never measures the position: ``C``
is fitted once (and re-solved at a switch, eq. 6) and the position follows from ``X = G(theta) C``
(eq. 1), so whatever moves the robot without the controller's knowledge is carried to the end
(issue #14).  :func:`study_disturbance` runs a scenario with the sampled engine under one kind of
disturbance at a time, over a log grid of sizes, for each :data:`VARIANTS` pair (feedback, heading
filter) and several seeds, and records each run's final distance to the goal:

* ``slip``: wheel slip noise, the standard deviation of ``e`` (each wheel's speed over the ground
  is the delivered speed times ``1 + e``, drawn per wheel and sample; needs a drive);
* ``kick``: a position kick of that size (m) along the world's x axis at half the undisturbed
  run's time;
* ``drift``: a constant drift velocity of that speed (m/s) along the world's x axis; by default
  the speeds that carry the robot 1 mm to 0.3 m over the undisturbed run's time;
* ``heading``: the heading sensor's noise, standard deviation (rad).

Everything else is the scenario as given (its sensors, drive, regions; its own ``[disturbances]``
are dropped, so each kind is seen alone).  The re-fit (:mod:`besselnav.core.feedback`) reads the
scenario's ``[sensors.position]``, or :data:`DEFAULT_POSITION_SENSOR` when it has none, with a
``refit_tolerance`` of :data:`REFIT_TOLERANCE_SIGMAS` times that sensor's noise unless given
(see :func:`refit_tolerance`).  Runs are independent and spread over worker processes
(:mod:`besselnav.studies.parallel`); each is seeded (``scenario seed + i``), so a study repeats
exactly whatever the number of workers.

This module is numerical only; the figure is in :mod:`besselnav.plots.disturbance`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import _validation as check
from ..core.disturbances import Disturbances, Kick, Slip
from ..core.feedback import DEFAULT_REFIT_TOLERANCE, Feedback
from ..core.sensors import PositionSensor
from ..engines import check as check_scenario
from ..engines import simulate
from ..engines.modes import AVOIDANCE
from ..result import SimulationResult
from ..scenario import Scenario
from .disturbance_records import KINDS, DisturbanceStudy, Kind, StudyPoint, StudyRun, Variant
from .parallel import run_in_processes

__all__ = [
    "DEFAULT_POSITION_SENSOR",
    "KINDS",
    "VARIANTS",
    "DisturbanceStudy",
    "Kind",
    "StudyPoint",
    "StudyRun",
    "Variant",
    "configured",
    "disturbed",
    "refit_tolerance",
    "relative_cost",
    "study_disturbance",
]


#: The variants a study runs unless told, as (feedback, heading filter) pairs: the paper's open
#: loop, the re-fit, and each with the Kalman filter of the heading (``[sensors.heading] filter``).
VARIANTS = (
    Variant("none", "none"),
    Variant("refit", "none"),
    Variant("none", "kalman"),
    Variant("refit", "kalman"),
)

#: The position sensor of the re-fit when the scenario has none: 1 cm noise, read at 1 Hz (the
#: setting of issue #14's kick target, ``benchmarks/kick_target.py``).
DEFAULT_POSITION_SENSOR = PositionSensor(noise=0.01, rate=1.0)
#: ``refit_tolerance`` unless given, in standard deviations of the position sensor's noise: after
#: a re-fit the residual is the difference of two readings' errors, and a reading exceeds ``r
#: sigma`` by chance with probability ``exp(-r^2 / 4)``; 8 sigma (1e-7 per reading) is what the
#: kick target needed on the paper's 5-million-step run (``docs/hardware.md``).
REFIT_TOLERANCE_SIGMAS = 8.0
#: Default seeds per point.
DEFAULT_SEEDS = 5
#: Rough cost of a run with wheel slip against one without, for the progress bar only: with slip
#: every sample is a step of the compiled loop (engines/stepwise.py), 5.2 million a second against
#: the open loop's 5.9 million in whole stretches (``benchmarks/bench_sampled.py --closed-loop``,
#: an idle machine).
SLIP_COST = 1.2
#: What a run costs against the undisturbed open loop, by kind and variant (feedback, heading
#: filter), at sizes between which it is interpolated (log-log; flat beyond them); a pair not
#: listed costs 1 (slip :data:`SLIP_COST`).  For the progress bar and the order of the runs only.
#: Measured on ``examples/paper-diffdrive.toml`` (its 5-million-step run takes 0.9 s): the guide's
#: study (kick, drift, heading; 3 seeds; 2026-12-23, the mean over the seeds).  The re-fit under
#: heading noise without the filter dominates: at 5 mrad nearly every position reading (one a
#: second, 99,000 over the run) re-fits, at 13 ms a re-fit, and one run takes 11 to 23 minutes,
#: more than the 225 other runs together; the filtered runs at 5 mrad take 8 times the open loop.
RELATIVE_COST: dict[tuple[str, str, str], tuple[tuple[float, float], ...]] = {
    ("heading", "refit", "none"): ((5e-4, 0.9), (1e-3, 1.5), (2e-3, 5.4), (5e-3, 1235.0)),
    ("heading", "none", "kalman"): ((2e-3, 1.0), (5e-3, 8.4)),
    ("heading", "refit", "kalman"): ((2e-3, 1.0), (5e-3, 8.0)),
}


def relative_cost(kind: str, size: float, variant: Variant) -> float:
    """The cost of a run of ``kind`` and ``size`` as ``variant`` against the undisturbed open
    loop, from :data:`RELATIVE_COST` (a measurement on the paper's run, not a bound)."""
    if kind == "slip":
        return SLIP_COST
    table = RELATIVE_COST.get((kind, variant.feedback, variant.heading_filter))
    if table is None or size <= 0.0:
        return 1.0
    sizes = np.log([point[0] for point in table])
    costs = np.log([point[1] for point in table])
    return float(np.exp(np.interp(math.log(size), sizes, costs)))


def refit_tolerance(
    scenario: Scenario, sensor: PositionSensor, tolerance: float | None = None
) -> float:
    """The re-fit's tolerance, m: ``tolerance`` if given; else the scenario's own when it says
    ``feedback = "refit"``; else :data:`REFIT_TOLERANCE_SIGMAS` times the sensor's noise, or
    :data:`~besselnav.core.feedback.DEFAULT_REFIT_TOLERANCE` for a sensor without noise."""
    if tolerance is not None:
        return check.positive("refit_tolerance", tolerance)
    if scenario.feedback.refit:
        return scenario.feedback.tolerance
    if sensor.noise > 0.0:
        return REFIT_TOLERANCE_SIGMAS * sensor.noise
    return DEFAULT_REFIT_TOLERANCE


def configured(
    scenario: Scenario, variant: Variant, sensor: PositionSensor, tolerance: float
) -> Scenario:
    """``scenario`` run as ``variant``: its feedback, and its heading filter on the heading sensor.

    The open loop keeps the scenario's sensors (a position sensor it has is read and unused); the
    re-fit reads ``sensor`` at ``tolerance``.  The variant's filter replaces the heading sensor's
    own (``"none"`` also turns off a filter the scenario has).
    """
    sensors = scenario.sensors
    heading = dataclasses.replace(sensors.heading, filter=variant.heading_filter)  # validated
    if variant.feedback == "refit":
        sensors = dataclasses.replace(sensors, heading=heading, position=sensor)
        feedback = Feedback("refit", tolerance)
    else:
        sensors = dataclasses.replace(sensors, heading=heading)
        feedback = Feedback()
    return dataclasses.replace(scenario, sensors=sensors, feedback=feedback)


def disturbed(scenario: Scenario, kind: str, size: float, kick_time: float) -> Scenario:
    """``scenario`` under one disturbance of ``kind`` and ``size`` (see the module docstring)."""
    if kind == "slip":
        return dataclasses.replace(scenario, disturbances=Disturbances(slip=Slip(noise=size)))
    if kind == "kick":
        kick = Kick(kick_time, dx=size)
        return dataclasses.replace(scenario, disturbances=Disturbances(kicks=[kick]))
    if kind == "drift":
        return dataclasses.replace(scenario, disturbances=Disturbances(drift=(size, 0.0)))
    if kind == "heading":
        heading = dataclasses.replace(scenario.sensors.heading, noise=size)
        sensors = dataclasses.replace(scenario.sensors, heading=heading)
        return dataclasses.replace(scenario, sensors=sensors)
    raise check.ParameterError("kind", _unknown_kind(kind))


def _unknown_kind(kind: str) -> str:
    close = difflib.get_close_matches(kind, list(KINDS), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown disturbance {kind!r}{hint}; known: {', '.join(KINDS)}"


@dataclass(frozen=True, slots=True)
class Case:
    """One run to make: the scenario fully configured, and what it stands for."""

    kind: str
    size: float
    variant: Variant
    seed: int
    scenario: Scenario


def run_case(case: Case, progress: Callable[[float], None] | None = None) -> StudyRun:
    """Simulate one case (in a worker process) and keep only its end: a result holds every
    sample, 5 million rows on the paper's run, which must not travel back to the caller.
    ``progress`` is the run's (the fraction of the ideal controller's time covered)."""
    began = time.perf_counter()
    result = simulate(case.scenario, progress=progress)
    return ended(case, result, time.perf_counter() - began)


def ended(case: Case, result: SimulationResult, seconds: float) -> StudyRun:
    """The record of ``case``'s run ``result``, which took ``seconds``."""
    return StudyRun(
        kind=case.kind,
        size=case.size,
        feedback=case.variant.feedback,
        heading_filter=case.variant.heading_filter,
        seed=case.seed,
        status=result.status,
        final_distance=result.final_distance,
        final_x=result.final_x,
        final_y=result.final_y,
        final_t=result.final_t,
        steps=int(result.steps or 0),
        switches=result.switches,
        refits=result.refits,
        seconds=seconds,
    )


def _checked_sizes(
    scenario: Scenario,
    kinds: Sequence[str] | None,
    sizes: Mapping[str, Sequence[float]] | None,
) -> dict[str, tuple[float, ...] | None]:
    """The kinds to run with their sizes (None: the default grid), refused early when bad."""
    sizes = dict(sizes or {})
    if kinds is None:
        # Slip acts on the wheels: without a drive it is not a disturbance the robot can have.
        kinds = [k for k in KINDS if k != "slip" or scenario.drive is not None]
    if not kinds:
        raise check.ParameterError("kinds", "name at least one disturbance")
    chosen: dict[str, tuple[float, ...] | None] = {}
    for kind in list(kinds) + [k for k in sizes if k not in kinds]:
        if kind not in KINDS:
            raise check.ParameterError("kinds", _unknown_kind(kind))
        if kind == "slip" and scenario.drive is None:
            raise check.ParameterError(
                "kinds", "slip needs a differential drive ([robot.drive]) in the scenario"
            )
        given = sizes.get(kind)
        if given is not None:
            if not len(given):
                raise check.ParameterError(f"sizes.{kind}", "name at least one size")
            given = tuple(sorted({check.positive(f"sizes.{kind}", size) for size in given}))
        chosen[kind] = given
    return chosen


def study_disturbance(
    scenario: Scenario,
    kinds: Sequence[str] | None = None,
    sizes: Mapping[str, Sequence[float]] | None = None,
    seeds: int = DEFAULT_SEEDS,
    variants: Sequence[Variant] = VARIANTS,
    position_sensor: PositionSensor | None = None,
    tolerance: float | None = None,
    workers: int = 1,
    progress: Callable[[float], None] | None = None,
    stage: Callable[[str], None] | None = None,
) -> DisturbanceStudy:
    """Run ``scenario`` (sampled engine) under each kind and size of disturbance, per variant.

    Parameters
    ----------
    scenario : Scenario
        Its drive, sensors, regions and rate apply; its engine setting and its disturbances are
        replaced.
    kinds : sequence of str, optional
        Names from :data:`KINDS`; default: all (``slip`` only with a drive), and those ``sizes``
        names.
    sizes : mapping of str to sequence of float, optional
        Sizes per kind, each ``> 0`` (units in :data:`KINDS`); a kind not given runs its default
        grid.
    seeds : int
        Runs per point, ``>= 1``: seeds ``scenario seed + 0 .. seeds - 1``.
    variants : sequence of Variant
        Default :data:`VARIANTS`.
    position_sensor : PositionSensor, optional
        The re-fit's sensor; default the scenario's, else :data:`DEFAULT_POSITION_SENSOR`.
    tolerance : float, optional
        The re-fit's tolerance, m; default by :func:`refit_tolerance`.
    workers : int
        Local processes (1: in this process).
    progress : callable, optional
        Called with the fraction of the study done (0 to 1).
    stage : callable, optional
        Called with a description of each stage as it starts (``"120 runs in 2 processes"``).

    Returns
    -------
    DisturbanceStudy

    Raises
    ------
    ParameterError
        For an unknown kind, a size ``<= 0``, ``seeds < 1``, no variant, before anything is run.
    """
    chosen = _checked_sizes(scenario, kinds, sizes)
    check.integer_at_least("seeds", seeds, 1)
    check.integer_at_least("workers", workers, 1)
    variants = tuple(variants)
    if not variants:
        raise check.ParameterError("variants", "name at least one variant")
    sensor = position_sensor or scenario.sensors.position or DEFAULT_POSITION_SENSOR
    tolerance = refit_tolerance(scenario, sensor, tolerance)
    base = dataclasses.replace(
        scenario.replace_settings(engine="sampled"), disturbances=Disturbances()
    )
    first_seed = base.settings.seed
    seed_list = tuple(range(first_seed, first_seed + seeds))
    replans = (
        AVOIDANCE[base.avoidance].segments == "planned" if base.avoidance in AVOIDANCE else False
    )
    if replans and any(variant.feedback == "refit" for variant in variants):
        raise check.ParameterError(
            "avoidance",
            "the disturbance study compares the open loop with the re-fit (feedback 'refit'), "
            f"which avoidance {base.avoidance!r} does not have on the sampled engine (it re-plans)",
        )
    for variant in variants:  # a variant the engine cannot run: refused before any run
        check_scenario(configured(base, variant, sensor, tolerance))

    # The undisturbed open loop first, here: its time places the kick and scales the drift.
    reference_variant = Variant("none", "none")
    reference_case = Case(
        "none", 0.0, reference_variant, first_seed, configured(base, reference_variant, sensor, 1.0)
    )
    cases: list[Case] = []
    for variant in variants:
        for seed in seed_list:
            if (variant, seed) != (reference_variant, first_seed):
                setup = configured(base.replace_settings(seed=seed), variant, sensor, tolerance)
                cases.append(Case("none", 0.0, variant, seed, setup))

    def report(done: float) -> None:
        if progress is not None:
            # Until the cases exist, the reference run's share of the default grids' cost.
            progress(min(1.0, done / total))

    total = 1.0 + len(cases)
    for kind, given in chosen.items():
        for size in given or KINDS[kind].default_sizes:  # drift's: a close enough proxy
            total += seeds * sum(relative_cost(kind, size, variant) for variant in variants)

    if stage is not None:
        stage("undisturbed run")
    began = time.perf_counter()
    reference_result = simulate(reference_case.scenario, progress=report)
    reference = ended(reference_case, reference_result, time.perf_counter() - began)
    kick_time = 0.5 * reference.final_t
    grids: dict[str, tuple[float, ...]] = {}
    for kind, given in chosen.items():
        if given is not None:
            grids[kind] = given
        elif kind == "drift":
            grids[kind] = tuple(d / reference.final_t for d in KINDS["drift"].default_sizes)
        else:
            grids[kind] = KINDS[kind].default_sizes
    for kind, grid in grids.items():
        for size in grid:
            for variant in variants:
                for seed in seed_list:
                    setup = disturbed(base.replace_settings(seed=seed), kind, size, kick_time)
                    setup = configured(setup, variant, sensor, tolerance)
                    cases.append(Case(kind, size, variant, seed, setup))

    # The slowest first (a stable sort), so that the workers finish together; the bar counts
    # each run by its cost.
    def cost(case: Case) -> float:
        return relative_cost(case.kind, case.size, case.variant)

    cases.sort(key=lambda case: -cost(case))
    total = 1.0 + sum(cost(case) for case in cases)
    done = 1.0
    report(done)
    if stage is not None:
        processes = min(workers, len(cases)) if len(cases) > 1 else 1
        stage(f"{len(cases)} runs in {processes} process{'es' if processes > 1 else ''}")

    def running(fractions: dict[int, float]) -> None:
        # The runs under way count by the share of their run done (their progress reports).
        report(done + sum(cost(cases[i]) * min(1.0, f) for i, f in fractions.items()))

    runs: list[StudyRun] = []
    for index, run in run_in_processes(run_case, cases, workers, running=running):
        runs.append(run)
        done += cost(cases[index])
        report(done)
    if reference_variant in variants:
        runs.append(reference)
    kind_rank = {kind: n for n, kind in enumerate(["none", *grids])}
    variant_rank = {variant: n for n, variant in enumerate(variants)}
    runs.sort(key=lambda r: (kind_rank[r.kind], r.size, variant_rank[r.variant], r.seed))
    return DisturbanceStudy(
        scenario=scenario,
        sizes=grids,
        variants=variants,
        seeds=seed_list,
        position_sensor=sensor,
        refit_tolerance=tolerance,
        kick_time=kick_time,
        undisturbed=tuple(r for r in runs if r.kind == "none"),
        runs=tuple(r for r in runs if r.kind != "none"),
    )
