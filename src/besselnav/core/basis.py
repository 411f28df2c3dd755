"""The functions the controller is built from: ``G(theta)`` of eq. (1) and ``H(theta)`` of eq. (3).

Column ``i`` (``i = 1..N``) of the position basis is

    G_i(theta) = R(theta)' [theta^(i+1) J_i(theta), -theta^(i+1) J_(i+1)(theta)]      eq. (1)

and entry ``i`` of the velocity row is ``H_i(theta) = (2i+1) a J_i(theta) theta^(i+1)`` (eq. 3).
With ``u1 = H(theta) C`` and ``u2 = a theta`` the unicycle of eq. (2) moves exactly along
``X(theta) = G(theta) C``, because ``d/dt [t^n J_n(t)] = t^n J_(n-1)(t)`` and
``J_(n-1) + J_(n+1) = (2n/t) J_n`` give ``dG_i/dtheta = (H_i / (a theta)) [cos, sin]``.

Two bases share that structure and differ only in the function standing for ``J_n``:

* :data:`BESSEL`, scipy's Bessel functions of the first kind (the exact controller);
* :data:`SMALL_ANGLE`, Corollary 2's ``J_n(theta) ~ (theta/2)^n / n!``, used in both ``G`` and
  ``H``. Its ``G`` is *not* the path its ``H`` drives, so only an engine that integrates eq. (2)
  shows what that controller really does (``models_motion`` is False).

The gain ``a`` is kept out of the basis: :meth:`BesselTypeBasis.velocity_row` returns ``H / a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import jv

from .._validation import ParameterError
from .polynomial import POLYNOMIAL

FloatArray = NDArray[np.float64]

#: n! for the orders in use; scipy's factorial costs more than the rest of a basis evaluation.
FACTORIALS = np.array([float(math.factorial(n)) for n in range(64)])
_ORDERS = np.arange(64)
_ODD = 2.0 * _ORDERS + 1.0  # the (2i+1) of eq. (3)
_HALF_POWER_OVER_FACTORIAL = 0.5**_ORDERS / FACTORIALS  # 1 / (2^n n!)


#: From this many headings on, J_n for a range of orders comes from the two highest by the
#: recurrence: scipy's jv costs far more per value than the recurrence's few array operations.
_RECURRENCE_FROM = 16
_UNDERFLOW = 1e-280  # below this a starting value has lost its digits to underflow


def _bessel_downwards(first: int, last: int, x: FloatArray) -> FloatArray:
    """``J_first(x) .. J_last(x)`` on a new last axis, from scipy's two highest orders by
    ``J_(n-1) = (2n/x) J_n - J_(n+1)``.

    Downwards ``J_n`` is the dominant solution (for ``n > |x|``; for ``n < |x|`` neither solution
    dominates), so the rounding errors of the recurrence do not grow: the result agrees with
    ``jv`` to a few units of rounding of the largest order's magnitude.
    """
    out = np.empty((*x.shape, last - first + 1))
    out[..., -1] = jv(last, x)
    out[..., -2] = jv(last - 1, x)
    with np.errstate(divide="ignore", invalid="ignore"):
        two_over_x = 2.0 / x
        for n in range(last - 1, first, -1):
            k = n - first
            out[..., k - 1] = n * two_over_x * out[..., k] - out[..., k + 1]
    # The recurrence divides by x (J_n(0) is 1 for n = 0, else 0), and it has nothing to start
    # from where the two highest orders underflow (many terms, tiny x): there, jv order by order.
    direct = (x == 0.0) | (np.abs(out[..., -2]) < _UNDERFLOW)
    if np.any(direct):
        out[direct] = jv(np.arange(first, last + 1), x[direct][:, None])
    return out


@runtime_checkable
class Basis(Protocol):
    """What the controller and the engines need from a basis."""

    @property
    def name(self) -> str:
        """The name scenarios use for the basis."""
        ...

    def __hash__(self) -> int:
        """Bases are immutable values (engines cache tables per basis)."""
        ...

    @property
    def models_motion(self) -> bool:
        """True when ``X = G(theta) C`` is the path that ``u1 = H(theta) C`` drives (eqs. 1-3)."""
        ...

    def position_matrix(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``G(theta)``, shape ``theta.shape + (2, terms)``, in metres per unit coefficient."""
        ...

    def velocity_row(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``H(theta) / a``, shape ``theta.shape + (terms,)``."""
        ...

    def slope_bound(self, coefficients: FloatArray, theta_max: ArrayLike) -> FloatArray:
        """Upper bound of ``|dX/dtheta|`` (m/rad) of the commanded motion, ``|theta| <= theta_max``.

        ``coefficients (..., N)`` and ``theta_max`` broadcast against each other (the last axis
        of ``coefficients`` is the terms').  The hit detection relies on it being a true bound.
        """
        ...

    def speed_slope_bound(
        self, coefficients: FloatArray, theta_max: ArrayLike
    ) -> FloatArray | None:
        """Upper bound of ``|dw/ds|``, ``w = (H/a)(theta) C``, ``s = log|theta|``, for
        ``|theta| <= theta_max`` (broadcast as in :meth:`slope_bound`); None if the basis has none.

        Along the commanded motion ``|dX/ds| = |w|``, so with this bound the speed on an interval
        is bounded by its end values: ``max |w| <= (|w(a)| + |w(b)| + h max|w'|) / 2``, far tighter
        than :meth:`slope_bound` where the terms cancel (as they do after switches).
        """
        ...


@dataclass(frozen=True, slots=True)
class BesselTypeBasis:
    """A basis of the form of eq. (1) built on some stand-in ``j_n`` for ``J_n``.

    Parameters
    ----------
    name : str
        ``"bessel"`` or ``"small-angle"``.
    exact : bool
        True for scipy's ``J_n``; False for Corollary 2's ``(theta/2)^n / n!``.
    """

    name: str
    exact: bool

    @property
    def models_motion(self) -> bool:
        # Only the true Bessel functions satisfy the recurrences that make G the integral of H.
        """Whether ``X = G(theta) C`` is the path ``u1 = H(theta) C`` drives: True for the exact
        Bessel functions only (the small-angle stand-in breaks the recurrences behind it)."""
        return self.exact

    def bessel(self, orders: NDArray[np.int_], theta: FloatArray | float) -> FloatArray:
        """``j_n(theta)`` broadcast over ``orders`` (last axis) and ``theta``."""
        if not self.exact:
            return np.asarray((0.5 * theta) ** orders / FACTORIALS[orders], dtype=np.float64)
        th = np.asarray(theta, dtype=np.float64)
        if th.size >= _RECURRENCE_FROM and len(orders) > 2 and th.shape[-1:] == (1,):
            return _bessel_downwards(int(orders[0]), int(orders[-1]), th[..., 0])
        return np.asarray(jv(orders, theta), dtype=np.float64)

    def position_matrix(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``G(theta)`` of eq. (1), shape ``theta.shape + (2, terms)``, m per unit coefficient
        (:meth:`position_and_velocity`'s first half)."""
        return self.position_and_velocity(theta, terms)[0]

    def position_and_velocity(self, theta: ArrayLike, terms: int) -> tuple[FloatArray, FloatArray]:
        """``G(theta)`` and ``H(theta) / a`` from one evaluation of the ``j_n``: column ``i`` of the
        velocity row is ``(2i+1)`` times the first entry of ``G_i`` before its rotation."""
        th = np.asarray(theta, dtype=np.float64)[..., None]
        j = self.bessel(_ORDERS[1 : terms + 2], th)
        power = th ** _ORDERS[2 : terms + 2]  # theta^(i+1)
        local_x = power * j[..., :terms]
        local_y = power * j[..., 1:]  # with the minus sign of eq. (1) folded in below
        cos, sin = np.cos(th), np.sin(th)
        # R(theta)' = [[cos, -sin], [sin, cos]]: the transpose of the paper's R(theta).
        out = np.empty((*th.shape[:-1], 2, terms))
        out[..., 0, :] = cos * local_x + sin * local_y
        out[..., 1, :] = sin * local_x - cos * local_y
        return out, _ODD[1 : terms + 1] * local_x

    def closed_form_at(
        self, theta: float, coefficients: FloatArray, position: bool = True
    ) -> tuple[float, float, float]:
        """``X(theta) = G(theta) C`` (x, y; zeros unless ``position``) and ``w = (H/a)(theta) C``
        at one heading, in plain floats.

        Per point this is several times faster than the array expressions of
        :meth:`position_matrix` and :meth:`velocity_row`, whose cost at one point is call
        overhead: the controller's command and the engines' root polishing call it.
        """
        top = len(coefficients) + 1 if position else len(coefficients)
        j = self.bessel(_ORDERS[1 : top + 1], theta).tolist()
        cos, sin = math.cos(theta), math.sin(theta)
        x = y = w = 0.0
        power = theta
        for i, c_i in enumerate(coefficients.tolist(), 1):
            power *= theta  # theta^(i+1)
            along = power * j[i - 1]
            w += (2 * i + 1) * along * c_i  # H_i / a = (2i+1) J_i theta^(i+1)
            if position:
                across = power * j[i]
                x += c_i * (cos * along + sin * across)
                y += c_i * (sin * along - cos * across)
        return x, y, w

    def velocity_row(self, theta: ArrayLike, terms: int) -> FloatArray:
        """``H(theta) / a`` of eq. (3), entry ``i`` ``(2i+1) j_i(theta) theta^(i+1)``, shape
        ``theta.shape + (terms,)``; a float or int ``theta`` gives shape ``(terms,)``."""
        if isinstance(theta, float | int):  # the controller's per-sample call: keep it lean
            th: Any = float(theta)
        else:
            th = np.asarray(theta, dtype=np.float64)[..., None]
        j = self.bessel(_ORDERS[1 : terms + 1], th)
        return np.asarray(_ODD[1 : terms + 1] * j * th ** _ORDERS[2 : terms + 2])

    def slope_bound(self, coefficients: FloatArray, theta_max: ArrayLike) -> FloatArray:
        # |dX/dtheta| = |sum (2i+1) C_i j_i(theta) theta^i|.  For real x and n >= 0,
        # |J_n(x)| <= min(1, |x/2|^n / n!); the small-angle j_n is that monomial itself.
        # Every term grows with |theta|, so evaluating at theta_max bounds the whole interval.
        """Upper bound of ``|dX/dtheta| = |sum_i (2i+1) C_i j_i(theta) theta^i|`` (m/rad) over
        ``|theta| <= theta_max``.

        ``coefficients (..., N)`` broadcasts against ``theta_max``; the result has their broadcast
        shape without the last axis.  Each term is bounded at ``|theta_max|`` with ``|J_n(x)| <=
        min(1, |x/2|^n / n!)`` (the small-angle ``j_n`` is the monomial itself), so the bound holds
        on the whole interval.
        """
        terms = coefficients.shape[-1]
        top = np.abs(np.asarray(theta_max, dtype=np.float64))[..., None]
        power = top ** _ORDERS[1 : terms + 1]
        monomial = power * _HALF_POWER_OVER_FACTORIAL[1 : terms + 1]
        j_max = np.minimum(1.0, monomial) if self.exact else monomial
        weights = _ODD[1 : terms + 1] * np.abs(coefficients)
        return np.asarray(np.sum(power * j_max * weights, axis=-1))

    def speed_slope_bound(
        self, coefficients: FloatArray, theta_max: ArrayLike
    ) -> FloatArray | None:
        # dw/ds = theta dw/dtheta = sum (2i+1) C_i (theta^(i+1) J_i + theta^(i+2) J_(i-1)), from
        # d/dx [x^n J_n] = x^n J_(n-1); each term grows with |theta| once J_n is replaced by
        # min(1, |x/2|^n / n!).  The identity fails for the small-angle stand-in: no bound.
        """Upper bound of ``|dw/ds|`` (``w = (H/a)(theta) C``, ``s = log|theta|``) over ``|theta|
        <= theta_max``, broadcast as in :meth:`slope_bound`; None for the small-angle basis, for
        which the identity ``d/dx [x^n J_n] = x^n J_(n-1)`` behind it fails."""
        if not self.exact:
            return None
        terms = coefficients.shape[-1]
        top = np.abs(np.asarray(theta_max, dtype=np.float64))[..., None]
        j_max = np.minimum(
            1.0, top ** _ORDERS[: terms + 1] * _HALF_POWER_OVER_FACTORIAL[: terms + 1]
        )
        power = top ** _ORDERS[2 : terms + 2]  # theta^(i+1)
        per_term = power * (j_max[..., 1:] + top * j_max[..., :-1])
        return np.asarray(np.sum(per_term * _ODD[1 : terms + 1] * np.abs(coefficients), axis=-1))


#: The paper's exact basis: Bessel functions in ``G`` and ``H`` (eqs. 1 and 3).
BESSEL = BesselTypeBasis("bessel", exact=True)
#: Corollary 2's small-angle basis, ``J_i(theta) ~ (theta/2)^i / i!`` in ``G`` and ``H``.
SMALL_ANGLE = BesselTypeBasis("small-angle", exact=False)

# The polynomial basis (Corollary 2's speed with its exact position) lives in polynomial.py.
#: Every basis by the name a scenario gives it (``basis = NAME``).
BASES: dict[str, Basis] = {basis.name: basis for basis in (BESSEL, SMALL_ANGLE, POLYNOMIAL)}


def get_basis(name: str) -> Basis:
    """Look a basis up by name (``"bessel"``, ``"small-angle"``, ``"polynomial"``)."""
    try:
        return BASES[name]
    except KeyError:
        known = ", ".join(repr(n) for n in BASES)
        raise ParameterError("basis", f"must be one of {known}, got {name!r}") from None
