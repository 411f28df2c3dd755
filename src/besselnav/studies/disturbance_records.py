"""The disturbance study's records: its variants and kinds, each run, each point, the whole study.

:mod:`besselnav.studies.disturbance` runs the study (what each kind of disturbance and each
variant means for a scenario, and the runs); this module holds what it returns, with the
aggregation over seeds (median, smallest, largest final distance to the goal), the Markdown table
and the JSON layout.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as check
from ..core.feedback import FEEDBACK_MODES
from ..core.sensors import PositionSensor
from ..scenario import Scenario


@dataclass(frozen=True, slots=True)
class Variant:
    """One way of running the controller: its feedback and its heading filter.

    Parameters
    ----------
    feedback : str
        ``[controller] feedback``: ``"none"`` (the paper's open loop) or ``"refit"``.
    heading_filter : str
        ``[sensors.heading] filter``: ``"none"`` (the raw reading) or a filter's name.
    """

    feedback: str
    heading_filter: str = "none"

    def __post_init__(self) -> None:
        if self.feedback not in FEEDBACK_MODES:
            known = ", ".join(repr(m) for m in FEEDBACK_MODES)
            raise check.ParameterError(
                "variant.feedback", f"must be one of {known}, got {self.feedback!r}"
            )

    @property
    def label(self) -> str:
        """One line for people, e.g. ``"feedback refit, filter kalman"``."""
        return f"feedback {self.feedback}, filter {self.heading_filter}"

    def to_dict(self) -> dict[str, str]:
        """``{"feedback": ..., "filter": ...}``."""
        return {"feedback": self.feedback, "filter": self.heading_filter}


@dataclass(frozen=True, slots=True)
class Kind:
    """A kind of disturbance: its name, what its size is, and the sizes run unless told."""

    name: str
    size: str
    unit: str
    default_sizes: tuple[float, ...]


#: The kinds of disturbance, by name.  ``drift``'s default sizes are displacements over the
#: undisturbed run (m), turned into speeds by dividing by its time.
KINDS = {
    "slip": Kind("slip", "wheel slip noise, std of e", "", (0.005, 0.01, 0.02, 0.05, 0.1)),
    "kick": Kind("kick", "position kick at mid-run", "m", (0.001, 0.003, 0.01, 0.03, 0.1, 0.3)),
    "drift": Kind("drift", "drift speed", "m/s", (0.001, 0.003, 0.01, 0.03, 0.1, 0.3)),
    "heading": Kind("heading", "heading noise, std", "rad", (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3)),
}


#: Prefixes of the sizes in the table, largest first.
_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))


def readable_size(value: float, unit: str) -> str:
    """``value`` in ``unit`` to three digits, with the prefix that puts it at 1 or more
    (``1.00975e-08`` m/s reads ``10.1 nm/s``, ``0.005`` rad ``5 mrad``); plain without a unit."""
    if not unit:
        return f"{value:.3g}"
    if value == 0.0:
        return f"0 {unit}"
    scale, prefix = next(((s, p) for s, p in _PREFIXES if abs(value) >= s), _PREFIXES[-1])
    return f"{value / scale:.3g} {prefix}{unit}"


@dataclass(frozen=True, slots=True)
class StudyRun:
    """One run of the study: what was applied and where the robot ended.

    ``kind`` is ``"none"`` (size 0) for the undisturbed runs.  ``seconds`` is measured (this
    machine's wall time for the run); every other field is computed and repeats exactly.
    """

    kind: str
    size: float
    feedback: str
    heading_filter: str
    seed: int
    status: str
    final_distance: float
    final_x: float
    final_y: float
    final_t: float
    steps: int
    switches: int
    refits: int
    seconds: float

    @property
    def variant(self) -> Variant:
        """The run's :class:`Variant` (its feedback and heading filter)."""
        return Variant(self.feedback, self.heading_filter)

    def to_dict(self) -> dict[str, Any]:
        """Every field by name, ``heading_filter`` as ``filter`` (SI units)."""
        data = {field.name: getattr(self, field.name) for field in dataclasses.fields(self)}
        data["filter"] = data.pop("heading_filter")
        return data


@dataclass(frozen=True, slots=True)
class StudyPoint:
    """The runs of one kind, size and variant over the seeds: final distances to the goal, m."""

    kind: str
    size: float
    variant: Variant
    median: float
    minimum: float
    maximum: float
    refits_median: float
    statuses: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        """Its fields as JSON-ready data, the variant's keys inline, ``minimum`` and ``maximum``
        as ``min`` and ``max`` (m)."""
        return {
            "kind": self.kind,
            "size": self.size,
            **self.variant.to_dict(),
            "median": self.median,
            "min": self.minimum,
            "max": self.maximum,
            "refits_median": self.refits_median,
            "statuses": self.statuses,
        }


def summarise(kind: str, size: float, variant: Variant, runs: Sequence[StudyRun]) -> StudyPoint:
    """The point of ``runs`` (one per seed, all of this kind, size and variant)."""
    finals = np.array([run.final_distance for run in runs])
    statuses: dict[str, int] = {}
    for run in runs:
        statuses[run.status] = statuses.get(run.status, 0) + 1
    return StudyPoint(
        kind,
        size,
        variant,
        float(np.median(finals)),
        float(finals.min()),
        float(finals.max()),
        float(np.median([run.refits for run in runs])),
        dict(sorted(statuses.items())),
    )


@dataclass(frozen=True, slots=True)
class DisturbanceStudy:
    """Every run of a study and how it was configured; :meth:`points` aggregates over seeds."""

    scenario: Scenario
    sizes: dict[str, tuple[float, ...]]
    variants: tuple[Variant, ...]
    seeds: tuple[int, ...]
    position_sensor: PositionSensor
    refit_tolerance: float
    kick_time: float
    undisturbed: tuple[StudyRun, ...]
    runs: tuple[StudyRun, ...]

    @property
    def kinds(self) -> tuple[str, ...]:
        """The names of the kinds of disturbance run, in the order of ``sizes``."""
        return tuple(self.sizes)

    def runs_of(self, kind: str, size: float, variant: Variant) -> list[StudyRun]:
        """The runs (one per seed) of one point; ``kind="none"`` for the undisturbed ones."""
        pool = self.undisturbed if kind == "none" else self.runs
        return [r for r in pool if r.kind == kind and r.size == size and r.variant == variant]

    def points(self) -> list[StudyPoint]:
        """Per kind, size and variant (in that order): the final distances over the seeds."""
        return [
            summarise(kind, size, variant, self.runs_of(kind, size, variant))
            for kind, sizes in self.sizes.items()
            for size in sizes
            for variant in self.variants
        ]

    def baselines(self) -> list[StudyPoint]:
        """Per variant: the undisturbed runs over the seeds (the floor of its curves)."""
        return [summarise("none", 0.0, v, self.runs_of("none", 0.0, v)) for v in self.variants]

    def astray(self) -> list[StudyRun]:
        """The runs that ended farther from the goal than the robot started: a re-fit late in
        a run, near ``theta = 0``, fits huge coefficients, and the robot can be sent hundreds
        of metres off before the run ends (``precision_lost``, ``time_limit``; docs/hardware.md)."""
        start, goal = self.scenario.start, self.scenario.goal
        away = math.hypot(start.x - goal.x, start.y - goal.y)
        return [r for r in self.undisturbed + self.runs if r.final_distance > away]

    def astray_note(self) -> str | None:
        """One sentence on :meth:`astray`'s runs (None without any): how many, their statuses,
        the farthest, and the points they belong to."""
        runs = sorted(self.astray(), key=lambda r: -r.final_distance)
        if not runs:
            return None
        start, goal = self.scenario.start, self.scenario.goal
        away = math.hypot(start.x - goal.x, start.y - goal.y)
        statuses: dict[str, int] = {}
        for run in runs:
            statuses[run.status] = statuses.get(run.status, 0) + 1
        ended = ", ".join(f"{name} {count}" for name, count in sorted(statuses.items()))
        where = "; ".join(
            f"{r.final_distance:.3g} m ({r.kind} {self._size(r)}, feedback {r.feedback}, "
            f"filter {r.heading_filter}, seed {r.seed}, {r.status})"
            for r in runs[:3]
        )
        more = f"; {len(runs) - 3} more in study.json" if len(runs) > 3 else ""
        refits = sum(r.feedback == "refit" for r in runs)
        why = (
            " A re-fit late in a run, near theta = 0, fits huge coefficients and can send the "
            "robot far off (docs/hardware.md)."
            if refits
            else ""
        )
        return (
            f"{len(runs)} of {len(self.runs) + len(self.undisturbed)} runs ended farther from "
            f"the goal than the start ({away:.3g} m): {ended}; {where}{more}.{why}"
        )

    def _size(self, run: StudyRun) -> str:
        kind = KINDS.get(run.kind)
        return readable_size(run.size, kind.unit) if kind else "0"

    def to_dict(self) -> dict[str, Any]:
        """The study as JSON-ready data (SI units): settings, every run, the points."""
        return {
            "settings": {
                "sizes": {kind: list(sizes) for kind, sizes in self.sizes.items()},
                "variants": [variant.to_dict() for variant in self.variants],
                "seeds": list(self.seeds),
                "engine": "sampled",
                "rate": self.scenario.settings.rate,
                "position_sensor": self.position_sensor.to_dict(),
                "refit_tolerance": self.refit_tolerance,
                "kick": {"t": self.kick_time, "direction": "world x"},
                "drift": {"direction": "world x"},
            },
            "undisturbed": [run.to_dict() for run in self.undisturbed],
            "runs": [run.to_dict() for run in self.runs],
            "points": [point.to_dict() for point in self.baselines() + self.points()],
        }

    def table(self) -> str:
        """The points as a Markdown table (final distances in metres), undisturbed rows first."""
        header = (
            "disturbance",
            "size",
            "feedback",
            "filter",
            "median [m]",
            "min [m]",
            "max [m]",
            "re-fits",
            "statuses",
        )
        rows = [header, ("---",) * len(header)]
        duration = 2.0 * self.kick_time  # the undisturbed run's time, s
        for point in self.baselines() + self.points():
            kind = KINDS.get(point.kind)
            size = readable_size(point.size, kind.unit) if kind else "0"
            if point.kind == "drift":
                size += f" ({readable_size(point.size * duration, 'm')} over the run)"
            rows.append(
                (
                    point.kind if kind else "none",
                    size,
                    point.variant.feedback,
                    point.variant.heading_filter,
                    f"{point.median:.3g}",
                    f"{point.minimum:.3g}",
                    f"{point.maximum:.3g}",
                    f"{point.refits_median:g}",
                    ", ".join(f"{name} {count}" for name, count in point.statuses.items()),
                )
            )
        return "\n".join("| " + " | ".join(row) + " |" for row in rows)
