"""Building the time-optimal schedule of one segment: the limits along the path, then the passes.

The path parameter is the heading itself, through ``p = |theta_start| - |theta|`` (rad, from 0 to
``|theta_start| - |theta_end|``), with ``q = dp/dt = |theta'|``.  Why not ``s = log|theta|``,
in which the exponential law is uniform: the goal ``theta = 0`` lies at ``s = -inf``, so a
timing that arrives in finite time cannot be tabulated in ``s``, while in ``theta`` the goal is
an ordinary end point and every coefficient below is smooth there (``f = w / theta`` is
``O(theta^2)``, ``w`` being ``O(theta^3)``).

With ``f(theta) = w / theta`` (:func:`.schedule.path_slope`), ``sigma`` the sign of the
heading, ``x = q^2`` and ``u = dq/dt``, so that ``theta' = -sigma q`` and
``theta'' = -sigma u``:

    u1 = f theta',                   du1/dt = f' x - sigma f u,
    u2 = theta',                     du2/dt = -sigma u,
    omega = (f -+ b/2) theta' / r,   d omega/dt = (f' x - sigma (f -+ b/2) u) / r   (wheels),

(``b`` the track width, ``r`` the wheel radius).  Speeds bound ``x`` (``x <= v_max^2 / f^2``,
``x <= omega_max^2``, ``x <= (r omega_w)^2 / (f -+ b/2)^2``); accelerations are the constraints
``|A x + B u| <= c`` that :mod:`._passes` takes.  Where the path has a cusp (``w`` changes sign)
``u1 = 0`` whatever ``theta'``: the forward motion stops and reverses by construction, and only
the acceleration ``|f'| x <= a_max`` bounds the rate there.  Near the goal ``f`` vanishes, so the
speed limit releases the rate and the turn-rate limit takes over: the robot arrives in finite
time (docs/timing.md).

``f'`` comes from a Chebyshev interpolant of ``f`` on the segment (``f`` is entire in ``theta``
for the package's bases, so the interpolant converges geometrically; its degree is raised until
the trailing coefficients are at rounding level), which works through the :class:`Basis`
protocol alone and costs a basis evaluation at a few dozen headings, whatever the number of
knots.  The limits are imposed with ``f`` and ``f'`` from it (to rounding level of ``max|f|``);
the commands evaluate ``f`` exactly.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Protocol

import numpy as np
from numpy.polynomial import Chebyshev
from numpy.typing import ArrayLike
from scipy.fft import dct

from ... import _validation as check
from ..basis import Basis, FloatArray, get_basis
from ._passes import OK, START_TOO_FAST, passes, worst_excess
from .limits import TimingLimits
from .schedule import Schedule, path_slope

#: Intervals per segment by default (docs/timing.md: the time lost to the grid against it).
DEFAULT_INTERVALS = 2000
#: Every limit is imposed at the knots reduced by this share, so that between knots, where the
#: limits curve away from the profile's interpolation, they hold too (raised if they do not).
MARGIN = 5e-5
_MARGIN_TRIES = 6
#: Fewest intervals: the check between knots takes each limit as a parabola across an interval,
#: which is sound only for intervals short against the path's features.
MIN_INTERVALS = 16
#: Chebyshev degrees tried for ``f``, until its trailing coefficients reach rounding level.
_DEGREES = (32, 64, 128, 256, 512)
_TAIL = 1e-14


class PlannedSegment(Protocol):
    """What :func:`segment_schedule` reads of a planned segment
    (:class:`besselnav.planning.planner.Segment` carries it)."""

    @property
    def theta0(self) -> float:
        """The heading at the segment's start relative to its via-pose's, rad."""

    @property
    def coefficients(self) -> FloatArray:
        """The segment's ``C``, shape ``(terms,)``, in its via-pose's frame."""

    @property
    def handover(self) -> float:
        """The ``|theta|`` (rad) at which the segment hands over (0: never, the last one)."""

    @property
    def final(self) -> bool:
        """Whether the segment's via-pose is the goal."""


def slope_series(
    basis: Basis, terms: int, coefficients: FloatArray, theta_a: float, theta_b: float
) -> Chebyshev:
    """A Chebyshev interpolant of ``f = w / theta`` (:func:`.schedule.path_slope`) on the heading
    interval between ``theta_a`` and ``theta_b`` (rad), to rounding level."""
    domain = [min(theta_a, theta_b), max(theta_a, theta_b)]

    def f(theta: FloatArray) -> FloatArray:
        return path_slope(basis, terms, coefficients, theta)

    for degree in _DEGREES:
        series = Chebyshev.interpolate(f, degree, domain=domain)
        size = np.abs(series.coef)
        if size[-4:].max() <= _TAIL * max(float(size.max()), 1e-300):
            return series
    raise RuntimeError(
        f"the path's slope w/theta did not converge to a Chebyshev series of degree "
        f"{_DEGREES[-1]} between {theta_a} and {theta_b} rad (coefficients too large?)"
    )


def time_optimal(
    basis: Basis | str,
    terms: int,
    coefficients: ArrayLike,
    theta_start: float,
    theta_end: float,
    limits: TimingLimits,
    *,
    start_rate: float = 0.0,
    end_rate: float | None = 0.0,
    intervals: int = DEFAULT_INTERVALS,
    clip_start_rate: bool = False,
) -> Schedule:
    """The time-optimal heading motion along one segment's path.

    The path ``dX/dtheta = f(theta) [cos theta, sin theta]`` (for the Bessel basis
    ``X = G(theta) C``, eq. 1) is kept; the heading runs monotonically from ``theta_start`` to
    ``theta_end`` as fast as ``limits`` allow (module docstring; forward-backward passes of
    :mod:`._passes`).

    Parameters
    ----------
    basis : Basis or str
    terms : int
        ``N``, >= 1.
    coefficients : array_like, shape (terms,)
        The segment's ``C`` (goal or via frame).
    theta_start : float
        Heading at the start relative to the goal (or via) heading, rad, non-zero.
    theta_end : float
        Heading at the end, rad: 0 (the goal) or of the sign of ``theta_start`` with
        ``|theta_end| < |theta_start|`` (a hand-over).
    limits : TimingLimits
    start_rate : float
        ``theta'`` at the start, rad/s: 0 (rest) or of the sign opposite to ``theta_start``'s
        (towards 0).  An error if the limits cannot be kept from it; a start rate at a limit is
        taken at the limit less :data:`MARGIN`.
    end_rate : float or None
        Largest ``|theta'|`` at the end, rad/s: 0 (arrive at rest, the default), or None (free).
    intervals : int
        Number of intervals ``M`` of the table (``M + 1`` knots), >= :data:`MIN_INTERVALS`.
    clip_start_rate : bool
        If True, a ``start_rate`` faster than the limits can be kept from is lowered to the
        fastest they can (a moving robot handed over to a segment that cannot take its turn
        rate: the loop then brakes towards the schedule); if False, the default, it is an error.

    Returns
    -------
    Schedule

    Raises
    ------
    ParameterError
        Naming the bad parameter; ``start_rate`` too fast for the limits (unless clipped);
        ``max_turn_rate`` when no limit bounds the rate somewhere (a speed limit alone where
        ``w = 0``).
    """
    if isinstance(basis, str):
        basis = get_basis(basis)
    elif not isinstance(basis, Basis):
        raise check.ParameterError("basis", f"must be a basis name or a Basis, got {basis!r}")
    check.integer_at_least("terms", terms, 1)
    c = np.array(coefficients, dtype=np.float64)
    if c.shape != (terms,) or not np.all(np.isfinite(c)):
        raise check.ParameterError(
            "coefficients", f"must be {terms} finite numbers, got shape {c.shape}"
        )
    c.setflags(write=False)
    start = check.finite("theta_start", theta_start)
    end = check.finite("theta_end", theta_end)
    if start == 0.0:
        raise check.ParameterError("theta_start", "must be non-zero (theta = 0 is the goal)")
    if end != 0.0 and (
        math.copysign(1.0, end) != math.copysign(1.0, start) or abs(end) >= abs(start)
    ):
        raise check.ParameterError(
            "theta_end",
            f"must be 0 or between 0 and theta_start = {start} (the heading runs towards 0), "
            f"got {end}",
        )
    rate0 = check.finite("start_rate", start_rate)
    if rate0 * start > 0.0:
        raise check.ParameterError(
            "start_rate",
            f"must be 0 or of the sign opposite to theta_start's (the heading runs towards 0), "
            f"got {rate0}",
        )
    top_end = math.inf if end_rate is None else check.non_negative("end_rate", end_rate)
    check.integer_at_least("intervals", intervals, MIN_INTERVALS)
    if not isinstance(limits, TimingLimits):
        raise check.ParameterError("limits", f"must be a TimingLimits, got {limits!r}")

    sign = math.copysign(1.0, start)
    progress = knot_progress(abs(start) - abs(end), intervals)
    theta = sign * (abs(start) - progress)
    theta[-1] = end
    theta.setflags(write=False)
    steps = np.diff(progress)
    series = slope_series(basis, terms, c, start, end)
    f, fp, inner = _slope_at_knots(series, intervals, sign)
    if end == 0.0:
        f[intervals] = 0.0  # w = O(theta^3): f(0) is 0, where the series leaves a rounding error
    along = _Limits(f, fp, sign, limits, inner)
    margin = MARGIN
    for _ in range(_MARGIN_TRIES):
        x, top, status = along.solve(intervals, steps, margin, rate0**2, top_end**2)
        if status == START_TOO_FAST and clip_start_rate:
            # The fastest start from which the rest can be driven: the backward pass's bound.
            rate0 = math.copysign(math.sqrt(top[0]), rate0)
            x, top, status = along.solve(intervals, steps, margin, rate0**2, top_end**2)
        if status != OK:
            break
        excess = along.excess(x, steps)
        if excess <= 0.0:
            break
        margin = 1.0 - (1.0 - margin) / (1.0 + 2.0 * excess)  # the limits shrunk by 1 + 2 excess
    else:
        raise RuntimeError(
            f"the timing exceeds a limit between its knots by {excess:.2g} relative even with a "
            f"margin of {margin:.2g}: use more intervals"
        )
    if status == START_TOO_FAST:
        raise check.ParameterError(
            "start_rate",
            f"must be at most {math.sqrt(top[0]) / (1.0 - margin):.6g} rad/s in magnitude for "
            f"this segment: from {abs(rate0):.6g} rad/s its limits cannot be kept",
        )
    if status != OK:
        raise check.ParameterError(
            "max_turn_rate",
            "needed here: where the forward speed w vanishes (the goal, a cusp) nothing else "
            "bounds theta' (give max_turn_rate, a turn acceleration or an end_rate)",
        )
    q = np.sqrt(x)
    pace = q[:-1] + q[1:]
    if np.any(pace <= 0.0):
        raise RuntimeError("the timing stopped inside the segment: the limits leave no motion")
    times = np.concatenate(([0.0], np.cumsum(2.0 * steps / pace)))
    rates = -sign * q
    for array in (rates, times):
        array.setflags(write=False)
    path_length = series.integ(lbnd=start)
    return Schedule(basis, terms, c, limits, theta, rates, times, path_length, margin)


def _slope_at_knots(
    series: Chebyshev, intervals: int, sign: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``f`` and ``f'`` from ``series`` at the ``intervals + 1`` knots and then at one point inside
    each interval, and where that point lies in its interval (share of its length).

    The knots (:func:`knot_progress`) are the Chebyshev-Lobatto points ``cos(pi j / M)`` of the
    series' window, and the inner points are taken at ``cos(pi (j + 1/2) / M)``, so both are sums
    ``sum_n c_n cos(pi n j / M)`` and ``sum_n c_n cos(pi n (2j + 1) / (2M))``: a type-I and a
    type-III discrete cosine transform of the coefficients, ``O(M log M)`` for all the points at
    once instead of Clenshaw's recurrence at each.
    """
    if series.coef.size > intervals + 1:  # fewer knots than terms: the transforms would alias
        unit = _unit_progress(intervals)
        share = np.concatenate((unit, unit[:-1] + _inner_share(intervals) * np.diff(unit)))
        low, high = (float(v) for v in series.domain)
        points = high - share * (high - low) if sign > 0 else low + share * (high - low)
        return series(points), series.deriv()(points), _inner_share(intervals)
    out = []
    for coefficients in (series.coef, series.deriv().coef):
        c = np.zeros(intervals + 1)
        c[: coefficients.size] = coefficients
        if sign < 0:  # theta_start is the window's -1: T_n(-y) = (-1)^n T_n(y)
            c[1::2] *= -1.0
        at_knots = 0.5 * (dct(c, type=1) + c[0])  # scipy's DCT-I doubles the inner terms
        inside = 0.5 * (dct(c[:intervals], type=3) + c[0])  # and DCT-III all but the first
        out.append(np.concatenate((at_knots, inside)))
    return out[0], out[1], _inner_share(intervals)


@lru_cache(maxsize=8)
def _inner_share(intervals: int) -> FloatArray:
    """Where ``cos(pi (j + 1/2) / M)`` lies in the interval between knots ``j`` and ``j + 1``,
    as a share of its length (1/2 in the middle, 1/4 and 3/4 in the end intervals)."""
    share = 0.5 * (1.0 - np.cos(np.pi * (np.arange(intervals) + 0.5) / intervals))
    low, high = _unit_progress(intervals)[:-1], _unit_progress(intervals)[1:]
    out = (share - low) / (high - low)
    out.setflags(write=False)
    return np.asarray(out)


@lru_cache(maxsize=8)
def _unit_progress(intervals: int) -> FloatArray:
    out = 0.5 * (1.0 - np.cos(np.pi * np.arange(intervals + 1) / intervals))
    out.setflags(write=False)
    return np.asarray(out)


def knot_progress(span: float, intervals: int) -> FloatArray:
    """``|theta_start| - |theta|`` (rad) at the ``intervals + 1`` knots of a segment whose heading
    runs ``span`` rad: ``span (1 - cos(pi j / intervals)) / 2``, ``j = 0..intervals``.

    Closer at the two ends, where a profile starting or arriving at rest varies fastest
    (``theta'`` grows like the square root of the heading run); for the same number of knots
    this halves to thirds the time lost to the grid on the paper's example and planned
    segments, against even spacing (docs/timing.md).
    """
    return np.asarray(span * _unit_progress(intervals))


class _Limits:
    """The limits along a segment as coefficients of ``q = |theta'|``, ``x = q^2`` and
    ``u = dq/dt`` (module docstring), at the knots and then at one point inside each interval:
    ``|k| q <= k_bound`` (speeds), ``|A x + B u| <= c`` (accelerations); ``inner`` is where
    each interval's inner point lies in it."""

    def __init__(
        self, f: FloatArray, fp: FloatArray, sign: float, limits: TimingLimits, inner: FloatArray
    ) -> None:
        self.inner = inner
        ones = np.ones_like(f)
        speeds: list[tuple[FloatArray, float]] = []
        accelerations: list[tuple[FloatArray, FloatArray, float]] = []
        if math.isfinite(limits.max_speed):
            speeds.append((f, limits.max_speed))
        if math.isfinite(limits.max_turn_rate):
            speeds.append((ones, limits.max_turn_rate))
        if math.isfinite(limits.max_acceleration):
            accelerations.append((fp, -sign * f, limits.max_acceleration))
        if math.isfinite(limits.max_turn_acceleration):
            accelerations.append((np.zeros_like(f), ones, limits.max_turn_acceleration))
        wheels = limits.wheel_limits()
        if wheels is not None:
            radius, track, wheel_speed, wheel_acceleration = wheels
            for side in (-1.0, 1.0):
                lever = (f + side * 0.5 * track) / radius
                if math.isfinite(wheel_speed):
                    speeds.append((lever, wheel_speed))
                if math.isfinite(wheel_acceleration):
                    accelerations.append((fp / radius, -sign * lever, wheel_acceleration))
        self.k = np.stack([k for k, _ in speeds], axis=1)
        self.k_bound = np.array([bound for _, bound in speeds])
        shape = (f.size, len(accelerations))
        self.a = (
            np.stack([a for a, _, _ in accelerations], axis=1) if accelerations else np.empty(shape)
        )
        self.b = (
            np.stack([b for _, b, _ in accelerations], axis=1) if accelerations else np.empty(shape)
        )
        self.c = np.array([c for _, _, c in accelerations], dtype=np.float64)

    def solve(
        self, intervals: int, steps: FloatArray, margin: float, x_start: float, x_end: float
    ) -> tuple[FloatArray, FloatArray, int]:
        """The passes at the knots with every limit reduced by the relative ``margin``."""
        scale = 1.0 - margin
        with np.errstate(divide="ignore"):
            x_max = np.min((scale * self.k_bound / self.k[: intervals + 1]) ** 2, axis=1)
        a, b = self.a[: intervals + 1], self.b[: intervals + 1]
        # A start at a limit is within K[0] but for the margin: taken at K[0] (2 margin in x).
        slack = 1.0 / scale**2 - 1.0 + 1e-12
        return passes(steps, a, b, scale * self.c, x_max, x_start, x_end, slack)

    def excess(self, x: FloatArray, steps: FloatArray) -> float:
        """The largest relative excess over a limit inside the intervals (:func:`worst_excess`)."""
        limits = (self.k, self.k_bound, self.a, self.b, self.c)
        return float(worst_excess(x, steps, self.inner, *limits))


def segment_schedule(
    segment: PlannedSegment,
    limits: TimingLimits,
    *,
    basis: Basis | str = "bessel",
    theta_start: float | None = None,
    start_rate: float = 0.0,
    intervals: int = DEFAULT_INTERVALS,
    clip_start_rate: bool = False,
    end_rate: float | None = None,
) -> Schedule:
    """The time-optimal schedule of a planned segment (:class:`besselnav.planning.planner.Segment`):
    from ``theta_start`` (default its ``theta0``; the heading relative to the via heading) to its
    hand-over heading with a free end (or at most ``end_rate``, rad/s), or, for the final
    segment, to 0 at rest (``start_rate``, ``intervals`` and ``clip_start_rate`` as
    :func:`time_optimal` takes them)."""
    start = segment.theta0 if theta_start is None else theta_start
    c = np.asarray(segment.coefficients, dtype=np.float64)
    if segment.final:
        end, end_rate = 0.0, 0.0
    else:
        end = math.copysign(segment.handover, start)
    return time_optimal(
        basis,
        c.size,
        c,
        start,
        end,
        limits,
        start_rate=start_rate,
        end_rate=end_rate,
        intervals=intervals,
        clip_start_rate=clip_start_rate,
    )
