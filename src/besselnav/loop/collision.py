"""The continuous collision check: the lowest clearance along the arcs a sampled robot drives,
certified to a tolerance, between the samples as well as at them.

The clearance of a point is 1-Lipschitz, so an arc of length ``L = |v| T`` between clearances
``d_a`` and ``d_b`` stays above ``(d_a + d_b - L) / 2``; a body's (:mod:`.footprint`), whose
points move at most ``|v| + reach |omega|``, with ``L = (|v| + reach |omega|) T``.  An arc whose
bound could fall below what is looked for is bisected (:func:`lowest_on_arcs`) until the minimum
is known to the tolerance.  Two ways to ask, for the two needs of a run:

* **deferred** (:class:`LowestClearance`): the arcs in doubt about the lowest clearance are kept
  and searched in batches; the lowest clearance is known at the end of the run (the sampled
  engine, which goes on through a contact: the switching law of eq. 6 acts there);
* **immediate** (:class:`ImmediateCheck`): each arc is searched as it is driven, so that a
  run that entered a region ends at the end of that arc (the benchmark's ``collision``): to a
  reporting tolerance for the lowest clearance, and to the depth tolerance wherever the arc may
  dip below zero.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..core.basis import FloatArray
from ..core.drive import unicycle_arc

#: At most this many sub-arcs per level are kept in the search for the lowest clearance.
_ARC_BUDGET = 256
#: Arcs in doubt about the lowest clearance are resolved once this many have accumulated.
_DOUBT_BATCH = 4096


#: The signed clearance (m) of the robot at positions ``(n, 2)`` (m) and headings ``(n,)`` (rad).
Clearance = Callable[[FloatArray, FloatArray], FloatArray]


def of_points(clearance: Callable[[FloatArray], FloatArray]) -> Clearance:
    """The robot's clearance from a clearance of points (a point robot: the heading is not read)."""

    def robot(points: FloatArray, headings: FloatArray) -> FloatArray:
        return clearance(points)

    return robot


def lowest_on_arcs(
    clearance: Clearance,
    start: tuple[FloatArray, FloatArray, FloatArray],
    speeds: tuple[FloatArray, FloatArray],
    period: float,
    ends: tuple[FloatArray, FloatArray],
    best: float,
    tolerance: float,
    reach: float = 0.0,
) -> float:
    """Lowest clearance (m) along arcs, given at their ends, to within ``tolerance``.

    Parameters
    ----------
    clearance : callable
        Signed clearance of the robot at positions ``(n, 2)`` and headings ``(n,)``
        (1-Lipschitz in the position; ``reach``-Lipschitz in the heading).
    start : (x, y, theta) of ndarray, shape (n,)
        The arcs' starting states.
    speeds : (v, omega) of ndarray, shape (n,)
        Inputs held over each arc.
    period : float
        Duration of every arc, s.
    ends : (d_start, d_end) of ndarray, shape (n,)
        Clearance at both ends of each arc.
    best : float
        Lowest clearance known so far.
    reach : float
        m: how far the robot's body reaches from its reference point (0: a point).

    Sub-arcs ``[f0, f1]`` (fractions of the period) are bisected while
    ``(d(f0) + d(f1) - (|v| + reach |omega|) (f1 - f0) T) / 2``, a lower bound of their
    clearance, is below ``best - tolerance``; at most :data:`_ARC_BUDGET` of the lowest bounds are
    kept per level.
    """
    x0, y0, th0 = start
    v, omega = speeds
    rate = np.abs(v) + reach * np.abs(omega)  # reach 0: |v|, to the bit
    d_lo, d_hi = ends
    lo, hi = np.zeros_like(d_lo), np.ones_like(d_lo)
    index = np.arange(len(d_lo))
    for _ in range(64):
        bound = 0.5 * (d_lo + d_hi - rate[index] * (hi - lo) * period)
        keep = np.flatnonzero(bound < best - tolerance)
        if not keep.size:
            break
        if keep.size > _ARC_BUDGET:
            keep = keep[np.argsort(bound[keep])[:_ARC_BUDGET]]
        lo, hi, d_lo, d_hi, index = lo[keep], hi[keep], d_lo[keep], d_hi[keep], index[keep]
        middle = 0.5 * (lo + hi)
        xm, ym, thm = unicycle_arc(
            x0[index], y0[index], th0[index], v[index], omega[index], middle * period
        )
        d_middle = clearance(np.stack([xm, ym], axis=-1), thm)
        best = min(best, float(d_middle.min()))
        lo, hi = np.concatenate([lo, middle]), np.concatenate([middle, hi])
        d_lo, d_hi = np.concatenate([d_lo, d_middle]), np.concatenate([d_middle, d_hi])
        index = np.concatenate([index, index])
    return best


class LowestClearance:
    """The lowest clearance of a sampled run: at its samples, and certified between them.

    Arcs whose lower bound ``(d_a + d_b - |v| T) / 2`` is below the lowest sample (less the
    tolerance) are kept, and searched in batches by :func:`lowest_on_arcs`: the lowest sample
    only falls as the run goes on, so an arc dropped once is never needed again.

    Parameters
    ----------
    clearance : callable
        Signed clearance of the robot at positions ``(n, 2)`` and headings ``(n,)``
        (:func:`lowest_on_arcs`; :func:`of_points` makes one of a clearance of points).
    period : float
        Duration of every arc, s.
    tolerance : float
        m: how closely the minimum between samples is resolved.
    reach : float
        m: how far the robot's body reaches from its reference point (0: a point).
    """

    def __init__(
        self, clearance: Clearance, period: float, tolerance: float, reach: float = 0.0
    ) -> None:
        self.clearance, self.period, self.tolerance = clearance, period, tolerance
        self.reach = reach
        self.sample_min = math.inf  # lowest clearance at the samples
        self.resolved_min = math.inf  # lowest clearance found between samples
        self.doubtful: list[tuple[FloatArray, ...]] = []  # arcs that may dip lower
        self.doubtful_count = 0

    def note_arcs(
        self,
        start: tuple[FloatArray, FloatArray, FloatArray],
        speeds: tuple[FloatArray, FloatArray],
        d: FloatArray,
    ) -> None:
        """Note the arcs starting at ``start`` (x, y, theta) with inputs ``speeds`` (v, omega);
        ``d`` holds the clearance at their ends, shape ``(n + 1,)`` for ``n`` arcs."""
        self.sample_min = min(self.sample_min, float(d.min()))
        rate = np.abs(speeds[0]) + self.reach * np.abs(speeds[1])
        bound = 0.5 * (d[:-1] + d[1:] - rate * self.period)
        doubtful = np.flatnonzero(bound < self.sample_min - self.tolerance)
        if doubtful.size:
            self.doubt(*(a[doubtful] for a in (*start, *speeds, d[:-1], d[1:])))

    def note_arc(
        self, x: float, y: float, theta: float, v: float, omega: float, d0: float, d1: float
    ) -> None:
        """Note one arc from ``(x, y, theta)`` with inputs ``(v, omega)`` and end clearances
        ``d0, d1`` (the per-sample form of :meth:`note_arcs`)."""
        self.sample_min = min(self.sample_min, d0, d1)
        rate = abs(v) + self.reach * abs(omega)
        if 0.5 * (d0 + d1 - rate * self.period) < self.sample_min - self.tolerance:
            self.doubt(*(np.array([c]) for c in (x, y, theta, v, omega, d0, d1)))

    def finish(self, final: float) -> None:
        """Note the final state's clearance ``final`` (m) and resolve the arcs still in doubt:
        :attr:`value` is then the run's lowest clearance."""
        self.sample_min = min(self.sample_min, final)
        self.resolve()

    def doubt(self, *arc: FloatArray) -> None:
        """Keep arcs ``(x, y, theta, v, omega, d_start, d_end)`` that may dip below the samples."""
        self.doubtful.append(arc)
        self.doubtful_count += len(arc[0])
        if self.doubtful_count >= _DOUBT_BATCH:
            self.resolve()

    @property
    def doubt_room(self) -> int:
        """How many more arcs in doubt :meth:`doubt` takes before it resolves them."""
        return max(0, _DOUBT_BATCH - self.doubtful_count)

    def resolve(self) -> None:
        """Search the arcs in doubt for the lowest clearance between samples."""
        if not self.doubtful:
            return
        x, y, theta, v, omega, d0, d1 = (
            np.concatenate(c) for c in zip(*self.doubtful, strict=True)
        )
        self.doubtful, self.doubtful_count = [], 0
        best = min(self.sample_min, self.resolved_min)
        self.resolved_min = lowest_on_arcs(
            self.clearance,
            (x, y, theta),
            (v, omega),
            self.period,
            (d0, d1),
            best,
            self.tolerance,
            self.reach,
        )

    @property
    def value(self) -> float:
        """The lowest clearance so far, m (call :meth:`resolve` first for the final one)."""
        return float(min(self.sample_min, self.resolved_min))


class ImmediateCheck:
    """The lowest clearance of a run, each arc searched as it is driven (see the module
    docstring): to ``report_tolerance`` for the lowest clearance, and to ``depth_tolerance``
    wherever an arc may dip below zero, so that an entry into a region is found at the arc that
    made it unless shallower than ``depth_tolerance``.

    Parameters
    ----------
    clearance : callable
        Signed clearance of the robot at positions ``(n, 2)`` and headings ``(n,)``
        (:func:`lowest_on_arcs`; :func:`of_points` makes one of a clearance of points).
    period : float
        Duration of every arc, s.
    report_tolerance, depth_tolerance : float
        m.
    reach : float
        m: how far the robot's body reaches from its reference point (0: a point).
    """

    def __init__(
        self,
        clearance: Clearance,
        period: float,
        report_tolerance: float,
        depth_tolerance: float,
        reach: float = 0.0,
    ) -> None:
        self.clearance, self.period, self.reach = clearance, period, reach
        self.report_tolerance, self.depth_tolerance = report_tolerance, depth_tolerance
        self.value = math.inf

    def start(self, clearance: float) -> None:
        """The clearance at the start of the run, m."""
        self.value = clearance

    def note_arc(
        self, x: float, y: float, theta: float, v: float, omega: float, d0: float, d1: float
    ) -> None:
        """Note one arc from ``(x, y, theta)`` with inputs ``(v, omega)`` and end clearances
        ``d0, d1``."""
        lowest = self.value
        bound = 0.5 * (d0 + d1 - (abs(v) + self.reach * abs(omega)) * self.period)
        # Searched where the arc may dip below the lowest so far (by more than the reporting
        # tolerance), and wherever it may enter a region deeper than the depth tolerance: an arc
        # ending within the reporting tolerance of a boundary could otherwise dip into a region
        # unseen (by up to that tolerance).
        if bound < min(lowest, d1) - self.report_tolerance or bound < -self.depth_tolerance:
            lowest = self._search((x, y, theta), (v, omega), (d0, d1), lowest)
        self.value = min(lowest, d1)

    def finish(self, final: float) -> None:
        """Nothing is left in doubt: each arc was searched as it was noted (``final``, the final
        state's clearance, was its last end)."""

    def _search(
        self,
        start: tuple[float, float, float],
        speeds: tuple[float, float],
        ends: tuple[float, float],
        lowest: float,
    ) -> float:
        def one(values: tuple[float, ...]) -> tuple[FloatArray, ...]:
            return tuple(np.array([c], dtype=np.float64) for c in values)

        x, y, theta = one(start)
        v, omega = one(speeds)
        d_start, d_end = one(ends)

        def search(best: float, tolerance: float) -> float:
            return lowest_on_arcs(
                self.clearance,
                (x, y, theta),
                (v, omega),
                self.period,
                (d_start, d_end),
                best,
                tolerance,
                self.reach,
            )

        best = search(min(lowest, *ends), self.report_tolerance)
        if best < self.report_tolerance:
            # Whether the path entered a region: search below zero with the depth tolerance.
            best = min(best, search(0.0, self.depth_tolerance))
        return best
