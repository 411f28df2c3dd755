"""The sampled engine's compiled per-sample loop: the samples its chunks cannot compute as arrays.

With wheel slip (:mod:`besselnav.core.disturbances`) the heading's recurrence
``theta_(k+1) = theta_k + omega_k T`` takes ``omega_k`` from the slipped wheel speeds, which
depend on the commanded forward speed ``u1 = H(theta_m) C`` (eq. 3) at that sample: there is no
closed form, and :meth:`besselnav.loop.LoopRun.step` (the reference, in Python)
takes every sample.  :func:`.stepwise_kernel.advance` is that step compiled (numba), for the
samples in which nothing needs Python; it stops *before* a sample that does, leaves the state as
it was at that sample, and the engine takes it by ``step`` and resumes:

* the end (``|theta| <= theta_stop``) or the last sample it was given (the engine cuts that before
  the next kick, :meth:`besselnav.loop.Disturbed.first_kick`, and at the time limit);
* a re-fit (the position reading off the prediction ``G(theta_m) C`` by more than the tolerance,
  :mod:`besselnav.core.feedback`), a contact decision that switches or stops
  (:class:`.contact.ContactRule`: the compiled loop follows its rule only while it decides
  nothing, and never while a switch's reversal is under way);
* a state about to leave double precision's range (the engine ends ``precision_lost`` there),
  and a heading reading beyond :data:`.stepwise_kernel.CLOSED_FORM_LIMIT` where the closed form is
  needed (re-fits near theta = 0 can ask for coefficients of 1e11 and more; slip then spins the
  heading off by thousands of radians and more in a sample, and such a run is about to leave that
  range: scipy's ``J_n`` in the Python step takes those samples).

Within a sample the order is the reference's (:meth:`besselnav.loop.LoopRun.step`): sensors, the
re-fit test, the contact rule, the command, the wheel limits
(:meth:`besselnav.core.drive.DifferentialDrive.deliver`, saturation and acceleration, taken here,
not handed back), the slip, one exact arc plus the drift; the row of every ``stride``-th sample, the
lowest clearance at the samples and the arcs in doubt about it (:class:`.arcs.LowestClearance`,
which the engine resolves as before).  The random draws are the reference's: each stream's draws of
the samples covered are drawn by :class:`besselnav.core.sensors.SampleNoise` (they depend only on
seed, stream and sample) and handed in as one array.  The forward speed and the prediction are the
power series of :mod:`.forward_speed` (the table lookups of
:meth:`.forward_speed.ForwardSpeed.scalar`), and beyond :data:`.rules.SERIES_LIMIT` the closed form
with the batch kernel's ``J_n`` (:func:`.batch.basis.bessel_orders`); the clearance is the batch
kernel's (:func:`.batch.obstacles.clearance`, circles, walls and polygons).
``tests/test_stepwise.py`` holds the whole run to the Python steps.

With a heading filter (:class:`besselnav.core.heading_filter.HeadingKalman`) the loop runs its
predict and update where the reading is taken, as the step does: the estimate and the turn sent
after it are in ``state``, the gains ``K_k`` (a function of ``k`` alone) are handed in with the
draws, and the estimate takes the reading's place in the re-fit's prediction, the command and the
contact rule; the filter predicts with the turn sent to the wheels (after their limits, before
the slip), and each row carries the reading and the estimate.

What the loop does not know sends the run back to the Python steps altogether
(:func:`unsupported`): a region shape or a basis the kernel has no twin of, the re-fit with a basis
other than Bessel's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.basis import FloatArray
from ..core.rules import SERIES_LIMIT
from .forward_speed import ForwardSpeed, PositionSeries
from .stepped_run import SteppedRun
from .stepwise_kernel import (
    D_DISTANCE,
    D_DROPOUT,
    D_GAIN,
    D_HEADING,
    D_ODOMETRY_X,
    D_ODOMETRY_Y,
    D_POSITION_X,
    D_POSITION_Y,
    D_SLIP_LEFT,
    D_SLIP_RIGHT,
    DOUBT_COLUMNS,
    DRAW_ROWS,
    EVENT,
    P_A,
    P_DEPTH_TOLERANCE,
    P_DISTANCE_BIAS,
    P_DISTANCE_IDEAL,
    P_DISTANCE_NOISE,
    P_DRIFT_X,
    P_DRIFT_Y,
    P_DRIVE,
    P_DROPOUT,
    P_END,
    P_FILTER_EXACT,
    P_FILTERED,
    P_HALF_TRACK,
    P_HEADING_BIAS,
    P_HYSTERESIS,
    P_MAX_RANGE,
    P_MAX_WHEEL_SPEED,
    P_MAX_WHEEL_STEP,
    P_PERIOD,
    P_POSITION_LEAST,
    P_POSITION_LIMIT,
    P_POSITION_NOISE,
    P_RADIUS,
    P_READING_RATIO,
    P_REFIT_TOLERANCE,
    P_REFITTING,
    P_REGIONS,
    P_SLIP_BIAS,
    P_SLIP_NOISE,
    P_SLIPPING,
    P_SPEED_LEAST,
    P_SPEED_LIMIT,
    P_STRIDE,
    P_THETA_STOP,
    P_TRACK,
    P_WALK,
    PARAMS_SIZE,
    ROW_COLUMNS,
    S_ARMED,
    S_ESTIMATE,
    S_ESTIMATE_TURN,
    S_K,
    S_LEFT,
    S_LIMITED,
    S_ODOMETRY_X,
    S_ODOMETRY_Y,
    S_PATH,
    S_PEAK,
    S_RIGHT,
    S_SAMPLE_MIN,
    S_SLIP_COUNT,
    S_SLIP_SQUARES,
    S_SLIP_SUM,
    S_THETA,
    S_TURN,
    S_V,
    S_X,
    S_Y,
    STATE_SIZE,
    advance,
)  # fmt: skip

__all__ = ["EVENT", "CompiledSteps", "kernel_cached", "unsupported"]

#: After a re-fit the loop evaluates the closed form (as ``step`` does) until the new
#: coefficients have lasted this many samples; then it builds their series (some milliseconds,
#: which re-fits at every few samples would pay again and again).
SERIES_AFTER = 2048


def unsupported(run: SteppedRun) -> str | None:
    """Why the compiled loop cannot take ``run`` (None: it can)."""
    from .batch import KERNEL_SHAPES

    shapes = {region.SHAPE for region in run.problem.regions} - set(KERNEL_SHAPES)
    if shapes:
        return f"regions of shape {', '.join(sorted(shapes))}"
    if not len(run.speed.series):
        return f"basis {run.controller.basis.name!r}"
    if run.loop is not None and run.loop.refitting and not PositionSeries.available(run.controller):
        return f"the re-fit with basis {run.controller.basis.name!r}"
    return None


def kernel_cached() -> bool | None:
    """Whether numba's cache holds the compiled loop for this Python (None: cannot tell); read
    as :func:`besselnav.studies.sweep.kernel_cached` reads the batch kernel's."""
    cache = getattr(advance, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    if not isinstance(index, str):
        return None
    return Path(index).exists()


class CompiledSteps:
    """The compiled loop's constants for one run, and :meth:`advance`, which calls it."""

    def __init__(self, run: SteppedRun) -> None:
        from .batch import pack_regions

        loop, drive = run.loop, run.drive
        distance, heading = run.distance_sensor, run.heading_sensor
        params = np.zeros(PARAMS_SIZE)
        params[P_A], params[P_PERIOD], params[P_THETA_STOP] = run.a, run.period, run.theta_stop
        params[P_HEADING_BIAS], params[P_STRIDE] = heading.bias, run.stride
        if drive is not None:
            params[P_DRIVE], params[P_RADIUS] = 1.0, drive.wheel_radius
            params[P_HALF_TRACK], params[P_TRACK] = 0.5 * drive.track_width, drive.track_width
            params[P_MAX_WHEEL_SPEED] = drive.max_wheel_speed
            params[P_MAX_WHEEL_STEP] = drive.max_wheel_acceleration * run.period
        if loop is not None:
            params[P_SLIPPING] = loop.slipping
            params[P_SLIP_BIAS], params[P_SLIP_NOISE] = loop.slip.bias, loop.slip.noise
            params[P_DRIFT_X], params[P_DRIFT_Y] = loop.drift_step
            params[P_REFITTING], params[P_REFIT_TOLERANCE] = loop.refitting, loop.tolerance
            params[P_READING_RATIO] = loop.reading_ratio
            params[P_POSITION_NOISE] = 0.0 if loop.sensor is None else loop.sensor.noise
            params[P_WALK] = loop.walk
        params[P_REGIONS], params[P_DISTANCE_IDEAL] = run.has_regions, distance.ideal
        params[P_DISTANCE_BIAS], params[P_DISTANCE_NOISE] = distance.bias, distance.noise
        params[P_MAX_RANGE], params[P_DROPOUT] = distance.max_range, distance.dropout
        params[P_HYSTERESIS], params[P_DEPTH_TOLERANCE] = distance.hysteresis, run.tolerance
        kalman = run.heading_filter
        if kalman is not None:
            params[P_FILTERED] = 1.0
            params[P_FILTER_EXACT] = kalman.measurement_variance == 0.0
        self.params = params
        self.geometry = pack_regions(tuple(run.problem.regions))
        self.bessel = np.zeros(run.controller.terms + 2)  # J_0 .. J_(N+1)
        self.nothing = np.zeros(1)
        self._coefficients, self._since = run.coefficients, run.k

    def _series(self, run: SteppedRun) -> bool:
        """Whether the series of the run's coefficients are to be used (else the closed form);
        builds them once the coefficients have lasted :data:`SERIES_AFTER` samples."""
        if run.coefficients is not self._coefficients:
            self._coefficients, self._since = run.coefficients, run.k
        if run.speed_stale and run.k - self._since >= SERIES_AFTER:
            run.speed, run.speed_stale = ForwardSpeed(run.controller, run.coefficients), False
        return not run.speed_stale

    def advance(self, run: SteppedRun, end: int) -> int:
        """Take the samples ``run.k .. end - 1`` in which nothing needs Python; returns why it
        stopped (:data:`FREE`, :data:`STOPPED`, :data:`EVENT`, :data:`DOUBTS_FULL`) with
        ``run`` at the first sample not taken."""
        k, count = run.k, end - run.k
        loop = run.loop
        params = self.params
        params[P_END] = end
        series = self._series(run)
        # A re-fit leaves the series stale (only the Bessel basis re-fits here: unsupported).
        speed = run.speed
        params[P_SPEED_LEAST] = speed.least
        params[P_SPEED_LIMIT] = speed.series_limit if series else -1.0
        along = across = position_counts = self.nothing
        params[P_POSITION_LIMIT] = -1.0
        if loop is not None and loop.refitting and series:
            position = loop.prediction(run.coefficients)
            assert isinstance(position, PositionSeries)  # the Bessel basis: unsupported() else
            along, across, position_counts = position.along, position.across, position.counts
            params[P_POSITION_LEAST], params[P_POSITION_LIMIT] = position.least, SERIES_LIMIT
        draws = self._draws(run, k, count)
        rows = np.empty((count // run.stride + 1, ROW_COLUMNS))
        doubts = np.empty((max(1, run.lowest.doubt_room), DOUBT_COLUMNS))
        state = self._state(run)
        reason, row_count, doubt_count = advance(
            state,
            params,
            np.asarray(run.coefficients, dtype=np.float64),
            np.asarray(speed.series, dtype=np.float64),
            speed.counts,
            along,
            across,
            position_counts,
            self.geometry,
            draws,
            rows,
            doubts,
            self.bessel,
        )
        self._write_back(run, state, rows[:row_count], doubts[:doubt_count])
        return int(reason)

    @staticmethod
    def _draws(run: SteppedRun, k: int, count: int) -> FloatArray:
        """Each stream's draws for samples ``k .. k + count - 1`` (:mod:`besselnav.core.sensors`:
        they depend only on the seed, the stream and the sample)."""
        draws = np.empty((DRAW_ROWS, count))
        heading, distance, loop = run.heading_sensor, run.distance_sensor, run.loop
        draws[D_HEADING] = (
            heading.noise * run.heading_noise.draws(k, count) if heading.noise else 0.0
        )
        kalman = run.heading_filter
        if kalman is not None and kalman.measurement_variance:
            draws[D_GAIN] = kalman.gains(k, count)
        if run.has_regions and distance.noise:
            draws[D_DISTANCE] = run.distance_noise.draws(k, count)
        if run.has_regions and distance.dropout:
            draws[D_DROPOUT] = run.dropout_draws.draws(k, count)
        if loop is not None:
            if loop.slipping and loop.slip.noise:
                draws[D_SLIP_LEFT] = loop.slip_left.draws(k, count)
                draws[D_SLIP_RIGHT] = loop.slip_right.draws(k, count)
            elif loop.slipping:
                draws[D_SLIP_LEFT] = draws[D_SLIP_RIGHT] = 0.0
            if loop.refitting and loop.sensor is not None and loop.sensor.noise:
                draws[D_POSITION_X] = loop.noise_x.draws(k, count)
                draws[D_POSITION_Y] = loop.noise_y.draws(k, count)
            if loop.walk:
                draws[D_ODOMETRY_X] = loop.odometry_x.draws(k, count)
                draws[D_ODOMETRY_Y] = loop.odometry_y.draws(k, count)
        return draws

    @staticmethod
    def _state(run: SteppedRun) -> FloatArray:
        state = np.zeros(STATE_SIZE)
        state[S_K], state[S_X], state[S_Y], state[S_THETA] = run.k, run.x, run.y, run.theta
        state[S_V], state[S_TURN] = run.held
        state[S_LEFT], state[S_RIGHT] = run.wheels
        state[S_PATH], state[S_SAMPLE_MIN] = run.path_length, run.lowest.sample_min
        state[S_ARMED], state[S_PEAK] = run.contact.armed, run.contact.peak
        state[S_LIMITED] = run.limited_steps
        loop = run.loop
        if loop is not None:
            state[S_ODOMETRY_X], state[S_ODOMETRY_Y] = loop.odometry
            state[S_SLIP_SUM], state[S_SLIP_SQUARES] = loop.slip_sum, loop.slip_squares
            state[S_SLIP_COUNT] = loop.slip_count
        kalman = run.heading_filter
        if kalman is not None:
            state[S_ESTIMATE], state[S_ESTIMATE_TURN] = kalman.estimate, kalman.turn
        return state

    @staticmethod
    def _write_back(
        run: SteppedRun, state: FloatArray, rows: FloatArray, doubts: FloatArray
    ) -> None:
        run.k = int(state[S_K])
        run.x, run.y, run.theta = float(state[S_X]), float(state[S_Y]), float(state[S_THETA])
        run.held = (float(state[S_V]), float(state[S_TURN]))
        run.wheels = (float(state[S_LEFT]), float(state[S_RIGHT]))
        run.path_length = float(state[S_PATH])
        run.lowest.sample_min = float(state[S_SAMPLE_MIN])
        run.contact.armed, run.contact.peak = bool(state[S_ARMED]), float(state[S_PEAK])
        run.limited_steps = int(state[S_LIMITED])
        loop = run.loop
        if loop is not None:
            loop.odometry = (float(state[S_ODOMETRY_X]), float(state[S_ODOMETRY_Y]))
            loop.slip_sum, loop.slip_squares = (
                float(state[S_SLIP_SUM]),
                float(state[S_SLIP_SQUARES]),
            )
            loop.slip_count = int(state[S_SLIP_COUNT])
        kalman = run.heading_filter
        if kalman is not None:
            kalman.advance(float(state[S_ESTIMATE]), float(state[S_ESTIMATE_TURN]))
        if len(rows):
            columns: dict[str, FloatArray | float] = {
                name: np.ascontiguousarray(rows[:, c])
                for c, name in enumerate(("t", "x", "y", "theta", "u1", "u2", "clearance"))
            }
            columns["segment"] = np.full(len(rows), float(run.segment))
            if run.drive is not None:
                columns["left"] = np.ascontiguousarray(rows[:, 7])
                columns["right"] = np.ascontiguousarray(rows[:, 8])
            if kalman is not None:
                columns["reading"] = np.ascontiguousarray(rows[:, 9])
                columns["estimate"] = np.ascontiguousarray(rows[:, 10])
            run.rows.add_arrays(**columns)
        if len(doubts):
            run.lowest.doubt(*(np.ascontiguousarray(doubts[:, c]) for c in range(DOUBT_COLUMNS)))
