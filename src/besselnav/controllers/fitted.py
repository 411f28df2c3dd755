"""Bessel's controller on the start fit's segment, with a reflex at contact: the paper's robot.

At reset it fits ``C(0)`` to the start pose in the goal's frame, ``G(theta0) C = X0`` (eq. 1),
and chooses its heading gain ``a``; at every sample, at the heading it reads
``theta = heading - theta_goal``:

1. with the feedback re-fit (:class:`besselnav.core.feedback.Feedback`), a position fix that is
   off the prediction ``G(theta) C`` by more than the tolerance re-fits ``C`` to it;
2. its reflex judges the distance reading (:class:`.reflex.ContactReflex`: the contact rule of
   :mod:`besselnav.avoidance.contact` and, at a contact that switches, the switching law of
   eq. (6) under the run's boundary rule, the paper's or the guarded one);
3. it commands eq. (3), ``(u1, u2) = (H(theta) C, a theta)``.

Two configurations are the package's: the sampled engine's robot
(:class:`besselnav.engines.sampled.SampledBessel`; the scenario's gain and rule, its sensors'
hysteresis, the run ended by the loop when the true heading settles) and the benchmark's ``bessel``
(:mod:`besselnav.bench.controllers.bessel`: a goal-heading rule, a gain from the limits, a contact
margin, its own ending at ``theta_stop``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.basis import FloatArray
from ..core.controller import BesselController
from ..core.feedback import Feedback
from ..core.frames import Goal
from ..loop.protocols import Task
from ..loop.sensors import Readings
from .reflex import ContactReflex, Rule

#: Relative excess of a commanded speed over the limit counted as over it (rounding is not).
SPEED_SLACK = 1e-9
#: ``rule(controller, task)``: the boundary rule of one run, for the controller as it was reset.
RuleFactory = Callable[[BesselController, Task], Rule]


@dataclass(frozen=True)
class SwitchRecord:
    """One switch of eq. (6) as the controller made it: sample ``k``, the heading it measured
    (goal frame, rad), its forward speed before and after (m/s), and the condition number of the
    system it solved."""

    k: int
    theta: float
    u1_before: float
    u1_after: float
    condition: float


class FittedBessel:
    """Bessel's controller on its start fit, with a reflex at contact (module docstring).

    Parameters
    ----------
    controller : BesselController
        Its terms, ``beta`` and basis, and its gain ``a`` unless ``gain`` chooses one.
    rule : callable
        ``rule(controller, task)``: the boundary rule of a run (:class:`.reflex.Rule`).
    hysteresis : float
        m: the contact rule's (the distance sensor's).
    margin : float
        m: the reflex judges ``reading - margin`` (the regions grown by it).
    theta_stop : float
        rad: where ``|theta|`` ends the run ``stopped`` if ``stops`` (else the loop's business).
    stops : bool
        End ``stopped`` at ``|theta| <= theta_stop`` (measured), as a robot with no one to tell
        it the run is over.
    feedback : Feedback or None
        The re-fit to position fixes (needs the ``position`` sensor).
    """

    name = "bessel"
    map_given = False

    def __init__(
        self,
        controller: BesselController,
        rule: RuleFactory,
        hysteresis: float = 0.0,
        margin: float = 0.0,
        theta_stop: float = 1e-4,
        stops: bool = False,
        feedback: Feedback | None = None,
    ) -> None:
        # Fits C: the path the start pose leaves on, whatever gain time_scale gives it later.
        self.path_model = controller
        self.controller = controller
        self.rule = rule
        self.hysteresis, self.margin = hysteresis, margin
        self.theta_stop, self.stops = theta_stop, stops
        self.feedback = feedback if feedback is not None and feedback.refit else None
        self.goal = Goal()
        self.coefficients: FloatArray = np.zeros(controller.terms)
        self.reflex = ContactReflex(rule(controller, _NO_TASK), hysteresis)
        self.ending: str | None = None
        self.switches: list[SwitchRecord] = []
        self.refit_times: list[float] = []
        #: The number of segments driven less one (each switch starts a new one).
        self.segment_index = 0
        #: Whether the last sample had an event of the controller's (a switch, a re-fit, a
        #: reversal not yet in effect).
        self.eventful = False
        self._u1 = 0.0

    @property
    def sensors(self) -> tuple[str, ...]:
        """The sensors it reads: heading and distance, and position with the feedback re-fit."""
        return ("heading", "distance", "position") if self.feedback else ("heading", "distance")

    @property
    def a(self) -> float:
        """The heading gain of the current run, 1/s."""
        return self.controller.a

    # -- a run ----------------------------------------------------------------------------------

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task``: the switches, re-fits and segment count cleared, the goal
        (:meth:`goal_heading`) set, ``C(0)`` fitted to the start pose in the goal's frame (eq. 1),
        the gain chosen (:meth:`time_scale`) and the reflex built with the run's boundary rule; then
        :meth:`started`.  With ``stops``, a start heading within ``theta_stop`` (rad) of the goal's
        ends the run ``stopped`` at once (eq. (3) could not turn it).

        Parameters
        ----------
        task : Task
            The run's start pose, goal (a goal heading is needed) and limits.
        """
        self.ending = None
        self.switches, self.refit_times = [], []
        self.segment_index, self.eventful, self._u1 = 0, False, 0.0
        theta = task.start[2]
        goal_theta = self.goal_heading(task)
        if self.stops and abs(theta - goal_theta) <= self.theta_stop:
            # The start heading already is the goal's: eq. (3) cannot turn (u2 = a theta = 0).
            self.goal = Goal(task.goal[0], task.goal[1], theta)
            self.ending = "stopped"
            return
        self.goal = Goal(task.goal[0], task.goal[1], goal_theta)
        local = self.goal.to_goal_frame(np.array(task.start[:2]))
        x, y = float(local[0]), float(local[1])
        self.coefficients = self.path_model.fit(x, y, theta - goal_theta)
        self.controller = self.time_scale(task, theta - goal_theta, self.coefficients)
        self.reflex = ContactReflex(self.rule(self.controller, task), self.hysteresis)
        self.started(task)

    def goal_heading(self, task: Task) -> float:
        """The goal heading, rad: the task's (the sampled engine gives one)."""
        assert task.goal_theta is not None, "a goal heading is needed"
        return task.goal_theta

    def time_scale(self, task: Task, theta0: float, coefficients: FloatArray) -> BesselController:
        """The controller with the run's gain ``a``: as given."""
        return self.controller

    def started(self, task: Task) -> None:
        """Called at the end of :meth:`reset` (a configuration's own preparations)."""

    def applied(self, k: int, v: float, command_v: float) -> None:
        """The speed the robot moved at over sample ``k``: the reflex waits for a switch's
        reversal to take effect."""
        if self.reflex.applied(k, v, self._u1):
            self.eventful = True

    def compute_command(self, readings: Readings) -> tuple[float, float]:
        """The command at the sample of ``readings`` (module docstring): a re-fit to a position fix
        off the prediction, the reflex's judgement of ``distance - margin`` (a switch of eq. (6), or
        an ending), then :meth:`heading_law`; ``(0, 0)`` once the run has an ending (``stopped`` at
        ``|theta| <= theta_stop`` with ``stops``, or the reflex's).

        Parameters
        ----------
        readings : Readings
            The sample's readings: its heading (rad) and distance (m) are needed, its position fix
            (m) is used with the feedback re-fit.

        Returns
        -------
        tuple of float
            ``(u1, u2)``: forward speed, m/s, and turn rate, rad/s.
        """
        heading = readings.heading
        assert heading is not None and readings.distance is not None
        self.eventful = False
        theta = heading - self.goal.theta
        if self.ending is not None:
            return 0.0, 0.0
        if self.stops and abs(theta) <= self.theta_stop:
            self.ending = "stopped"
            return 0.0, 0.0
        if self.feedback is not None and readings.position is not None:
            self._refit(readings, theta)
        reading = readings.distance - self.margin
        reaction = self.reflex.judge(readings.k, reading, theta, self.coefficients,
                                     len(self.switches), readings.applied[0])  # fmt: skip
        if reaction.ending is not None:
            self.ending = reaction.ending
            return 0.0, 0.0
        if reaction.solution is not None:
            self._switch(readings.k, theta, reaction.solution.coefficients,
                         reaction.solution.condition)  # fmt: skip
        u1, u2 = self.heading_law(theta, readings)
        self._u1 = u1
        return u1, u2

    def heading_law(self, theta: float, readings: Readings) -> tuple[float, float]:
        """The command ``(u1, u2)`` (m/s, rad/s) at goal-frame heading ``theta`` (rad): eq. (3),
        ``(H(theta) C, a theta)``; a configuration may drive the same path at another pace."""
        return self.forward_speed(theta), self.controller.a * theta  # eq. (3)

    def forward_speed(self, theta: float) -> float:
        """``u1 = H(theta) C`` (eq. 3), m/s."""
        return float(self.controller.command(theta, self.coefficients)[0])

    def _switch(self, k: int, theta: float, after: FloatArray, condition: float) -> None:
        controller, before = self.controller, self.coefficients
        self.switches.append(
            SwitchRecord(
                k,
                theta,
                float(controller.forward_speed(theta, before)),
                float(controller.forward_speed(theta, after)),
                condition,
            )
        )
        self.coefficients = after
        self.segment_index += 1
        self.eventful = True
        self.switched(theta)

    def switched(self, theta: float) -> None:
        """Called after each switch, at goal-frame heading ``theta`` (a configuration's hook)."""

    def _refit(self, readings: Readings, theta: float) -> None:
        """Re-fit ``C`` to the position fix where it is off the prediction by more than the
        tolerance (:class:`besselnav.core.feedback.Feedback`)."""
        feedback, controller = self.feedback, self.controller
        assert feedback is not None and readings.position is not None
        if not abs(theta) > self.theta_stop:
            return
        mx, my = readings.position
        goal = self.goal
        if (goal.x, goal.y, goal.theta) != (0.0, 0.0, 0.0):  # the fix is in the run's frame
            mx, my = (float(c) for c in goal.to_goal_frame(np.array([mx, my])))
        predicted = controller.position(theta, self.coefficients)
        if math.hypot(mx - predicted[0], my - predicted[1]) <= feedback.tolerance:
            return
        # After a switch a re-fit keeps the speed too, or it would forget the reversal and fit
        # the start's kind of path, back into the region (docs/hardware.md).
        self.coefficients = controller.refit(
            mx, my, theta, self.coefficients, self.segment_index > 0
        )
        self.refit_times.append(readings.k * readings.period)
        self.refitted()
        self.eventful = True

    def refitted(self) -> None:
        """Called after each re-fit (a configuration's hook)."""

    def counters(self) -> dict[str, int]:
        """The run's switches and re-fits so far: ``{"switches": n, "refits": m}``."""
        return {"switches": len(self.switches), "refits": len(self.refit_times)}


class _NoTask:
    """The task before the first reset: none (the rule built then is replaced at reset)."""


_NO_TASK: Task = _NoTask()  # type: ignore[assignment]
