"""The sampled engine: Bessel's controller as a robot's computer runs it.

The controller runs at ``rate`` Hz with zero-order hold.  At sample ``k`` (time ``t_k = k T``,
``T = 1 / rate``) it

1. reads the heading sensor, ``theta_m = theta_k + bias + noise``, and the distance sensor (the
   distance to the nearest region boundary, see :mod:`besselnav.core.sensors`);
2. on a contact (below), applies the switching law of eq. (6) at the *measured* heading,
   ``C <- controller.switch(theta_m, C)``;
3. commands ``(u1, u2) = (H(theta_m) C, a theta_m)`` (eq. 3) and, with a drive, turns them into
   wheel speeds, scales both wheels together to the speed limit (which keeps the curvature) and
   limits their change to the acceleration limit (:class:`besselnav.core.drive.DifferentialDrive`);
4. holds the applied ``(v, omega)`` for one period, over which the unicycle of eq. (2) moves
   exactly on an arc (:func:`besselnav.core.drive.unicycle_arc`): no ODE solver.

The run ends at the first sample where the true ``|theta - theta_goal| <= theta_stop``, at a hit
after ``max_switches`` switches, when the switching law can no longer be resolved (as in the other
engines, ``precision_lost``), when the contacts come faster than the samples (``zeno``, below), or
after ten times the ideal controller's time (``time_limit``).

Contacts.  A sample is a *contact* when the distance reading is ``<= 0``: the robot is at or
inside a region's boundary.  Whether a contact switches by eq. (6), is ignored, or ends the run
(``zeno``: the switches come faster than the samples resolve them) is decided by
:class:`besselnav.engines.contact.ContactRule`: the first contact from outside switches; while the
wheels still carry out a switch's reversal, contacts are ignored; after it, a contact whose reading
has not risen above its peak (less the hysteresis) switches again, so the robot never drives on
into a region.

Speed.  A per-step Python loop manages a few 10^4 steps per second; the paper's example needs
about 5 million at 50 Hz (``benchmarks/bench_sampled.py`` measures both).  Between contacts, with
no wheel limit active, every step of the recurrence is known in closed form or as a linear filter,
so whole stretches are computed as arrays:

* headings: ``theta_(k+1) = theta_k + a theta_m,k T``; without heading noise
  ``theta_k + b = (theta_j + b) (1 + a T)^(k - j)`` (a geometric sequence), with noise a
  first-order linear recurrence (``scipy.signal.lfilter``);
* forward speeds: ``u1 = a theta^3 sum_p c_p theta^(2p-2)``, the Bessel functions of eq. (3)
  expanded once per segment into one power series in ``theta``
  (:class:`.forward_speed.ForwardSpeed`);
* positions: cumulative sums of the arcs' chords.

Each chunk is computed on the assumption that nothing happens in it; the first sample where a
contact, a wheel limit or the end occurs is then located, everything after it discarded, and that
sample is taken by a plain per-step update (:meth:`_SampledRun.step`) before chunks resume.  The
random draws of sample ``k`` depend only on the seed and ``k``
(:class:`besselnav.core.sensors.SampleNoise`), so the split into chunks does not change the result
beyond rounding.

Closing the loop.  Disturbances (wheel slip, kicks, a drift), a position sensor and the feedback
re-fit of issue #14 live in :mod:`.closed_loop`; the run holds a :class:`.closed_loop.ClosedLoop`
only when one of them is configured, and every line that uses it is skipped otherwise, so the
paper's runs are computed exactly as without them.  Kicks and re-fits are events of a chunk, the
drift a linear term; with wheel slip the heading's recurrence has no closed form and every sample
is a step: the compiled loop of :mod:`.stepwise` takes the samples in which nothing needs Python,
:meth:`_SampledRun.step` (the reference) the others.

Heading filter.  With ``[sensors.heading] filter = "kalman"`` the controller commands and switches
at the estimate of :mod:`besselnav.core.heading_filter` instead of the reading ``theta_m``; its
error obeys a linear recurrence whatever the heading, so stretches are still arrays (with slip,
the compiled loop runs the filter sample by sample).

Penetration.  The clearance is known at every sample; between samples the robot is on an arc of
known length ``|v| T``, and the clearance is 1-Lipschitz, so the arc between two samples with
clearances ``d_a, d_b`` stays above ``(d_a + d_b - |v| T) / 2``.  Arcs whose bound falls below the
lowest sampled clearance are kept and, in batches, bisected until the minimum is known to
``depth_tolerance`` (:func:`.arcs.lowest_on_arcs`; certified while at most a few hundred sub-arcs
per level remain in doubt, as near any isolated minimum).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..core.basis import FloatArray
from ..core.drive import sinc
from ..core.heading_filter import HeadingKalman
from ..core.sensors import DISTANCE_STREAM, DROPOUT_STREAM, HEADING_STREAM, SampleNoise
from ..result import SimulationResult, SwitchEvent
from ..scenario import Scenario
from .arcs import LowestClearance
from .boundary import rule_for
from .closed_loop import ClosedLoop
from .contact import ContactRule
from .forward_speed import ForwardSpeed
from .hybrid import LocalProblem

if TYPE_CHECKING:
    from .stepwise import CompiledSteps

#: The run ends, ``time_limit``, after this many times the ideal controller's time to theta_stop.
TIME_LIMIT_FACTOR = 10.0
#: Chunk sizes, in samples: chunks start small after an event and double up to the maximum.
MIN_CHUNK = 64
MAX_CHUNK = 1 << 16


@dataclass
class _Samples:
    """Output rows gathered during a run (goal frame), concatenated at the end."""

    t: list[FloatArray] = field(default_factory=list)
    x: list[FloatArray] = field(default_factory=list)
    y: list[FloatArray] = field(default_factory=list)
    theta: list[FloatArray] = field(default_factory=list)
    u1: list[FloatArray] = field(default_factory=list)
    u2: list[FloatArray] = field(default_factory=list)
    clearance: list[FloatArray] = field(default_factory=list)
    segment: list[FloatArray] = field(default_factory=list)
    left: list[FloatArray] = field(default_factory=list)
    right: list[FloatArray] = field(default_factory=list)
    reading: list[FloatArray] = field(default_factory=list)
    estimate: list[FloatArray] = field(default_factory=list)

    def add(self, **columns: FloatArray | float) -> None:
        for name, values in columns.items():
            getattr(self, name).append(np.atleast_1d(np.asarray(values, dtype=np.float64)))

    def column(self, name: str) -> FloatArray:
        return np.concatenate(getattr(self, name))


class _SampledRun:
    """The state of one sampled run and the two ways of advancing it (chunks and single steps)."""

    def __init__(self, scenario: Scenario, progress: Callable[[float], None] | None) -> None:
        self.problem = problem = LocalProblem.from_scenario(scenario, progress)
        self.scenario = scenario
        self.controller = controller = scenario.controller
        settings = scenario.settings
        self.a = controller.a
        self.period = 1.0 / settings.rate
        self.theta_stop = settings.theta_stop
        self.tolerance = settings.depth_tolerance
        self.drive = scenario.drive
        self.distance_sensor = scenario.sensors.distance
        self.heading_sensor = scenario.sensors.heading
        self.has_regions = bool(problem.regions)
        nominal = max(1, math.ceil(problem.t_stop * settings.rate))
        self.step_limit = math.ceil(TIME_LIMIT_FACTOR * nominal) + 1
        self.stride = max(1, nominal // settings.samples)
        seed = settings.seed
        self.heading_noise = SampleNoise(seed, HEADING_STREAM)
        self.distance_noise = SampleNoise(seed, DISTANCE_STREAM)
        self.dropout_draws = SampleNoise(seed, DROPOUT_STREAM, uniform=True)

        x0, y0 = problem.start_position
        self.coefficients = controller.fit(float(x0), float(y0), problem.start_theta)
        self.speed = ForwardSpeed(controller, self.coefficients)
        # After a re-fit the series of ForwardSpeed (about 10 ms to build) is rebuilt only when a
        # chunk needs it; single steps use the controller's closed form meanwhile.
        self.speed_stale = False
        self.k = 0
        self.theta = problem.start_theta
        self.x, self.y = float(x0), float(y0)
        self.contact = ContactRule(self.distance_sensor.hysteresis)
        self.boundary = rule_for(scenario)  # engines/boundary.py, the scenario's avoidance mode
        # Applied over the previous period: the robot starts at rest.
        self.held = (0.0, 0.0)
        self.wheels = (0.0, 0.0)
        self.segment = 0
        self.events: list[SwitchEvent] = []
        self.all_coefficients = [self.coefficients]
        # The lowest clearance, at the samples and certified between them (engines/arcs.py).
        self.lowest = LowestClearance(problem.clearance, self.period, self.tolerance)
        self.path_length = 0.0
        self.limited_steps = 0
        self.rows = _Samples()
        # Disturbances, a position sensor, the re-fit (engines/closed_loop.py); None: none of them,
        # and every line guarded by it is skipped.
        self.loop = ClosedLoop.of(scenario)
        # The heading observer (core/heading_filter.py); None: the controller uses the reading.
        heading = self.heading_sensor
        self.heading_filter = (
            HeadingKalman(heading.noise, heading.process_noise, self.period)
            if heading.filtered
            else None
        )
        self.heading_read = (math.nan, math.nan)  # sample k's reading and estimate, for its rows
        # Samples taken one by one go through the compiled loop of engines/stepwise.py where it
        # applies; False: all by step(), the reference (the parity tests set it).
        self.compiled = True

    # -- pieces shared by both ways of stepping -------------------------------------------------

    def _heading_draws(self, start: int, count: int) -> FloatArray:
        sensor = self.heading_sensor
        if not sensor.noise:
            return np.zeros(count)
        return sensor.noise * self.heading_noise.draws(start, count)

    def _readings(self, start: int, distance: FloatArray) -> FloatArray:
        sensor = self.distance_sensor
        if sensor.ideal:
            return distance
        count = len(distance)
        normal = self.distance_noise.draws(start, count) if sensor.noise else distance
        uniform = self.dropout_draws.draws(start, count) if sensor.dropout else distance
        return sensor.read(distance, normal, uniform)

    # -- many steps at once -------------------------------------------------------------------

    def chunk(self, size: int) -> tuple[int, str | None]:
        """Advance over up to ``size`` samples in which nothing happens (see module docstring).

        Returns the number of samples advanced and why it stopped: ``"stop"`` (the next sample
        has ``|theta| <= theta_stop``), ``"event"`` (the next sample has a contact or an active
        wheel limit and must be taken by :meth:`step`), or None (the whole chunk was free).
        """
        j, a, period = self.k, self.a, self.period
        if self.speed_stale:
            self.speed, self.speed_stale = ForwardSpeed(self.controller, self.coefficients), False
        n = min(size, self.step_limit - j)
        heading = self.heading_sensor
        noise = self._heading_draws(j, n)
        theta = np.empty(n + 1)
        theta[0] = self.theta
        kalman = self.heading_filter
        if kalman is not None and heading.noise:
            # The controller uses the estimate: theta_(k+1) = (1 + aT) theta_k - aT e_k.  (Without
            # noise the gain is 1 and the estimate the reading: the lines below.)
            theta, estimate = kalman.stretch(j, self.theta, heading.bias + noise, a * period)
        elif heading.noise:
            # theta_(k+1) = (1 + aT) theta_k + aT (bias + noise_k): a first-order linear filter.
            q = 1.0 + a * period
            forcing = a * period * (heading.bias + noise)
            from scipy.signal import lfilter  # here: scipy.signal costs ~0.5 s to import

            theta[1:] = lfilter([1.0], [1.0, -q], forcing, zi=[q * self.theta])[0]
        else:
            # theta_k + bias = (theta_j + bias) (1 + aT)^(k-j): a geometric sequence.
            growth = np.exp(np.arange(n + 1) * math.log1p(a * period))
            theta[:] = (self.theta + heading.bias) * growth - heading.bias
        measured = theta[:-1] + heading.bias + noise
        if kalman is not None:
            heading_reading = measured
            if heading.noise:
                measured = estimate
        u1 = self.speed(measured)
        omega = a * measured  # eq. (3)
        stop_at = n  # first sample of the chunk that is not free
        reason: str | None = None

        drive = self.drive
        left = right = u1
        if drive is not None:
            left, right = drive.wheel_speeds(u1, omega)
            if math.isfinite(drive.max_wheel_speed):
                over = np.maximum(np.abs(left), np.abs(right)) > drive.max_wheel_speed
                if over.any():
                    stop_at = min(stop_at, int(np.argmax(over)))
            if math.isfinite(drive.max_wheel_acceleration):
                step = drive.max_wheel_acceleration * period
                jump = np.maximum(
                    np.abs(np.diff(left, prepend=self.wheels[0])),
                    np.abs(np.diff(right, prepend=self.wheels[1])),
                )
                fast = jump > step
                if fast.any():
                    stop_at = min(stop_at, int(np.argmax(fast)))

        # Positions at samples j .. j+n: chords of the arcs (drive.unicycle_arc), summed.
        half = omega * (0.5 * period)
        chord = u1 * period * sinc(half)
        middle = theta[:-1] + half
        x = np.empty(n + 1)
        y = np.empty(n + 1)
        x[0], y[0] = 0.0, 0.0
        np.cumsum(chord * np.cos(middle), out=x[1:])
        np.cumsum(chord * np.sin(middle), out=y[1:])
        x += self.x
        y += self.y
        loop = self.loop
        if loop is not None:
            if loop.drifting:
                steps = np.arange(n + 1)
                x += loop.drift_step[0] * steps
                y += loop.drift_step[1] * steps
            stop_at = min(stop_at, loop.first_kick(j, stop_at))
            stop_at = min(
                stop_at,
                loop.first_refit(
                    j, x[:stop_at], y[:stop_at], measured[:stop_at], self.coefficients
                ),
            )

        rearm_at = -1
        d = reading = np.empty(0)
        if self.has_regions:
            d = self.problem.clearance(np.stack([x, y], axis=-1))
            reading = self._readings(j, d[:-1])
            first, rearm_at = self.contact.first_decision(reading)
            stop_at = min(stop_at, first)

        done = np.abs(theta[1:]) <= self.theta_stop
        end = int(np.argmax(done)) + 1 if done.any() else n + 1
        if end <= stop_at:
            count, reason = end, "stop"
        elif stop_at < n:
            count, reason = stop_at, "event"
        else:
            count = n

        if count:
            self.path_length += period * float(np.sum(np.abs(u1[:count])))
            if self.has_regions:
                self.lowest.note_arcs(
                    (x[:count], y[:count], theta[:count]),
                    (u1[:count], omega[:count]),
                    d[: count + 1],
                )
                self.contact.advance(reading[:count], rearm_at)
            kept = np.arange((-j) % self.stride, count, self.stride)
            if kept.size:
                columns: dict[str, FloatArray | float] = {
                    "t": np.asarray((j + kept) * period, dtype=np.float64),
                    "x": x[kept],
                    "y": y[kept],
                    "theta": theta[kept],
                    "u1": u1[kept],
                    "u2": omega[kept],
                    "clearance": d[kept] if self.has_regions else np.full(kept.size, np.inf),
                    "segment": np.full(kept.size, float(self.segment)),
                }
                if drive is not None:
                    columns["left"], columns["right"] = left[kept], right[kept]
                if kalman is not None:
                    columns["reading"], columns["estimate"] = heading_reading[kept], measured[kept]
                self.rows.add(**columns)
            last = count - 1
            self.held = (float(u1[last]), float(omega[last]))
            if drive is not None:
                self.wheels = (float(left[last]), float(right[last]))
            self.theta, self.x, self.y = float(theta[count]), float(x[count]), float(y[count])
            if kalman is not None:
                kalman.advance(float(measured[last]), float(omega[last]))
            if loop is not None:
                loop.advance(j, count)
            self.k += count
        return count, reason

    # -- one step --------------------------------------------------------------------------------

    def step(self) -> tuple[bool, str | None]:
        """Take sample ``k`` in full: sensors, a possible switch, wheel limits, one arc.

        Returns whether anything happened at the sample (a switch or an active wheel limit) and,
        if the run ends here, why (``"max_switches"``, ``"precision_lost"`` or ``"zeno"``).
        """
        k, a, period = self.k, self.a, self.period
        drive = self.drive
        loop = self.loop
        disturbed = False  # a kick or a re-fit at this sample
        if loop is not None:
            dx, dy, dtheta = loop.kick(k, k * period)
            if dx or dy or dtheta:
                self.x, self.y, self.theta = self.x + dx, self.y + dy, self.theta + dtheta
                disturbed = True
        measured = self.theta + self.heading_sensor.bias + float(self._heading_draws(k, 1)[0])
        kalman = self.heading_filter
        if kalman is not None:
            self.heading_read = (measured, kalman.update(k, measured))
            measured = self.heading_read[1]  # the controller commands and switches at theta_hat
        if loop is not None:
            # After a switch a re-fit keeps the speed too, or it would forget the reversal and
            # fit the start's kind of path, back into the region (docs/hardware.md).
            refitted = loop.refit(
                k, self.x, self.y, measured, self.coefficients, keep_speed=self.segment > 0
            )
            if refitted is not None:
                self.coefficients, self.speed_stale = refitted, True
                disturbed = True
        point = np.array([self.x, self.y])
        eventful = False
        d_here = math.inf
        if self.has_regions:
            d_here = float(self.problem.clearance(point))
            reading = float(self._readings(k, np.array([d_here]))[0])
            decision = self.contact.decide(k, reading)  # engines/contact.py
            if decision == "zeno":
                return True, "zeno"
            if decision == "switch":
                speed_before = self.held[0]
                ended = self._switch(measured, point, d_here)
                if ended:
                    return True, ended
                self.contact.switched(reading, speed_before)
                eventful = True

        switched = eventful
        if self.speed_stale:
            u1 = self.controller.command(measured, self.coefficients)[0]
        else:
            u1 = self.speed.scalar(measured)
        omega = a * measured  # eq. (3)
        v, turn = u1, omega
        if kalman is not None:
            kalman.hold(turn)
        left = right = 0.0
        if drive is not None:
            (left, right), (v, turn), limited = drive.deliver(u1, omega, self.wheels, period)
            if limited:
                eventful = True
                self.limited_steps += 1
            if kalman is not None:
                kalman.hold(turn)  # what the wheels were sent; the slip below is unknown to it
            if loop is not None and loop.slipping:
                # The motor turns at (left, right); the ground moves under the slipping wheels.
                ground_left, ground_right = loop.slipped(k, left, right)
                radius = drive.wheel_radius
                v = radius * 0.5 * (ground_left + ground_right)
                turn = radius * (ground_right - ground_left) / drive.track_width

        if self.contact.braking and self.contact.applied(k, v, u1):
            eventful = True  # sample by sample until the reversal has taken effect
        if self.k % self.stride == 0 or switched:
            self._row(v, turn, left, right, d_here)
        # drive.unicycle_arc, in plain floats.
        half = 0.5 * turn * period
        chord = v * period * (math.sin(half) / half if half else 1.0)
        middle = self.theta + half
        x1, y1 = self.x + chord * math.cos(middle), self.y + chord * math.sin(middle)
        if loop is not None and loop.drifting:
            # The clearance search between samples below follows the arc alone (off by at most
            # |drift| T).
            x1, y1 = x1 + loop.drift_step[0], y1 + loop.drift_step[1]
        if self.has_regions:
            d_next = float(self.problem.clearance(np.array([x1, y1])))
            self.lowest.sample_min = min(self.lowest.sample_min, d_here, d_next)
            if 0.5 * (d_here + d_next - abs(v) * period) < self.lowest.sample_min - self.tolerance:
                self.lowest.doubt(
                    *(np.array([c]) for c in (self.x, self.y, self.theta, v, turn)),
                    np.array([d_here]),
                    np.array([d_next]),
                )
        self.path_length += abs(v) * period
        self.held, self.wheels = (v, turn), (left, right)
        self.theta, self.x, self.y = self.theta + turn * period, x1, y1
        self.k = k + 1
        return eventful or disturbed, None

    def _switch(self, measured: float, point: FloatArray, d_here: float) -> str | None:
        """Apply eq. (6) at the measured heading, or say why the run ends here instead."""
        controller = self.controller
        # No root to polish: the robot switches where it measured the contact (uncertainty 0).
        outcome = self.boundary.at_hit(measured, self.coefficients, len(self.events))
        if outcome.solution is None:
            return outcome.status
        switched = outcome.solution
        goal = self.scenario.goal
        world = goal.to_world(point)
        self.events.append(
            SwitchEvent(
                t=self.k * self.period,
                theta=self.theta + goal.theta,
                x=float(world[0]),
                y=float(world[1]),
                u1_before=float(controller.forward_speed(measured, self.coefficients)),
                u1_after=float(controller.forward_speed(measured, switched.coefficients)),
                obstacle=self.problem.nearest_region(point),
                condition=switched.condition,
            )
        )
        # The row just before the switch, with what was applied until now.
        self._row(*self.held, *self.wheels, d_here)
        self.coefficients = switched.coefficients
        self.all_coefficients.append(self.coefficients)
        self.speed, self.speed_stale = ForwardSpeed(controller, self.coefficients), False
        self.segment += 1
        return None

    def _row(self, v: float, omega: float, left: float, right: float, d: float) -> None:
        columns: dict[str, FloatArray | float] = {
            "t": self.k * self.period,
            "x": self.x,
            "y": self.y,
            "theta": self.theta,
            "u1": v,
            "u2": omega,
            "clearance": d,
            "segment": float(self.segment),
        }
        if self.drive is not None:
            columns["left"], columns["right"] = left, right
        if self.heading_filter is not None:
            columns["reading"], columns["estimate"] = self.heading_read
        self.rows.add(**columns)

    # -- the whole run --------------------------------------------------------------------------

    def run(self) -> SimulationResult:
        if self.loop is not None and self.loop.slipping:
            return self._result(self._run_stepwise())
        size = MIN_CHUNK
        ending = ""
        while not ending:
            if abs(self.theta) <= self.theta_stop:
                ending = "stop"
                break
            if self.k >= self.step_limit:
                ending = "time_limit"
                break
            if self.loop is not None:
                self._keep()
            _, reason = self.chunk(size)
            self.problem.report(self.k * self.period)
            if self.loop is not None and self._lost():
                ending = "precision_lost"
                break
            if reason == "stop":
                ending = "stop"
            elif reason == "event":
                while True:  # single steps until a sample in which nothing happens
                    if self.loop is not None:
                        self._keep()
                    eventful, ended = self.step()
                    if ended:
                        ending = ended
                        break
                    if abs(self.theta) <= self.theta_stop:
                        ending = "stop"
                        break
                    if self.loop is not None and self._lost():
                        ending = "precision_lost"
                        break
                    if not eventful or self.k >= self.step_limit:
                        break
                size = MIN_CHUNK
            else:
                size = min(2 * size, MAX_CHUNK)
        return self._result(ending)

    def _keep(self) -> None:
        """Remember the state (closed loop only), to end on it if the next advance is lost."""
        self.kept = (self.k, self.x, self.y, self.theta, self.path_length, self.held, self.wheels)
        self.kept_rows = len(self.rows.t)

    def _lost(self) -> bool:
        """True when the state has left double precision's range (re-fits near theta = 0 can
        ask for coefficients, and speeds, without bound: docs/hardware.md, "Closing the loop");
        the run then ends on the last state kept, and its rows."""
        values = (self.x, self.y, self.theta, self.path_length)
        if all(math.isfinite(v) and abs(v) <= 1e100 for v in values):
            return False
        self.k, self.x, self.y, self.theta, self.path_length, self.held, self.wheels = self.kept
        for name in dataclasses.fields(_Samples):
            del getattr(self.rows, name.name)[self.kept_rows :]
        return True

    def _run_stepwise(self) -> str:
        """Every sample one by one: with wheel slip, the heading's recurrence depends on the
        speed and has no closed form (engines/closed_loop.py).  The samples in which nothing
        needs Python are taken by the compiled loop of engines/stepwise.py, the others (a kick,
        a re-fit, a contact that switches or stops, a switch's reversal, leaving double
        precision's range, a heading reading beyond the loop's closed form) by :meth:`step`,
        which stays the reference."""
        compiled = self._compiled_steps()
        python_steps = False  # take the next sample by step() even where the loop could
        size = MIN_CHUNK  # samples per call of the loop: small after an event, then doubling
        while True:
            if abs(self.theta) <= self.theta_stop:
                return "stop"
            if self.k >= self.step_limit:
                return "time_limit"
            if compiled is not None and not python_steps and not self.contact.braking:
                from .stepwise import EVENT

                # Up to the next progress report, the time limit or the next kick (Python's).
                end = min(self.step_limit, self.k + size, (self.k // MAX_CHUNK + 1) * MAX_CHUNK)
                assert self.loop is not None  # only a closed loop runs sample by sample
                end = self.k + self.loop.first_kick(self.k, end - self.k)
                if end > self.k:
                    reason = compiled.advance(self, end)
                    if self.k % MAX_CHUNK == 0:
                        self.problem.report(self.k * self.period)
                    if reason != EVENT:
                        size = min(2 * size, MAX_CHUNK)
                        continue
                size = MIN_CHUNK
            self._keep()
            before = self.coefficients
            _, ended = self.step()
            if ended:
                return ended
            if self._lost():
                return "precision_lost"
            if self.k % MAX_CHUNK == 0:
                self.problem.report(self.k * self.period)
            # After a re-fit the next sample may well re-fit again (a tolerance near the noise):
            # Python takes it, so that re-fits in a row cost no round trips.
            python_steps = self.coefficients is not before

    def _compiled_steps(self) -> CompiledSteps | None:
        """The compiled per-sample loop for this run, or None where it does not apply
        (:func:`.stepwise.unsupported`) or the run asks for the Python steps."""
        if not self.compiled:
            return None
        from .stepwise import CompiledSteps, unsupported

        return None if unsupported(self) else CompiledSteps(self)

    def _result(self, ending: str) -> SimulationResult:
        scenario, goal, problem = self.scenario, self.scenario.goal, self.problem
        d_final = float(problem.clearance(np.array([self.x, self.y]))) if self.has_regions else 0.0
        if self.has_regions:
            self.lowest.sample_min = min(self.lowest.sample_min, d_final)
            self.lowest.resolve()
        self.heading_read = (math.nan, math.nan)  # no reading at the final state
        self._row(*self.held, *self.wheels, d_final if self.has_regions else math.inf)
        rows = self.rows
        local = np.stack([rows.column("x"), rows.column("y")], axis=-1)
        world = goal.to_world(local)
        final_distance = math.hypot(self.x, self.y)
        if ending == "stop":
            status = "converged" if final_distance <= goal.tolerance else "stopped"
        else:
            status = ending
        problem.report(problem.t_stop)
        final_world = goal.to_world(np.array([self.x, self.y]))
        drive = self.drive
        return SimulationResult(
            scenario=scenario,
            engine="sampled",
            status=status,
            t=rows.column("t"),
            x=np.ascontiguousarray(world[:, 0]),
            y=np.ascontiguousarray(world[:, 1]),
            theta=rows.column("theta") + goal.theta,
            u1=rows.column("u1"),
            u2=rows.column("u2"),
            clearance=rows.column("clearance"),
            segment=rows.column("segment").astype(np.int_),
            events=tuple(self.events),
            coefficients=tuple(self.all_coefficients),
            final_t=self.k * self.period,
            final_x=float(final_world[0]),
            final_y=float(final_world[1]),
            final_theta=self.theta + goal.theta,
            final_distance=final_distance,
            min_clearance=self.lowest.value,
            path_length=self.path_length,
            saturated_fraction=(None if drive is None else self.limited_steps / max(1, self.k)),
            wheel_left=None if drive is None else rows.column("left"),
            wheel_right=None if drive is None else rows.column("right"),
            steps=self.k,
            closed_loop=None if self.loop is None else self.loop.summary(self.k),
            heading_reading=(
                None if self.heading_filter is None else rows.column("reading") + goal.theta
            ),
            heading_estimate=(
                None if self.heading_filter is None else rows.column("estimate") + goal.theta
            ),
        )


def simulate_sampled(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> SimulationResult:
    """Run ``scenario`` with the sampled engine (see the module docstring).

    ``progress``, if given, is called with the fraction of the ideal controller's time covered.
    """
    return _SampledRun(scenario, progress).run()
