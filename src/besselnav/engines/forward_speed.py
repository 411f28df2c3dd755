"""The forward speed of eq. (3) and the position of eq. (1) for long arrays of headings, as power
series: what makes the sampled engine's chunks (:mod:`.sampled`), its re-fit test
(:mod:`.stretches`) and its compiled per-sample loop (:mod:`.stepwise`) cheap."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.rules import EPS, SERIES_LIMIT

#: Terms of the power series kept beyond the controller's N (far more than |theta| <= 4 needs).
_SERIES_EXTRA = 40
#: Top of the grid of ``|theta|`` bounds on which the series' term counts are tabulated.  Up to
#: :data:`.rules.SERIES_LIMIT` the Bessel forward speed is summed as one power series (the
#: kernel's ``J_n`` switch too); beyond it the alternating series cancels too much and scipy's
#: Bessel functions are used instead.
_GRID_TOP = SERIES_LIMIT


def _term_count(magnitude: FloatArray, powers: NDArray[Any], theta_max: float) -> int:
    """Terms of ``sum_p c_p theta^(powers_p)`` (``|c_p| <= magnitude_p``) needed for ``|theta| <=
    theta_max``: the neglected tail below ``eps/4`` of the sum of the terms' magnitudes."""
    sizes = magnitude * theta_max**powers
    total = float(sizes.sum())
    if total == 0.0:
        return 1
    # after[P - 1]: the magnitudes of the terms beyond term P, summed from the smallest.
    after = np.append(np.cumsum(sizes[::-1])[::-1][1:], 0.0)
    return int(np.argmax(after <= 0.25 * EPS * total)) + 1


def _count_table(magnitude: FloatArray, powers: NDArray[Any]) -> tuple[int, list[int]]:
    """The least term count (the first term with a non-zero magnitude: it dominates near
    ``theta = 0``) and the counts for ``|theta|`` up to the bounds ``_GRID_TOP 2^(-i/4)``,
    ``i = 0, 1, ...``, until they reach the least (counts grow with ``|theta|``)."""
    nonzero = np.flatnonzero(magnitude)
    least = int(nonzero[0]) + 1 if nonzero.size else 1
    counts: list[int] = []
    while len(magnitude) and (not counts or counts[-1] > least) and len(counts) < 4096:
        counts.append(_term_count(magnitude, powers, _GRID_TOP * 2.0 ** (-len(counts) / 4)))
    return least, counts


def _lookup(counts: list[int], least: int, theta_max: float) -> int:
    """The count a heading of magnitude ``theta_max`` needs: the table's at the next bound above."""
    if theta_max <= 0.0:
        return least
    index = max(0, math.floor(4.0 * math.log2(_GRID_TOP / theta_max)))
    return counts[index] if index < len(counts) else least


class ForwardSpeed:
    """``u1 = H(theta) C`` of eq. (3) for arrays of headings, as one odd power series.

    For the Bessel basis, ``J_i(theta) = sum_m (-1)^m (theta/2)^(2m+i) / (m! (m+i)!)`` turns
    ``H(theta) C / a = sum_i (2i+1) C_i theta^(i+1) J_i(theta)`` into

        u1 / a = sum_(p >= 1) c_p theta^(2p+1),
        c_p = sum_(i=1..min(p, N)) (2i+1) C_i (-1)^(p-i) / (2^(2p-i) (p-i)! p!),

    summed by Horner's rule in ``theta^2`` with as many terms as the largest ``|theta|`` needs for
    the neglected tail to stay below ``eps/4`` of the sum of the terms' magnitudes (the rounding
    level of the sum itself).  This costs about as much as two or three multiplications per term,
    where scipy's ``jv`` costs some 170 ns per order and heading.  The small-angle and polynomial
    bases share the velocity row ``(2i+1) theta^(2i+1) / (2^i i!)`` (Corollary 2), an odd
    polynomial of the same form.  Any other basis is evaluated by its own ``velocity_row``.

    Parameters
    ----------
    controller : BesselController
    coefficients : ndarray, shape (N,)
        ``C`` of the current segment, goal frame.
    """

    def __init__(self, controller: BesselController, coefficients: FloatArray) -> None:
        self.controller, self.coefficients = controller, coefficients
        self.a = controller.a
        terms, name = controller.terms, controller.basis.name
        self.series_limit = math.inf
        if name == "bessel":
            count = terms + _SERIES_EXTRA
            series = np.zeros(count)
            magnitude = np.zeros(count)
            for p in range(1, count + 1):
                for i in range(1, min(p, terms) + 1):
                    weight = (2 * i + 1) / (
                        2.0 ** (2 * p - i) * math.factorial(p - i) * math.factorial(p)
                    )
                    series[p - 1] += (-1) ** (p - i) * weight * coefficients[i - 1]
                    magnitude[p - 1] += weight * abs(coefficients[i - 1])
            self.series_limit = SERIES_LIMIT
        elif name in ("small-angle", "polynomial"):
            weights = np.array(
                [(2 * i + 1) / (2.0**i * math.factorial(i)) for i in range(1, terms + 1)]
            )
            series = weights * coefficients
            magnitude = np.abs(series)
        else:
            series = magnitude = np.zeros(0)
        self.series: FloatArray = series
        self.magnitude: FloatArray = magnitude
        self._powers = 2.0 * np.arange(1, len(series) + 1) + 1.0
        self._terms = [float(c) for c in series]
        # Term counts for |theta| up to the bounds _GRID_TOP 2^(-i/4), i = 0, 1, ...: the count a
        # heading needs is looked up at the next bound above it (counts grow with |theta|).
        # Near theta = 0 the first term with a non-zero magnitude dominates: the least count.
        self._least, self._counts = _count_table(magnitude, self._powers)

    def term_count(self, theta_max: float) -> int:
        """Terms of the series needed for ``|theta| <= theta_max`` (see the class docstring)."""
        return _term_count(self.magnitude, self._powers, theta_max)

    @property
    def counts(self) -> FloatArray:
        """The term counts for ``|theta|`` up to ``_GRID_TOP 2^(-i/4)``, ``i = 0, 1, ...`` (the
        compiled loop's copy of the table :meth:`scalar` looks counts up in)."""
        return np.array(self._counts, dtype=np.float64)

    @property
    def least(self) -> int:
        """The term count below the table's last bound."""
        return self._least

    def _count(self, theta_max: float) -> int:
        return _lookup(self._counts, self._least, theta_max)

    def scalar(self, theta: float) -> float:
        """``u1`` (m/s) at one heading (rad): the same sum as :meth:`__call__`, in plain floats."""
        magnitude = abs(theta)
        if not self._terms or magnitude > self.series_limit:
            return float(self.controller.forward_speed(theta, self.coefficients))
        terms = self._terms
        z = theta * theta
        total = 0.0
        for p in range(self._count(magnitude) - 1, -1, -1):
            total = total * z + terms[p]
        return self.a * theta * z * total

    def __call__(self, theta: FloatArray) -> FloatArray:
        """``u1`` (m/s) at headings ``theta`` (rad, goal frame), shape of ``theta``."""
        if not len(self.series):
            return self.controller.forward_speed(theta, self.coefficients)
        theta_max = float(np.max(np.abs(theta))) if theta.size else 0.0
        if theta_max > self.series_limit:
            return self.controller.forward_speed(theta, self.coefficients)
        count = self._count(theta_max)
        z = theta * theta
        total = np.full_like(theta, self.series[count - 1])
        for p in range(count - 2, -1, -1):
            total *= z
            total += self.series[p]
        return np.asarray(self.a * theta * z * total, dtype=np.float64)


class PositionSeries:
    """``X(theta) = G(theta) C`` of eq. (1) for arrays of headings, the Bessel basis only.

    Column ``i`` of ``G`` is ``R(theta)' [theta^(i+1) J_i, -theta^(i+1) J_(i+1)]``, so with
    ``L_x = sum_i C_i theta^(i+1) J_i(theta)`` and ``L_y = sum_i C_i theta^(i+1) J_(i+1)(theta)``,
    ::

        X = (cos theta L_x + sin theta L_y,  sin theta L_x - cos theta L_y),

    and the power series of ``J_n`` (as in :class:`ForwardSpeed`, without the ``(2i+1)``) give::

        L_x = sum_(p >= 1) d_p theta^(2p+1),   d_p = sum_(i=1..min(p, N)) C_i (-1)^(p-i)
                                                      / (2^(2p-i) (p-i)! p!),
        L_y = sum_(p >= 1) d_p / (2 (p+1)) theta^(2p+2),

    summed by Horner's rule in ``theta^2`` with the term counts of ``L_x`` (the terms of ``L_y``
    are smaller).  Beyond :data:`.rules.SERIES_LIMIT` the controller's closed form (scipy) is used.
    The re-fit compares the position reading with this prediction at every reading
    (:mod:`.stretches`): scipy's Bessel functions there cost several times the rest of a chunk.

    Parameters
    ----------
    controller : BesselController
        With the Bessel basis (:meth:`available`).
    coefficients : ndarray, shape (N,)
        ``C``, goal frame.
    """

    def __init__(self, controller: BesselController, coefficients: FloatArray) -> None:
        self.controller, self.coefficients = controller, coefficients
        terms = controller.terms
        count = terms + _SERIES_EXTRA
        along = np.zeros(count)
        magnitude = np.zeros(count)
        for p in range(1, count + 1):
            for i in range(1, min(p, terms) + 1):
                weight = 1.0 / (2.0 ** (2 * p - i) * math.factorial(p - i) * math.factorial(p))
                along[p - 1] += (-1) ** (p - i) * weight * coefficients[i - 1]
                magnitude[p - 1] += weight * abs(coefficients[i - 1])
        #: ``d_p`` and ``d_p / (2 (p+1))``, ``p = 1 ..``.
        self.along: FloatArray = along
        self.across: FloatArray = along / (2.0 * (np.arange(1, count + 1) + 1.0))
        self.series_limit = SERIES_LIMIT
        self.least, counts = _count_table(magnitude, 2.0 * np.arange(1, count + 1) + 1.0)
        self._counts = counts

    @staticmethod
    def available(controller: BesselController) -> bool:
        """True for the controllers this series is written for (the Bessel basis)."""
        return controller.basis.name == "bessel"

    @property
    def counts(self) -> FloatArray:
        """The term-count table, as :attr:`ForwardSpeed.counts`."""
        return np.array(self._counts, dtype=np.float64)

    def __call__(self, theta: FloatArray) -> FloatArray:
        """``X(theta)`` (m, goal frame), shape ``theta.shape + (2,)``."""
        theta_max = float(np.max(np.abs(theta))) if theta.size else 0.0
        if theta_max > self.series_limit:
            return self.controller.position(theta, self.coefficients)
        count = _lookup(self._counts, self.least, theta_max)
        z = theta * theta
        along = np.full_like(theta, self.along[count - 1])
        across = np.full_like(theta, self.across[count - 1])
        for p in range(count - 2, -1, -1):
            along *= z
            along += self.along[p]
            across *= z
            across += self.across[p]
        along *= theta * z  # L_x
        across *= z * z  # L_y
        cos, sin = np.cos(theta), np.sin(theta)
        out = np.empty((*theta.shape, 2))
        out[..., 0] = cos * along + sin * across
        out[..., 1] = sin * along - cos * across
        return out
