"""The sampled engine's disturbances, position sensor and feedback re-fit, sample by sample.

:class:`ClosedLoop` holds what :mod:`besselnav.engines.sampled` needs beyond the paper's open
loop (:mod:`besselnav.core.disturbances`, :class:`besselnav.core.sensors.PositionSensor`,
:mod:`besselnav.core.feedback`): the draws of sample ``k`` (each from its own
:class:`~besselnav.core.sensors.SampleNoise` stream, so they depend only on the seed and ``k``),
the odometry's random walk, and the counts the summary reports.  The engine creates one only when
something of the kind is configured, so the paper's runs take exactly the path they took before.

Order within sample ``k`` (:meth:`_SampledRun.step`): kicks due at ``k`` move the robot; the
sensors read (heading, position, distance); a re-fit if the position reading is off the prediction
``G(theta_m) C`` by more than the tolerance; a switch on a contact; the command, the wheels, the
slip; one arc, plus the drift.

Between events the engine still computes whole stretches as arrays (kicks and re-fits are events,
the drift a linear term, the readings and their predictions vectorised, the predictions as power
series: :class:`.forward_speed.PositionSeries`); wheel slip makes the heading's recurrence depend
on the speed, so with slip the engine takes sample after sample, in a compiled loop
(:mod:`.stepwise`) between the samples that need this module's Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.disturbances import (
    KICK_EVENT_STREAM,
    KICK_THETA_STREAM,
    KICK_X_STREAM,
    KICK_Y_STREAM,
    SLIP_LEFT_STREAM,
    SLIP_RIGHT_STREAM,
)
from ..core.sensors import (
    ODOMETRY_X_STREAM,
    ODOMETRY_Y_STREAM,
    POSITION_X_STREAM,
    POSITION_Y_STREAM,
    SampleNoise,
)
from ..scenario import Scenario
from .forward_speed import PositionSeries

#: At most this many kicks and re-fit times are listed in a summary (a re-fit at every sample of
#: the paper's run would be 5 million); the counts are always complete.
LISTED = 1000


class ClosedLoop:
    """Disturbances, position readings and re-fit decisions of one sampled run (goal frame)."""

    def __init__(self, scenario: Scenario) -> None:
        settings = scenario.settings
        seed, rate = settings.seed, settings.rate
        self.period = period = 1.0 / rate
        self.controller: BesselController = scenario.controller
        self.theta_stop = settings.theta_stop
        goal = scenario.goal
        c, s = math.cos(goal.theta), math.sin(goal.theta)

        def local(dx: float, dy: float) -> tuple[float, float]:
            # World-frame vector to the goal's frame (frames.Goal.to_goal_frame without the shift).
            return c * dx + s * dy, -s * dx + c * dy

        self._world = (c, s)
        disturbances = scenario.disturbances
        self.slip = disturbances.slip
        self.slipping = self.slip.active
        self.slip_left = SampleNoise(seed, SLIP_LEFT_STREAM)
        self.slip_right = SampleNoise(seed, SLIP_RIGHT_STREAM)
        self.drift_step = tuple(v * period for v in local(*disturbances.drift))
        self.drifting = disturbances.drift != (0.0, 0.0)
        # Scheduled kicks at the first sample at or after their time (rounding t * rate down by
        # a hair, so a kick "at 10 s" at 50 Hz is taken at sample 500, not 501).
        self.scheduled: dict[int, list[tuple[float, float, float]]] = {}
        for kick in disturbances.kicks:
            index = max(0, math.ceil(kick.t * rate - 1e-9))
            self.scheduled.setdefault(index, []).append((*local(kick.dx, kick.dy), kick.dtheta))
        self._kick_samples = np.array(sorted(self.scheduled), dtype=np.int64)
        random = disturbances.random_kicks
        self.random_kicks = random
        self.kick_probability = random.probability(period) if random.active else 0.0
        self.kick_event = SampleNoise(seed, KICK_EVENT_STREAM, uniform=True)
        self.kick_x = SampleNoise(seed, KICK_X_STREAM)
        self.kick_y = SampleNoise(seed, KICK_Y_STREAM)
        self.kick_theta = SampleNoise(seed, KICK_THETA_STREAM)

        self.sensor = sensor = scenario.sensors.position
        self.refitting = scenario.feedback.refit
        self.tolerance = scenario.feedback.tolerance
        self.reading_ratio = 1.0
        if sensor is not None and sensor.rate is not None:
            self.reading_ratio = min(1.0, sensor.rate / rate)
        self.noise_x = SampleNoise(seed, POSITION_X_STREAM)
        self.noise_y = SampleNoise(seed, POSITION_Y_STREAM)
        self.odometry_x = SampleNoise(seed, ODOMETRY_X_STREAM)
        self.odometry_y = SampleNoise(seed, ODOMETRY_Y_STREAM)
        self.odometry = (0.0, 0.0)  # the random walk's error at the current sample
        self.walk = 0.0 if sensor is None else sensor.drift * math.sqrt(period)
        # The prediction G(theta_m) C as a power series, rebuilt when C changes (a re-fit, a
        # switch); None for a basis it is not written for (the controller's closed form then).
        self._series: PositionSeries | None = None

        # What was applied, for the summary.
        self.kicks_applied: list[dict[str, float]] = []
        self.refits: list[float] = []  # times of the re-fits
        self.slip_sum = 0.0
        self.slip_squares = 0.0
        self.slip_count = 0
        self.drift_steps = 0

    @classmethod
    def of(cls, scenario: Scenario) -> ClosedLoop | None:
        """The closed loop of ``scenario``, or None for the paper's open loop without disturbances
        (then the engine runs exactly as before)."""
        if (
            scenario.disturbances.active
            or scenario.sensors.position is not None
            or scenario.feedback.refit
        ):
            return cls(scenario)
        return None

    # -- kicks ------------------------------------------------------------------------------------

    def _random_kicks(self, start: int, count: int) -> np.ndarray[Any, np.dtype[np.intp]]:
        """Indices (from ``start``) of the samples among ``count`` that have a random kick."""
        if not self.kick_probability or count <= 0:
            return np.empty(0, dtype=np.intp)
        return np.flatnonzero(self.kick_event.draws(start, count) < self.kick_probability)

    def first_kick(self, start: int, count: int) -> int:
        """The offset from ``start`` of the first kicked sample among ``count``, or ``count``."""
        first = count
        samples = self._kick_samples
        if samples.size:
            at = int(np.searchsorted(samples, start))
            if at < samples.size and samples[at] < start + count:
                first = int(samples[at] - start)
        random = self._random_kicks(start, min(count, first))
        if random.size:
            first = int(random[0])
        return first

    def kick(self, k: int, t: float) -> tuple[float, float, float]:
        """The kick ``(dx, dy, dtheta)`` (goal frame) applied at sample ``k``, zero if none."""
        dx = dy = dtheta = 0.0
        for kdx, kdy, kdt in self.scheduled.get(k, ()):
            dx, dy, dtheta = dx + kdx, dy + kdy, dtheta + kdt
        if self._random_kicks(k, 1).size:
            random = self.random_kicks
            dx += random.position * float(self.kick_x.draws(k, 1)[0])
            dy += random.position * float(self.kick_y.draws(k, 1)[0])
            dtheta += random.heading * float(self.kick_theta.draws(k, 1)[0])
        if dx or dy or dtheta:
            c, s = self._world
            self.kicks_applied.append(
                {"t": t, "dx": c * dx - s * dy, "dy": s * dx + c * dy, "dtheta": dtheta}
            )
        return dx, dy, dtheta

    # -- slip -------------------------------------------------------------------------------------

    def slipped(self, k: int, left: float, right: float) -> tuple[float, float]:
        """The wheel speeds over the ground at sample ``k``, rad/s."""
        slip = self.slip
        e_left = slip.bias + slip.noise * float(self.slip_left.draws(k, 1)[0])
        e_right = slip.bias + slip.noise * float(self.slip_right.draws(k, 1)[0])
        self.slip_sum += e_left + e_right
        self.slip_squares += e_left * e_left + e_right * e_right
        self.slip_count += 2
        return left * (1.0 + e_left), right * (1.0 + e_right)

    # -- the position sensor and the re-fit -------------------------------------------------------

    def _has_reading(self, samples: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
        ratio = self.reading_ratio
        if ratio >= 1.0:
            return np.ones(samples.shape, dtype=bool)
        steps_up = np.floor(samples * ratio) != np.floor((samples - 1) * ratio)
        return np.asarray(steps_up | (samples == 0), dtype=bool)

    def _odometry(self, start: int, count: int) -> tuple[FloatArray, FloatArray]:
        """The random walk's error at samples ``start .. start + count`` (``count + 1`` values)."""
        wx, wy = self.odometry
        if not self.walk:
            return np.full(count + 1, wx), np.full(count + 1, wy)
        out = []
        for stream, w0 in ((self.odometry_x, wx), (self.odometry_y, wy)):
            w = np.empty(count + 1)
            w[0] = w0
            np.cumsum(self.walk * stream.draws(start, count), out=w[1:])
            w[1:] += w0
            out.append(w)
        return out[0], out[1]

    def _readings(
        self, start: int, x: FloatArray, y: FloatArray, odometry: tuple[FloatArray, FloatArray]
    ) -> tuple[FloatArray, FloatArray]:
        sensor = self.sensor
        assert sensor is not None  # a reading is only asked for with a sensor
        count = len(x)
        mx, my = x + odometry[0][:count], y + odometry[1][:count]
        if sensor.noise:
            mx = mx + sensor.noise * self.noise_x.draws(start, count)
            my = my + sensor.noise * self.noise_y.draws(start, count)
        return mx, my

    def first_refit(
        self,
        start: int,
        x: FloatArray,
        y: FloatArray,
        measured: FloatArray,
        coefficients: FloatArray,
    ) -> int:
        """The offset of the first sample (of ``len(x)`` from ``start``) whose reading is off the
        prediction by more than the tolerance, or ``len(x)``."""
        count = len(x)
        if not self.refitting or count == 0:
            return count
        samples = start + np.arange(count)
        where = np.flatnonzero(self._has_reading(samples) & (np.abs(measured) > self.theta_stop))
        if not where.size:
            return count
        mx, my = self._readings(start, x, y, self._odometry(start, count - 1))
        predicted = self.prediction(coefficients)(measured[where])
        off = np.hypot(mx[where] - predicted[:, 0], my[where] - predicted[:, 1]) > self.tolerance
        return int(where[np.argmax(off)]) if off.any() else count

    def prediction(self, coefficients: FloatArray) -> Callable[[FloatArray], FloatArray]:
        """``X(theta) = G(theta) C`` for arrays of headings: the power series of
        :class:`.forward_speed.PositionSeries` (kept while ``C`` is the same array), or the
        controller's closed form for a basis the series is not written for."""
        controller = self.controller
        if not PositionSeries.available(controller):
            return lambda theta: controller.position(theta, coefficients)
        if self._series is None or self._series.coefficients is not coefficients:
            self._series = PositionSeries(controller, coefficients)
        return self._series

    def advance(self, start: int, count: int) -> None:
        """Move the odometry's random walk on over ``count`` samples from ``start``."""
        if self.walk and count:
            wx, wy = self._odometry(start, count)
            self.odometry = (float(wx[count]), float(wy[count]))

    def refit(
        self,
        k: int,
        x: float,
        y: float,
        measured: float,
        coefficients: FloatArray,
        keep_speed: bool = False,
    ) -> FloatArray | None:
        """At sample ``k``: the re-fitted ``C`` if a reading is due and off the prediction by more
        than the tolerance, else None.  Advances the odometry by one sample.  ``keep_speed``
        (after a switch): the re-fit keeps the forward speed too
        (:meth:`besselnav.core.controller.BesselController.refit`)."""
        result = None
        if (
            self.refitting
            and bool(self._has_reading(np.array([k]))[0])
            and abs(measured) > self.theta_stop
        ):
            mx, my = self._readings(k, np.array([x]), np.array([y]), self._odometry(k, 0))
            predicted = self.controller.position(measured, coefficients)
            if (
                math.hypot(float(mx[0]) - predicted[0], float(my[0]) - predicted[1])
                > self.tolerance
            ):
                result = self.controller.refit(
                    float(mx[0]), float(my[0]), measured, coefficients, keep_speed
                )
                self.refits.append(k * self.period)
        self.advance(k, 1)
        return result

    # -- the summary ------------------------------------------------------------------------------

    def summary(self, steps: int) -> dict[str, Any]:
        """What was applied, world frame (``SimulationResult.to_dict()["applied"]``): the first
        :data:`LISTED` kicks and re-fit times, and their counts."""
        slip: dict[str, Any] = {"samples": self.slip_count // 2}
        if self.slip_count:
            mean = self.slip_sum / self.slip_count
            slip["mean"] = mean
            slip["std"] = math.sqrt(max(0.0, self.slip_squares / self.slip_count - mean * mean))
        c, s = self._world
        dx, dy = (steps * v for v in self.drift_step)
        return {
            "kick_count": len(self.kicks_applied),
            "kicks": self.kicks_applied[:LISTED],
            "slip": slip,
            "drift_displacement": [c * dx - s * dy, s * dx + c * dy],
            "refits": len(self.refits),
            "refit_times": self.refits[:LISTED],
        }
