"""The traced engines' runs as a :class:`besselnav.SimulationResult`: the hybrid loop's segments
(:mod:`besselnav.engines.hybrid`) and the planned mode's pieces
(:mod:`besselnav.engines.planned`), assembled in one place.

Each piece is a traced :class:`.hybrid.Segment` in its own frame (the goal's, or a planned
segment's via-pose), sampled uniformly in time (``samples`` shared by duration, at least 2 a
piece), turned into the world frame, with the forward speed of eq. (3) at its coefficients, the
turn rate ``a theta`` (``theta`` in the piece's frame) and the clearance to the scenario's
regions (world frame).  Under ``[controller] timing = "time-optimal"`` the pieces are first
put on their schedules' time axis, with the schedules' commands (:mod:`.timed_pieces`).  The
sampled engine's runs through the loop are assembled by :mod:`.sampled_result`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.obstacles import RegionSet
from ..result import SimulationResult, SwitchEvent
from ..scenario import Scenario
from .traced_pieces import Piece, Segment


def sample_counts(segments: list[Segment], total: int) -> list[int]:
    """Output samples per segment, ``total`` shared by duration (at least 2 each)."""
    # Samples follow time, which is uniform in log|theta|: where the heading decays.
    durations = np.array([s.t_end - s.t_start for s in segments])
    share = durations / durations.sum() if durations.sum() > 0 else np.ones(len(segments))
    return [max(2, round(total * f)) for f in share]


def traced_result(
    scenario: Scenario,
    engine: str,
    status: str,
    pieces: Sequence[Piece],
    events: Sequence[SwitchEvent],
    final_distance: float,
    planned: dict[str, Any] | None = None,
) -> SimulationResult:
    """The run of ``pieces`` (in order) as one result (module docstring).

    ``final_distance`` is the distance to the goal the run's status was decided by (m).  Without a
    piece (no segment could start) the robot stays at its start: two rows there, at rest.
    """
    controller = scenario.controller
    if scenario.timing == "time-optimal" and pieces:
        # Here: the timing's passes are compiled (numba), which the paper's runs do not load.
        from .timed_pieces import time_optimal_pieces

        pieces, events = time_optimal_pieces(scenario, pieces, events)
    world_map = RegionSet(scenario.regions)
    columns: dict[str, list[FloatArray]] = {k: [] for k in ("t", "x", "y", "th", "u1", "u2", "d")}
    index: list[FloatArray] = []
    counts = sample_counts([p.traced for p in pieces], scenario.settings.samples) if pieces else []
    for k, (piece, count) in enumerate(zip(pieces, counts, strict=True)):
        traced = piece.traced
        times = np.linspace(traced.t_start, traced.t_end, count)
        local, theta = traced.evaluate(times)
        world = piece.frame.to_world(local)
        columns["t"].append(times)
        columns["x"].append(world[:, 0])
        columns["y"].append(world[:, 1])
        columns["th"].append(theta + piece.frame.theta)
        if traced.commands is None:
            columns["u1"].append(controller.forward_speed(theta, traced.coefficients))
            columns["u2"].append(controller.a * theta)
        else:
            u1, u2 = traced.commands(theta)
            columns["u1"].append(u1)
            columns["u2"].append(u2)
        columns["d"].append(world_map.clearance(world))
        index.append(np.full(count, k))
    if pieces:
        last = pieces[-1]
        end = last.frame.to_world(last.traced.end_position)
        final = (last.traced.t_end, float(end[0]), float(end[1]))
        final_theta = last.traced.end_theta + last.frame.theta
        lowest = min(p.traced.min_clearance for p in pieces)
    else:  # no segment from the start: the robot stays where it is
        start = scenario.start
        final, final_theta = (0.0, start.x, start.y), start.theta
        rest = {
            "t": np.zeros(2),
            "x": np.full(2, start.x),
            "y": np.full(2, start.y),
            "th": np.full(2, start.theta),
            "u1": np.zeros(2),
            "u2": np.zeros(2),
            "d": world_map.clearance(np.tile(start.position, (2, 1))),
        }
        for key, values in rest.items():
            columns[key].append(np.asarray(values, dtype=np.float64))
        index.append(np.zeros(2))
        lowest = float(world_map.clearance(start.position))  # it never moved
    return SimulationResult(
        scenario=scenario,
        engine=engine,
        status=status,
        t=np.concatenate(columns["t"]),
        x=np.concatenate(columns["x"]),
        y=np.concatenate(columns["y"]),
        theta=np.concatenate(columns["th"]),
        u1=np.concatenate(columns["u1"]),
        u2=np.concatenate(columns["u2"]),
        clearance=np.concatenate(columns["d"]),
        segment=np.concatenate(index).astype(np.int_),
        events=tuple(events),
        coefficients=tuple(p.traced.coefficients for p in pieces),
        final_t=final[0],
        final_x=final[1],
        final_y=final[2],
        final_theta=final_theta,
        final_distance=final_distance,
        min_clearance=lowest,
        path_length=float(sum(p.traced.path_length for p in pieces)),
        planned=planned,
    )


def final_distance_of(scenario: Scenario, pieces: Sequence[Piece]) -> float:
    """The distance (m) from the last piece's end (or the start, without one) to the goal."""
    goal = scenario.goal
    if not pieces:
        return float(math.hypot(scenario.start.x - goal.x, scenario.start.y - goal.y))
    last = pieces[-1]
    end = last.frame.to_world(last.traced.end_position)
    return float(math.hypot(float(end[0]) - goal.x, float(end[1]) - goal.y))


__all__ = ["Piece", "Segment", "final_distance_of", "sample_counts", "traced_result"]
