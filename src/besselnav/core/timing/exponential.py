"""The paper's timing, ``theta' = a theta`` (eq. 3), with the one ``a`` that keeps a segment within
the limits: the baseline the time-optimal timing is compared with.

With ``theta = theta_start exp(a t)`` and ``s = log|theta|`` (so ``ds/dt = a``), eq. (3) gives

    u1 = a w,   du1/dt = a^2 dw/ds,   u2 = a theta,   du2/dt = a^2 theta,

(``w = (H/a)(theta) C = theta f``, ``dw/ds = theta f + theta^2 f'``) and for a wheel
``omega = a (w -+ theta b/2) / r``, ``d omega/dt = a^2 (dw/ds -+ theta b/2) / r``.  So
``|a|`` is the least of ``v_max / max|w|``, ``omega_max / |theta_start|``,
``sqrt(a_max / max|dw/ds|)``, ``sqrt(alpha_max / |theta_start|)`` and the wheels' two, over the
segment: the rule of the benchmark's ``bessel-planned``, without its sampling term
(``rate / 2``, which is the loop's, not the robot's).  The law starts with
``u2 = a theta_start`` at once (not from rest) and reaches ``theta = 0`` only as ``t -> inf``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..basis import Basis, get_basis
from .build import slope_series
from .limits import TimingLimits

#: Headings at which the segment's speed and its slope are evaluated for the gain.
_SAMPLES = 4000


def exponential_gain(
    basis: Basis | str,
    terms: int,
    coefficients: ArrayLike,
    theta_start: float,
    theta_end: float,
    limits: TimingLimits,
) -> float:
    """The paper's heading gain ``a`` (1/s, < 0) that keeps the segment from ``theta_start`` to
    ``theta_end`` (rad, as for :func:`.build.time_optimal`) within ``limits`` (module docstring),
    from the speeds and slopes at evenly spaced headings."""
    if isinstance(basis, str):
        basis = get_basis(basis)
    c = np.asarray(coefficients, dtype=np.float64)
    theta = np.linspace(theta_start, theta_end, _SAMPLES)
    series = slope_series(basis, terms, c, theta_start, theta_end)  # f to rounding level
    f, fp = series(theta), series.deriv()(theta)
    w = theta * f
    dw = theta * f + theta**2 * fp  # dw/ds, s = log|theta|
    top = abs(theta_start)
    bounds = [
        limits.max_speed / max(float(np.max(np.abs(w))), 1e-300),
        limits.max_turn_rate / top,
        math.sqrt(limits.max_acceleration / max(float(np.max(np.abs(dw))), 1e-300)),
        math.sqrt(limits.max_turn_acceleration / top),
    ]
    wheels = limits.wheel_limits()
    if wheels is not None:
        radius, track, wheel_speed, wheel_acceleration = wheels
        for side in (-1.0, 1.0):
            speed = float(np.max(np.abs(w + side * 0.5 * track * theta)))
            slope = float(np.max(np.abs(dw + side * 0.5 * track * theta)))
            bounds.append(radius * wheel_speed / max(speed, 1e-300))
            bounds.append(math.sqrt(radius * wheel_acceleration / max(slope, 1e-300)))
    return -min(bounds)


def exponential_time(a: float, theta_start: float, theta_end: float) -> float:
    """Time (s) for ``theta = theta_start exp(a t)`` to reach ``theta_end``: ``log(theta_start /
    theta_end) / |a|``, infinite for ``theta_end = 0``."""
    if theta_end == 0.0:
        return math.inf
    return math.log(theta_start / theta_end) / abs(a)
