"""The one per-sample loop: sense, command, move, check for contact.

At sample ``k`` (time ``t_k = k T``, ``T = 1 / rate``) :meth:`LoopRun.step`

1. lets the plant apply what acts before the sensors read (kicks: :meth:`.plants.Plant.disturb`);
2. has every sensor of the run read the plant's true state and the world (:mod:`.sensors`) into
   the sample's readings;
3. calls the controller (:meth:`.protocols.Controller.compute_command`), timing that call alone
   (``time.perf_counter_ns``, or the settings' ``clock``); a controller that sets its own
   ``ending`` ends the run with that status before its command is applied;
4. has the plant carry out the command over one period (with a ``latency``, the command in force:
   :mod:`.settings`): the limits of
   :class:`.limits.MotionLimits`, then any slip (:meth:`.plants.Plant.actuate`); tells a controller
   that asks (:class:`.protocols.Notified`) what was carried out;
5. keeps the sample's row (every ``record_every``-th sample, and at a switch of the controller's
   segment the row before it as well), moves the plant over the period (:meth:`.plants.Plant.move`),
   and checks the arc it drove for a collision *between* the samples
   (:mod:`.collision`: deferred or immediate, to the depth tolerance); a plant that reports its
   own contacts (``reports_contact``: :class:`besselnav.physics.plant.MujocoPlant`, whose body
   meets the obstacles' geometry) decides the collision instead, at its first ``contact``.

Before every sample the run's endings (:mod:`.endings`) are asked in order; after it, an
immediate collision check that found an entry ends the run ``collision`` where the settings say
so, and a state that left double precision's range ends it ``precision_lost`` on the last state
in range (``guard_range``: re-fits near ``theta = 0`` can ask for speeds without bound).

Every call's compute time is kept (a call longer than the period has missed its deadline);
under a ``latency`` a command acts only from the first sample boundary at or after it is ready,
the command in force held until then (:mod:`.settings` gives the whole rule).

A controller may offer a faster way through the samples (:class:`Schedule`: Bessel's controller
computes whole stretches between events as arrays, from its closed form): :func:`run` then hands
the run to it, and it takes the samples in which something happens by :meth:`LoopRun.step`
(never with a latency: the schedules compute commands that act at once).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..core.obstacles import RegionSet, shrunk
from .collision import ImmediateCheck, LowestClearance, of_points
from .plants import Plant
from .protocols import Controller, Task
from .recorder import Rows
from .result import LoopResult
from .sensors import Readings, Sample, Sensor
from .settings import (
    DELAY_ROUNDING,
    REPORT_TOLERANCE,
    Latency,
    LoopSettings,
    check_latency,
    delay_samples,
)

#: Samples between two progress reports of a run stepped sample by sample (about 0.1 s of
#: Python's work; the closed-form stretches report at their own chunks).
PROGRESS_EVERY = 1 << 12
#: A state beyond this magnitude has left double precision's useful range (``guard_range``).
STATE_LIMIT = 1e100


class Schedule(Protocol):
    """A faster way through a run's samples, offered by its controller (``controller.schedule``)."""

    def applies(self, run: LoopRun) -> bool:
        """Whether it can take this run (its plant, sensors and world)."""
        ...

    def __call__(self, run: LoopRun) -> str:
        """Take the run to its end; the status it ends with."""
        ...


@dataclass
class _Kept:
    """A state to end on if the next advance leaves double precision's range."""

    k: int
    pose: tuple[float, float, float]
    held: tuple[float, float]
    sent: object
    path_length: float
    rows: int


@dataclass
class LoopRun:
    """One run's state: the parts, the sample index, the rows, the metrics (module docstring)."""

    plant: Plant
    sensors: Sequence[Sensor]
    controller: Controller
    world: RegionSet
    settings: LoopSettings
    progress: Callable[[float], None] | None = None
    k: int = 0
    rows: Rows = field(default_factory=Rows)
    path_length: float = 0.0
    limited_steps: int = 0
    near_time: float = 0.0
    effort: float = 0.0
    variation: float = 0.0
    calls: list[int] = field(default_factory=list)
    #: ``(k, x, y, theta)``: the true state at every sample where the controller switched.
    switch_states: list[tuple[int, float, float, float]] = field(default_factory=list)
    #: Whether the last step had an event (a disturbance, an active limit, the controller's).
    eventful: bool = False
    kept: _Kept | None = None
    #: With a latency: the command in force (held until the next one acts), and the next one with
    #: the sample it acts at (None: the controller is free to be called).
    in_force: tuple[float, float] = (0.0, 0.0)
    pending: tuple[int, tuple[float, float]] | None = None
    #: m: by how much the world's regions were grown (``task.robot_radius``); a footprint is
    #: judged against the regions less this (:mod:`.footprint`).
    robot_radius: float = 0.0

    def __post_init__(self) -> None:
        settings = self.settings
        self.period = settings.period
        self.has_regions = bool(self.world.regions)
        # What the collision check judges: the point among the regions, or the footprint at the
        # pose among the obstacles they were grown from.
        footprint = settings.footprint
        if footprint is None:
            judged, reach = of_points(self.world.clearance), 0.0
            self.obstacles = self.world
        else:
            regions = self.world.regions
            self.obstacles = RegionSet(tuple(shrunk(r, self.robot_radius) for r in regions))

            def judged(points: np.ndarray, headings: np.ndarray) -> np.ndarray:
                return footprint.clearance(self.obstacles, points[:, 0], points[:, 1], headings)

            reach = footprint.reach
        self.check: ImmediateCheck | LowestClearance
        if settings.collision == "deferred":
            self.check = LowestClearance(judged, self.period, settings.depth_tolerance, reach)
        else:
            self.check = ImmediateCheck(
                judged, self.period, settings.report_tolerance, settings.depth_tolerance, reach
            )
        # What the controller and the sensors ask of the loop, looked up once.
        self.notify = getattr(self.controller, "applied", None)
        self.noting = [s.note_sent for s in self.sensors if hasattr(s, "note_sent")]
        self.segmented = hasattr(self.controller, "segment_index")
        self.reports_events = hasattr(self.controller, "eventful")
        self.segment = float(getattr(self.controller, "segment_index", 0))
        # A plant that reports its own contacts (a physics plant's body against the obstacles'
        # geometry) decides the collision: the first contact it reports.
        self.contacts = bool(getattr(self.plant, "reports_contact", False))
        self.clearance_here = self.clearance_at(self.plant.x, self.plant.y)
        self._body_here = self.body_clearance()
        self.clock = settings.clock
        latency = settings.latency
        self.fixed_delay = (
            delay_samples(latency, self.period) if isinstance(latency, float) else None
        )
        self.in_force = self.plant.held
        if isinstance(self.check, ImmediateCheck):
            self.check.start(self.body_here)

    def clearance_at(self, x: float, y: float) -> float:
        """The true clearance at ``(x, y)``, m (+inf without regions)."""
        if not self.has_regions:
            return math.inf
        return self.world.clearance_at(x, y)

    @property
    def body_here(self) -> float:
        """The robot's clearance at the current sample as the collision check judges it, m."""
        return self.clearance_here if self.settings.footprint is None else self._body_here

    def body_clearance(self) -> float:
        """The robot's clearance as the collision check judges it at the plant's pose, m: the
        clearance at its position (:attr:`clearance_here`), or its footprint's."""
        footprint = self.settings.footprint
        if footprint is None or not self.has_regions:
            return self.clearance_here
        plant = self.plant
        pose = (np.array([plant.x]), np.array([plant.y]), np.array([plant.theta]))
        return float(footprint.clearance(self.obstacles, *pose)[0])

    # -- one sample ------------------------------------------------------------------------------

    def step(self) -> str | None:
        """Take sample ``k`` in full (module docstring); the status if the run ends here."""
        k, period, plant, controller = self.k, self.period, self.plant, self.controller
        settings = self.settings
        t = k * period
        disturbed = plant.disturb(k, t)
        if disturbed:
            self.clearance_here = self.clearance_at(plant.x, plant.y)
            self._body_here = self.body_clearance()
        here = self.clearance_here
        x, y, theta = plant.x, plant.y, plant.theta
        readings = Readings(k, t, period, plant.held)
        if self.sensors:
            sample = Sample(k, t, x, y, theta, here, plant.sent, self.world)
            for sensor in self.sensors:
                sensor.read(sample, readings)
        if settings.latency is None:
            started = self.clock()
            command = controller.compute_command(readings)
            self.calls.append(self.clock() - started)
            if controller.ending is not None:
                return controller.ending
        else:
            pending = self.pending
            if pending is not None and pending[0] <= k:
                self.in_force, self.pending = pending[1], None
            if self.pending is None:  # the controller is free: called on this sample's readings
                started = self.clock()
                computed = controller.compute_command(readings)
                elapsed = self.clock() - started
                self.calls.append(elapsed)
                if controller.ending is not None:
                    return controller.ending
                delay = self.fixed_delay
                if delay is None:
                    delay = delay_samples(elapsed * 1e-9, period)
                if delay == 0:
                    self.in_force = computed
                else:
                    self.pending = (k + delay, computed)
            command = self.in_force
        actuation = plant.actuate(k, command, period)
        sent = actuation.sent
        for note in self.noting:
            note(sent)
        if sent.limited:
            self.limited_steps += 1
        if self.notify is not None:
            self.notify(k, actuation.v, command[0])
        v, omega = actuation.v, actuation.omega
        segment = self.segment
        switched = False
        if self.segmented:
            segment = float(controller.segment_index)  # type: ignore[attr-defined]
            switched = segment != self.segment
        # The heading sensor's reading and the estimate the controller used, where a filter
        # gives the one from the other (nan otherwise).
        reading = readings.heading_reading
        if reading is None:
            reading = estimate = math.nan
        else:
            estimate = readings.heading  # type: ignore[assignment]
        if switched:
            self.switch_states.append((k, x, y, theta))
            if settings.event_rows:
                # The row just before the switch, with what was applied until then.
                held, previous = plant.held, plant.sent
                self.rows.add(
                    (t, x, y, theta, held[0], held[1], here, self.segment, previous.left,
                     previous.right, reading, estimate)
                )  # fmt: skip
            self.segment = segment
        if k % settings.record_every == 0 or (switched and settings.event_rows):
            self.rows.add(
                (t, x, y, theta, v, omega, here, segment, sent.left, sent.right, reading, estimate)
            )
        plant.move(actuation, period)
        after = self.clearance_at(plant.x, plant.y)
        if self.has_regions:
            body_before, self.clearance_here = self.body_here, after
            self._body_here = self.body_clearance()
            self.check.note_arc(x, y, theta, v, omega, body_before, self.body_here)
        length = abs(v) * period
        self.path_length += length
        if here < NEAR:
            self.near_time += period
        self.effort += (v * v + omega * omega) * period
        self.variation += abs(v - readings.applied[0])
        self.clearance_here = after
        self.k = k + 1
        self.eventful = (
            disturbed or sent.limited or (self.reports_events and controller.eventful)  # type: ignore[attr-defined]
        )
        if settings.stop_on_collision:
            if self.contacts:
                if plant.contact is not None:  # type: ignore[attr-defined]
                    return "collision"
            elif self.check.value < 0.0:
                return "collision"
        return None

    def ending(self) -> str | None:
        """What the run's endings say at the top of the current sample (None: go on)."""
        for ending in self.settings.endings:
            status = ending.check(self)
            if status is not None:
                return status
        return None

    # -- a run ----------------------------------------------------------------------------------

    def every_sample(self) -> str:
        """Take sample after sample until the run ends; its status.  The progress callback hears
        every :data:`PROGRESS_EVERY` samples."""
        guard = self.settings.guard_range
        reporting = self.progress is not None
        while True:
            if reporting and self.k % PROGRESS_EVERY == 0 and self.k:
                self.report()
            status = self.ending()
            if status is not None:
                return status
            if guard:
                self.keep()
            status = self.step()
            if status is not None:
                return status
            if guard and self.lost():
                return "precision_lost"

    def keep(self) -> None:
        """Remember the state, to end on it if the next advance leaves double precision's range."""
        plant = self.plant
        self.kept = _Kept(
            self.k,
            (plant.x, plant.y, plant.theta),
            plant.held,
            plant.sent,
            self.path_length,
            len(self.rows),
        )

    def lost(self) -> bool:
        """True when the state has left double precision's range (re-fits near theta = 0 can ask
        for coefficients, and speeds, without bound); the run then ends on the last state kept,
        and its rows."""
        plant = self.plant
        values = (plant.x, plant.y, plant.theta, self.path_length)
        if all(math.isfinite(v) and abs(v) <= STATE_LIMIT for v in values):
            return False
        kept = self.kept
        assert kept is not None, "keep() before each advance with guard_range"
        self.k = kept.k
        plant.x, plant.y, plant.theta = kept.pose
        plant.held, plant.sent = kept.held, kept.sent  # type: ignore[assignment]
        self.path_length = kept.path_length
        self.rows.truncate(kept.rows)
        return True

    def report(self) -> None:
        """Tell the progress callback, if any, the time reached, s."""
        if self.progress is not None:
            self.progress(self.k * self.period)

    def finish(self, status: str, name: str = "") -> LoopResult:
        """The result of the run, ended with ``status``: the final row, the lowest clearance."""
        plant = self.plant
        here = self.clearance_at(plant.x, plant.y)
        if self.has_regions:
            self.clearance_here = here
            self.check.finish(self.body_clearance())
        sent = plant.sent
        self.rows.add(
            (self.k * self.period, plant.x, plant.y, plant.theta, plant.held[0], plant.held[1],
             here, self.segment, sent.left, sent.right, math.nan, math.nan)
        )  # fmt: skip
        counters = self.controller.counters()
        compute = np.asarray(self.calls, dtype=np.float64) / 1e3
        total = self.k * self.period
        return LoopResult(
            controller=name or self.controller.name,
            status=status,
            time=total,
            path_length=self.path_length,
            min_clearance=float(self.check.value),
            near_share=self.near_time / total if total else 0.0,
            effort=self.effort,
            mean_abs_dv=self.variation / total if total else 0.0,
            compute_us_median=float(np.median(compute)) if compute.size else math.nan,
            compute_us_p99=float(np.percentile(compute, 99)) if compute.size else math.nan,
            compute_us_max=float(compute.max()) if compute.size else math.nan,
            deadline_misses=int(np.count_nonzero(compute > self.period * 1e6)),
            steps=self.k,
            final_distance=math.nan,
            switches=counters.get("switches"),
            qp_solves=counters.get("qp_solves"),
            qp_infeasible=counters.get("qp_infeasible"),
            counters=counters,
            samples=self.rows.columns(),
            limited_steps=self.limited_steps,
            switch_states=list(self.switch_states),
        )


#: "Near a region" for the share of time near one, m.
NEAR = 0.1


def start(
    plant: Plant,
    sensors: Sequence[Sensor],
    controller: Controller,
    world: RegionSet,
    settings: LoopSettings,
    task: Task,
    progress: Callable[[float], None] | None = None,
) -> LoopRun:
    """A run at its first sample: the plant at the task's start, the parts reset."""
    plant.reset(task.start)
    for sensor in sensors:
        sensor.reset(task.start)
    for ending in settings.endings:
        ending.reset()
    controller.reset(task)
    return LoopRun(
        plant, sensors, controller, world, settings, progress, robot_radius=task.robot_radius
    )


def run(
    plant: Plant,
    sensors: Sequence[Sensor],
    controller: Controller,
    world: RegionSet,
    settings: LoopSettings,
    task: Task,
    progress: Callable[[float], None] | None = None,
) -> LoopResult:
    """Run ``controller`` on ``plant`` with ``sensors`` in ``world`` for ``task``.

    Parameters
    ----------
    plant : Plant
        The robot's motion (:mod:`.plants`); placed at ``task.start``.
    sensors : sequence of Sensor
        What the controller is given (:mod:`.sensors`).
    controller : Controller
        Reset for ``task`` (:mod:`.protocols`).
    world : RegionSet
        The regions, in the frame of ``task``; the sensors and the collision check read them.
    settings : LoopSettings
    task : Task
    progress : callable, optional
        Called with the time reached (s) now and then, by a controller's schedule.

    Returns
    -------
    LoopResult
    """
    loop = start(plant, sensors, controller, world, settings, task, progress)
    if loop.settings.stop_on_collision and not loop.contacts and loop.body_here < 0.0:
        return loop.finish("collision")
    schedule: Schedule | None = getattr(controller, "schedule", None)
    if schedule is not None and settings.latency is None and schedule.applies(loop):
        status = schedule(loop)
    else:
        status = loop.every_sample()
    return loop.finish(status)


__all__ = [
    "DELAY_ROUNDING",
    "NEAR",
    "REPORT_TOLERANCE",
    "Latency",
    "LoopRun",
    "LoopSettings",
    "Schedule",
    "check_latency",
    "delay_samples",
    "run",
    "start",
]
