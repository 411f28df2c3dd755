"""``polar-cbf``: the polar law filtered by a control-barrier-function QP at every sample.

The unicycle's clearance has relative degree 2 in ``omega`` (the turn rate does not move the
axle), so the barrier is put on a point ``l`` from the axle on the side the robot drives to (the
usual way round it; ``d = +1`` when the polar law drives forwards, ``-1`` when it drives the whole
way backwards to a goal behind the start, Corke's rule)::

    p      = (x + d l cos theta, y + d l sin theta)
    p'     = J(theta) u,   J = [[cos theta, -d l sin theta], [sin theta, d l cos theta]],
    u      = (v, omega)

With the point always ahead (``d = +1``, as before issue #31), a robot driving backwards had it
trailing: the filter held the point while the axle backed into the region, or halted it (at
seed 1, 41 of 100 random-circles cases with the goal ahead succeeded, 2 of 100 behind).

For each region ``i`` within sensing range, ``h_i = clearance_i(p) - margin`` and its gradient
``n_i`` (the unit vector away from the nearest boundary point; ``(p - c) / |p - c|`` for a circle),
the constraint ``h_i' + gamma h_i >= 0`` is linear in ``u``:  ``-n_i' J u <= gamma h_i``.

The margin covers the offset and the sampling: the axle is within ``l`` of ``p``, so
``h_i >= 0`` keeps it ``margin - l`` clear of region ``i``; ``margin - l`` covers what zero-order
hold adds between samples, where the constraint is enforced at the sample only (the point's
velocity turns by at most ``omega T``: a drift of ``|omega| T^2 sqrt(v^2 + l^2 omega^2) / 2``,
about 8 mm a period at the limits, decaying at ``gamma``).

The QP, solved by Clarabel (an interior-point conic solver) at every sample::

    minimise   (v - v_p)^2 + w (omega - omega_p)^2
    subject to -n_i' J u <= gamma h_i                        every region in range
               v_lo <= v <= v_hi,  omega_lo <= omega <= omega_hi

where ``(v_p, omega_p)`` is :func:`.polar.polar_law`'s command and the box is the speed limits
intersected with what the acceleration limits reach from the applied command within one period,
so that the loop's limits (:meth:`besselnav.loop.MotionLimits.body`) leave the solution as it is.
``w`` (m^2) weighs turning against slowing.  An infeasible QP (or a solver failure) commands a
stop, ``(0, 0)``, for that sample (the loop brakes at the acceleration limit) and is counted; a
robot that stays stopped ends ``stuck``.

Gains: the polar law's textbook triple (3, 8, -1.5: :class:`.polar.PolarGains`' defaults, not
``polar``'s tuned ones, so that the barrier's grid was run on the nominal law it filters);
``l = 0.1`` m, ``margin = l + 0.02`` m, ``gamma = 1`` /s and ``w = 0.02`` m^2, chosen by the
procedure of :mod:`besselnav.bench.tuning` (30 held-out cases of each suite, seed 0, success
share first, then the median time of the successes): ``gamma`` in {1, 2, 5} x ``w`` in
{0.02, 0.1, 0.5} at ``l = 0.1`` gave success shares 0.550 0.450 0.267 / 0.433 0.517 0.283 /
0.050 0.050 0.050, and ``l = 0.3`` with ``w = 0.02`` gave 0.083, 0.067, 0.017.  (On the
procedure's former cases, 60 of ``random-circles`` alone, ``gamma = 2``, ``w = 0.1`` had won
with 0.533; with the point always ahead the best had been 0.250.)  The failures
are mostly ``stuck``: the filter slows the robot to a halt in front of a region (the known
deadlock of CBF-QP filters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _validation as check
from ...core.obstacles import Circle
from ...loop.limits import MotionLimits
from ...loop.sensors import Surroundings
from ...planning.canonical import canonical_regions
from .base import POSE_AND_REGIONS, Pose3, Readings, Task
from .polar import PolarGains, goal_pose, polar_law, start_direction


def _clarabel() -> Any:
    try:
        import clarabel
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError(
            "the polar-cbf controller needs the Clarabel QP solver, which besselnav's install "
            "brings: pip install clarabel (or install besselnav again)"
        ) from None
    return clarabel


@dataclass(frozen=True)
class BarrierGains:
    """``look_ahead`` l (m, > 0), ``margin`` (m, > l), ``gamma`` (1/s, > 0, ``gamma T <= 1``
    checked at reset), ``turn_weight`` w (m^2, > 0)."""

    look_ahead: float = 0.1
    margin: float = 0.12
    gamma: float = 1.0
    turn_weight: float = 0.02

    def __post_init__(self) -> None:
        check.positive("look_ahead", self.look_ahead)
        check.positive("gamma", self.gamma)
        check.positive("turn_weight", self.turn_weight)
        if not self.margin > self.look_ahead:
            raise check.ParameterError(
                "margin", f"must be > look_ahead = {self.look_ahead} m, got {self.margin}"
            )


class PolarCBF:
    """The polar law through a CBF quadratic program (see the module docstring)."""

    name = "polar-cbf"
    sensors = POSE_AND_REGIONS
    map_given = False

    def __init__(self, gains: PolarGains | None = None, barrier: BarrierGains | None = None):
        self.gains = gains or PolarGains()
        self.barrier = barrier or BarrierGains()
        self.ending: str | None = None
        self.goal = (0.0, 0.0, 0.0)
        self.direction = 1.0
        self.solves = self.infeasible = 0
        _clarabel()  # fail here, naming the extra, if the solver is missing
        self._settings: Any = None  # the solver's settings, made when first needed
        self._limits = MotionLimits()

    def __getstate__(self) -> dict[str, Any]:
        # The solver's settings object does not pickle; the runner may send controllers to
        # other processes.
        return {**self.__dict__, "_settings": None}

    def reset(self, task: Task) -> None:
        """Take the goal pose, the start direction and the limits of ``task``; clear the counters.

        Raises
        ------
        ParameterError
            If ``gamma T > 1`` for the task's period ``T``.
        """
        if self.barrier.gamma * task.period > 1.0:
            raise check.ParameterError(
                "gamma", f"gamma T must be <= 1 (T = {task.period} s), got {self.barrier.gamma}"
            )
        self.ending = None
        self.goal = goal_pose(task)
        self.direction = start_direction(task)
        self.solves = self.infeasible = 0
        self._limits = task.limits

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The polar law's command at the true pose through the barrier's QP (:meth:`filter`;
        ``(0, 0)`` where it fails): ``(v, omega)``, m/s and rad/s."""
        pose = readings.pose
        assert pose is not None
        nominal = polar_law(pose, self.goal, self.gains, self.direction)
        return self.filter(pose, nominal, readings)

    def filter(
        self, pose: Pose3, nominal: tuple[float, float], sensing: Readings
    ) -> tuple[float, float]:
        """The QP's ``(v, omega)`` closest to ``nominal``, or ``(0, 0)`` if infeasible."""
        limits, barrier = self._limits, self.barrier
        period = sensing.period
        v0, w0 = sensing.applied
        dv, dw = limits.max_acceleration * period, limits.max_turn_acceleration * period
        v_lo, v_hi = max(-limits.max_speed, v0 - dv), min(limits.max_speed, v0 + dv)
        w_lo, w_hi = max(-limits.max_turn_rate, w0 - dw), min(limits.max_turn_rate, w0 + dw)

        x, y, theta = pose
        c, s = math.cos(theta), math.sin(theta)
        # The point leads the motion: ahead of the axle when the polar law drives forwards,
        # behind it when it drives backwards (Corke's rule for a goal behind the robot); a point
        # trailing the motion would be held by the filter while the axle drives into a region.
        ahead = barrier.look_ahead * self.direction
        point = np.array([x + ahead * c, y + ahead * s])
        rows: list[Any] = []
        bounds: list[Any] = []
        if sensing.surroundings is not None and len(sensing.surroundings):
            h, n = canonical(sensing.surroundings).barriers(point)
            # n' J = [n . (c, s), l n . (-s, c)]
            along, across = n[:, 0] * c + n[:, 1] * s, ahead * (n[:, 1] * c - n[:, 0] * s)
            rows.append(-np.stack([along, across], axis=1))
            bounds.append(barrier.gamma * (h - barrier.margin))
        rows.append(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]))
        bounds.append(np.array([v_hi, -v_lo, w_hi, -w_lo]))
        a_matrix = np.concatenate(rows)
        b_vector = np.concatenate(bounds)

        from scipy import sparse

        weight = barrier.turn_weight
        p_matrix = sparse.csc_matrix(np.diag([2.0, 2.0 * weight]))
        q_vector = np.array([-2.0 * nominal[0], -2.0 * weight * nominal[1]])
        solver = _clarabel()
        if self._settings is None:
            self._settings = solver.DefaultSettings()
            self._settings.verbose = False
        self.solves += 1
        solution = solver.DefaultSolver(
            p_matrix,
            q_vector,
            sparse.csc_matrix(a_matrix),
            b_vector,
            [solver.NonnegativeConeT(len(b_vector))],
            self._settings,
        ).solve()
        if solution.status not in (solver.SolverStatus.Solved, solver.SolverStatus.AlmostSolved):
            self.infeasible += 1
            return 0.0, 0.0
        v, w = (float(u) for u in solution.x)
        # Interior-point solutions may sit a rounding outside the box: clip to it.
        return min(max(v, v_lo), v_hi), min(max(w, w_lo), w_hi)

    def counters(self) -> dict[str, int]:
        """``{"qp_solves": n, "qp_infeasible": m}``: the QPs solved and those that failed (the
        robot then stopped)."""
        return {"qp_solves": self.solves, "qp_infeasible": self.infeasible}


def canonical(seen: Surroundings) -> Surroundings:
    """The regions in range in their canonical writing (:mod:`besselnav.planning.canonical`:
    duplicates and circles inside circles dropped, the rest sorted): one QP row per region of
    the set, in an order no rewriting of the world changes, so that the solver's answer does
    not depend on how the world is listed."""
    pairs = zip(seen.centres.tolist(), seen.radii.tolist(), strict=True)
    circles = [Circle(x, y, r) for (x, y), r in pairs]
    regions = canonical_regions([*circles, *seen.others])
    kept = [r for r in regions if isinstance(r, Circle)]
    return Surroundings(
        np.array([(c.x, c.y) for c in kept], dtype=np.float64).reshape(-1, 2),
        np.array([c.radius for c in kept], dtype=np.float64),
        tuple(r for r in regions if not isinstance(r, Circle)),
    )
