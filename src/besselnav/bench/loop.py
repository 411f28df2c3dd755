"""The one sampled loop that runs every controller of the benchmark.

At sample ``k`` (time ``t_k = k T``, ``T = 1 / rate``) the loop

1. ends the run if the robot is within ``goal_tolerance`` of the goal position (``success``),
   at the time limit (``timeout``) or without progress (``stuck``, below);
2. builds what the controller may sense (:mod:`.sensing`): for the baselines the true pose and
   the regions within ``sensing_range``; for a distance-only controller (Bessel's) the heading and
   the distance reading ``world.clearance(position)``, the position hidden as ``nan``;
3. calls the controller, timing that call alone (``time.perf_counter_ns``); a controller that
   reports its own ending (``ending``, e.g. ``zeno``) ends the run with that status;
4. applies the same limits to every command (:func:`apply_limits`): ``|v| <= max_speed`` and
   ``|omega| <= max_turn_rate`` by scaling both together, which keeps the curvature (the path of
   Bessel's controller is a function of the heading alone, see :mod:`besselnav.core.drive`), then
   the acceleration limits on the change from the previous applied command, scaling the change of
   both together;
5. holds the applied ``(v, omega)`` for one period, over which the robot moves exactly on an arc
   (:func:`besselnav.core.drive.unicycle_arc`), and checks the arc for a collision *between*
   samples.

Collision check.  The clearance is 1-Lipschitz, so an arc of length ``L = |v| T`` between
clearances ``d_a`` and ``d_b`` stays above ``(d_a + d_b - L) / 2``.  An arc whose bound falls
below the lowest clearance so far (less :data:`METRIC_TOLERANCE`) is bisected
(:func:`besselnav.engines.arcs.lowest_on_arcs`) for the minimum clearance; one whose minimum may
be below zero is searched again down to :data:`DEPTH_TOLERANCE`.  A region entered and left between
two samples is therefore never missed unless shallower than 1e-9 m.

Statuses (:data:`STATUSES`):

* ``success``: within ``goal_tolerance`` of the goal position at a sample, before the time limit,
  without a collision (the goal heading is not judged);
* ``collision``: the clearance fell below zero anywhere on the path (the run ends at the end of the
  arc that entered the region);
* ``timeout``: ``time_limit`` reached;
* ``stuck``: the distance to the goal did not fall by ``stuck_progress`` for ``stuck_time``.  A
  controller with no admissible command stops (``polar-cbf`` on an infeasible QP, ``dwa`` with an
  empty window) and is counted here once it stays stopped, not as a status of its own;
* a controller's own ending: ``zeno``, ``precision_lost``, ``max_switches`` and ``stopped`` (the
  heading reached ``theta_stop`` away from the goal) from Bessel's controller, and ``cascade``
  from ``bessel-guarded`` (a cascade of switches it could not break).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.drive import unicycle_arc
from ..engines.arcs import lowest_on_arcs
from .controllers.base import Controller
from .sensing import Sensing, Surroundings
from .world import Case, Limits, World

STATUSES = (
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
#: The minimum clearance is reported to this, m.
METRIC_TOLERANCE = 1e-4
#: A collision shallower than this may go unseen between samples, m (the engines' depth tolerance).
DEPTH_TOLERANCE = 1e-9
#: "Near a region" for the share of time near one, m.
NEAR = 0.1


def apply_limits(
    command: tuple[float, float], previous: tuple[float, float], limits: Limits
) -> tuple[float, float]:
    """The command ``(v, omega)`` (m/s, rad/s) the robot can carry out after ``previous``.

    Speed limits first, both scaled by one factor so the curvature ``omega / v`` is kept; then the
    change from ``previous`` limited to ``max_acceleration T`` and ``max_turn_acceleration T``,
    the change of both scaled by one factor.  ``previous`` lies within the speed limits, so the
    result does too (the box is convex).
    """
    v, omega = command
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ValueError(f"the controller commanded a non-finite (v, omega) = ({v}, {omega})")
    scale = max(1.0, abs(v) / limits.max_speed, abs(omega) / limits.max_turn_rate)
    v, omega = v / scale, omega / scale
    period = limits.period
    dv, domega = v - previous[0], omega - previous[1]
    change = max(
        1.0,
        abs(dv) / (limits.max_acceleration * period),
        abs(domega) / (limits.max_turn_acceleration * period),
    )
    return previous[0] + dv / change, previous[1] + domega / change


@dataclass
class RunRecord:
    """One run of one controller on one case: its status, metrics and path.

    Times in s, lengths in m.  ``time`` is the time to the goal for a success, else the time at
    which the run ended.  ``effort`` is ``int (v^2 + omega^2) dt`` (units m^2/s + rad^2/s, summed
    as numbers); ``mean_abs_dv`` is the mean of ``|dv/dt|`` over the run, the total variation of
    the piecewise-constant applied speed (from rest) divided by ``time``, m/s^2.  ``near_share`` is
    the share of samples whose clearance is below :data:`NEAR`.  ``compute_us_median`` and
    ``compute_us_p99`` are the controller's time per call, µs.  ``switches`` (Bessel's controller),
    ``qp_solves`` and ``qp_infeasible`` (``polar-cbf``) are None for controllers without them.

    ``t, x, y, theta`` (shape ``(steps + 1,)``) are the samples of the path; ``v, omega`` (shape
    ``(steps,)``) the commands applied over each period.
    """

    controller: str
    status: str
    time: float
    path_length: float
    min_clearance: float
    near_share: float
    effort: float
    mean_abs_dv: float
    compute_us_median: float
    compute_us_p99: float
    steps: int
    final_distance: float
    switches: int | None = None
    qp_solves: int | None = None
    qp_infeasible: int | None = None
    counters: dict[str, int] = field(default_factory=dict)
    t: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    x: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    y: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    theta: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    v: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    omega: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def success(self) -> bool:
        return self.status == "success"

    def to_dict(self, arrays: bool = False) -> dict[str, Any]:
        """JSON-ready: plain floats and ints, non-finite numbers as None (JSON has no inf),
        the path samples only with ``arrays``."""
        data: dict[str, Any] = {}
        for name in (
            "controller",
            "status",
            "time",
            "path_length",
            "min_clearance",
            "near_share",
            "effort",
            "mean_abs_dv",
            "compute_us_median",
            "compute_us_p99",
            "steps",
            "final_distance",
            "switches",
            "qp_solves",
            "qp_infeasible",
        ):
            value = getattr(self, name)
            if isinstance(value, float) and not math.isfinite(value):
                value = None
            data[name] = value
        data["counters"] = dict(self.counters)
        if arrays:
            for name in ("t", "x", "y", "theta", "v", "omega"):
                data[name] = [float(c) for c in getattr(self, name)]
        return data


def run_case(controller: Controller, case: Case, limits: Limits) -> RunRecord:
    """Run ``controller`` on ``case`` under ``limits`` (see the module docstring)."""
    world = case.world
    period = limits.period
    controller.reset(case, limits)
    gx, gy = case.goal
    x, y, theta = (float(c) for c in case.start)
    applied = (0.0, 0.0)  # the robot starts at rest
    step_limit = math.ceil(limits.time_limit * limits.rate - 1e-9)
    distance_only = controller.senses == "distance"

    d = float(world.clearance(np.array([x, y])))
    lowest = d
    xs, ys, thetas = [x], [y], [theta]
    vs: list[float] = []
    omegas: list[float] = []
    calls: list[int] = []
    near = effort = path = variation = 0.0
    anchor_distance, anchor_k = math.hypot(gx - x, gy - y), 0
    k = 0
    status = "collision" if d < 0.0 else ""
    while not status:
        distance = math.hypot(gx - x, gy - y)
        if distance <= limits.goal_tolerance:
            status = "success"
            break
        if k >= step_limit:
            status = "timeout"
            break
        if distance <= anchor_distance - limits.stuck_progress:
            anchor_distance, anchor_k = distance, k
        elif (k - anchor_k) * period >= limits.stuck_time:
            status = "stuck"
            break
        if distance_only:
            pose = (math.nan, math.nan, theta)
            sensing = Sensing(k, period, applied, d)
        else:
            pose = (x, y, theta)
            seen = Surroundings.around(world, (x, y), limits.sensing_range)
            sensing = Sensing(k, period, applied, d, seen)
        started = time.perf_counter_ns()
        command = controller.command(k * period, pose, sensing)
        calls.append(time.perf_counter_ns() - started)
        if controller.ending is not None:
            status = controller.ending
            break
        v, omega = apply_limits(command, applied, limits)
        x1, y1, theta1 = (float(c) for c in unicycle_arc(x, y, theta, v, omega, period))
        d1 = float(world.clearance(np.array([x1, y1])))
        length = abs(v) * period
        if 0.5 * (d + d1 - length) < min(lowest, d1) - METRIC_TOLERANCE:
            lowest = _lowest_on_arc(world, (x, y, theta), (v, omega), period, (d, d1), lowest)
        lowest = min(lowest, d1)
        near += period if d < NEAR else 0.0
        effort += (v * v + omega * omega) * period
        path += length
        variation += abs(v - applied[0])
        applied = (v, omega)
        x, y, theta, d = x1, y1, theta1, d1
        xs.append(x)
        ys.append(y)
        thetas.append(theta)
        vs.append(v)
        omegas.append(omega)
        k += 1
        if lowest < 0.0:
            status = "collision"

    total = k * period
    compute = np.asarray(calls, dtype=np.float64) / 1e3
    counters = controller.counters()
    return RunRecord(
        controller=controller.name,
        status=status,
        time=total,
        path_length=path,
        min_clearance=lowest,
        near_share=near / total if total else 0.0,
        effort=effort,
        mean_abs_dv=variation / total if total else 0.0,
        compute_us_median=float(np.median(compute)) if compute.size else math.nan,
        compute_us_p99=float(np.percentile(compute, 99)) if compute.size else math.nan,
        steps=k,
        final_distance=math.hypot(gx - x, gy - y),
        switches=counters.get("switches"),
        qp_solves=counters.get("qp_solves"),
        qp_infeasible=counters.get("qp_infeasible"),
        counters=counters,
        t=np.arange(k + 1, dtype=np.float64) * period,
        x=np.array(xs),
        y=np.array(ys),
        theta=np.array(thetas),
        v=np.array(vs),
        omega=np.array(omegas),
    )


def _lowest_on_arc(
    world: World,
    start: tuple[float, float, float],
    speeds: tuple[float, float],
    period: float,
    ends: tuple[float, float],
    lowest: float,
) -> float:
    """The lowest clearance on one arc, or so far (m): to :data:`METRIC_TOLERANCE`, and to
    :data:`DEPTH_TOLERANCE` wherever it may be below zero."""

    def one(values: tuple[float, ...]) -> tuple[FloatArray, ...]:
        return tuple(np.array([c], dtype=np.float64) for c in values)

    x, y, theta = one(start)
    v, omega = one(speeds)
    d_start, d_end = one(ends)

    def search(best: float, tolerance: float) -> float:
        return lowest_on_arcs(
            world.clearance, (x, y, theta), (v, omega), period, (d_start, d_end), best, tolerance
        )

    best = search(min(lowest, *ends), METRIC_TOLERANCE)
    if best < METRIC_TOLERANCE:
        # Whether the path entered a region: search below zero with the depth tolerance.
        best = min(best, search(0.0, DEPTH_TOLERANCE))
    return best
