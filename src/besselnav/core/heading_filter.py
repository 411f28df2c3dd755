"""The heading observer: a Kalman filter of the measured heading on the controller's own model.

The paper's future work names observers that "reconstruct and filter noisy posture angle
measurements".  The heading is the one state Bessel's controller measures (eq. 3: ``u1 = H(theta)
C``, ``u2 = a theta``), and its dynamics are known exactly: the robot turns at the rate it is
commanded, held over the period (zero-order hold), so between samples ``k`` and ``k + 1``

    theta_(k+1) = theta_k + T u2_k,        u2_k = a theta_hat_k (the turn actually sent),

and the sensor reads ``z_k = theta_k + bias + noise N(0, 1)`` (:class:`.sensors.HeadingSensor`).
With ``[sensors.heading] filter = "kalman"`` the controller commands and switches (eq. 6) at the
filter's estimate ``theta_hat`` instead of the reading:

* predict: ``theta^-_k = theta_hat_(k-1) + T u2_(k-1)``, ``P^-_k = P_(k-1) + Q``;
* update: ``theta_hat_k = theta^-_k + K_k (z_k - theta^-_k)``, ``K_k = P^-_k / (P^-_k + R)``,
  ``P_k = R K_k``;
* start: ``theta_hat_0 = z_0``, ``P_0 = R`` (no heading known before the first reading).

Noise settings.  ``R = noise^2`` (the sensor's variance); ``Q = process_noise^2 T``, a random walk
of the heading that the model does not know (wheel slip, bumps), ``process_noise`` in rad per
square root of second, default 0: the zero-order hold's heading is integrated exactly, so without
disturbances the model has no error and ``Q = 0`` is the true value (``docs/hardware.md``).

The error ``e_k = theta_k - theta_hat_k`` obeys ``e_k = (1 - K_k) e^-_k - K_k (bias + n_k)`` with
``e^-_k = e_(k-1)`` (the command cancels: the filter predicts the turn it sent), whatever the
heading; and ``K_k`` depends on ``k`` only (:func:`kalman_gain`, in closed form).  So a stretch of
samples is computed as arrays (:meth:`HeadingKalman.stretch`), as the engine computes the
unfiltered headings.  A bias is not noise: it passes through (``e -> -bias``) and cannot be
filtered.
"""

from __future__ import annotations

import difflib
import math

import numpy as np

from .. import _validation as check
from .basis import FloatArray

#: The values of ``[sensors.heading] filter``.
HEADING_FILTERS = ("none", "kalman")
#: In the transient, the product of ``1 - K`` over a block stays above ``exp(-UNDERFLOW_GUARD)``.
UNDERFLOW_GUARD = 345.0


def heading_filter_name(value: object) -> str:
    """``value`` if it names a heading filter, else a :class:`ParameterError` (did you mean)."""
    if isinstance(value, str) and value in HEADING_FILTERS:
        return value
    close = difflib.get_close_matches(str(value), HEADING_FILTERS, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    known = ", ".join(repr(name) for name in HEADING_FILTERS)
    raise check.ParameterError(
        "heading_sensor.filter", f"must be one of {known}, got {value!r}{hint}"
    )


def kalman_gain(k: FloatArray, measurement_variance: float, step_variance: float) -> FloatArray:
    """The gains ``K_k`` at samples ``k`` (array of sample numbers, ``>= 0``), in closed form.

    With ``p = P / R`` and ``s = Q / R`` the update is the Moebius map
    ``p <- (p + s) / (p + s + 1)``
    from ``p_0 = 1``; its fixed points ``p_1 = 2 s / (s + sqrt(s^2 + 4 s))`` (the steady-state gain)
    and ``p_2 = -(s + p_1)`` give ``(p_k - p_1) / (p_k - p_2) = r_k = (1 - p_1)^(2 (k + 1))``, so
    ``K_k = p_k = (p_1 + (s + p_1) r_k) / (1 - r_k)``; ``Q = 0``: ``K_k = 1 / (k + 1)``.  Without
    noise (``R = 0``) every gain is 1: the estimate is the reading.
    """
    k = np.asarray(k, dtype=np.float64)
    if measurement_variance == 0.0:
        return np.ones_like(k)
    s = step_variance / measurement_variance
    if s == 0.0:
        return 1.0 / (k + 1.0)
    if not math.isfinite(s):
        return np.ones_like(k)
    p1 = 2.0 * s / (s + math.sqrt(s * s + 4.0 * s))
    exponent = 2.0 * (k + 1.0) * math.log1p(-p1)  # log r_k, without cancellation for small s
    with np.errstate(invalid="ignore"):  # p1 == 1 (s beyond 1e32): exponent -inf, r = 0
        r = np.exp(exponent)
        gain = (p1 + (s + p1) * r) / -np.expm1(exponent)
    return np.asarray(np.where(k == 0.0, 1.0, gain), dtype=np.float64)


class HeadingKalman:
    """The filter's state in one run: the last estimate and the turn sent since (goal frame).

    Parameters
    ----------
    noise : float
        The heading sensor's standard deviation, rad (``R = noise^2``).
    process_noise : float
        The heading's unmodelled random walk, rad per square root of second (``Q = process_noise^2
        T``).
    period : float
        The control period ``T``, s.
    """

    def __init__(self, noise: float, process_noise: float, period: float) -> None:
        self.measurement_variance = noise * noise
        self.step_variance = process_noise * process_noise * period
        self.period = period
        self.estimate = math.nan  # theta_hat of the last sample read
        self.turn = 0.0  # the turn rate sent over the period after it, rad/s

    def gains(self, start: int, count: int) -> FloatArray:
        """``K_k`` for ``k = start .. start + count - 1``."""
        k = np.arange(start, start + count, dtype=np.float64)
        return kalman_gain(k, self.measurement_variance, self.step_variance)

    def variance(self, k: FloatArray) -> FloatArray:
        """The variance the filter predicts for its error after the update at samples ``k``."""
        return self.measurement_variance * kalman_gain(
            k, self.measurement_variance, self.step_variance
        )

    def prior(self) -> float:
        """``theta^-`` of the next sample: the last estimate moved on by the turn sent."""
        return self.estimate + self.period * self.turn

    def update(self, k: int, reading: float) -> float:
        """Sample ``k``'s estimate from its reading; the turn sent next is given by :meth:`hold`."""
        if k == 0 or self.measurement_variance == 0.0:  # K = 1: the estimate is the reading
            self.estimate = reading
        else:
            prior = self.prior()
            gain = float(self.gains(k, 1)[0])
            self.estimate = prior + gain * (reading - prior)
        return self.estimate

    def hold(self, turn: float) -> None:
        """The turn rate sent over the period after the last estimate, rad/s (after the wheel
        limits, which the robot's computer applies itself; not any slip, which it cannot know)."""
        self.turn = turn

    def errors(self, start: int, prior_error: float, offset: FloatArray) -> FloatArray:
        """``e_k = theta_k - theta_hat_k`` for ``k = start ..`` (``len(offset)`` samples).

        ``prior_error`` is ``theta_start - theta^-_start`` (ignored at ``start = 0``), ``offset``
        the readings' errors ``bias + noise_k``.  ``e_k = a_k e_(k-1) - K_k offset_k`` with ``a_k =
        1 - K_k``: in the transient by ``e_k = A_k (e - sum_m K_m offset_m / A_m)``, ``A_k`` the
        product of the ``a`` (in blocks, so that it does not underflow); once the gain has reached
        its steady state (to the last bit) by a linear filter.
        """
        count = len(offset)
        gains = self.gains(start, count)
        if count == 0 or self.measurement_variance == 0.0:
            return np.asarray(-offset, dtype=np.float64)
        e = np.empty(count)
        done, previous = 0, prior_error
        if start == 0:  # K_0 = 1: the first reading is the estimate
            e[0] = previous = -offset[0]
            done = 1
        steady = gains[-1] == gains[count - 2] if count > 1 else False
        # The transient: the gains still fall (they decrease monotonically to the steady one).
        end = int(np.argmax(gains == gains[-1])) if steady else count
        while done < end:
            retained = 1.0 - gains[done]
            length = end - done
            if retained < 1.0:
                length = min(length, max(1, int(UNDERFLOW_GUARD / -math.log(retained))))
            stop = done + length
            kept = np.cumprod(1.0 - gains[done:stop])
            e[done:stop] = kept * (
                previous - np.cumsum(gains[done:stop] * offset[done:stop] / kept)
            )
            done, previous = stop, float(e[stop - 1])
        if done < count:
            from scipy.signal import lfilter  # here: scipy.signal costs ~0.5 s to import

            gain = float(gains[-1])
            e[done:] = lfilter(
                [-gain], [1.0, gain - 1.0], offset[done:], zi=[(1.0 - gain) * previous]
            )[0]
        return e

    def stretch(
        self, start: int, theta: float, offset: FloatArray, turn_step: float
    ) -> tuple[FloatArray, FloatArray]:
        """The true headings and the estimates over a stretch in which the turn sent is
        ``a theta_hat`` (no wheel limit, no slip): ``theta_(k+1) = (1 + aT) theta_k - aT e_k``.

        ``theta`` is the heading at sample ``start``, ``offset`` the readings' errors, ``turn_step``
        ``aT``.  Returns ``theta`` at ``start .. start + n`` (``n + 1`` values) and ``theta_hat``
        at ``start .. start + n - 1``.  Does not change the state (see :meth:`advance`).
        """
        prior_error = theta - self.prior() if start else 0.0
        e = self.errors(start, prior_error, offset)
        headings = np.empty(len(offset) + 1)
        headings[0] = theta
        from scipy.signal import lfilter

        q = 1.0 + turn_step
        headings[1:] = lfilter([1.0], [1.0, -q], -turn_step * e, zi=[q * theta])[0]
        return headings, headings[:-1] - e

    def advance(self, estimate: float, turn: float) -> None:
        """Take the state at the end of a stretch: the last estimate and the turn sent after it."""
        self.estimate, self.turn = estimate, turn
