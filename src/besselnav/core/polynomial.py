"""An exact polynomial controller: Corollary 2's velocity shape with the position it really drives.

Corollary 2 replaces ``J_i(theta)`` by ``(theta/2)^i / i!`` in both ``G`` and ``H``.  The new ``G``
is then no longer the path that the new ``H`` commands, and the robot stops short of the goal.
This basis keeps the polynomial forward speed and replaces the position model by the motion it
drives.  For any velocity shape ``phi_i`` with

    u1 = a theta sum_i C_i phi_i(theta),      u2 = a theta                       (eq. 3 shape)

the unicycle of eq. (2) gives ``dX/dtheta = (u1 / (a theta)) [cos theta, sin theta]``, so

    X(theta) = sum_i C_i K_i(theta),   K_i(theta) = int_0^theta phi_i(s) [cos s, sin s] ds,

which vanishes at ``theta = 0``: the goal.  (The Bessel basis is the case where this integral has
the closed form of eq. (1).)  Here

    phi_i(theta) = (2i+1) theta^i (theta/2)^i / i! = c_i theta^(2i),   c_i = (2i+1) / (2^i i!),

Corollary 2's shape with the factorial of its proof, so ``H / a = theta phi_i`` is exactly the
small-angle basis's velocity row, and ``K_i = c_i [A_(2i), B_(2i)]`` with the elementary moments

    A_m(theta) = int_0^theta s^m cos s ds = sum_(k=0..m) m!/(m-k)! theta^(m-k) sin(theta + k pi/2)
                                             - m! sin(m pi/2),
    B_m(theta) = int_0^theta s^m sin s ds = -sum_(k=0..m) m!/(m-k)! theta^(m-k) cos(theta + k pi/2)
                                             + m! cos(m pi/2)

(repeated integration by parts).  No quadrature is done at run time.

Numerical stability.  The sum above is accurate where ``|theta| >= m + 1`` but cancels
catastrophically near 0, where the moments are ``O(theta^(m+1))`` while the constant ``m!`` is
not (for ``m = 16`` it loses everything below ``|theta| ~ 0.5``).  So the moments are computed in
two ways, each free of cancellation where it is used:

* ``|theta| >= m + 1``: the integration-by-parts recurrence
  ``A_j = theta^j sin(theta) - j B_(j-1)``, ``B_j = -theta^j cos(theta) + j A_(j-1)``, from
  ``A_0 = sin(theta)``, ``B_0 = 1 - cos(theta)`` (the sums above, built term by term).  An error
  made at step ``j`` is multiplied by ``j / theta < 1`` at the next, so it does not grow.
* ``|theta| < m + 1``: writing ``s = theta t`` and expanding ``exp(-i theta (1 - t))`` under
  ``int_0^1 t^m exp(i theta t) dt`` (a Beta integral term by term),

      A_m + i B_m = theta^(m+1) e^(i theta) sum_(k>=0) (-i theta)^k m! / (m+k+1)!,

  whose terms have decreasing magnitudes (ratio ``theta / (m+k+2) < 1``), summed by Horner's
  rule; it tends to ``theta^(m+1) / (m+1)`` as ``theta -> 0`` with full relative accuracy.

Against a 60-digit evaluation of the Taylor series of ``int_0^theta s^m e^(is) ds``, the two
together are accurate to 5e-16 relative to ``|A_m + i B_m|`` for ``|theta|`` from 1e-10 to 25
and even ``m`` up to 40.  ``phi_i`` is even, so ``A_m`` is odd in ``theta`` and ``B_m`` even: the
moments are computed at ``|theta|``.  As for the Bessel basis, ``K_i`` underflows (to 0 or
subnormals) once ``|theta|^(2i+1)`` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

_EPS = float(np.finfo(np.float64).eps)
_MAX_SERIES_TERMS = 10_000


@lru_cache(maxsize=64)
def _coefficient_tuple(terms: int) -> tuple[float, ...]:
    return tuple((2 * i + 1) / (2.0**i * math.factorial(i)) for i in range(1, terms + 1))


def _coefficients(terms: int) -> FloatArray:
    """``c_i = (2i+1) / (2^i i!)``, ``i = 1..terms``: ``phi_i(theta) = c_i theta^(2i)``."""
    return np.array(_coefficient_tuple(terms), dtype=np.float64)


def _moments_recurrence(theta: FloatArray, m: int) -> tuple[FloatArray, FloatArray]:
    """``(A_m, B_m)`` by the integration-by-parts recurrence; stable for ``theta >= m + 1``."""
    sin, cos = np.sin(theta), np.cos(theta)
    a = sin
    b = 2.0 * np.sin(0.5 * theta) ** 2  # 1 - cos(theta), without its cancellation near 0
    power = np.ones_like(theta)
    for j in range(1, m + 1):
        power = power * theta
        a, b = power * sin - j * b, -power * cos + j * a
    return a, b


def _series_length(theta_max: float, m: int) -> int:
    """Terms after the first that bring ``theta^k m!/(m+k+1)!`` below ``eps/16`` of the first.

    The magnitudes grow with ``theta``, so the count for ``theta_max`` serves all smaller
    ``theta``.  They decrease geometrically (ratio ``theta/(m+k+2) < 1`` wherever the series is
    used), so the neglected tail is below the last term kept, to within that ratio's sum.
    """
    ratio_product = 1.0
    for k in range(1, _MAX_SERIES_TERMS):
        ratio_product *= theta_max / (m + k + 1)
        if ratio_product <= _EPS / 16.0:
            return k
    raise RuntimeError("polynomial basis: the moment series did not converge")  # pragma: no cover


def _moments_series(theta: FloatArray, m: int) -> tuple[FloatArray, FloatArray]:
    """``(A_m, B_m)`` by the series about ``s = theta``; meant for ``0 <= theta < m + 1``.

    ``A_m + i B_m = theta^(m+1) e^(i theta) S`` with ``S = sum_k z^k m!/(m+k+1)!``,
    ``z = -i theta``, summed by Horner's rule from the last term:
    ``S = (1 + z/(m+2) (1 + z/(m+3) (1 + ...))) / (m+1)``.
    """
    count = _series_length(float(theta.max()), m) if theta.size else 0
    z = -1j * theta
    nested = np.ones_like(z)
    for k in range(count, 0, -1):
        nested = 1.0 + nested * z / (m + k + 1)
    moment = theta ** (m + 1) * np.exp(1j * theta) * nested / (m + 1)
    return np.asarray(moment.real, dtype=np.float64), np.asarray(moment.imag, dtype=np.float64)


def moments(theta: ArrayLike, m: int) -> tuple[FloatArray, FloatArray]:
    """``A_m(theta) = int_0^theta s^m cos s ds`` and ``B_m(theta) = int_0^theta s^m sin s ds``.

    Parameters
    ----------
    theta : array_like
        Upper limits, rad, any shape.
    m : int
        Even power, ``m >= 0`` (only even powers occur in this basis; the symmetry used for
        negative ``theta`` holds for them).

    Returns
    -------
    A, B : ndarray, shape of ``theta``
        The two moments, in rad^(m+1).
    """
    if m < 0 or m % 2:
        raise ValueError(f"m: must be an even integer >= 0, got {m}")
    th = np.asarray(theta, dtype=np.float64)
    magnitude = np.abs(th)
    a = np.empty_like(magnitude)
    b = np.empty_like(magnitude)
    near = magnitude < m + 1
    if np.any(near):
        a[near], b[near] = _moments_series(magnitude[near], m)
    if not np.all(near):
        a[~near], b[~near] = _moments_recurrence(magnitude[~near], m)
    # s^m cos s is even for even m, so A_m is odd in theta; s^m sin s is odd, so B_m is even.
    return np.where(th < 0.0, -a, a), b


@dataclass(frozen=True, slots=True)
class PolynomialBasis:
    """Corollary 2's polynomial forward speed with its exact position model ``K(theta)``.

    Satisfies :class:`besselnav.core.basis.Basis`.  ``models_motion`` is True: ``X = K(theta) C``
    is the path that ``u1 = a theta sum_i C_i phi_i(theta)`` drives, so the analytic engine
    applies, and the start fit and the switching law (eq. 6) use ``K`` in place of ``G``.
    """

    @property
    def name(self) -> str:
        """``"polynomial"``, the name scenarios use for it."""
        return "polynomial"

    @property
    def models_motion(self) -> bool:
        """True: ``X = K(theta) C`` is exactly the path its speed drives."""
        return True

    def position_matrix(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``K(theta)``, shape ``theta.shape + (2, terms)``, m per unit coefficient.

        Column ``i`` is ``K_i(theta) = int_0^theta phi_i(s) [cos s, sin s] ds``.
        """
        th = np.asarray(theta, dtype=np.float64)
        scale = _coefficients(terms)
        columns = [moments(th, 2 * i) for i in range(1, terms + 1)]
        x = np.stack([c[0] for c in columns], axis=-1) * scale
        y = np.stack([c[1] for c in columns], axis=-1) * scale
        return np.asarray(np.stack([x, y], axis=-2), dtype=np.float64)

    def velocity_row(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``H(theta) / a = theta phi_i(theta) = c_i theta^(2i+1)``, shape ``theta.shape + (N,)``.

        ``N = terms``.  The same as the small-angle basis's row (Corollary 2 with the factorial of
        its proof).
        """
        th = np.asarray(theta, dtype=np.float64)[..., None]
        powers = 2 * np.arange(1, terms + 1) + 1
        return np.asarray(_coefficients(terms) * th**powers, dtype=np.float64)

    def slope_bound(self, coefficients: FloatArray, theta_max: ArrayLike) -> FloatArray:
        """Upper bound of ``|dX/dtheta|`` (m/rad) over ``|theta| <= theta_max``, vectorised.

        ``|dX/dtheta| = |sum_i C_i phi_i(theta)| <= sum_i |C_i| c_i |theta|^(2i)``, and every term
        grows with ``|theta|``, so the value at ``theta_max`` bounds the whole interval.
        """
        top = np.abs(np.asarray(theta_max, dtype=np.float64))[..., None]
        count = coefficients.shape[-1]
        powers = 2 * np.arange(1, count + 1)
        terms = _coefficients(count) * np.abs(coefficients) * top**powers
        return np.asarray(np.sum(terms, axis=-1), dtype=np.float64)

    def speed_slope_bound(self, coefficients: FloatArray, theta_max: ArrayLike) -> FloatArray:
        """Upper bound of ``|dw/ds|``: ``w = sum_i c_i C_i theta^(2i+1)`` gives
        ``dw/ds = sum_i (2i+1) c_i C_i theta^(2i+1)``, each term growing with ``|theta|``."""
        top = np.abs(np.asarray(theta_max, dtype=np.float64))[..., None]
        count = coefficients.shape[-1]
        powers = 2 * np.arange(1, count + 1) + 1
        terms = powers * _coefficients(count) * np.abs(coefficients) * top**powers
        return np.asarray(np.sum(terms, axis=-1), dtype=np.float64)


#: The polynomial basis: Corollary 2's speed with its exact position model.
POLYNOMIAL = PolynomialBasis()
