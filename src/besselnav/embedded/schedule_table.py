"""The time-optimal schedule as the C export carries it (``besselnav export-c --timing
time-optimal``, docs/embedded.md): what a robot's processor needs to evaluate
:meth:`besselnav.core.timing.Schedule.sample_command` at each sample with no search.

:meth:`Schedule.sample_command` at a measured heading ``theta`` takes ``tau = time_at(theta)``,
the heading ``theta_at(tau + T)`` one period later and the path length ``S`` at both.  The
smallest data that reproduces it, for the period ``T`` compiled into the export:

* the rates ``|theta'_j|`` at the ``M + 1`` knots (:meth:`Schedule.table`): the knot of a heading
  comes from an arccos, as :func:`besselnav.core.timing.table_rate` finds it;
* the times ``t_j`` at the knots, ``M + 1`` numbers: ``time_at`` is then ``t_j`` plus the
  closed-form time into the interval (the rate is linear in time there);
* for each knot, the interval that holds ``t_j + T`` (``M + 1`` integers below 65,536): the
  interval of ``tau + T`` is at most :attr:`ScheduleTable.later_span` intervals after it
  (``t_j <= tau < t_(j+1)``), a bounded step instead of a search over the times;
* the Chebyshev series of ``S`` (about 34 coefficients), which the schedule itself evaluates.

The ``M + 1`` times cannot be recovered from the rates without a sum over the intervals, and the
interval of ``tau + T`` not without a search over the times: so the rates, the times and the
index table are each needed, and the series is the smallest form of ``S``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polyutils

from ..core.basis import FloatArray
from ..core.timing import Schedule

#: The index table's C type holds intervals up to this count.
MAX_INDEX = 65_535


@dataclass(frozen=True, slots=True, eq=False)
class ScheduleTable:
    """The arrays and constants of a schedule for one control ``period`` (s).

    Attributes
    ----------
    schedule : Schedule
        The schedule it was made from (goal frame).
    period : float
        s.
    start : (float, float)
        The goal-frame start position the schedule's path begins at, m.
    later : ndarray of int, shape (M + 1,)
        ``later[j]``: the interval ``i`` (``0 .. M - 1``) with ``t_i <= t_j + period < t_(i+1)``
        (the last one past the end).
    later_span : int
        The largest ``later[j + 1] - later[j]``: how many intervals past ``later[j]`` the
        interval of ``tau + period`` may lie, for ``tau`` in interval ``j``.
    path_offset, path_scale : float
        ``S(theta) = sum_k c_k T_k(path_offset + path_scale theta)``, the series' window map.
    end_command : (float, float)
        ``(u1, u2)`` at the end (m/s, rad/s), held past it: 0 for a segment that ends at rest.
    """

    schedule: Schedule
    period: float
    start: tuple[float, float]
    later: np.ndarray
    later_span: int
    path_offset: float
    path_scale: float
    end_command: tuple[float, float]

    @property
    def intervals(self) -> int:
        """``M``."""
        return int(self.schedule.knot_count - 1)

    @property
    def rates(self) -> FloatArray:
        """``|theta'|`` at the knots, rad/s, shape (M + 1,)."""
        return np.asarray(np.abs(self.schedule.rates))

    @property
    def path_coefficients(self) -> FloatArray:
        """The Chebyshev coefficients of ``S``, m."""
        return np.asarray(self.schedule.path_length.coef)

    def size_bytes(self, precision: str) -> int:
        """Bytes of the constant arrays in a build of ``precision``: rates, times and the series
        in ``bn_real`` (4 or 8 bytes), the index table in 2-byte integers."""
        real = 4 if precision == "float" else 8
        knots = self.intervals + 1
        return real * (2 * knots + self.path_coefficients.size) + 2 * knots


def schedule_table(schedule: Schedule, period: float, start: tuple[float, float]) -> ScheduleTable:
    """The C export's form of ``schedule`` for a loop of ``period`` (s).

    Raises
    ------
    ValueError
        If the schedule has more than :data:`MAX_INDEX` intervals.
    """
    intervals = schedule.knot_count - 1
    if intervals > MAX_INDEX:
        raise ValueError(f"at most {MAX_INDEX} intervals, got {intervals}")
    times = schedule.times
    # The interval of t_j + T, as Schedule.theta_at finds it (searchsorted, clipped).
    later = np.clip(np.searchsorted(times, times + period, side="right") - 1, 0, intervals - 1)
    offset, scale = polyutils.mapparms(schedule.path_length.domain, schedule.path_length.window)
    u1, u2 = schedule.commands(schedule.theta_end)
    return ScheduleTable(
        schedule=schedule,
        period=float(period),
        start=(float(start[0]), float(start[1])),
        later=later.astype(np.int64),
        later_span=int(np.max(np.diff(later))) if intervals > 1 else 0,
        path_offset=float(offset),
        path_scale=float(scale),
        end_command=(float(u1), float(u2)),
    )


def _array(name: str, kind: str, values: np.ndarray, literal: str) -> list[str]:
    """A C constant array, eight values a line."""
    lines = [f"static const {kind} {name}[{values.size}] = {{"]
    for first in range(0, values.size, 8):
        chunk = values[first : first + 8]
        text = ", ".join(literal.format(v) for v in chunk.tolist())
        lines.append(f"    {text},")
    lines.append("};")
    return lines


def render_schedule_header(table: ScheduleTable, precision: str) -> str:
    """The text of ``besselnav_schedule.h``: the arrays, included by ``besselnav_ctrl.c`` only."""
    suffix = "f" if precision == "float" else ""
    real = "{!r}" + suffix

    def reals(values: np.ndarray) -> np.ndarray:
        out = np.asarray(values, dtype=np.float64)
        if not np.all(np.isfinite(out)):  # pragma: no cover - a schedule is finite
            raise ValueError("internal: a schedule's table holds a non-finite number")
        return out

    knots = table.intervals + 1
    lines = [
        "/* besselnav_schedule.h: the time-optimal schedule of the first segment, generated by",
        " * `besselnav export-c --timing time-optimal` (besselnav.core.timing.Schedule), for",
        " * BN_PERIOD.  Included by besselnav_ctrl.c only; read-only data.",
        f" * {knots} knots; {table.size_bytes(precision)} bytes. */",
        "#ifndef BESSELNAV_SCHEDULE_H",
        "#define BESSELNAV_SCHEDULE_H",
        "",
        "/* |theta'| at knot j, rad/s (Schedule.table()[2:]) */",
        *_array("bn_schedule_rates", "bn_real", reals(table.rates), real),
        "",
        "/* time at knot j from the start, s */",
        *_array("bn_schedule_times", "bn_real", reals(table.schedule.times), real),
        "",
        "/* the interval holding (time at knot j) + BN_PERIOD */",
        *_array("bn_schedule_later", "unsigned short", table.later, "{:d}"),
        "",
        "/* S(theta), m: Chebyshev coefficients in BN_SCHEDULE_PATH_OFFSET + _SCALE theta */",
        *_array("bn_schedule_path", "bn_real", reals(table.path_coefficients), real),
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def schedule_macros(table: ScheduleTable, fmt: Callable[[float], str]) -> list[str]:
    """The ``#define`` lines of ``besselnav_ctrl.h`` for the schedule; ``fmt`` writes a number
    as a ``bn_real`` literal."""
    schedule = table.schedule
    limits = schedule.limits
    lines = [
        "/* The time-optimal schedule of the first segment (besselnav_schedule.h): from the",
        " * start below, bn_step holds the schedule's mean command over each period",
        " * (Schedule.sample_command); after a switch, the paper's law u2 = a theta. */",
        "#define BN_HAS_SCHEDULE 1",
        f"#define BN_SCHEDULE_INTERVALS {table.intervals}",
        f"#define BN_SCHEDULE_THETA_START {fmt(schedule.theta_start)}  /* rad, goal frame */",
        f"#define BN_SCHEDULE_THETA_END {fmt(schedule.theta_end)}",
        f"#define BN_SCHEDULE_X {fmt(table.start[0])}  /* the start it was computed for, m */",
        f"#define BN_SCHEDULE_Y {fmt(table.start[1])}",
        f"#define BN_SCHEDULE_TOTAL_TIME {fmt(schedule.total_time)}  /* s */",
        f"#define BN_SCHEDULE_LATER_SPAN {table.later_span}",
        f"#define BN_SCHEDULE_PATH_TERMS {table.path_coefficients.size}",
        f"#define BN_SCHEDULE_PATH_OFFSET {fmt(table.path_offset)}",
        f"#define BN_SCHEDULE_PATH_SCALE {fmt(table.path_scale)}",
        f"#define BN_SCHEDULE_END_U1 {fmt(table.end_command[0])}  /* held past the end */",
        f"#define BN_SCHEDULE_END_U2 {fmt(table.end_command[1])}",
    ]
    for name, value in (
        ("ACCELERATION", limits.max_acceleration),
        ("TURN_ACCELERATION", limits.max_turn_acceleration),
    ):
        finite = math.isfinite(value)
        lines.append(f"#define BN_SCHEDULE_HAS_MAX_{name} {int(finite)}")
        if finite:
            lines.append(f"#define BN_SCHEDULE_MAX_{name} {fmt(value)}")
    return lines


__all__ = [
    "MAX_INDEX",
    "ScheduleTable",
    "render_schedule_header",
    "schedule_macros",
    "schedule_table",
]
