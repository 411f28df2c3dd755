"""The three controllers side by side: where Corollary 2's condition ``theta << sqrt(2)`` matters.

Each start pose of a grid (start headings from 0.1 to 3 rad, several start distances) is run with

* ``bessel``: the exact controller (eqs. 1, 3), analytic engine;
* ``small-angle``: Corollary 2's approximation in both ``G`` and ``H``, ode engine (its ``G`` is
  not its motion, so only an integration of eq. (2) shows what it does);
* ``polynomial``: Corollary 2's forward speed with its exact position model
  (:mod:`besselnav.core.polynomial`), analytic engine;

once in free space and once with a circular avoidance region in the way, and the final distance
to the goal and the number of switches are collected.

The region is placed as in the paper's example: there the obstacle (this project's choice,
centre ``(0.3, -1.2)``, radius 0.3 m) sits across the exact controller's path where that path first
comes within ``|(0.3, -1.2)| = 1.24 m`` of the goal.  Here, for every start pose, a circle of
radius ``region_radius`` is centred on the exact (Bessel) controller's path where it first comes
within ``region_reach`` of the goal, so it is in the way of the exact controller by construction
and, the paths being alike, usually of the other two.  The goal stays outside the region, so
Theorem 1's finite-switching case is the one exercised.

The whole geometry scales with the start distance except the region, which has a fixed size; that
is what makes the start distance a variable of the comparison.

This module is numerical only; figures are in :mod:`besselnav.plots.comparison`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from .. import _validation as check
from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.frames import Goal, Pose
from ..core.obstacles import Circle
from ..engines import simulate
from ..scenario import Scenario, SimulationSettings

IntArray = NDArray[np.int_]

#: Start headings, rad: 0.1 to 3, with the paper's 2.0 among them.
DEFAULT_HEADINGS = (0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)
#: Start distances from the goal, m; 5.22 is the paper's ``|X(0)| = |(1.5, -5)|``.
DEFAULT_DISTANCES = (2.0, 3.5, 5.22)
#: Direction of the start position seen from the goal, rad: the paper's ``X(0) = (1.5, -5)``.
PAPER_BEARING = math.atan2(-5.0, 1.5)
#: The two cases of every start pose.
CASES = ("free", "region")
#: Final distances below this, m, are drawn at it in the figure: a log axis cannot show 0 m.
DISTANCE_FLOOR = 1e-16


@dataclass(frozen=True, slots=True)
class ControllerRun:
    """One of the compared controllers: its key in the results, its basis and its engine."""

    key: str
    basis: str
    engine: str


#: The compared controllers, in the order of tables and figures.
CONTROLLERS = (
    ControllerRun("bessel", "bessel", "analytic"),
    ControllerRun("small-angle", "small-angle", "ode"),
    ControllerRun("polynomial", "polynomial", "analytic"),
)


@dataclass(frozen=True, slots=True)
class ComparisonResult:
    """Final distances and switch counts of every controller over the grid.

    Attributes
    ----------
    headings : ndarray, shape (n_h,)
        Start headings relative to the goal heading, rad.
    distances : ndarray, shape (n_d,)
        Start distances from the goal, m.
    bearing : float
        Direction of the start positions seen from the goal, rad.
    cases : tuple of str
        ``("free", "region")``: the first axis of the per-controller arrays.
    controllers : tuple of ControllerRun
    region_centres : ndarray, shape (n_d, n_h, 2)
        Centre of the region of each start pose in the ``"region"`` case, m, world frame.
    region_radius : float
        Its radius, m.
    final_distance : dict of str to ndarray, shape (2, n_d, n_h)
        Per controller key: distance from the last position to the goal, m (NaN if the run
        failed).
    switches : dict of str to ndarray of int, shape (2, n_d, n_h)
        Per controller key: number of switches (-1 if the run failed).
    status : dict of str to ndarray of str, shape (2, n_d, n_h)
        Per controller key: the run's status (``"converged"``, ``"stopped"``, ``"max_switches"``,
        ``"precision_lost"``), or ``"failed"`` when the run raised ``RuntimeError``.
    failures : tuple of str
        One line per failed run, saying which and why.
    settings : dict
        The gains and simulation settings used (JSON-ready).
    """

    headings: FloatArray
    distances: FloatArray
    bearing: float
    cases: tuple[str, ...]
    controllers: tuple[ControllerRun, ...]
    region_centres: FloatArray
    region_radius: float
    final_distance: dict[str, FloatArray]
    switches: dict[str, IntArray]
    status: dict[str, NDArray[np.str_]]
    failures: tuple[str, ...]
    settings: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary; arrays become nested lists indexed ``[case][distance][heading]``."""
        return {
            "headings": self.headings.tolist(),
            "distances": self.distances.tolist(),
            "bearing": self.bearing,
            "cases": list(self.cases),
            "region": {
                "radius": self.region_radius,
                "centres": self.region_centres.tolist(),
            },
            "settings": dict(self.settings),
            "controllers": {
                run.key: {
                    "basis": run.basis,
                    "engine": run.engine,
                    "final_distance": [
                        [[_json_float(v) for v in row] for row in case]
                        for case in self.final_distance[run.key]
                    ],
                    "switches": self.switches[run.key].tolist(),
                    "status": self.status[run.key].tolist(),
                }
                for run in self.controllers
            },
            "failures": list(self.failures),
        }


def region_on_path(
    start: Pose, controller: BesselController, reach: float, radius: float
) -> Circle:
    """A circle of ``radius`` (m) centred on the exact path where it first comes within ``reach``.

    The path is the closed form ``X(theta) = G(theta) C(0)`` (eq. 1) of ``controller``, goal at
    the origin with heading 0; "first" is along a grid of 4000 headings uniform in
    ``log|theta|`` from ``start.theta`` to ``1e-6 start.theta``, the crossing then polished.
    """
    c0 = controller.fit(start.x, start.y, start.theta)

    def distance(s: float) -> float:
        return float(np.hypot(*controller.position(math.copysign(math.exp(s), start.theta), c0)))

    s_grid = np.linspace(
        math.log(abs(start.theta)), math.log(abs(start.theta)) - 6 * math.log(10), 4000
    )
    along = np.hypot(*controller.position(np.copysign(np.exp(s_grid), start.theta), c0).T)
    inside = np.flatnonzero(along <= reach)
    if inside.size == 0 or inside[0] == 0:
        raise check.ParameterError(
            "region_reach", f"the exact path from {start} never comes within {reach} m"
        )
    k = int(inside[0])
    s_cross = brentq(lambda s: distance(s) - reach, s_grid[k - 1], s_grid[k], xtol=1e-14)
    centre = controller.position(math.copysign(math.exp(s_cross), start.theta), c0)
    return Circle(float(centre[0]), float(centre[1]), radius)


def compare_controllers(
    headings: tuple[float, ...] = DEFAULT_HEADINGS,
    distances: tuple[float, ...] = DEFAULT_DISTANCES,
    *,
    bearing: float = PAPER_BEARING,
    region_reach: float = 1.24,
    region_radius: float = 0.3,
    a: float = -0.0001,
    beta: float = -5.0,
    terms: int = 3,
    theta_stop: float = 1e-6,
    max_switches: int = 50,
    samples: int = 200,
    progress: Callable[[float], None] | None = None,
) -> ComparisonResult:
    """Run the three controllers over the grid of start poses, free and with a region.

    Parameters
    ----------
    headings : tuple of float
        Start headings, rad, relative to the goal heading 0; non-zero, ``|heading| > theta_stop``.
    distances : tuple of float
        Start distances from the goal, m, each greater than ``region_reach + region_radius`` so
        the start lies outside the region.
    bearing : float
        Direction of the start positions seen from the goal (at the origin), rad.
    region_reach, region_radius : float
        The region of the ``"region"`` case: radius ``region_radius`` (m), centred on the exact
        path where it first comes within ``region_reach`` (m) of the goal; ``region_reach >
        region_radius`` so the goal is outside it.
    a, beta, terms
        Gains and number of coefficients of all three controllers (see :class:`BesselController`).
    theta_stop, max_switches, samples
        Simulation settings of every run (see :class:`SimulationSettings`).
    progress : callable, optional
        Called with the fraction of the runs done (0 to 1) after each run.

    Returns
    -------
    ComparisonResult

    Notes
    -----
    ``theta_stop`` defaults to 1e-6 rather than the simulations' 1e-4: an exact controller then
    ends ``|G(theta_stop) C| ~ theta_stop^3 |C|`` from the goal, far below any error of the
    approximation, and the runs at small start headings, which switch a dozen times against the
    region and make long excursions, have the headroom to finish.

    Cost: the small-angle runs integrate eq. (2) (0.05 to 0.3 s each); the default grid, 11
    headings x 3 distances x 2 cases x 3 controllers, takes 7 to 12 s on one core.
    """
    heading_array = np.array([check.finite("headings", h) for h in headings], dtype=np.float64)
    distance_array = np.array([check.positive("distances", d) for d in distances], dtype=np.float64)
    if heading_array.size == 0 or distance_array.size == 0:
        raise check.ParameterError("headings, distances", "must not be empty")
    check.positive("region_radius", region_radius)
    if not check.finite("region_reach", region_reach) > region_radius:
        raise check.ParameterError(
            "region_reach",
            f"must be > region_radius ({region_radius}) so the goal is outside the region, "
            f"got {region_reach}",
        )
    if not distance_array.min() > region_reach + region_radius:
        raise check.ParameterError(
            "distances",
            f"must be > region_reach + region_radius ({region_reach + region_radius}) so the "
            f"start is outside the region, got {distance_array.min()}",
        )
    settings = {
        "a": a,
        "beta": beta,
        "terms": terms,
        "theta_stop": theta_stop,
        "max_switches": max_switches,
        "region_reach": region_reach,
        "goal_tolerance": Goal().tolerance,
    }
    shape = (len(CASES), distance_array.size, heading_array.size)
    final = {run.key: np.full(shape, np.nan) for run in CONTROLLERS}
    switches = {run.key: np.full(shape, -1, dtype=np.int_) for run in CONTROLLERS}
    status = {run.key: np.full(shape, "failed", dtype="<U16") for run in CONTROLLERS}
    centres = np.empty((distance_array.size, heading_array.size, 2))
    failures: list[str] = []
    exact = BesselController(a=a, beta=beta, terms=terms, basis="bessel")
    total, done = final[CONTROLLERS[0].key].size * len(CONTROLLERS), 0
    for d_index, distance in enumerate(distance_array):
        for h_index, heading in enumerate(heading_array):
            start = Pose(
                float(distance * math.cos(bearing)), float(distance * math.sin(bearing)), heading
            )
            region = region_on_path(start, exact, region_reach, region_radius)
            centres[d_index, h_index] = region.centre
            for c_index, regions in enumerate(((), (region,))):
                for run in CONTROLLERS:
                    scenario = Scenario(
                        start=start,
                        controller=BesselController(a=a, beta=beta, terms=terms, basis=run.basis),
                        regions=regions,
                        settings=SimulationSettings(
                            engine=run.engine,
                            theta_stop=theta_stop,
                            max_switches=max_switches,
                            samples=samples,
                        ),
                        name=f"compare-{run.key}",
                    )
                    index = (c_index, d_index, h_index)
                    done += 1
                    if progress is not None:
                        progress((done - 1) / total)
                    try:
                        result = simulate(scenario)
                    except RuntimeError as error:
                        # One singular or unresolvable run must not hide the rest of the grid;
                        # it is reported as failed, with its reason.
                        failures.append(
                            f"{run.key}, {CASES[c_index]}, distance {distance:g} m, heading "
                            f"{heading:g} rad: {error}"
                        )
                        continue
                    final[run.key][index] = result.final_distance
                    switches[run.key][index] = result.switches
                    status[run.key][index] = result.status
    if progress is not None:
        progress(1.0)
    return ComparisonResult(
        headings=heading_array,
        distances=distance_array,
        bearing=float(bearing),
        cases=CASES,
        controllers=CONTROLLERS,
        region_centres=centres,
        region_radius=float(region_radius),
        final_distance=final,
        switches=switches,
        status=status,
        failures=tuple(failures),
        settings=settings,
    )


def comparison_table(result: ComparisonResult, markdown: bool = True) -> str:
    """The comparison as a table: one row per case, start distance and controller.

    Each cell, one column per start heading, reads ``final distance [m] (switches)``; a run that
    ended ``precision_lost`` has a ``*`` after it, a failed run reads ``failed``.  The markdown
    table is followed by its caption (pandoc's ``Table:`` paragraph), which says what the cells,
    the rows and the marks mean.  ``markdown=False`` gives plain aligned text, without caption.
    """
    header = ["case", "distance [m]", "controller"] + [f"{h:.3g} rad" for h in result.headings]
    rows: list[list[str]] = []
    for c_index, case in enumerate(result.cases):
        for d_index, distance in enumerate(result.distances):
            for run in result.controllers:
                cells = []
                for h_index in range(result.headings.size):
                    index = (c_index, d_index, h_index)
                    status = result.status[run.key][index]
                    if status == "failed":
                        cells.append("failed")
                    else:
                        cells.append(
                            f"{result.final_distance[run.key][index]:.1e} "
                            f"({result.switches[run.key][index]})"
                            + ("*" if status == "precision_lost" else "")
                        )
                rows.append([case, f"{distance:g}", run.key, *cells])
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(lines) + "\n\n" + comparison_caption(result) + "\n"
    widths = [max(len(line[k]) for line in [header, *rows]) for k in range(len(header))]
    return (
        "\n".join(
            "  ".join(cell.ljust(width) for cell, width in zip(line, widths, strict=True)).rstrip()
            for line in [header, *rows]
        )
        + "\n"
    )


def comparison_caption(result: ComparisonResult) -> str:
    """The caption of :func:`comparison_table`: what is compared, what a cell holds, the marks."""
    runs = ", ".join(
        f"{run.key} ({run.basis} basis, {run.engine} engine)" for run in result.controllers
    )
    lost = sum(
        int(np.count_nonzero(status == "precision_lost")) for status in result.status.values()
    )
    failed = sum(int(np.count_nonzero(status == "failed")) for status in result.status.values())
    tolerance = result.settings.get("goal_tolerance")
    return (
        f"Table: final distance to the goal in metres, and in brackets the number of switches, "
        f"of the controllers {runs}, from start headings of "
        f"{result.headings.min():g} to {result.headings.max():g} rad (columns, relative to the "
        f"goal heading) at start distances of "
        f"{', '.join(f'{d:g}' for d in result.distances)} m, in free space ('free') and with a "
        f"circle of radius {result.region_radius:g} m on the exact controller's path "
        f"('region'). "
        + (f"A run converged when it ends within {tolerance:g} m. " if tolerance else "")
        + f"{lost} run{'s' if lost != 1 else ''} ended precision_lost (marked *): after many "
        f"switches double precision no longer resolved the path, and the run stopped at the "
        f"last switch it could resolve. "
        + (f"{failed} run{'s' if failed != 1 else ''} failed. " if failed else "")
        + f"compare.png draws distances below {DISTANCE_FLOOR:g} m on a floor at "
        f"{DISTANCE_FLOOR:g} m (a log axis has no 0)."
    )


def _json_float(value: float) -> float | None:
    # JSON has no NaN: a failed run has no final distance.
    return float(value) if math.isfinite(value) else None
