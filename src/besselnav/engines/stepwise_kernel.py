"""The compiled loop of :mod:`.stepwise` (numba): one sampled-engine step per sample, as
:meth:`besselnav.loop.LoopRun.step` takes it, for the samples in which nothing
needs Python (the rules, and what stops the loop: :mod:`.stepwise`).

The arrays it takes and gives back are laid out by the index constants below (numba takes
arrays far better than objects); :class:`.stepwise.CompiledSteps` fills and reads them.
"""

from __future__ import annotations

import math
from pathlib import Path

from numba import njit

from ..core.basis import FloatArray
from ..core.rules import SERIES_LIMIT
from .batch.basis import bessel_orders
from .batch.obstacles import clearance
from .compiled_cache import drop_stale

# numba stamps a cached function by its own file only; this loop inlines the batch kernel's
# clearance and calls its J_n, so the cache is dropped when any of these files changes.
_HERE = Path(__file__).resolve().parent
drop_stale(
    [_HERE / "stepwise_kernel.py", _HERE.parent / "core" / "rules.py",
     _HERE.parent / "core" / "statuses.py", _HERE / "batch" / "obstacles.py",
     _HERE / "batch" / "basis.py"],
    _HERE / "__pycache__",
    "stepwise-sources.sha256",
    "stepwise_kernel.",
)  # fmt: skip

#: ``state``: what the loop reads and writes back (``k`` as a float: exact to 2^53 samples).
(
    S_K, S_X, S_Y, S_THETA, S_V, S_TURN, S_LEFT, S_RIGHT, S_PATH, S_SAMPLE_MIN,
    S_ODOMETRY_X, S_ODOMETRY_Y, S_ARMED, S_PEAK, S_LIMITED, S_SLIP_SUM, S_SLIP_SQUARES,
    S_SLIP_COUNT, S_ESTIMATE, S_ESTIMATE_TURN,
) = range(20)  # fmt: skip
#: Length of the compiled loop's state vector (the ``S_*`` indices above).
STATE_SIZE = 20
#: ``params``: the run's constants (and the sample to stop at, ``P_END``).
(
    P_A, P_PERIOD, P_THETA_STOP, P_HEADING_BIAS, P_STRIDE, P_END,
    P_DRIVE, P_RADIUS, P_HALF_TRACK, P_TRACK, P_MAX_WHEEL_SPEED, P_MAX_WHEEL_STEP,
    P_SLIPPING, P_SLIP_BIAS, P_SLIP_NOISE, P_DRIFT_X, P_DRIFT_Y,
    P_REFITTING, P_REFIT_TOLERANCE, P_READING_RATIO, P_POSITION_NOISE, P_WALK,
    P_REGIONS, P_DISTANCE_IDEAL, P_DISTANCE_BIAS, P_DISTANCE_NOISE, P_MAX_RANGE, P_DROPOUT,
    P_HYSTERESIS, P_DEPTH_TOLERANCE, P_SPEED_LEAST, P_SPEED_LIMIT, P_POSITION_LEAST,
    P_POSITION_LIMIT, P_FILTERED, P_FILTER_EXACT,
) = range(36)  # fmt: skip
#: Length of the compiled loop's parameter vector (the ``P_*`` indices above).
PARAMS_SIZE = 36
#: Rows of ``draws``, each a stream's draws for the samples covered (the heading's already times
#: the sensor's noise, as the reference adds it), and the heading filter's gains ``K_k`` (which
#: depend on ``k`` alone: :func:`besselnav.core.heading_filter.kalman_gain`); a row the run does
#: not use is not read.
(
    D_HEADING, D_DISTANCE, D_DROPOUT, D_SLIP_LEFT, D_SLIP_RIGHT, D_POSITION_X, D_POSITION_Y,
    D_ODOMETRY_X, D_ODOMETRY_Y, D_GAIN,
) = range(10)  # fmt: skip
#: Rows of ``draws`` (the ``D_*`` indices above).
DRAW_ROWS = 10
#: Columns of ``rows``: t, x, y, theta, u1, u2, clearance, left, right, and the heading's reading
#: and estimate (with a heading filter); the segment is constant.
ROW_COLUMNS = 11
#: Columns of ``doubts``: an arc's x, y, theta, v, omega, and the clearance at both ends.
DOUBT_COLUMNS = 7

#: Why :func:`advance` stopped: every sample given taken; the next has ``|theta| <= theta_stop``;
#: the next needs the Python step; the arcs in doubt filled the room given (resolve, go on).
FREE, STOPPED, EVENT, DOUBTS_FULL = 0, 1, 2, 3
#: The largest magnitude the engine's state may reach (``besselnav.loop.LoopRun.lost``).
STATE_RANGE = 1e100
#: Top of the series' term-count tables (:mod:`.forward_speed`).
GRID_TOP = SERIES_LIMIT
#: The largest ``|theta_m|`` at which the loop evaluates the closed form; a sample whose reading
#: is beyond it is Python's (scipy's ``jv``).  Miller's recurrence (:func:`.batch.basis.
#: bessel_orders`) starts above ``|theta|`` and takes about ``|theta|`` steps per evaluation, and
#: drifts off scipy's ``J_n`` as ``|theta|`` grows (1e-14 relative at 500 rad, 2e-13 at 5,000):
#: re-fits near theta = 0 can ask for coefficients of 1e11 and more, slip then turns the heading
#: by 1e18 rad in a sample, and one evaluation there would take some 1e18 steps (the loop never
#: returned).  Headings of that size come only of a run about to leave double precision's range.
CLOSED_FORM_LIMIT = 1e3


@njit(cache=True, inline="always")
def _term_count(counts: FloatArray, least: float, theta_max: float) -> int:
    """The series' term count for ``|theta| <= theta_max`` (``forward_speed._lookup``)."""
    if theta_max <= 0.0:
        return int(least)
    index = max(0, math.floor(4.0 * math.log2(GRID_TOP / theta_max)))
    return int(counts[index]) if index < counts.shape[0] else int(least)


@njit(cache=True)
def _closed_form(theta: float, c: FloatArray, j: FloatArray) -> tuple[float, float, float]:
    """``X = G(theta) C`` and ``w = (H/a)(theta) C`` at one heading
    (:meth:`besselnav.core.basis.BesselTypeBasis.closed_form_at`), with the batch kernel's
    ``J_n`` at ``|theta|`` and ``J_n(-x) = (-1)^n J_n(x)``."""
    terms = c.shape[0]
    bessel_orders(abs(theta), terms + 1, j)
    mirrored = theta < 0.0
    cos, sin = math.cos(theta), math.sin(theta)
    x = y = w = 0.0
    power = theta
    for i in range(1, terms + 1):
        power *= theta  # theta^(i+1)
        j_here, j_next = j[i], j[i + 1]
        if mirrored:
            if i % 2 == 1:
                j_here = -j_here
            else:
                j_next = -j_next
        along, across = power * j_here, power * j_next
        w += (2 * i + 1) * along * c[i - 1]
        x += c[i - 1] * (cos * along + sin * across)
        y += c[i - 1] * (sin * along - cos * across)
    return x, y, w


@njit(cache=True, inline="always")
def _forward_speed(
    theta: float, params: FloatArray, c: FloatArray, series: FloatArray, counts: FloatArray,
    j: FloatArray,
) -> float:  # fmt: skip
    """``u1 = H(theta) C`` (eq. 3): :meth:`.forward_speed.ForwardSpeed.scalar`."""
    magnitude = abs(theta)
    if magnitude > params[P_SPEED_LIMIT]:
        return float(params[P_A] * _closed_form(theta, c, j)[2])
    z = theta * theta
    total = 0.0
    for p in range(_term_count(counts, params[P_SPEED_LEAST], magnitude) - 1, -1, -1):
        total = total * z + series[p]
    return float(params[P_A] * theta * z * total)


@njit(cache=True, inline="always")
def _position(
    theta: float, params: FloatArray, c: FloatArray, along_series: FloatArray,
    across_series: FloatArray, counts: FloatArray, j: FloatArray,
) -> tuple[float, float]:  # fmt: skip
    """``X(theta) = G(theta) C`` (eq. 1): :class:`.forward_speed.PositionSeries` at one heading."""
    magnitude = abs(theta)
    if magnitude > params[P_POSITION_LIMIT]:
        x, y, _ = _closed_form(theta, c, j)
        return x, y
    count = _term_count(counts, params[P_POSITION_LEAST], magnitude)
    z = theta * theta
    along, across = along_series[count - 1], across_series[count - 1]
    for p in range(count - 2, -1, -1):
        along = along * z + along_series[p]
        across = across * z + across_series[p]
    along *= theta * z
    across *= z * z
    cos, sin = math.cos(theta), math.sin(theta)
    return cos * along + sin * across, sin * along - cos * across


@njit(cache=True)
def advance(
    state: FloatArray,
    params: FloatArray,
    c: FloatArray,
    series: FloatArray,
    counts: FloatArray,
    along: FloatArray,
    across: FloatArray,
    position_counts: FloatArray,
    geometry: FloatArray,
    draws: FloatArray,
    rows: FloatArray,
    doubts: FloatArray,
    j: FloatArray,
) -> tuple[int, int, int]:
    """Samples from ``state[S_K]`` up to ``params[P_END]`` as the Python step takes them (see the
    module docstring), stopping before one that needs Python; ``state`` is updated in place.

    Returns why it stopped, the rows written to ``rows`` and the arcs in doubt to ``doubts``.
    """
    a, period, theta_stop = params[P_A], params[P_PERIOD], params[P_THETA_STOP]
    bias, stride, end = params[P_HEADING_BIAS], int(params[P_STRIDE]), int(params[P_END])
    drive, radius, half_track = params[P_DRIVE] != 0.0, params[P_RADIUS], params[P_HALF_TRACK]
    track, max_speed, max_step = (
        params[P_TRACK],
        params[P_MAX_WHEEL_SPEED],
        params[P_MAX_WHEEL_STEP],
    )
    slipping, slip_bias, slip_noise = (
        params[P_SLIPPING] != 0.0,
        params[P_SLIP_BIAS],
        params[P_SLIP_NOISE],
    )
    drift_x, drift_y = params[P_DRIFT_X], params[P_DRIFT_Y]
    refitting, refit_tolerance = params[P_REFITTING] != 0.0, params[P_REFIT_TOLERANCE]
    ratio, position_noise, walk = params[P_READING_RATIO], params[P_POSITION_NOISE], params[P_WALK]
    regions, ideal = params[P_REGIONS] != 0.0, params[P_DISTANCE_IDEAL] != 0.0
    distance_bias, distance_noise = params[P_DISTANCE_BIAS], params[P_DISTANCE_NOISE]
    max_range, dropout, hysteresis = params[P_MAX_RANGE], params[P_DROPOUT], params[P_HYSTERESIS]
    depth_tolerance = params[P_DEPTH_TOLERANCE]
    filtered, filter_exact = params[P_FILTERED] != 0.0, params[P_FILTER_EXACT] != 0.0

    first = int(state[S_K])
    x, y, theta = state[S_X], state[S_Y], state[S_THETA]
    v, turn, left, right = state[S_V], state[S_TURN], state[S_LEFT], state[S_RIGHT]
    path, sample_min = state[S_PATH], state[S_SAMPLE_MIN]
    odometry_x, odometry_y = state[S_ODOMETRY_X], state[S_ODOMETRY_Y]
    armed, peak, limited = state[S_ARMED] != 0.0, state[S_PEAK], state[S_LIMITED]
    slip_sum, slip_squares, slip_count = (
        state[S_SLIP_SUM],
        state[S_SLIP_SQUARES],
        state[S_SLIP_COUNT],
    )
    estimate, estimate_turn = state[S_ESTIMATE], state[S_ESTIMATE_TURN]
    d_here = clearance(x, y, geometry) if regions else math.inf
    row_count = doubt_count = 0
    reason = FREE
    k = first
    while k < end:
        if abs(theta) <= theta_stop:
            reason = STOPPED
            break
        i = k - first
        heading_reading = theta + bias + draws[D_HEADING, i]
        measured = heading_reading
        if filtered and not (k == 0 or filter_exact):
            # HeadingKalman.update: the controller commands, switches and predicts at the
            # estimate (K = 1 at k = 0 and without noise: the estimate is the reading).
            prior = estimate + period * estimate_turn
            measured = prior + draws[D_GAIN, i] * (heading_reading - prior)
        magnitude = abs(measured)
        if not magnitude <= CLOSED_FORM_LIMIT and (
            not magnitude <= params[P_SPEED_LIMIT]
            or (refitting and not magnitude <= params[P_POSITION_LIMIT])
        ):
            reason = EVENT  # beyond the closed form's range (or a NaN reading): Python's
            break
        # The position reading and the re-fit test (besselnav.controllers.fitted): a re-fit is
        # Python's.
        if refitting and abs(measured) > theta_stop:
            read = ratio >= 1.0 or k == 0 or math.floor(k * ratio) != math.floor((k - 1) * ratio)
            if read:
                mx, my = x + odometry_x, y + odometry_y
                if position_noise:
                    mx = mx + position_noise * draws[D_POSITION_X, i]
                    my = my + position_noise * draws[D_POSITION_Y, i]
                px, py = _position(measured, params, c, along, across, position_counts, j)
                if math.hypot(mx - px, my - py) > refit_tolerance:
                    reason = EVENT
                    break
        next_odometry_x, next_odometry_y = odometry_x, odometry_y
        if walk:
            next_odometry_x = walk * draws[D_ODOMETRY_X, i] + odometry_x
            next_odometry_y = walk * draws[D_ODOMETRY_Y, i] + odometry_y
        # The distance reading and the contact rule while it decides nothing (ContactRule.decide).
        next_armed, next_peak = armed, peak
        if regions:
            reading = d_here
            if not ideal:
                reading = d_here + distance_bias
                if distance_noise:
                    reading = reading + distance_noise * draws[D_DISTANCE, i]
                if reading > max_range:
                    reading = math.inf
                if dropout and draws[D_DROPOUT, i] < dropout:
                    reading = math.nan
            if not next_armed and reading > hysteresis:
                next_armed = True
            if not reading <= 0.0:
                if not next_armed and not math.isnan(reading):
                    next_peak = max(next_peak, reading)
            elif next_armed or not reading > next_peak - hysteresis:
                reason = EVENT  # a switch or a stop: Python's
                break
            else:
                next_peak = max(next_peak, reading)
        # The command (eq. 3), the wheels (DifferentialDrive.deliver), the slip.
        u1 = _forward_speed(measured, params, c, series, counts, j)
        omega = a * measured
        new_v, new_turn = u1, omega
        sent_turn = omega  # what the filter predicts with (HeadingKalman.hold)
        new_left = new_right = 0.0
        was_limited = False
        slip_left = slip_right = 0.0
        if drive:
            new_left = (u1 - omega * half_track) / radius
            new_right = (u1 + omega * half_track) / radius
            fastest = max(abs(new_left), abs(new_right))
            if fastest > max_speed:
                scale = max_speed / fastest
                new_left, new_right = new_left * scale, new_right * scale
                was_limited = True
            change_left, change_right = new_left - left, new_right - right
            largest = max(abs(change_left), abs(change_right))
            if not largest <= max_step:
                fraction = max_step / largest
                new_left = left + fraction * change_left
                new_right = right + fraction * change_right
                was_limited = True
            new_v = radius * 0.5 * (new_left + new_right)
            new_turn = radius * (new_right - new_left) / track
            sent_turn = new_turn  # after the wheel limits; the slip below is unknown to it
            if slipping:
                slip_left = slip_bias + slip_noise * draws[D_SLIP_LEFT, i]
                slip_right = slip_bias + slip_noise * draws[D_SLIP_RIGHT, i]
                ground_left = new_left * (1.0 + slip_left)
                ground_right = new_right * (1.0 + slip_right)
                new_v = radius * 0.5 * (ground_left + ground_right)
                new_turn = radius * (ground_right - ground_left) / track
        # One arc (drive.unicycle_arc), the drift, the clearance at its end.
        half = 0.5 * new_turn * period
        chord = new_v * period * (math.sin(half) / half if half else 1.0)
        middle = theta + half
        x1, y1 = x + chord * math.cos(middle), y + chord * math.sin(middle)
        x1, y1 = x1 + drift_x, y1 + drift_y
        theta1 = theta + new_turn * period
        path1 = path + abs(new_v) * period
        if not (
            abs(x1) <= STATE_RANGE
            and abs(y1) <= STATE_RANGE
            and abs(theta1) <= STATE_RANGE
            and abs(path1) <= STATE_RANGE
        ):
            reason = EVENT  # out of double precision's range: Python ends the run
            break
        # The sample is taken: its row, the lowest clearance, the state.
        if k % stride == 0:
            rows[row_count, 0] = k * period
            rows[row_count, 1], rows[row_count, 2], rows[row_count, 3] = x, y, theta
            rows[row_count, 4], rows[row_count, 5], rows[row_count, 6] = new_v, new_turn, d_here
            rows[row_count, 7], rows[row_count, 8] = new_left, new_right
            rows[row_count, 9], rows[row_count, 10] = heading_reading, measured
            row_count += 1
        d_next = math.inf
        if regions:
            d_next = clearance(x1, y1, geometry)
            sample_min = min(sample_min, d_here, d_next)
            if 0.5 * (d_here + d_next - abs(new_v) * period) < sample_min - depth_tolerance:
                doubts[doubt_count, 0], doubts[doubt_count, 1] = x, y
                doubts[doubt_count, 2], doubts[doubt_count, 3] = theta, new_v
                doubts[doubt_count, 4], doubts[doubt_count, 5] = new_turn, d_here
                doubts[doubt_count, 6] = d_next
                doubt_count += 1
        if slipping:
            slip_sum += slip_left + slip_right
            slip_squares += slip_left * slip_left + slip_right * slip_right
            slip_count += 2.0
        if was_limited:
            limited += 1.0
        if filtered:
            estimate, estimate_turn = measured, sent_turn
        x, y, theta, path, d_here = x1, y1, theta1, path1, d_next
        v, turn, left, right = new_v, new_turn, new_left, new_right
        odometry_x, odometry_y, armed, peak = (
            next_odometry_x,
            next_odometry_y,
            next_armed,
            next_peak,
        )
        k += 1
        if doubt_count == doubts.shape[0]:
            reason = DOUBTS_FULL
            break

    state[S_K], state[S_X], state[S_Y], state[S_THETA] = k, x, y, theta
    state[S_V], state[S_TURN], state[S_LEFT], state[S_RIGHT] = v, turn, left, right
    state[S_PATH], state[S_SAMPLE_MIN] = path, sample_min
    state[S_ODOMETRY_X], state[S_ODOMETRY_Y] = odometry_x, odometry_y
    state[S_ARMED], state[S_PEAK], state[S_LIMITED] = 1.0 if armed else 0.0, peak, limited
    state[S_SLIP_SUM], state[S_SLIP_SQUARES], state[S_SLIP_COUNT] = (
        slip_sum,
        slip_squares,
        slip_count,
    )
    state[S_ESTIMATE], state[S_ESTIMATE_TURN] = estimate, estimate_turn
    return reason, row_count, doubt_count
