"""The ``guarded`` avoidance mode: the paper's switch (eq. 6), a speed cap and a cascade breaker.

It senses what the paper's robot senses (the heading and "a boundary is here") and uses what only
the closed form gives: after a switch, the whole future path ``X(theta) = G(theta) C`` and its
speed ``u1 = a (H/a)(theta) C`` (eqs. 1, 3) are known to the robot before it moves.

Eq. (6) is 3 linear equations in ``N`` unknowns, and linear in ``beta``: its solutions are
``C = P + beta Q + Z z``, with ``P, Q`` the minimum-norm solutions for the right-hand sides
``[X; 0]`` and ``[0; w]`` (Corollary 1) and ``Z`` a basis of the null space of ``[G; H]``
(``N - 3`` columns).  At every hit at heading ``theta`` (``s = log|theta|``) the rule

1. **caps the speed.**  The speed along the new segment, on a grid of ``s`` from ``theta`` to
   ``theta_stop`` (spacing :data:`CAP_SPACING`), is ``|a| |p(s) + beta q(s)|`` (``p, q`` the
   speed profiles of the chosen ``P + Z z`` and ``Q``).  ``|beta|`` is shrunk from the paper's
   value to the largest one, at least ``min_beta`` (:data:`MIN_BETA`), for which that stays within
   :data:`CAP_SHARE` of the speed limit everywhere (at the switch itself that is the issue's rule
   ``|beta| |u1| <= limit``; the whole segment is checked because the speed can grow along it;
   ``whole_segment=False`` checks the switch only).  Where no ``beta`` in the range does, the one
   of least peak speed among those that respect the limit at the switch (all, if none does).
   The limit is the drive's (``max_wheel_speed`` times the wheel radius: the speed of a straight
   run at the wheels' limit); without a drive, or with unlimited wheels, the largest speed of the
   first segment (the path fitted at the start): a guarded run never goes faster than its
   unobstructed path would have.
2. **detects a cascade.**  From its own switches only (their headings and the closed-form
   positions ``G(theta_k) C``, which the robot knows without a map): the last
   :data:`CASCADE_SWITCHES` switches lie within :data:`CASCADE_WINDOW` of ``s`` (the switches
   accumulate), or the robot switches for the third time near where it switched two switches
   before while the switch in between was far (it bounces between the same two regions:
   ``|X_k - X_(k-2)| <= PING_PONG |X_k - X_(k-1)|`` twice in a row).
3. **breaks a cascade.**  For ``N >= 4``: ``z`` minimises the new segment's energy
   ``int w(s)^2 ds`` from the hit to ``theta_stop`` (a linear least-squares problem; the path that
   travels least in the L2 sense); the position and the reversed speed at the switch are eq. (6)'s
   and do not change.  For ``N = 3`` (no null space): ``beta`` itself is the freedom, taken in
   the capped range to minimise the same energy.  After :data:`CASCADE_BREAKS` consecutive
   switches in a cascade the rule gives up: the run ends ``cascade``.

Every ``C`` it returns satisfies eq. (6) for the ``beta`` it chose: position to
:data:`EQ6_POSITION` m, speed to :data:`EQ6_SPEED` relative (checked; one step of iterative
refinement is taken if not, and the minimum-norm solution kept if that fails too).  The tests
before and after a switch (``max_switches``, ``precision_lost``) are the paper rule's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import null_space

from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.rules import CASCADE, GRID_SPACING, STATUS_NAMES, SWITCH, after_switch, before_switch
from ..core.switching import Solution, minimum_norm_solution, switch_law
from .boundary import BoundaryRule, Outcome, closed_form_rounding

#: The smallest ``|beta|`` the speed cap may shrink to: a reversal at a tenth of the speed.
MIN_BETA = 0.1
#: A cascade: this many switches within :data:`CASCADE_WINDOW` of ``log|theta|``...
CASCADE_SWITCHES = 4
#: The window of ``log|theta|`` in which :data:`CASCADE_SWITCHES` switches make a cascade.
CASCADE_WINDOW = 0.1
#: ... or a return to within this share of the last hop of the place two switches back, twice.
PING_PONG = 0.25
#: Consecutive switches in a cascade after which the run ends ``cascade``.
CASCADE_BREAKS = 8
#: Share of the speed limit the cap holds the grid to, and the grid's spacing in ``log|theta|``:
#: between grid points the speed, smooth, exceeds its grid values by far less than the rest.
CAP_SHARE = 0.999
#: The cap's grid spacing in ``log|theta|`` (a fifth of the hit search's).
CAP_SPACING = GRID_SPACING / 5
#: How exactly a returned ``C`` meets eq. (6): the precision the switch tests hold the law to.
EQ6_POSITION = 1e-12
#: How exactly a returned ``C`` meets eq. (6)'s speed equation (relative).
EQ6_SPEED = 1e-12


@dataclass
class GuardedRule:
    """The guarded rule of this module, for one run (it remembers the run's switches).

    Parameters
    ----------
    controller : BesselController
    max_switches : int
    depth_tolerance : float
        As for :class:`.boundary.BoundaryRule`.
    speed_limit : float
        m/s, > 0: the largest forward speed a segment after a switch may reach.
    theta_stop : float
        rad: where the segments end (the speed cap and the energy are taken up to it).
    """

    controller: BesselController
    max_switches: int
    depth_tolerance: float
    speed_limit: float
    theta_stop: float
    #: The smallest ``|beta|`` the cap may shrink to.
    min_beta: float = MIN_BETA
    #: Cap the speed along the whole new segment (True), or at the switch only (the issue's rule
    #: ``|beta| |u1| <= limit``; for a controller that keeps the segment's speed by its time scale).
    whole_segment: bool = True
    #: ``(s, x, y)`` of every switch so far, goal frame.
    history: list[tuple[float, float, float]] = field(default_factory=list)
    #: Consecutive switches in a cascade so far.
    in_cascade: int = 0
    #: Switches whose ``|beta|`` was shrunk, and cascades broken (for summaries and tests).
    capped: int = 0
    broken: int = 0

    def root_uncertainty(self, theta: float, coefficients: FloatArray) -> float:
        """As :meth:`.boundary.BoundaryRule.root_uncertainty`."""
        paper = BoundaryRule(self.controller, self.max_switches, self.depth_tolerance)
        return paper.root_uncertainty(theta, coefficients)

    def at_hit(
        self, theta: float, coefficients: FloatArray, switches: int, hit_uncertainty: float = 0.0
    ) -> Outcome:
        """The outcome of a hit at heading ``theta`` (goal frame) with coefficients ``C``."""
        depth = self.depth_tolerance
        code = before_switch(switches, self.max_switches, hit_uncertainty, depth)
        if code != SWITCH:
            return Outcome(None, STATUS_NAMES[code])
        controller = self.controller
        basis, terms = controller.basis, controller.terms
        # The paper's switch first: where [G; H] has lost rank it raises SingularSwitchError, as
        # the paper's rule does, before any solve of this rule's own.
        switch_law(basis, terms, controller.beta, theta, coefficients)
        position = basis.position_matrix(theta, terms)
        row = basis.velocity_row(np.array([theta]), terms)[0]
        here = position @ coefficients
        speed = float(row @ coefficients)  # w = u1 / a before the switch
        cascade = self._note(theta, here)
        if self.in_cascade > CASCADE_BREAKS:
            return Outcome(None, STATUS_NAMES[CASCADE])
        # The speed profiles along the new segment, w(s) = p(s) + beta q(s) (eq. 6 is linear).
        rows = _segment_rows(controller, theta, self.theta_stop)
        matrix = np.vstack([position, row[None, :]])
        particular = minimum_norm_solution(matrix, np.concatenate([here, [0.0]])).coefficients
        reversal = minimum_norm_solution(matrix, np.array([0.0, 0.0, speed])).coefficients
        shift_p = shift_q = np.zeros(terms)
        if cascade and terms > 3:
            shift_p, shift_q = _least_energy_shifts(matrix, rows, particular, reversal)
        p, q = rows @ (particular + shift_p), rows @ (reversal + shift_q)
        beta = controller.beta
        if controller.beta < -self.min_beta:
            limit = CAP_SHARE * self.speed_limit / abs(controller.a)
            where = slice(None) if self.whole_segment else slice(0, 1)  # rows[0] is the hit's
            allowed = _capped_interval(p[where], q[where], limit, (controller.beta, -self.min_beta))
            if cascade and terms == 3:
                beta = _least_energy_beta(p, q, allowed)
            else:
                beta = allowed[0]
        if beta != controller.beta:
            self.capped += 1
        if cascade:
            self.broken += 1
        shift = shift_p + beta * shift_q
        solution = self._solve(theta, coefficients, beta, shift, matrix, here, speed)
        rounding = closed_form_rounding(controller, theta, solution.coefficients)
        if after_switch(rounding, depth) != SWITCH and shift.any():
            # The null-space term costs resolution near the goal: keep eq. (6)'s minimum norm.
            solution = self._solve(theta, coefficients, beta, 0.0 * shift, matrix, here, speed)
            rounding = closed_form_rounding(controller, theta, solution.coefficients)
        code = after_switch(rounding, depth)
        if code != SWITCH:
            return Outcome(None, STATUS_NAMES[code])
        return Outcome(solution)

    def _note(self, theta: float, here: FloatArray) -> bool:
        """Record the switch at ``theta`` (position ``here``) and say whether it is in a cascade."""
        s = math.log(abs(theta))
        self.history.append((s, float(here[0]), float(here[1])))
        cascade = is_cascade(self.history)
        self.in_cascade = self.in_cascade + 1 if cascade else 0
        return cascade

    def _solve(
        self,
        theta: float,
        coefficients: FloatArray,
        beta: float,
        shift: FloatArray,
        matrix: FloatArray,
        here: FloatArray,
        speed: float,
    ) -> Solution:
        """Eq. (6) for ``beta``, plus the null-space ``shift``; checked against the equations."""
        controller = self.controller
        base = switch_law(controller.basis, controller.terms, beta, theta, coefficients)
        rhs = np.concatenate([here, [beta * speed]])
        candidate = base.coefficients + shift
        for _ in range(2):
            if meets_eq6(matrix, candidate, rhs):
                return Solution(candidate, base.condition)
            residual = rhs - matrix @ candidate
            candidate = candidate + minimum_norm_solution(matrix, residual).coefficients
        return base


def is_cascade(history: list[tuple[float, float, float]]) -> bool:
    """Whether the last switch of ``history`` (``(log|theta|, x, y)`` per switch) is in a cascade
    (the module docstring's test)."""
    if len(history) >= CASCADE_SWITCHES:
        recent = [s for s, _, _ in history[-CASCADE_SWITCHES:]]
        if max(recent) - min(recent) <= CASCADE_WINDOW:
            return True
    if len(history) >= 4:
        points = np.array([(x, y) for _, x, y in history[-4:]])
        back = np.hypot(*(points[3] - points[1])), np.hypot(*(points[2] - points[0]))
        hops = np.hypot(*(points[3] - points[2])), np.hypot(*(points[2] - points[1]))
        return bool(back[0] <= PING_PONG * hops[0] and back[1] <= PING_PONG * hops[1])
    return False


def meets_eq6(matrix: FloatArray, coefficients: FloatArray, rhs: FloatArray) -> bool:
    """``[G; H] C = [X; beta w]`` to :data:`EQ6_POSITION` (m) and :data:`EQ6_SPEED` (relative)."""
    got = matrix @ coefficients
    position_ok = bool(np.all(np.abs(got[:2] - rhs[:2]) <= EQ6_POSITION * max(1.0, *abs(rhs[:2]))))
    return position_ok and abs(got[2] - rhs[2]) <= EQ6_SPEED * abs(rhs[2])


def peak_speed(
    controller: BesselController, theta0: float, coefficients: FloatArray, theta_stop: float
) -> float:
    """Largest ``|u1|`` (m/s) of the segment from ``theta0`` to ``theta_stop``, on the grid."""
    rows = _segment_rows(controller, theta0, theta_stop)
    return float(abs(controller.a) * np.max(np.abs(rows @ coefficients)))


def _segment_rows(controller: BesselController, theta: float, theta_stop: float) -> FloatArray:
    """``(H/a)`` at ``theta`` and on the grid of ``s = log|theta'|`` down to ``theta_stop``."""
    s0, s1 = math.log(abs(theta)), math.log(theta_stop)
    count = max(2, 1 + math.ceil((s0 - s1) / CAP_SPACING))
    headings = math.copysign(1.0, theta) * np.exp(np.linspace(s0, s1, count))
    return np.asarray(controller.basis.velocity_row(headings, controller.terms))


def _least_energy_shifts(
    matrix: FloatArray, rows: FloatArray, particular: FloatArray, reversal: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Null-space terms ``(Z z_p, Z z_q)`` such that ``C = P + beta Q + Z (z_p + beta z_q)`` is,
    for every ``beta``, eq. (6)'s solution of least energy ``sum_s (rows C)^2`` along the new
    segment (the grid's uniform spacing in ``s`` is the quadrature; the least-squares solution
    is linear in the right-hand side, hence in ``beta``)."""
    columns = np.linalg.norm(matrix, axis=0)
    basis = null_space(matrix / columns[None, :]) / columns[:, None]  # well scaled near the goal
    if basis.size == 0:
        zero = np.zeros(matrix.shape[1])
        return zero, zero
    design = rows @ basis
    targets = -np.stack([rows @ particular, rows @ reversal], axis=1)
    z = np.linalg.lstsq(design, targets, rcond=None)[0]
    shifts = basis @ z
    return np.asarray(shifts[:, 0], dtype=np.float64), np.asarray(shifts[:, 1], dtype=np.float64)


def _capped_interval(
    p: FloatArray, q: FloatArray, limit: float, beta_range: tuple[float, float]
) -> tuple[float, float]:
    """The betas in ``beta_range`` with ``|p + beta q| <= limit`` at every grid point, an interval
    ``(first, last)`` (``first`` the most negative); if there are none, the beta of least peak
    ``max |p + beta q|`` as a one-point interval."""
    low, high = beta_range
    with np.errstate(divide="ignore", invalid="ignore"):
        ends = np.stack([(-limit - p) / q, (limit - p) / q])
    moving = q != 0.0
    lower = np.where(moving, ends.min(axis=0), -np.inf)
    upper = np.where(moving, ends.max(axis=0), np.inf)
    fixed_ok = bool(np.all(np.abs(p[~moving]) <= limit))
    first, last = max(low, float(lower.max())), min(high, float(upper.min()))
    if fixed_ok and first <= last:
        return first, last
    candidates = np.linspace(low, high, 201)
    # The switch itself (the first grid point) within the limit first, where any beta allows it.
    at_switch = np.abs(p[0] + candidates * q[0]) <= limit
    if at_switch.any():
        candidates = candidates[at_switch]
    peaks = np.max(np.abs(p[None, :] + candidates[:, None] * q[None, :]), axis=1)
    best = float(candidates[int(np.argmin(peaks))])
    return best, best


def _least_energy_beta(p: FloatArray, q: FloatArray, allowed: tuple[float, float]) -> float:
    """``N = 3``: the ``beta`` of least energy ``sum (p + beta q)^2`` in the ``allowed`` range."""
    denominator = float(q @ q)
    if not denominator > 0.0:
        return allowed[0]
    return min(max(-float(p @ q) / denominator, allowed[0]), allowed[1])
