"""The sampled engine's controller: Bessel's controller with the scenario's gain, rule and timing.

:class:`SampledBessel` is :class:`besselnav.controllers.fitted.FittedBessel` with the scenario's
gain and boundary rule, its forward speed as the power series the closed-form stretches use
(:mod:`.forward_speed`), the coefficients of every segment kept, and under ``[controller] timing =
"time-optimal"`` each segment's schedule.  Apart from the run's state (:mod:`.stepped_run`, the
names the stretches and the compiled loop read and write, which decide nothing) because this is
what decides the robot's commands; :mod:`.stepped_run` gives the class too, its home before.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from .._validation import ParameterError
from ..controllers.fitted import FittedBessel
from ..core.basis import FloatArray
from ..loop import Task
from ..loop.sensors import Readings
from ..scenario import Scenario
from .forward_speed import ForwardSpeed
from .modes import rule_for

if TYPE_CHECKING:
    from ..core.timing import Schedule


class SampledBessel(FittedBessel):
    """The sampled engine's controller: :class:`besselnav.controllers.fitted.FittedBessel` with
    the scenario's gain and boundary rule, its forward speed from the power series the stretches
    use (:class:`.forward_speed.ForwardSpeed`), and the coefficients of every segment kept.

    Under ``[controller] timing = "time-optimal"`` it drives each segment's path on its
    time-optimal schedule (:func:`besselnav.core.timing.time_optimal`, within
    :meth:`besselnav.Scenario.timing_limits`) to the goal heading at rest, commanding at every
    sample the schedule's mean command over the coming period from the measured heading
    (:meth:`besselnav.core.timing.Schedule.sample_command`, its change from the applied
    command limited to the acceleration limits).  A new schedule starts at each switch of
    eq. (6), from rest (``start_rate = 0``: eq. 6 scales ``u1 = f theta'`` by ``beta`` at the
    switch heading, so at any turn rate the forward speed would jump; the robot, still moving
    at the contact, brakes at the acceleration limits through ``previous``), and after each
    re-fit, from the applied turn rate where the new path's limits admit it (a re-fit keeps
    the path's slope nearly the same), else from rest.
    """

    def __init__(self, scenario: Scenario) -> None:
        sensors, settings = scenario.sensors, scenario.settings
        super().__init__(
            scenario.controller,
            lambda controller, task: rule_for(scenario),
            hysteresis=sensors.distance.hysteresis,
            theta_stop=settings.theta_stop,
            feedback=scenario.feedback,
        )
        self.speed = ForwardSpeed(self.controller, self.coefficients)
        # After a re-fit the series of ForwardSpeed (about 10 ms to build) is rebuilt only when a
        # stretch needs it; single steps use the controller's closed form meanwhile.
        self.speed_stale = False
        self.all_coefficients: list[FloatArray] = []
        self.timing_limits = scenario.timing_limits() if scenario.timing == "time-optimal" else None
        #: The current segment's time-optimal schedule (None under the paper's law).
        self.timing: Schedule | None = None
        self._retime = False  # a re-fit since the last command: a new schedule is due

    def started(self, task: Task) -> None:
        """At the end of a reset: the forward speed's power series of the start fit's ``C``, the
        first entry of :attr:`all_coefficients`, and under the time-optimal timing the first
        schedule, from the start heading (goal frame, rad) at rest.

        Parameters
        ----------
        task : Task
            The run being started.
        """
        self.speed, self.speed_stale = ForwardSpeed(self.controller, self.coefficients), False
        self.all_coefficients = [self.coefficients]
        if self.timing_limits is not None:
            self.timing, self._retime = self._schedule(task.start[2] - self.goal.theta), False

    def heading_law(self, theta: float, readings: Readings) -> tuple[float, float]:
        """Eq. (3) under the paper's law; under the time-optimal timing the schedule's mean
        command over the coming period from ``theta`` (rad), its change from the applied
        command within the acceleration limits (m/s, rad/s; class docstring)."""
        if self.timing_limits is None:
            return super().heading_law(theta, readings)
        applied = readings.applied
        if self._retime or self.timing is None:
            self.timing, self._retime = self._schedule(theta, applied[1]), False
        return self.timing.sample_command(theta, readings.period, applied)

    def _schedule(self, theta: float, rate: float = 0.0) -> Schedule:
        """The time-optimal schedule of the current path from ``theta`` (rad) to the goal at
        rest, from the turn rate ``rate`` (rad/s) if its limits admit it, else from rest."""
        from ..core.timing import time_optimal  # compiled passes (numba): loaded when timed

        controller, limits = self.controller, self.timing_limits
        assert limits is not None
        args = (controller.basis, controller.terms, self.coefficients, theta, 0.0, limits)
        if rate != 0.0:
            try:
                return time_optimal(*args, start_rate=rate)
            except ParameterError:  # turning away from 0, or faster than the new path allows
                pass
        return time_optimal(*args)

    def forward_speed(self, theta: float) -> float:
        """``u1 = H(theta) C`` (eq. 3), m/s, at goal-frame heading ``theta`` (rad): from the power
        series of :class:`.forward_speed.ForwardSpeed`, or from the controller's closed form while
        the series is stale after a re-fit."""
        if self.speed_stale:
            return float(self.controller.command(theta, self.coefficients)[0])
        return self.speed.scalar(theta)

    def switched(self, theta: float) -> None:
        """After a switch of eq. (6) at goal-frame heading ``theta`` (rad): keeps the new segment's
        coefficients, builds its forward speed's series and, under the time-optimal timing, starts
        its schedule from rest and rewrites the switch's record with the speeds the schedule drove
        (eq. (6) scales them by the record's ratio ``u1_after / u1_before``)."""
        self.all_coefficients.append(self.coefficients)
        self.speed, self.speed_stale = ForwardSpeed(self.controller, self.coefficients), False
        if self.timing_limits is not None:
            self.timing, self._retime = self._schedule(theta), False  # from rest (class docs)
            # The record's speeds are eq. (3)'s at the gain a; the robot's were the schedule's,
            # and eq. (6) scales them by the same ratio.
            record = self.switches[-1]
            ratio = record.u1_after / record.u1_before if record.u1_before != 0.0 else 0.0
            self.switches[-1] = dataclasses.replace(
                record, u1_before=self._u1, u1_after=self._u1 * ratio
            )

    def refitted(self) -> None:
        """After a re-fit: the forward speed's series is stale (rebuilt when a stretch needs it),
        and under the time-optimal timing a new schedule is due at the next command."""
        self.speed_stale = True
        self._retime = self.timing_limits is not None
