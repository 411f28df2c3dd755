"""Compiled twin of :mod:`besselnav.core.basis` for the batch kernel: ``J_n`` and the closed form.

``J_0 .. J_n`` at one argument by their power series (``x <=`` :data:`~besselnav.core.rules.
SERIES_LIMIT`) or Miller's backward recurrence, where the numpy basis calls scipy's ``jv``; from
them the closed form of eqs. (1) and (3) at one heading (:func:`evaluate`, :func:`closed_form`:
:meth:`besselnav.core.basis.BesselTypeBasis.closed_form_at` and ``position_and_velocity``) and the
bounds of the speed and its slope (:func:`speed_bounds`: ``slope_bound`` and
``speed_slope_bound`` there).  ``tests/test_kernel_parity.py`` holds each to its twin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...core.basis import FloatArray
from ...core.rules import SERIES_LIMIT

_RESCALE = 1e250

#: ``1 / (k (n + k))``, the ratios of successive terms of the power series of ``J_n`` (over
#: ``-x^2/4``), for orders ``n < 64`` and terms ``k < 48``.
_SERIES_RATIOS = 1.0 / np.maximum(
    np.arange(48.0)[None, :] * (np.arange(64.0)[:, None] + np.arange(48.0)[None, :]), 1.0
)


@njit(cache=True)
def _bessel_pair_series(x: float, n: int) -> tuple[float, float]:
    """``J_(n-1)(x)`` and ``J_n(x)`` by their power series, ``0 < x <= 4``, ``n >= 3``.

    ``J_n(x) = (x/2)^n / n! sum_k (-x^2/4)^k / (k! (n+1)...(n+k))``; for these orders and
    arguments the sum of the terms' magnitudes exceeds the result by less than 10 times.
    """
    quarter = -0.25 * x * x
    term_low = term_high = total_low = total_high = 1.0
    for k in range(1, 48):
        term_low *= quarter * _SERIES_RATIOS[n - 1, k]
        term_high *= quarter * _SERIES_RATIOS[n, k]
        total_low += term_low
        total_high += term_high
        if abs(term_low) < 1e-17 * abs(total_low):
            break
    leading = 1.0  # (x/2)^(n-1) / (n-1)!
    for k in range(1, n):
        leading *= 0.5 * x / k
    return leading * total_low, leading * (0.5 * x / n) * total_high


@njit(cache=True)
def bessel_orders(x: float, top: int, out: FloatArray) -> None:
    """``J_0(x)`` to ``J_top(x)`` into ``out[0:top + 1]`` for ``x > 0``, ``top >= 3``.

    Downwards, ``J_n`` is the dominant solution of ``J_(n-1) = (2n/x) J_n - J_(n+1)``, so
    rounding errors do not grow when the recurrence runs that way.  For ``x <= 4`` it starts
    from the power series of the two highest orders; above, from an order far beyond both
    ``top`` and ``x`` (where ``J_n`` is negligible) with rescaling against overflow, normalised
    by ``J_0 + 2 sum J_2k = 1`` (Miller's algorithm).
    """
    if x <= SERIES_LIMIT:
        out[top - 1], out[top] = _bessel_pair_series(x, top)
        if abs(out[top - 1]) < 1e-280:
            # Underflowed (many orders, tiny x): nothing to recur from; each order on its own.
            for n in range(1, top + 1, 2):
                out[n - 1], out[n] = _bessel_pair_series(x, n)
            if top % 2 == 0:
                out[top - 1], out[top] = _bessel_pair_series(x, top)
            return
        two_over_x = 2.0 / x
        for n in range(top - 1, 0, -1):
            out[n - 1] = n * two_over_x * out[n] - out[n + 1]
        return
    larger = max(float(top), x)
    start = int(larger) + 16 + int(math.sqrt(40.0 * larger))
    start += start % 2
    two_over_x = 2.0 / x
    above, current, norm = 0.0, 1e-300, 0.0  # J_(n+1), J_n (unnormalised), sum of even orders
    for i in range(top + 1):
        out[i] = 0.0
    for n in range(start, 0, -1):
        below = n * two_over_x * current - above  # J_(n-1)
        above, current = current, below
        if abs(current) > _RESCALE:
            current /= _RESCALE
            above /= _RESCALE
            norm /= _RESCALE
            for i in range(n - 1, top + 1):
                out[i] /= _RESCALE
        if n - 1 <= top:
            out[n - 1] = current
        if (n - 1) % 2 == 0 and n - 1 > 0:
            norm += current
    norm = 2.0 * norm + current
    for i in range(top + 1):
        out[i] /= norm


@njit(cache=True, inline="always")
def evaluate(s: float, c: FloatArray, mirror: float, j: FloatArray) -> tuple[float, float, float]:
    """Goal-frame position ``(x, y)`` and speed ``w = (H/a) C`` at ``s`` (eqs. 1 and 3)."""
    theta = math.exp(s)
    terms = c.shape[0]
    bessel_orders(theta, terms + 1, j)
    cos, sin = math.cos(theta), math.sin(theta)
    x = y = w = 0.0
    power = theta
    for i in range(1, terms + 1):
        power *= theta  # theta^(i+1)
        along = power * j[i]
        across = power * j[i + 1]
        ci = c[i - 1]
        x += ci * (cos * along + sin * across)
        y += ci * (sin * along - cos * across)
        w += ci * (2 * i + 1) * along
    return mirror * x, y, w


@njit(cache=True)
def closed_form(theta: float, terms: int, j: FloatArray, system: FloatArray) -> None:
    """``G(theta)`` into ``system[0:2]`` and ``H(theta) / a`` into ``system[2]`` (eqs. 1, 3)."""
    bessel_orders(theta, terms + 1, j)
    cos, sin = math.cos(theta), math.sin(theta)
    power = theta
    for i in range(1, terms + 1):
        power *= theta  # theta^(i+1)
        along, across = power * j[i], power * j[i + 1]
        system[0, i - 1] = cos * along + sin * across
        system[1, i - 1] = sin * along - cos * across
        system[2, i - 1] = (2 * i + 1) * along


@njit(cache=True, inline="always")
def speed_bounds(top: float, c: FloatArray) -> tuple[float, float]:
    """Bounds of ``|w|`` and ``|dw/ds|`` for ``|theta| <= top``, term by term.

    ``w = sum (2i+1) C_i theta^(i+1) J_i`` and ``dw/ds = sum (2i+1) C_i (theta^(i+1) J_i +
    theta^(i+2) J_(i-1))`` (from ``d/dx [x^n J_n] = x^n J_(n-1)``); every term grows with
    ``|theta|`` once ``J_n`` is replaced by ``min(1, |x/2|^n / n!)``.
    """
    speed = acceleration = 0.0
    power = top  # top^(i+1), from i = 1
    below = 1.0  # bound of J_(i-1)
    monomial = 1.0  # (top/2)^i / i!
    for i in range(1, c.shape[0] + 1):
        power *= top
        monomial *= 0.5 * top / i
        here = min(1.0, monomial)
        weight = (2 * i + 1) * abs(c[i - 1])
        speed += weight * power * here
        acceleration += weight * (power * here + power * top * below)
        below = here
    return speed, acceleration
