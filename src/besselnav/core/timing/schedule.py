"""A timed segment: the heading's rate as a function of the heading, and what follows from it.

The table.  A schedule is stored as ``M + 1`` knots in the heading, from ``theta_start`` to
``theta_end``, at ``theta_j = theta_start + (theta_end - theta_start) (1 - cos(pi j / M)) / 2``
(closer at the ends, :func:`.build.knot_progress`), with the rate's magnitude ``|theta'|`` at
each; between two knots ``theta'^2`` is linear in ``theta`` (the turn acceleration is constant on
each interval).  That is the whole timing: :func:`table_rate` evaluates it in a few operations
(the knot's index is ``M arccos(1 - 2 (theta_start - theta) / (theta_start - theta_end)) / pi``,
no search), and a robot's processor needs only ``theta_start``, ``theta_end`` and the ``M + 1``
rates.  The commands follow with the path's slope ``f = w / theta``
(``w = (H/a)(theta) C``, eq. 3), which the processor already evaluates for eq. (3):
``u2 = theta'``, ``u1 = f(theta) theta'``.

Time.  With ``theta'^2`` linear on an interval the rate is linear in time there, so the time
across a piece of an interval is ``2 |d theta| / (|theta'_a| + |theta'_b|)`` exactly, and the
heading at a time solves a quadratic: :meth:`Schedule.time_at` and :meth:`Schedule.theta_at`
are exact inverses of each other, with no quadrature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Chebyshev
from numpy.typing import ArrayLike, NDArray

from ..basis import Basis, FloatArray
from .limits import TimingLimits


def table_rate(table: FloatArray, theta: ArrayLike) -> FloatArray:
    """``|theta'|`` (rad/s) of a schedule's table at headings ``theta`` (rad), clipped to the
    table's range; shape of ``theta``.

    ``table = [theta_start, theta_end, |theta'_0|, ..., |theta'_M|]`` (see the module docstring).
    """
    start, end = float(table[0]), float(table[1])
    rates = table[2:]
    intervals = rates.size - 1
    share = np.clip((start - np.asarray(theta, dtype=np.float64)) / (start - end), 0.0, 1.0)
    position = intervals * np.arccos(1.0 - 2.0 * share) / np.pi  # the knot index, fractional
    index = np.minimum(position.astype(np.int64), intervals - 1)
    # The fraction of the interval in the heading (the interpolation is linear in theta).
    low = 0.5 * (1.0 - np.cos(np.pi * index / intervals))
    high = 0.5 * (1.0 - np.cos(np.pi * (index + 1) / intervals))
    fraction = np.clip((share - low) / (high - low), 0.0, 1.0)
    x_low, x_high = rates[index] ** 2, rates[index + 1] ** 2
    return np.asarray(np.sqrt(np.maximum(x_low + (x_high - x_low) * fraction, 0.0)))


@dataclass(frozen=True, slots=True, eq=False)
class Schedule:
    """The heading's motion ``theta(t)`` along one segment (build it with
    :func:`besselnav.core.timing.time_optimal`).

    Attributes
    ----------
    basis : Basis
    terms : int
    coefficients : ndarray, shape (terms,)
        The segment's ``C``: its path is ``dX/dtheta = f(theta) [cos theta, sin theta]``,
        ``f = w / theta`` (for a basis that models motion, ``X = G(theta) C``, eq. 1).
    limits : TimingLimits
    thetas : ndarray, shape (M + 1,)
        The knots, rad, from ``theta_start`` to ``theta_end`` (module docstring).
    rates : ndarray, shape (M + 1,)
        ``theta'`` at the knots, rad/s (its sign is the one towards 0).
    times : ndarray, shape (M + 1,)
        Time at the knots from the start, s; ``times[-1]`` is :attr:`total_time`.
    path_length : Chebyshev
        ``S(theta) = int_theta_start^theta f``, m: the signed distance travelled, so that
        ``u1 = dS/dt``.
    margin : float
        The share by which every limit was reduced at the knots, so that it holds between them
        too (:data:`besselnav.core.timing.build.MARGIN`, or more where that did not suffice).
    """

    basis: Basis
    terms: int
    coefficients: FloatArray
    limits: TimingLimits
    thetas: FloatArray
    rates: FloatArray
    times: FloatArray
    path_length: Chebyshev
    margin: float

    @property
    def theta_start(self) -> float:
        """rad."""
        return float(self.thetas[0])

    @property
    def theta_end(self) -> float:
        """rad."""
        return float(self.thetas[-1])

    @property
    def total_time(self) -> float:
        """Time from ``theta_start`` to ``theta_end``, s."""
        return float(self.times[-1])

    @property
    def knot_count(self) -> int:
        """``M + 1``."""
        return int(self.thetas.size)

    def table(self) -> FloatArray:
        """The compact representation: ``[theta_start, theta_end, |theta'_0|, ..., |theta'_M|]``
        (rad, rad/s), ``M + 3`` numbers, evaluated by :func:`table_rate`.  Its size is
        ``8 (M + 3)`` bytes in double precision, ``4 (M + 3)`` in single (rates to 6e-8
        relative, far below any limit's accuracy)."""
        return np.concatenate(([self.theta_start, self.theta_end], np.abs(self.rates)))

    # -- the heading -------------------------------------------------------------------------

    def _sign(self) -> float:
        return math.copysign(1.0, self.theta_start)

    def _done(self) -> FloatArray:
        """``|theta_start| - |theta|`` at the knots, rad."""
        return np.asarray(self._sign() * (self.theta_start - self.thetas))

    def _progress(self, theta: ArrayLike) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
        """Interval index, offset into it (rad, >= 0) and ``|theta'|`` at ``theta`` (clipped)."""
        knots = self._done()
        intervals = knots.size - 1
        done = self._sign() * (self.theta_start - np.asarray(theta, dtype=np.float64))
        done = np.clip(done, 0.0, knots[-1])
        index = np.clip(np.searchsorted(knots, done, side="right") - 1, 0, intervals - 1)
        offset = done - knots[index]
        step = knots[index + 1] - knots[index]
        low, high = self.rates[index] ** 2, self.rates[index + 1] ** 2
        rate = np.sqrt(np.maximum(low + (high - low) * (offset / step), 0.0))
        return index, offset, rate

    def rate_at(self, theta: ArrayLike) -> FloatArray:
        """``theta'`` (rad/s) at headings ``theta`` (rad, clipped to the segment); shape of
        ``theta``."""
        return np.asarray(-self._sign() * self._progress(theta)[2])

    def time_at(self, theta: ArrayLike) -> FloatArray:
        """Time (s) at which the heading is ``theta`` (rad, clipped to the segment); monotone."""
        index, offset, rate = self._progress(theta)
        start = np.abs(self.rates[index])
        pace = start + rate
        with np.errstate(divide="ignore", invalid="ignore"):
            # Exact for a rate linear in time: the interval's mean rate is (start + rate) / 2.
            inside = np.where(pace > 0.0, 2.0 * offset / pace, 0.0)
        return np.asarray(self.times[index] + inside)

    def theta_at(self, t: ArrayLike) -> FloatArray:
        """Heading (rad) at time ``t`` (s, clipped to ``[0, total_time]``); monotone."""
        tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.total_time)
        intervals = self.thetas.size - 1
        index = np.clip(np.searchsorted(self.times, tt, side="right") - 1, 0, intervals - 1)
        step = np.abs(self.thetas[index + 1] - self.thetas[index])
        since = tt - self.times[index]
        low, high = np.abs(self.rates[index]), np.abs(self.rates[index + 1])
        gain = (high**2 - low**2) / (2.0 * step)  # d|theta'|/dt on the interval
        moved = np.clip(low * since + 0.5 * gain * since**2, 0.0, step)
        return np.asarray(self.thetas[index] - self._sign() * moved)

    # -- the commands ------------------------------------------------------------------------

    def slope(self, theta: ArrayLike) -> FloatArray:
        """``f = w / theta = dX/dtheta . [cos theta, sin theta]`` (m/rad), ``w = (H/a)(theta) C``
        (eq. 3); 0 at ``theta = 0``; shape of ``theta``."""
        return path_slope(self.basis, self.terms, self.coefficients, theta)

    def commands(self, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(u1, u2) = (f(theta) theta', theta')`` (m/s, rad/s) at headings ``theta`` (rad):
        eq. (2) then moves along the segment's path whatever ``theta'`` is."""
        rate = self.rate_at(theta)
        return np.asarray(self.slope(theta) * rate), rate

    def commands_at_time(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(u1, u2)`` (m/s, rad/s) at times ``t`` (s) of the schedule."""
        return self.commands(self.theta_at(t))

    def sample_command(
        self, theta: float, period: float, previous: tuple[float, float] | None = None
    ) -> tuple[float, float]:
        """The command to hold for one ``period`` (s) from the measured heading ``theta`` (rad):
        the schedule's mean ``(u1, u2)`` over the coming period (see docs/timing.md).

        Held over ``[tau, tau + period]``, ``tau = time_at(theta)``, the mean turn rate brings
        the heading exactly to ``theta_at(tau + period)``, and since the held values are means
        of the continuous commands over consecutive periods, each is within the speed limits
        and two consecutive ones differ by at most ``limit x period`` for every acceleration
        limit (the wheels' included).  Past the end the schedule's end command is held (rest,
        for a segment that arrives at rest).

        Parameters
        ----------
        theta : float
            The measured heading relative to the segment's goal (or via) heading, rad.
        period : float
            The control period, s, > 0.
        previous : (u1, u2) or None
            The command applied over the last period; if given, the change from it is scaled
            down (one factor for both, which keeps the ratio of the change) to the acceleration
            limits times the period: active only off schedule (a disturbed heading).

        Returns
        -------
        u1, u2 : float
            m/s, rad/s.
        """
        now = float(self.time_at(theta))
        later = now + period
        theta_now = float(self.theta_at(now))
        end_u1, end_u2 = (float(v) for v in self.commands(self.theta_end))
        beyond = max(later - self.total_time, 0.0)
        theta_later = float(self.theta_at(later))
        turned = theta_later - theta_now + end_u2 * beyond
        travelled = float(self.path_length(theta_later) - self.path_length(theta_now))
        travelled += end_u1 * beyond
        u1, u2 = travelled / period, turned / period
        if previous is not None:
            u1, u2 = self._limit_change(previous, (u1, u2), period)
        return u1, u2

    def _limit_change(
        self, previous: tuple[float, float], target: tuple[float, float], period: float
    ) -> tuple[float, float]:
        """``target`` ``(u1, u2)`` (m/s, rad/s) with its change from ``previous`` scaled down, one
        factor for both components, to every acceleration limit (the wheels' too) times
        ``period`` (s): what :meth:`sample_command` does with its ``previous``."""
        limits = self.limits
        d1, d2 = target[0] - previous[0], target[1] - previous[1]
        scale = 1.0
        for change, bound in ((d1, limits.max_acceleration), (d2, limits.max_turn_acceleration)):
            if abs(change) * scale > bound * period:
                scale = bound * period / abs(change)
        wheels = limits.wheel_limits()
        if wheels is not None:
            radius, track, _, wheel_acceleration = wheels
            for side in (-1.0, 1.0):
                change = abs(d1 + side * 0.5 * track * d2) / radius
                if change * scale > wheel_acceleration * period:
                    scale = wheel_acceleration * period / change
        return previous[0] + scale * d1, previous[1] + scale * d2

    def limit_usage(self) -> dict[str, FloatArray]:
        """Per interval, shape (M,): the largest share of each finite limit used at its two ends
        (1 where the limit binds), from the knots' commands and the interval's acceleration.

        Keys: ``speed``, ``turn rate``, ``acceleration``, ``turn acceleration``, and with a
        drive ``wheel speed`` and ``wheel acceleration`` (the faster wheel).
        """
        limits = self.limits
        theta, rate = self.thetas, np.abs(self.rates)
        step = np.abs(np.diff(theta))
        f = self.slope(theta)
        fp = self.path_length.deriv(2)(theta)  # f'(theta)
        sign = self._sign()
        turn_acc = np.diff(rate**2) / (2.0 * step)  # d|theta'|/dt on each interval
        x = rate**2

        def ends(values: FloatArray) -> FloatArray:
            return np.asarray(np.maximum(values[:-1], values[1:]))

        def both(start: FloatArray, stop: FloatArray) -> FloatArray:
            return np.asarray(np.maximum(np.abs(start), np.abs(stop)))

        usage: dict[str, FloatArray] = {}
        if math.isfinite(limits.max_speed):
            usage["speed"] = ends(np.abs(f) * rate) / limits.max_speed
        if math.isfinite(limits.max_turn_rate):
            usage["turn rate"] = ends(rate) / limits.max_turn_rate
        # theta'' = -sign d|theta'|/dt; du1/dt = f' theta'^2 + f theta''.
        if math.isfinite(limits.max_acceleration):
            acc = both(
                fp[:-1] * x[:-1] - sign * f[:-1] * turn_acc,
                fp[1:] * x[1:] - sign * f[1:] * turn_acc,
            )
            usage["acceleration"] = acc / limits.max_acceleration
        if math.isfinite(limits.max_turn_acceleration):
            usage["turn acceleration"] = np.abs(turn_acc) / limits.max_turn_acceleration
        wheels = limits.wheel_limits()
        if wheels is not None:
            radius, track, wheel_speed, wheel_acceleration = wheels
            speeds, accelerations = [], []
            for side in (-1.0, 1.0):
                lever = f + side * 0.5 * track
                speeds.append(ends(np.abs(lever) * rate) / radius)
                accelerations.append(
                    both(
                        fp[:-1] * x[:-1] - sign * lever[:-1] * turn_acc,
                        fp[1:] * x[1:] - sign * lever[1:] * turn_acc,
                    )
                    / radius
                )
            if math.isfinite(wheel_speed):
                usage["wheel speed"] = np.maximum(*speeds) / wheel_speed
            if math.isfinite(wheel_acceleration):
                usage["wheel acceleration"] = np.maximum(*accelerations) / wheel_acceleration
        return usage


def path_slope(basis: Basis, terms: int, coefficients: FloatArray, theta: ArrayLike) -> FloatArray:
    """``f = w / theta`` (m/rad) with ``w = (H/a)(theta) C`` (eq. 3), 0 at ``theta = 0`` (where
    ``w = O(theta^3)``); shape of ``theta``.

    Along any heading motion, eq. (2) with ``u1 = f theta'``, ``u2 = theta'`` gives
    ``dX/dtheta = f [cos theta, sin theta]``: for the exponential law ``theta' = a theta`` this is
    eq. (3)'s ``u1 = a w``.
    """
    th = np.asarray(theta, dtype=np.float64)
    w = np.asarray(basis.velocity_row(th, terms) @ coefficients, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(th != 0.0, w / th, 0.0))
