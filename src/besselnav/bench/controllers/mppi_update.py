"""nav2's MPPI update of the control sequence (``Optimizer::updateControlSequence`` and the
``utils`` it calls), the pure functions :mod:`.mppi` applies at each call: the softmax-weighted
average of the samples (:func:`weighted_update`), the Savitzky-Golay filter
(:func:`savitzky_golay`) and the limits applied step by step (:func:`constrained`,
:func:`clamp_by_accel`)."""

from __future__ import annotations

import numpy as np

from ...core.basis import FloatArray
from ...loop.limits import MotionLimits

#: nav2's Savitzky-Golay windows (``utils::savitskyGolayFilter``): quadratic and linear fits.
SAVITZKY_GOLAY = {
    2: np.array([-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0]) / 231.0,
    1: np.full(9, 1.0 / 9.0),
}
#: Below this many steps after the first, nav2 leaves the sequence unfiltered.
_SHORTEST_FILTERED = 20


def clamp_by_accel(last: float, value: float, down: float, up: float) -> float:
    """nav2's ``utils::clampVelocityByAccel``: ``value`` within what a change of ``up`` (> 0,
    away from zero) or ``down`` (< 0, towards it) reaches from ``last``."""
    if last >= 0.0:
        return min(max(value, last + down), last + up)
    return min(max(value, last - up), last - down)


def weighted_update(
    costs: FloatArray,
    sequence: FloatArray,
    noise: FloatArray,
    stds: tuple[float, float],
    temperature: float,
    gamma: float,
) -> FloatArray:
    """nav2's softmax update of the control sequence.

    Parameters
    ----------
    costs : ndarray, shape (B,)
        The critics' cost of each sample.
    sequence : ndarray, shape (2, T)
        ``u``: speeds and turn rates, m/s and rad/s.
    noise : ndarray, shape (2, B, T)
        Standard normal draws: sample ``k`` is ``u + std * noise[:, k]`` (``eps_k = std
        noise[:, k]``).
    stds : (float, float)
        The sampling standard deviations of the two axes.
    temperature, gamma : float

    Returns
    -------
    ndarray, shape (2, T)
        ``sum_k w_k (u + eps_k)``, ``w_k = exp(-(S_k - min S) / temperature) / sum``, with
        ``S_k = costs_k + sum_axes gamma / std^2 sum_t eps_kt u_t``.
    """
    total = np.array(costs, dtype=np.float64)
    for axis in range(2):
        # gamma / std^2 (std noise) . u, without forming the samples
        total += gamma / stds[axis] * (noise[axis] @ sequence[axis])
    weights = np.exp(-(total - total.min()) / temperature)
    weights /= weights.sum()
    return np.stack([sequence[axis] + stds[axis] * (weights @ noise[axis]) for axis in range(2)])


def savitzky_golay(
    sequence: FloatArray, history: FloatArray, order: int
) -> tuple[FloatArray, FloatArray]:
    """nav2's ``utils::savitskyGolayFilter``: each element but the last replaced by the 9-point
    window around it, the four commands sent before (``history``, shape ``(4, 2)``, oldest
    first) before the sequence's start and its last element repeated past its end; and the
    history with the filtered first element appended (the sequence unchanged, and the history
    too, if it has fewer than 21 steps)."""
    steps = sequence.shape[1]
    if steps - 1 < _SHORTEST_FILTERED:
        return sequence, history
    window = SAVITZKY_GOLAY[order]
    out = sequence.copy()
    for axis in range(2):
        extended = np.concatenate(
            [history[:, axis], sequence[axis], np.repeat(sequence[axis, -1], 4)]
        )
        out[axis, :-1] = np.convolve(extended, window[::-1], "valid")[: steps - 1]
    return out, np.vstack([history[1:], out[:, 0]])


def constrained(
    sequence: FloatArray,
    speed: tuple[float, float],
    limits: MotionLimits,
    vx_min: float,
    dt: float,
) -> FloatArray:
    """nav2's ``applyControlSequenceConstraints``: each speed within ``[vx_min, max_speed]`` and
    each turn rate within ``+-max_turn_rate``, then within what the accelerations reach from the
    element before (from ``speed`` for the first)."""
    out = sequence.copy()
    up, turn = limits.max_acceleration * dt, limits.max_turn_acceleration * dt
    v_last, w_last = speed
    for t in range(out.shape[1]):
        v = min(max(out[0, t], vx_min), limits.max_speed)
        v_last = out[0, t] = clamp_by_accel(v_last, v, -up, up)
        w = min(max(out[1, t], -limits.max_turn_rate), limits.max_turn_rate)
        w_last = out[1, t] = min(max(w, w_last - turn), w_last + turn)
    return out
