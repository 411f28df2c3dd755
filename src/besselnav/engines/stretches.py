"""Bessel's controller through the loop a stretch at a time: the sampled engine's speed.

A per-sample Python loop manages a few 10^4 samples per second; the paper's example needs about 5
million at 50 Hz (``benchmarks/bench_sampled.py`` measures both).  Between contacts, with no wheel
limit active, every sample of the recurrence is known in closed form or as a linear filter, so
:class:`ClosedFormStretches`, the sampled engine's :class:`besselnav.loop.Schedule`, computes whole
stretches of the loop (:meth:`besselnav.loop.LoopRun.step`, sample for sample) as arrays:

* headings: ``theta_(k+1) = theta_k + a theta_m,k T``; without heading noise
  ``theta_k + b = (theta_j + b) (1 + a T)^(k - j)`` (a geometric sequence), with noise a
  first-order linear recurrence (``scipy.signal.lfilter``), through the Kalman filter its error
  recurrence (:meth:`besselnav.core.heading_filter.HeadingKalman.stretch`);
* forward speeds: ``u1 = a theta^3 sum_p c_p theta^(2p-2)``, the Bessel functions of eq. (3)
  expanded once per segment into one power series in ``theta``
  (:class:`.forward_speed.ForwardSpeed`);
* positions: cumulative sums of the arcs' chords, plus the drift.

Each stretch is computed on the assumption that nothing happens in it; the first sample where a
contact, a wheel limit, a kick, a re-fit or the end occurs is then located, everything after it
discarded, and that sample is taken by the loop's step before stretches resume.  The random draws
of sample ``k`` depend only on the seed and ``k`` (:class:`besselnav.core.sensors.SampleNoise`),
so the split into stretches does not change the result beyond rounding.  With wheel slip the
heading's recurrence has no closed form: the compiled loop of :mod:`.stepwise` takes the samples
in which nothing needs Python, the loop's step the others.

The parts it computes for are the sampled engine's: the kinematic plant
(:class:`besselnav.loop.KinematicPlant`), the heading, distance and position readers, and the
controller :class:`.sampled_bessel.SampledBessel`; it reads and writes their state as the step
would, through :class:`.stepped_run.SteppedRun`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..core.basis import FloatArray
from ..core.drive import sinc
from ..loop import KinematicPlant, LoopRun
from ..loop.limits import Delivery
from .forward_speed import ForwardSpeed
from .stepped_run import SteppedRun

if TYPE_CHECKING:
    from .stepwise import CompiledSteps

#: Stretch sizes, in samples: stretches start small after an event and double up to the maximum.
MIN_CHUNK = 64
#: The largest stretch, in samples.
MAX_CHUNK = 1 << 16


class ClosedFormStretches(SteppedRun):
    """The sampled engine's schedule (module docstring); its parameters are
    :class:`.stepped_run.SteppedRun`'s (with ``closed_loop``, the state is kept before each
    advance, and a state leaving double precision's range ends the run ``precision_lost``)."""

    #: Samples taken one by one go through the compiled loop of :mod:`.stepwise` where it
    #: applies; False: all by the loop's step, the reference (the parity tests set it).
    compiled: bool = True

    def applies(self, run: LoopRun) -> bool:
        """Whether it takes ``run``: the run of its own plant and controller, a kinematic plant
        without body limits (the wheels' are the drive's, which the stretches know)."""
        # The stretches know the drive's limits, not the body's: with those, sample by sample.
        # A physics plant moves the robot by its own steps: sample by sample.  A footprint is
        # judged by the loop's step (the stretches check the point's clearance).
        return (
            run.settings.footprint is None
            and run.plant is self.plant
            and isinstance(self.plant, KinematicPlant)
            and run.controller is self.owner
            and not self.plant.limits.body_limited
        )

    # -- many samples at once -------------------------------------------------------------------

    def chunk(self, size: int) -> tuple[int, str | None]:
        """Advance over up to ``size`` samples in which nothing happens (module docstring).

        Returns the number of samples advanced and why it stopped: ``"stop"`` (the next sample
        has ``|theta| <= theta_stop``), ``"event"`` (the next sample has a contact or an active
        wheel limit and must be taken by the loop's step), or None (the whole chunk was free).
        """
        run, owner, plant = self._run, self.owner, self.plant
        j, a, period = run.k, self.a, run.period
        if owner.speed_stale:
            owner.speed = ForwardSpeed(owner.controller, owner.coefficients)
            owner.speed_stale = False
        n = min(size, self.step_limit - j)
        heading = self.heading.sensor
        noise = self.heading.draws(j, n)
        theta = np.empty(n + 1)
        theta[0] = plant.theta
        kalman = self.heading.kalman
        if kalman is not None and heading.noise:
            # The controller uses the estimate: theta_(k+1) = (1 + aT) theta_k - aT e_k.  (Without
            # noise the gain is 1 and the estimate the reading: the lines below.)
            theta, estimate = kalman.stretch(j, plant.theta, heading.bias + noise, a * period)
        elif heading.noise:
            # theta_(k+1) = (1 + aT) theta_k + aT (bias + noise_k): a first-order linear filter.
            q = 1.0 + a * period
            forcing = a * period * (heading.bias + noise)
            from scipy.signal import lfilter  # here: scipy.signal costs ~0.5 s to import

            theta[1:] = lfilter([1.0], [1.0, -q], forcing, zi=[q * plant.theta])[0]
        else:
            # theta_k + bias = (theta_j + bias) (1 + aT)^(k-j): a geometric sequence.
            growth = np.exp(np.arange(n + 1) * math.log1p(a * period))
            theta[:] = (plant.theta + heading.bias) * growth - heading.bias
        measured = theta[:-1] + heading.bias + noise
        if kalman is not None:
            heading_reading = measured
            if heading.noise:
                measured = estimate
        u1 = owner.speed(measured)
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
                wheels = self.wheels
                jump = np.maximum(
                    np.abs(np.diff(left, prepend=wheels[0])),
                    np.abs(np.diff(right, prepend=wheels[1])),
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
        x += plant.x
        y += plant.y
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
                    j, x[:stop_at], y[:stop_at], measured[:stop_at], owner.coefficients
                ),
            )

        rearm_at = -1
        d = reading = np.empty(0)
        contact = owner.reflex.contact
        if run.has_regions:
            d = run.world.clearance(np.stack([x, y], axis=-1))
            reading = self.distance.readings(j, d[:-1])
            first, rearm_at = contact.first_decision(reading)
            stop_at = min(stop_at, first)

        done = np.abs(theta[1:]) <= owner.theta_stop
        end = int(np.argmax(done)) + 1 if done.any() else n + 1
        if end <= stop_at:
            count, reason = end, "stop"
        elif stop_at < n:
            count, reason = stop_at, "event"
        else:
            count = n

        if count:
            run.path_length += period * float(np.sum(np.abs(u1[:count])))
            if run.has_regions:
                run.check.note_arcs(  # type: ignore[union-attr]
                    (x[:count], y[:count], theta[:count]),
                    (u1[:count], omega[:count]),
                    d[: count + 1],
                )
                contact.advance(reading[:count], rearm_at)
            stride = run.settings.record_every
            kept = np.arange((-j) % stride, count, stride)
            if kept.size:
                columns: dict[str, FloatArray] = {
                    "t": np.asarray((j + kept) * period, dtype=np.float64),
                    "x": x[kept],
                    "y": y[kept],
                    "theta": theta[kept],
                    "u1": u1[kept],
                    "u2": omega[kept],
                    "clearance": d[kept] if run.has_regions else np.full(kept.size, np.inf),
                    "segment": np.full(kept.size, float(owner.segment_index)),
                }
                if drive is not None:
                    columns["left"], columns["right"] = left[kept], right[kept]
                if kalman is not None:
                    columns["reading"], columns["estimate"] = heading_reading[kept], measured[kept]
                run.rows.add_arrays(**columns)
            last = count - 1
            if kalman is not None:
                kalman.advance(float(measured[last]), float(omega[last]))
            wheels = (float(left[last]), float(right[last])) if drive is not None else self.wheels
            plant.held = (float(u1[last]), float(omega[last]))
            plant.sent = Delivery(plant.held[0], plant.held[1], wheels[0], wheels[1])
            plant.theta, plant.x, plant.y = float(theta[count]), float(x[count]), float(y[count])
            if self.position is not None:
                self.position.advance(j, count)
            run.k += count
            run.clearance_here = run.clearance_at(plant.x, plant.y)  # as the step computes it
        return count, reason

    # -- the whole run --------------------------------------------------------------------------

    def __call__(self, run: LoopRun) -> str:
        self.run = run
        if self.loop is not None and self.loop.slipping:
            return self._stepwise(run)
        guard = run.settings.guard_range
        size = MIN_CHUNK
        while True:
            status = run.ending()
            if status is not None:
                return status
            if guard:
                run.keep()
            _, reason = self.chunk(size)
            run.report()
            if guard and run.lost():
                return "precision_lost"
            if reason == "event":
                while True:  # single steps until a sample in which nothing happens
                    if guard:
                        run.keep()
                    status = run.step()
                    if status is not None:
                        return status
                    if abs(self.plant.theta) <= self.owner.theta_stop:
                        break  # the run's endings take it
                    if guard and run.lost():
                        return "precision_lost"
                    if not run.eventful or run.k >= self.step_limit:
                        break
                size = MIN_CHUNK
            elif reason is None:
                size = min(2 * size, MAX_CHUNK)

    def _stepwise(self, run: LoopRun) -> str:
        """Every sample one by one: with wheel slip, the heading's recurrence depends on the
        speed and has no closed form.  The samples in which nothing needs Python are taken by the
        compiled loop of :mod:`.stepwise`, the others (a kick, a re-fit, a contact that switches
        or stops, a switch's reversal, leaving double precision's range, a heading reading
        beyond the loop's closed form) by the loop's step, which stays the reference."""
        compiled = self._compiled_steps()
        loop = self.loop
        assert loop is not None  # only a closed loop runs sample by sample
        python_steps = False  # take the next sample by the step even where the loop could
        size = MIN_CHUNK  # samples per call of the loop: small after an event, then doubling
        while True:
            status = run.ending()
            if status is not None:
                return status
            if compiled is not None and not python_steps and not self.owner.reflex.braking:
                from .stepwise import EVENT

                # Up to the next progress report, the time limit or the next kick (Python's).
                end = min(self.step_limit, run.k + size, (run.k // MAX_CHUNK + 1) * MAX_CHUNK)
                end = run.k + loop.first_kick(run.k, end - run.k)
                if end > run.k:
                    reason = compiled.advance(self, end)
                    run.clearance_here = run.clearance_at(self.plant.x, self.plant.y)
                    if run.k % MAX_CHUNK == 0:
                        run.report()
                    if reason != EVENT:
                        size = min(2 * size, MAX_CHUNK)
                        continue
                size = MIN_CHUNK
            run.keep()
            before = self.owner.coefficients
            status = run.step()
            if status is not None:
                return status
            if run.lost():
                return "precision_lost"
            if run.k % MAX_CHUNK == 0:
                run.report()
            # After a re-fit the next sample may well re-fit again (a tolerance near the noise):
            # Python takes it, so that re-fits in a row cost no round trips.
            python_steps = self.owner.coefficients is not before

    def _compiled_steps(self) -> CompiledSteps | None:
        """The compiled per-sample loop for this run, or None where it does not apply
        (:func:`.stepwise.unsupported`) or the run asks for the loop's steps."""
        if not self.compiled:
            return None
        from .stepwise import CompiledSteps, unsupported

        return None if unsupported(self) else CompiledSteps(self)
