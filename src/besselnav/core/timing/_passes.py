"""The forward-backward passes of the time-optimal timing, compiled (numba).

The profile is sought on knots ``p_0 < ... < p_M`` of the path coordinate, spaced ``delta_i``, as
``x_j = q_j^2`` (``q = dp/dt >= 0``) with the path acceleration ``u_i = dq/dt`` constant on
interval ``i``, so that ``x_(i+1) = x_i + 2 delta_i u_i`` (``x`` is linear in ``p`` between knots).
Every limit is imposed at both ends of every interval:

* a speed-type limit as ``x_j <= x_max[j]``;
* an acceleration-type limit ``k`` as ``|A[j, k] x_j + B[j, k] u_i| <= c[k]`` at ``j = i`` and
  ``j = i + 1``.

Interval ``i`` is then a polygon in the plane ``(x_i, x_(i+1))``, which holds ``(0, 0)`` (rest is
always admissible).  The backward pass gives each knot the largest ``x`` from which the rest of
the path can still be driven within the limits (``K[j]``, the controllable set ``[0, K[j]]``):
the discrete form of Bobrow's backward integration at the largest deceleration from the end and
from every point of the speed limit's curve.  The forward pass then takes, from the start, the
largest ``x_(i+1)`` the interval allows below ``K[i+1]`` (the integration at the largest
acceleration, clipped by the backward curve).  For intervals as short as the knots are, the
largest ``x_(i+1)`` grows with ``x_i``, so the greedy forward pass is the largest admissible
profile at every knot (the argument of Pham and Pham's TOPP-RA), hence the fastest.

Each pass solves one two-variable linear programme per interval in closed form: the largest
``x_i`` of the polygon (backward) is the least upper bound of Fourier-Motzkin elimination of
``x_(i+1)`` (every pair of a lower and an upper bound on ``x_(i+1)``); the largest ``x_(i+1)``
at a given ``x_i`` (forward) is the least of the upper bounds.

Every function here is plain Python that numba compiles; ``.py_func`` runs the same code
uncompiled (the parity test compares the two).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..basis import FloatArray

#: Status codes of :func:`passes`.
OK = 0
START_TOO_FAST = 1  # the start's x exceeds the controllable K[0]
UNBOUNDED = 2  # some x is infinite: no limit bounds the rate there


@njit(cache=True)
def _half_planes(
    i: int,
    delta: FloatArray,
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
    x_max: FloatArray,
    y_top: float,
    alpha: FloatArray,
    beta: FloatArray,
    gamma: FloatArray,
) -> int:
    """Fill ``alpha x + beta y <= gamma`` (``x = x_i``, ``y = x_(i+1)``) for interval ``i``;
    return how many.  Vacuous half-planes (an infinite bound) are left out."""
    span = 2.0 * delta[i]
    n = 0
    for k in range(c.shape[0]):
        bound = c[k] * span  # the limit times 2 delta: u = (y - x) / (2 delta), multiplied out
        # At knot i: A x + B (y - x) / (2 delta), times 2 delta.
        ax = a[i, k] * span - b[i, k]
        by = b[i, k]
        alpha[n], beta[n], gamma[n] = ax, by, bound
        alpha[n + 1], beta[n + 1], gamma[n + 1] = -ax, -by, bound
        # At knot i + 1: A y + B (y - x) / (2 delta), times 2 delta.
        ax = -b[i + 1, k]
        by = a[i + 1, k] * span + b[i + 1, k]
        alpha[n + 2], beta[n + 2], gamma[n + 2] = ax, by, bound
        alpha[n + 3], beta[n + 3], gamma[n + 3] = -ax, -by, bound
        n += 4
    if math.isfinite(y_top):
        alpha[n], beta[n], gamma[n] = 0.0, 1.0, y_top
        n += 1
    alpha[n], beta[n], gamma[n] = 0.0, -1.0, 0.0  # y >= 0
    n += 1
    if math.isfinite(x_max[i]):
        alpha[n], beta[n], gamma[n] = 1.0, 0.0, x_max[i]
        n += 1
    return n


@njit(cache=True)
def _largest_x(
    n: int, alpha: FloatArray, beta: FloatArray, gamma: FloatArray, order: np.ndarray
) -> float:
    """The largest ``x >= 0`` of the polygon: Fourier-Motzkin elimination of ``y``.  ``order``
    is scratch space for ``n`` indices."""
    best = math.inf
    uppers = 0
    lowers = n
    for k in range(n):  # the upper bounds of y first in order, the lower ones last
        if beta[k] > 0.0:
            order[uppers] = k
            uppers += 1
        elif beta[k] < 0.0:
            lowers -= 1
            order[lowers] = k
        elif alpha[k] > 0.0:
            best = min(best, gamma[k] / alpha[k])
    for upper in range(uppers):
        k = order[upper]
        for lower in range(lowers, n):
            j = order[lower]
            # y <= (gamma_k - alpha_k x) / beta_k and y >= (gamma_j - alpha_j x) / beta_j,
            # beta_j = -m < 0: compatible iff (beta_k alpha_j + m alpha_k) x <= m gamma_k +
            # beta_k gamma_j (multiplied out, so a tiny beta divides nothing).
            m = -beta[j]
            slope = beta[k] * alpha[j] + m * alpha[k]
            if slope > 0.0:
                best = min(best, (m * gamma[k] + beta[k] * gamma[j]) / slope)
    return max(best, 0.0)


@njit(cache=True)
def _largest_y(x: float, n: int, alpha: FloatArray, beta: FloatArray, gamma: FloatArray) -> float:
    """The largest ``y >= 0`` of the polygon at ``x``: the least upper bound."""
    best = math.inf
    for k in range(n):
        if beta[k] > 0.0:
            best = min(best, (gamma[k] - alpha[k] * x) / beta[k])
    return max(best, 0.0)


@njit(cache=True)
def passes(
    delta: FloatArray,
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
    x_max: FloatArray,
    x_start: float,
    x_end: float,
    start_slack: float,
) -> tuple[FloatArray, FloatArray, int]:
    """The backward and forward passes (module docstring).

    Parameters
    ----------
    delta : ndarray, shape (M,)
        Knot spacing of the path coordinate, per interval.
    a, b : ndarray, shape (M + 1, m)
        ``A`` and ``B`` of the ``m`` acceleration-type limits at each knot.
    c : ndarray, shape (m,)
        Their bounds, > 0 and finite.
    x_max : ndarray, shape (M + 1,)
        Speed-type bound of ``x`` at each knot (``inf`` for none).
    x_start : float
        ``x`` at the first knot.
    x_end : float
        Largest ``x`` at the last knot (0: arrive at rest; ``inf``: free).
    start_slack : float
        Relative excess of ``x_start`` over ``K[0]`` taken as ``K[0]`` (the margin by which the
        limits were reduced, so that a start at a limit is not refused).

    Returns
    -------
    x : ndarray, shape (M + 1,)
        The profile (valid when the status is ``OK``).
    top : ndarray, shape (M + 1,)
        The controllable bound ``K``.
    status : int
        ``OK``, ``START_TOO_FAST`` or ``UNBOUNDED``.
    """
    knots = x_max.shape[0]
    if a.shape != (knots, c.shape[0]) or b.shape != a.shape or delta.shape[0] != knots - 1:
        raise ValueError("passes: a, b must be (M + 1, m), x_max (M + 1,) and delta (M,)")
    size = 4 * c.shape[0] + 3
    alpha, beta, gamma = np.empty(size), np.empty(size), np.empty(size)
    order = np.empty(size, dtype=np.int64)
    top = np.empty(knots)
    top[-1] = min(x_end, x_max[-1])
    for i in range(knots - 2, -1, -1):
        n = _half_planes(i, delta, a, b, c, x_max, top[i + 1], alpha, beta, gamma)
        top[i] = _largest_x(n, alpha, beta, gamma, order)
    x = np.zeros(knots)
    if x_start > top[0] * (1.0 + start_slack):
        return x, top, START_TOO_FAST
    x[0] = min(x_start, top[0])
    for i in range(knots - 1):
        if not math.isfinite(x[i]):
            return x, top, UNBOUNDED
        n = _half_planes(i, delta, a, b, c, x_max, top[i + 1], alpha, beta, gamma)
        x[i + 1] = min(_largest_y(x[i], n, alpha, beta, gamma), top[i + 1])
    if not math.isfinite(x[-1]):
        return x, top, UNBOUNDED
    return x, top, OK


@njit(cache=True)
def _parabola_top(start: float, inner: float, end: float, at: float) -> float:
    """The largest value on ``[0, 1]`` of the parabola through ``(0, start)``, ``(at, inner)``
    and ``(1, end)``, ``0 < at < 1``."""
    curvature = (inner - start - (end - start) * at) / (at * (at - 1.0))
    slope = end - start - curvature
    top = max(start, end)
    if curvature < 0.0:
        vertex = -slope / (2.0 * curvature)
        if 0.0 < vertex < 1.0:
            top = max(top, start + slope * vertex + curvature * vertex * vertex)
    return top


@njit(cache=True)
def worst_excess(
    x: FloatArray,
    delta: FloatArray,
    inner: FloatArray,
    k: FloatArray,
    k_bound: FloatArray,
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
) -> float:
    """The largest relative excess of the profile ``x`` over a limit inside its intervals.

    ``k (2M + 1, n)`` are the speed-type limits' ``|k| q <= k_bound``, ``a, b (2M + 1, m)`` the
    acceleration-type limits' ``|A x + B u| <= c``, at the ``M + 1`` knots and then at one point
    inside each of the ``M`` intervals, at the share ``inner`` of its length.  On each interval
    ``x`` is linear and ``u`` constant; a limit's share is taken on the parabola through its
    values at the two ends and the inner point (exact for a share quadratic across the interval,
    as it is to leading order in the spacing).
    """
    knots = x.shape[0]
    worst = -math.inf
    for i in range(knots - 1):
        mid = knots + i
        at = inner[i]
        x_in = x[i] + (x[i + 1] - x[i]) * at
        q0, q1, qm = math.sqrt(x[i]), math.sqrt(x[i + 1]), math.sqrt(x_in)
        u = (x[i + 1] - x[i]) / (2.0 * delta[i])
        for j in range(k_bound.shape[0]):
            share = _parabola_top(
                abs(k[i, j]) * q0 / k_bound[j],
                abs(k[mid, j]) * qm / k_bound[j],
                abs(k[i + 1, j]) * q1 / k_bound[j],
                at,
            )
            worst = max(worst, share)
        for j in range(c.shape[0]):
            low = (a[i, j] * x[i] + b[i, j] * u) / c[j]
            middle = (a[mid, j] * x_in + b[mid, j] * u) / c[j]
            high = (a[i + 1, j] * x[i + 1] + b[i + 1, j] * u) / c[j]
            worst = max(
                worst,
                _parabola_top(low, middle, high, at),
                _parabola_top(-low, -middle, -high, at),
            )
    return worst - 1.0
