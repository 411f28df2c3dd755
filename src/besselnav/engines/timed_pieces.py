"""The analytic and ode engines' runs under ``[controller] timing = "time-optimal"``.

A traced piece's path is a function of the heading alone (docs/timing.md, "The law"): the
engines trace it under the paper's law ``theta' = a theta``, whose clock only tells where along
the path a time falls.  This module keeps every traced piece as it is and gives it the time axis
and the commands of its time-optimal schedule (:func:`besselnav.core.timing.time_optimal`,
within :meth:`besselnav.Scenario.timing_limits`): the sample at time ``t`` of the retimed piece
is the traced sample at the heading ``theta_at(t)`` of the schedule, and its commands are the
schedule's ``(f theta', theta')`` there.

The ends of the pieces:

* a piece that ends at ``theta_stop`` (the goal reached) is scheduled from rest to the goal heading
  ``0`` at rest and ends at the schedule's ``time_at(theta_stop)``;
* every other piece (one that ends at a switch of eq. (6), a planned hand-over, a re-plan or the
  run's end) arrives at rest at its end heading, and the next piece starts from rest
  (``start_rate = 0``).  At a switch this is not a choice: eq. (6) gives the path after it a
  slope ``f`` that is ``beta`` times the one before at the switch heading (the forward speed
  reverses), so at any non-zero ``theta'`` the forward speed ``u1 = f theta'`` would jump, which
  no acceleration limit allows.  At a planned hand-over it is a simplification (the two
  segments' ``f`` differ there, so ``u1`` stays continuous only at rest, unless the planner
  matched them), which costs time and keeps every limit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ..core.basis import FloatArray
from ..core.timing import Schedule, TimingLimits, time_optimal
from ..result import SwitchEvent
from ..scenario import Scenario
from .traced_pieces import Piece, Segment

#: Headings (rad) to ``(u1, u2)`` (m/s, rad/s), or to goal-frame positions and headings.
_Commands = Callable[[FloatArray], tuple[FloatArray, FloatArray]]
_Evaluate = _Commands

#: A piece whose end heading is within this share of ``theta_stop`` reached the goal (the ode
#: engine's heading at its last time is ``theta_stop`` to its tolerances).
ARRIVAL_SHARE = 1e-6


def time_optimal_pieces(
    scenario: Scenario, pieces: Sequence[Piece], events: Sequence[SwitchEvent]
) -> tuple[list[Piece], list[SwitchEvent]]:
    """``pieces`` on the time axis of their time-optimal schedules, one after the other from
    ``t = 0``, and ``events`` at the retimed times of the piece ends they happened at (module
    docstring)."""
    limits = scenario.timing_limits()
    theta_stop = scenario.settings.theta_stop
    clock = 0.0
    timed: list[Piece] = []
    ends_before, ends_after = [pieces[0].traced.t_start], [0.0]
    for piece in pieces:
        traced = piece.traced
        segment = _retimed(scenario, traced, clock, limits, theta_stop)
        timed.append(dataclasses.replace(piece, traced=segment))
        clock = segment.t_end
        ends_before.append(traced.t_end)
        ends_after.append(clock)
    retimed_events = [
        dataclasses.replace(event, t=float(np.interp(event.t, ends_before, ends_after)))
        for event in events
    ]
    return timed, retimed_events


def _retimed(
    scenario: Scenario, traced: Segment, clock: float, limits: TimingLimits, theta_stop: float
) -> Segment:
    """``traced`` from time ``clock`` on its schedule's time axis."""
    controller = scenario.controller
    theta_start = float(traced.evaluate(np.array([traced.t_start]))[1][0])
    theta_end = traced.end_theta
    if not abs(theta_end) < abs(theta_start) or traced.t_end <= traced.t_start:
        # A piece that did not move (a hit at its start): it takes no time.
        return dataclasses.replace(
            traced,
            t_start=clock,
            t_end=clock,
            evaluate=_at_rest(traced),
            commands=_no_commands,
        )
    arrives = not traced.hit and abs(theta_end) <= theta_stop * (1.0 + ARRIVAL_SHARE)
    schedule = time_optimal(
        controller.basis,
        controller.terms,
        traced.coefficients,
        theta_start,
        0.0 if arrives else theta_end,
        limits,
    )
    duration = float(schedule.time_at(theta_end)) if arrives else schedule.total_time
    a, t_traced = controller.a, traced.t_start

    def evaluate(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        theta = schedule.theta_at(np.asarray(times) - clock)
        # The traced clock of the paper's law, theta = theta_start exp(a (t - t_start)).
        with np.errstate(divide="ignore"):
            traced_times = t_traced + np.log(np.abs(theta) / abs(theta_start)) / a
        return traced.evaluate(np.clip(traced_times, traced.t_start, traced.t_end))

    return dataclasses.replace(
        traced,
        t_start=clock,
        t_end=clock + duration,
        evaluate=evaluate,
        commands=_commands_of(schedule),
    )


def _commands_of(schedule: Schedule) -> _Commands:
    def commands(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        return schedule.commands(theta)

    return commands


def _at_rest(traced: Segment) -> _Evaluate:
    def evaluate(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        return traced.evaluate(np.full(np.shape(times), traced.t_start))

    return evaluate


def _no_commands(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    zeros = np.zeros(np.shape(theta))
    return zeros, zeros.copy()


__all__ = ["ARRIVAL_SHARE", "time_optimal_pieces"]
