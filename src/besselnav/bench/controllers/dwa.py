"""``dwa``: the dynamic window approach (Fox, Burgard and Thrun, IEEE RAM 1997).

At every sample, with ``(v_0, omega_0)`` the command applied over the last period:

1. **Dynamic window.**  ``v`` in ``[v_0 - a T, v_0 + a T] & [0, max_speed]`` (forward only, as in
   the paper) and ``omega`` in ``[omega_0 - a_w T, omega_0 + a_w T] & [-max_turn_rate,
   max_turn_rate]``: what the acceleration limits reach within one period, sampled on a grid of
   ``speeds x turns`` values (ends included).
2. **Rollouts.**  Each ``(v, omega)`` held for ``horizon`` s, the arc sampled every ``step`` s
   (:func:`besselnav.core.drive.unicycle_arc`, exact) and the clearance of the sampled points to the
   regions within sensing range computed at once (the robot's own position among them: the
   distance reading is not read).  ``dist(v, omega)``, the paper's distance to the
   closest obstacle on the curvature, is the arc length to the first piece of the arc whose
   Lipschitz lower bound ``(d_j + d_(j+1) - v step) / 2`` is not positive (so no obstacle is
   missed between the points), or ``dist_cap`` if none; turning on the spot has ``dist_cap``.
3. **Admissible velocities.**  The robot must be able to stop before the obstacle:
   ``v T + v^2 / (2 a) <= dist(v, omega)`` (the paper's ``v <= sqrt(2 dist a)``, with the period
   during which the command is held).
4. **Objective.**  ``G = alpha heading + beta dist + gamma velocity``, each term divided by its
   largest value over the admissible set (the paper normalises all three to [0, 1]), where
   ``heading = pi - |bearing of the goal|`` seen from the pose the robot reaches when it drives
   one period at ``(v, omega)`` and then brakes at the acceleration limit along the same
   curvature (the paper's definition), ``dist`` is capped at ``dist_cap`` and ``velocity = v``.
   The paper's smoothing of ``G`` over the window is left out.
5. The best ``G`` wins; scores within :data:`SCORE_TIE` of it are a tie, which goes to the first
   velocity of the grid (the slowest, then the most clockwise), so that rounding does not choose.
6. If no velocity is admissible, brake: ``v = max(0, v_0 - a T)`` with the curvature kept, and
   count it (``no_admissible``).

DWA steers to a position: the goal heading is not used.

Weights and horizon: ``alpha, beta, gamma = 0.6, 0.2, 0.2`` and a 1.5 s horizon (points every
0.1 s, a window of 7 x 15 velocities, ``dist_cap = 3`` m), chosen by the procedure of
:mod:`besselnav.bench.tuning` (30 held-out cases of each suite, seed 0, success share first,
then the median time of the successes): weights (0.8, 0.1, 0.1), (0.6, 0.2, 0.2),
(0.4, 0.3, 0.3) x horizons 1.5 s, 3 s gave success shares 0.650 0.417 / 0.650 0.450 /
0.483 0.383; the tie at 1.5 s went to the median time, 7.10 s against 7.25 s.  (On the
procedure's former cases, 60 of ``random-circles`` alone, (0.8, 0.1, 0.1) had won, 0.683
against 0.600.)  The winner lies at the grid's edge (the shorter horizon); shorter was not
tried.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import _validation as check
from ...core.drive import unicycle_arc
from ...loop.limits import MotionLimits
from .base import POSE_AND_REGIONS, Pose3, Readings, Task

#: Scores (each term in [0, 1]) closer than this to the best are a tie.  Turning in place at rest,
#: every rollout ends where the robot stands, and scores equal in exact arithmetic differ by
#: rounding (1e-13 seen), which no two frames of one world share: the same world rotated chose
#: another turn rate (issue #32, the world moved).
SCORE_TIE = 1e-9


@dataclass(frozen=True)
class WindowSettings:
    """Weights and sampling of the dynamic window.

    Parameters
    ----------
    alpha, beta, gamma : float
        Weights of heading, clearance (``dist``) and velocity, ``>= 0``.
    horizon : float
        Rollout time, s.
    step : float
        Spacing of the rollout's points, s.
    speeds, turns : int
        Grid of the window: values of ``v`` and of ``omega`` (``>= 2``).
    dist_cap : float
        ``dist`` of a velocity with no obstacle on its arc within the horizon, m.
    """

    alpha: float = 0.6
    beta: float = 0.2
    gamma: float = 0.2
    horizon: float = 1.5
    step: float = 0.1
    speeds: int = 7
    turns: int = 15
    dist_cap: float = 3.0

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "gamma"):
            check.non_negative(name, getattr(self, name))
        for name in ("horizon", "step", "dist_cap"):
            check.positive(name, getattr(self, name))
        check.integer_at_least("speeds", self.speeds, 2)
        check.integer_at_least("turns", self.turns, 2)


class DynamicWindow:
    """The dynamic window approach (see the module docstring)."""

    name = "dwa"
    sensors = POSE_AND_REGIONS
    map_given = False

    def __init__(self, settings: WindowSettings | None = None) -> None:
        self.settings = settings or WindowSettings()
        self.ending: str | None = None
        self.goal = (0.0, 0.0)
        self.limits = MotionLimits()
        self.no_admissible = 0
        s = self.settings
        self._times = np.arange(1, math.ceil(s.horizon / s.step - 1e-9) + 1) * s.step

    def reset(self, task: Task) -> None:
        """Take the goal and the limits of ``task``; clear the ending and the counter."""
        self.ending = None
        self.goal = task.goal
        self.limits = task.limits
        self.no_admissible = 0

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The best-scoring ``(v, omega)`` (m/s, rad/s) of the window's grid around the applied
        speeds, among those that can stop within their arc's clearance; without one, the hardest
        braking along the applied curvature (counted ``no_admissible``)."""
        pose, sensing = readings.pose, readings
        assert pose is not None
        s, limits, period = self.settings, self.limits, sensing.period
        v0, w0 = sensing.applied
        accel, turn_accel = limits.max_acceleration, limits.max_turn_acceleration
        v_lo, v_hi = max(0.0, v0 - accel * period), min(limits.max_speed, v0 + accel * period)
        if v_lo > v_hi:  # only if the applied speed was negative
            v_lo = v_hi = max(0.0, min(limits.max_speed, v0 + accel * period))
        w_step = turn_accel * period
        w_lo = max(-limits.max_turn_rate, w0 - w_step)
        w_hi = min(limits.max_turn_rate, w0 + w_step)
        v_grid, w_grid = np.meshgrid(
            np.linspace(v_lo, v_hi, s.speeds), np.linspace(w_lo, w_hi, s.turns), indexing="ij"
        )
        v, w = v_grid.ravel(), w_grid.ravel()

        dist = self._distances(pose, v, w, sensing, v_hi)
        admissible = v * period + v * v / (2.0 * accel) <= dist
        if not admissible.any():
            self.no_admissible += 1
            v_brake = max(0.0, v0 - accel * period)
            return v_brake, (w0 * v_brake / v0 if v0 > 0.0 else 0.0)

        heading = self._heading(pose, v, w, period, accel)
        scores = np.zeros_like(v)
        for weight, term in ((s.alpha, heading), (s.beta, dist), (s.gamma, v)):
            top = float(np.max(term[admissible]))
            if weight and top > 0.0:
                scores += weight * term / top
        scores[~admissible] = -np.inf
        best = int(np.flatnonzero(scores >= scores.max() - SCORE_TIE)[0])
        return float(v[best]), float(w[best])

    def _distances(
        self, pose: Pose3, v: np.ndarray, w: np.ndarray, sensing: Readings, v_hi: float
    ) -> np.ndarray:
        """``dist(v, omega)`` (m) for every velocity of the window (module docstring, step 2)."""
        s = self.settings
        cap = np.full(v.shape, s.dist_cap)
        seen = sensing.surroundings
        if seen is None or not len(seen):
            return cap
        x, y, theta = pose
        # Only regions the rollouts can reach matter.
        seen = seen.near((x, y), v_hi * s.horizon + 1e-9)
        moving = v > 0.0
        if not len(seen) or not moving.any():
            return cap
        vm, wm = v[moving], w[moving]
        px, py, _ = unicycle_arc(x, y, theta, vm[:, None], wm[:, None], self._times[None, :])
        d = seen.clearance(np.stack([px, py], axis=-1))
        # The first piece starts at the robot: its clearance from the same regions, never the
        # distance reading, whose error (a reading a few millimetres high, --noise distance=)
        # would let the first piece's bound pass an arc into a region within that error.
        here = float(seen.clearance(np.array([[x, y]]))[0])
        d = np.concatenate([np.full((len(vm), 1), here), d], axis=1)
        bound = 0.5 * (d[:, :-1] + d[:, 1:] - vm[:, None] * s.step)
        blocked = bound <= 0.0
        first = np.where(blocked.any(axis=1), np.argmax(blocked, axis=1), -1)
        along = np.where(first >= 0, vm * first * s.step, s.dist_cap)
        cap[moving] = np.minimum(along, s.dist_cap)
        return cap

    def _heading(
        self, pose: Pose3, v: np.ndarray, w: np.ndarray, period: float, accel: float
    ) -> np.ndarray:
        """``pi - |bearing of the goal|`` after one period at ``(v, omega)`` and braking (rad)."""
        x, y, theta = pose
        x1, y1, th1 = unicycle_arc(x, y, theta, v, w, period)
        # Braking at ``accel`` along the same curvature: a further arc of length v^2 / (2 a),
        # turning by omega v / (2 a) (the time to stop is v / a at the mean speed v / 2).
        brake = v / accel
        x2, y2, th2 = unicycle_arc(x1, y1, th1, 0.5 * v, w * 0.5, brake)
        bearing = np.arctan2(self.goal[1] - y2, self.goal[0] - x2) - th2
        bearing = np.abs(np.remainder(bearing + np.pi, 2.0 * np.pi) - np.pi)
        return np.asarray(np.pi - bearing, dtype=np.float64)

    def counters(self) -> dict[str, int]:
        """``{"no_admissible": n}``: the samples with no admissible velocity."""
        return {"no_admissible": self.no_admissible}
