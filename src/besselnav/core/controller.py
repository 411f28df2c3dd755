"""Bessel's controller (eqs. 1, 3 and 5) with its gains, in the goal's frame.

The controller knows nothing of the world: it works in a frame whose origin is the goal and whose
x axis is the goal heading (see :mod:`besselnav.core.frames`).  Its whole state is the heading
``theta`` and the coefficient vector ``C``; positions are never measured, they follow from
``X(theta) = G(theta) C``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from .basis import Basis, BesselTypeBasis, FloatArray, get_basis
from .switching import SingularSystemError, Solution, fit_start, fit_through, switch_law

#: Most coefficients: the Bessel bases tabulate orders and factorials up to 63 and G, H use orders
#: up to terms + 2 (beyond, the fit fails with a shape error instead of a message).
MAX_TERMS = 61


@dataclass(frozen=True, slots=True, init=False)
class BesselController:
    """Gains and basis of Bessel's controller.

    Parameters
    ----------
    a : float
        Heading gain, 1/s, ``a < 0``: ``u2 = a theta`` so ``theta(t) = theta0 exp(a t)``.
    beta : float
        Forward-speed factor applied at each boundary hit, ``beta < 0`` (Theorem 1).
    terms : int
        Number of coefficients ``N``: at least 2 to fit a start position, 3 to switch.
    basis : str or Basis
        ``"bessel"`` (eq. 1) or ``"small-angle"`` (Corollary 2), or a :class:`Basis` object.
    """

    a: float
    beta: float
    terms: int
    basis: Basis

    def __init__(
        self, a: float = -0.0001, beta: float = -5.0, terms: int = 3, basis: Basis | str = "bessel"
    ) -> None:
        object.__setattr__(self, "a", check.negative("a", a))
        object.__setattr__(self, "beta", check.negative("beta", beta))
        object.__setattr__(self, "terms", check.integer_at_least("terms", terms, 2))
        if terms > MAX_TERMS:
            raise check.ParameterError("terms", f"must be an integer <= {MAX_TERMS}, got {terms}")
        if isinstance(basis, str):
            basis = get_basis(basis)
        elif not isinstance(basis, Basis):
            raise check.ParameterError("basis", f"must be a basis name or a Basis, got {basis!r}")
        object.__setattr__(self, "basis", basis)

    def fit(self, x: float, y: float, theta: float) -> FloatArray:
        """``C(0)`` placing the closed-form path at the start pose (minimum norm when N > 2)."""
        return self.fit_solution(x, y, theta).coefficients

    def fit_solution(self, x: float, y: float, theta: float) -> Solution:
        """``C(0)`` placing the closed-form path at the start pose, ``G(theta) C = X0`` (eq. 1;
        minimum norm when N > 2), with the condition number of the system solved.

        Parameters
        ----------
        x, y : float
            The start position in the goal's frame, m.
        theta : float
            The start heading relative to the goal's, rad, non-zero.

        Returns
        -------
        Solution
            ``C(0)``, shape ``(terms,)``, and the condition number.

        Raises
        ------
        ParameterError
            For ``theta == 0`` (eq. (3) cannot turn: ``u2 = a theta = 0``, ``G(0) = 0``).
        SingularSystemError
            Where ``G(theta)`` has lost rank.
        """
        if theta == 0.0:
            raise check.ParameterError(
                "theta",
                "the heading relative to the goal must be non-zero: with theta = 0 the "
                "controller cannot turn (u2 = a theta = 0, G(0) = 0); turn in place first",
            )
        return fit_start(self.basis, self.terms, theta, np.array([x, y], dtype=np.float64))

    def refit(
        self, x: float, y: float, theta: float, coefficients: FloatArray, keep_speed: bool
    ) -> FloatArray:
        """``C`` re-fitted to a measured pose (the feedback re-fit, docs/hardware.md): the start's
        fit (position only), or with ``keep_speed`` the path through the pose with the forward
        speed ``coefficients`` command there (``G C' = X``, ``H C' = H C``; ``N >= 3``), which
        keeps what a switch (eq. 6) chose: its reversed speed.  Where ``[G; H]`` has lost rank
        at ``theta`` (for N = 3 at about 6.69 and 9.97 rad) the speed cannot be kept and the
        re-fit is the start's fit."""
        if not keep_speed or self.terms < 3:
            return self.fit(x, y, theta)
        speed = float(self.basis.velocity_row(theta, self.terms) @ coefficients)
        try:
            return fit_through(
                self.basis, self.terms, theta, np.array([x, y], dtype=np.float64), speed
            ).coefficients
        except SingularSystemError:
            return self.fit(x, y, theta)

    def position(self, theta: ArrayLike, coefficients: FloatArray) -> FloatArray:
        """``X(theta) = G(theta) C`` (eq. 1), shape ``theta.shape + (2,)``, metres."""
        return np.asarray(
            self.basis.position_matrix(theta, self.terms) @ coefficients, dtype=np.float64
        )

    def forward_speed(self, theta: ArrayLike, coefficients: FloatArray) -> FloatArray:
        """``u1 = H(theta) C`` (eq. 3), m/s, shape of ``theta``."""
        row = self.basis.velocity_row(theta, self.terms)
        return np.asarray(self.a * (row @ coefficients), dtype=np.float64)

    def command(self, theta: float, coefficients: FloatArray) -> tuple[float, float]:
        """``(u1, u2) = (H(theta) C, a theta)`` (eq. 3): forward speed m/s, turn rate rad/s."""
        theta = float(theta)
        if not isinstance(self.basis, BesselTypeBasis):
            row = self.basis.velocity_row(theta, self.terms)
            return self.a * float(row @ coefficients), self.a * theta
        # A robot calls this once per control step: in plain floats.
        speed = self.basis.closed_form_at(theta, np.asarray(coefficients), position=False)[2]
        return self.a * speed, self.a * theta

    def switch(self, theta: float, coefficients: FloatArray) -> FloatArray:
        """``C(k+1)`` after a boundary hit at heading ``theta`` (eq. 6, Corollary 1)."""
        return self.switch_solution(theta, coefficients).coefficients

    def switch_solution(self, theta: float, coefficients: FloatArray) -> Solution:
        """``C(k+1)`` after a boundary hit at heading ``theta`` (eq. 6, Corollary 1): the same
        position, ``G(theta) C(k+1) = G(theta) C(k)``, and the forward speed scaled by ``beta``,
        ``H(theta) C(k+1) = beta H(theta) C(k)``; with the condition number of the system solved.

        Parameters
        ----------
        theta : float
            The heading relative to the goal's at the hit, rad.
        coefficients : ndarray, shape (terms,)
            ``C(k)``.

        Returns
        -------
        Solution
            ``C(k+1)``, shape ``(terms,)``, and the condition number.

        Raises
        ------
        ParameterError
            For ``terms < 3`` (eq. (6) has three equations).
        SingularSwitchError
            Where ``[G; H]`` has lost rank at ``theta``.
        """
        if self.terms < 3:
            raise check.ParameterError("terms", "the switching law (eq. 6) needs terms >= 3")
        return switch_law(self.basis, self.terms, self.beta, theta, coefficients)
