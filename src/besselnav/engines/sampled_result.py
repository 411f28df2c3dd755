"""A sampled run through the loop as a :class:`besselnav.SimulationResult`: what every sampled
run of the engine (:mod:`.sampled`, :mod:`.sampled_planned`) returns, assembled in one place."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..controllers.fitted import SwitchRecord
from ..core.basis import FloatArray
from ..loop import KinematicPlant, LoopResult
from ..result import SimulationResult, SwitchEvent
from ..scenario import Scenario
from .hybrid import LocalProblem

#: The run ends, ``time_limit``, after this many times the ideal controller's time to theta_stop.
TIME_LIMIT_FACTOR = 10.0


def sampled_result(
    scenario: Scenario,
    problem: LocalProblem,
    record: LoopResult,
    plant: KinematicPlant,
    switches: Sequence[SwitchRecord],
    coefficients: Sequence[FloatArray],
    filtered: bool = False,
    closed_loop: dict[str, Any] | None = None,
    planned: dict[str, Any] | None = None,
) -> SimulationResult:
    """A sampled run through the loop as a :class:`besselnav.SimulationResult` (world frame):
    the loop's rows (goal frame), the controller's switches (eq. 6) at the true states the loop
    kept for them, and the coefficients of every piece."""
    goal, period = scenario.goal, 1.0 / scenario.settings.rate
    rows = record.samples
    world = goal.to_world(np.stack([rows["x"], rows["y"]], axis=-1))
    final_world = goal.to_world(np.array([plant.x, plant.y]))
    drive = scenario.drive
    states = {k: (x, y, theta) for k, x, y, theta in record.switch_states}
    events = []
    for switch in switches:
        x, y, theta = states[switch.k]
        point = np.array([x, y])
        hit = goal.to_world(point)
        events.append(
            SwitchEvent(
                t=switch.k * period,
                theta=theta + goal.theta,
                x=float(hit[0]),
                y=float(hit[1]),
                u1_before=switch.u1_before,
                u1_after=switch.u1_after,
                obstacle=problem.nearest_region(point),
                condition=switch.condition,
            )
        )
    return SimulationResult(
        scenario=scenario,
        engine="sampled",
        status=record.status,
        t=rows["t"],
        x=np.ascontiguousarray(world[:, 0]),
        y=np.ascontiguousarray(world[:, 1]),
        theta=rows["theta"] + goal.theta,
        u1=rows["u1"],
        u2=rows["u2"],
        clearance=rows["clearance"],
        segment=rows["segment"].astype(np.int_),
        events=tuple(events),
        coefficients=tuple(coefficients),
        final_t=record.steps * period,
        final_x=float(final_world[0]),
        final_y=float(final_world[1]),
        final_theta=plant.theta + goal.theta,
        final_distance=math.hypot(plant.x, plant.y),
        min_clearance=record.min_clearance,
        path_length=record.path_length,
        saturated_fraction=(None if drive is None else record.limited_steps / max(1, record.steps)),
        wheel_left=None if drive is None else rows["left"],
        wheel_right=None if drive is None else rows["right"],
        steps=record.steps,
        closed_loop=closed_loop,
        heading_reading=rows["reading"] + goal.theta if filtered else None,
        heading_estimate=rows["estimate"] + goal.theta if filtered else None,
        planned=planned,
    )


__all__ = ["TIME_LIMIT_FACTOR", "sampled_result"]
