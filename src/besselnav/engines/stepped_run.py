"""The state of one sampled run as the stretches and the compiled loop see it.

:class:`SteppedRun` is the state of one sampled run (the loop's sample index, rows and collision
check; the plant's pose and speeds; the readers; the controller's coefficients and contact rule)
under the names the stretches (:mod:`.stretches`) and the compiled loop (:mod:`.stepwise`) read
and write; :class:`ClosedLoopParts` the closed loop's parts (slip, kicks, drift, position fixes,
the re-fit) under theirs.  Nothing here decides anything: each property reads or writes one part.
The controller whose state this is, :class:`SampledBessel`, is :mod:`.sampled_bessel`'s (given
from here as well).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.basis import FloatArray
from ..core.drive import DifferentialDrive
from ..core.feedback import Feedback
from ..core.heading_filter import HeadingKalman
from ..core.obstacles import Region
from ..loop import DistanceReader, HeadingReader, KinematicPlant, LoopRun, PositionReader
from ..loop.limits import Delivery
from .forward_speed import ForwardSpeed, PositionSeries
from .sampled_bessel import SampledBessel


class ClosedLoopParts:
    """The parts of a closed loop (slip, kicks, drift, position fixes, the re-fit) as the
    compiled loop of :mod:`.stepwise` reads and writes them."""

    def __init__(
        self,
        plant: KinematicPlant,
        position: PositionReader | None,
        feedback: Feedback,
        controller: SampledBessel,
    ) -> None:
        disturbances = plant.disturbances
        assert disturbances is not None, "a closed loop's plant has its disturbances"
        self.disturbances, self.position, self.controller = disturbances, position, controller
        self.slipping, self.slip = disturbances.slipping, disturbances.slip
        self.slip_left, self.slip_right = disturbances.slip_left, disturbances.slip_right
        self.drift_step, self.drifting = disturbances.drift_step, disturbances.drifting
        self.first_kick = disturbances.first_kick
        self.refitting, self.tolerance = feedback.refit, feedback.tolerance
        self.sensor = None if position is None else position.sensor
        self.reading_ratio = 1.0 if position is None else position.ratio
        self.walk = 0.0 if position is None else position.walk
        if position is not None:
            self.noise_x, self.noise_y = position.noise_x, position.noise_y
            self.odometry_x, self.odometry_y = position.walk_x, position.walk_y
        self._series: PositionSeries | None = None

    @property
    def odometry(self) -> tuple[float, float]:
        """The position sensor's random-walk error ``(x, y)`` at the current sample, m (``(0, 0)``
        without a position sensor, where writing it does nothing)."""
        return (0.0, 0.0) if self.position is None else self.position.odometry

    @odometry.setter
    def odometry(self, value: tuple[float, float]) -> None:
        if self.position is not None:
            self.position.odometry = value

    @property
    def slip_sum(self) -> float:
        """The sum of the wheel slips' relative errors drawn so far (dimensionless; both wheels)."""
        return self.disturbances.slip_sum

    @slip_sum.setter
    def slip_sum(self, value: float) -> None:
        self.disturbances.slip_sum = value

    @property
    def slip_squares(self) -> float:
        """The sum of the squares of the wheel slips' relative errors drawn so far
        (dimensionless)."""
        return self.disturbances.slip_squares

    @slip_squares.setter
    def slip_squares(self, value: float) -> None:
        self.disturbances.slip_squares = value

    @property
    def slip_count(self) -> int:
        """The number of wheel slip errors drawn so far (two per sample: one per wheel)."""
        return self.disturbances.slip_count

    @slip_count.setter
    def slip_count(self, value: int) -> None:
        self.disturbances.slip_count = value

    def prediction(self, coefficients: FloatArray) -> Callable[[FloatArray], FloatArray]:
        """``X(theta) = G(theta) C`` for arrays of headings: the power series of
        :class:`.forward_speed.PositionSeries` (kept while ``C`` is the same array), or the
        controller's closed form for a basis the series is not written for."""
        controller = self.controller.controller
        if not PositionSeries.available(controller):
            return lambda theta: controller.position(theta, coefficients)
        if self._series is None or self._series.coefficients is not coefficients:
            self._series = PositionSeries(controller, coefficients)
        return self._series

    def first_refit(
        self, start: int, x: FloatArray, y: FloatArray, measured: FloatArray, c: FloatArray
    ) -> int:
        """The offset of the first sample (of ``len(x)`` from ``start``) whose position fix is
        off the prediction by more than the tolerance, or ``len(x)``."""
        count, position = len(x), self.position
        if not self.refitting or count == 0 or position is None:
            return count
        samples = start + np.arange(count)
        theta_stop = self.controller.theta_stop
        where = np.flatnonzero(position.due(samples) & (np.abs(measured) > theta_stop))
        if not where.size:
            return count
        mx, my = position.fixes(start, x, y, position.walks(start, count - 1))
        predicted = self.prediction(c)(measured[where])
        off = np.hypot(mx[where] - predicted[:, 0], my[where] - predicted[:, 1]) > self.tolerance
        return int(where[np.argmax(off)]) if off.any() else count


class SteppedRun:
    """The state of one sampled run, under the names the stretches and the compiled loop use.

    Parameters
    ----------
    controller : SampledBessel
    plant : KinematicPlant
    heading, distance : HeadingReader, DistanceReader
    position : PositionReader or None
    feedback : Feedback
    regions : tuple of Region
        The run's regions (the compiled loop's geometry).
    step_limit : int
        The time limit, in samples.
    closed_loop : bool
        Disturbances, a position sensor or the re-fit are configured (:class:`ClosedLoopParts`).
    """

    def __init__(
        self,
        controller: SampledBessel,
        plant: KinematicPlant,
        heading: HeadingReader,
        distance: DistanceReader,
        position: PositionReader | None,
        feedback: Feedback,
        regions: tuple[Region, ...],
        step_limit: int,
        closed_loop: bool,
    ) -> None:
        self.owner, self.plant = controller, plant
        self.heading, self.distance, self.position = heading, distance, position
        self.regions, self.step_limit = regions, step_limit
        self.loop = ClosedLoopParts(plant, position, feedback, controller) if closed_loop else None
        self.run: LoopRun | None = None

    # -- the run's state, as the compiled loop of engines/stepwise.py reads and writes it -------

    @property
    def _run(self) -> LoopRun:
        assert self.run is not None
        return self.run

    @property
    def controller(self) -> Any:
        """The :class:`besselnav.core.controller.BesselController` of the current run (its basis,
        terms, ``beta`` and gain ``a``)."""
        return self.owner.controller

    @property
    def coefficients(self) -> FloatArray:
        """The current segment's coefficients ``C``, shape ``(terms,)``."""
        return self.owner.coefficients

    @coefficients.setter
    def coefficients(self, value: FloatArray) -> None:
        self.owner.coefficients = value

    @property
    def speed(self) -> ForwardSpeed:
        """The current segment's forward speed as a power series
        (:class:`.forward_speed.ForwardSpeed`)."""
        return self.owner.speed

    @speed.setter
    def speed(self, value: ForwardSpeed) -> None:
        self.owner.speed = value

    @property
    def speed_stale(self) -> bool:
        """Whether :attr:`speed` is out of date after a re-fit (the closed form is used until it is
        rebuilt)."""
        return self.owner.speed_stale

    @speed_stale.setter
    def speed_stale(self, value: bool) -> None:
        self.owner.speed_stale = value

    @property
    def segment(self) -> int:
        """The index of the current segment (the number of switches so far)."""
        return self.owner.segment_index

    @property
    def k(self) -> int:
        """The loop's sample index."""
        return self._run.k

    @k.setter
    def k(self, value: int) -> None:
        self._run.k = value

    @property
    def x(self) -> float:
        """The plant's true ``x``, m (goal frame); writing it updates the loop's clearance here."""
        return self.plant.x

    @x.setter
    def x(self, value: float) -> None:
        self.plant.x = value
        self._moved()

    @property
    def y(self) -> float:
        """The plant's true ``y``, m (goal frame); writing it updates the loop's clearance here."""
        return self.plant.y

    @y.setter
    def y(self, value: float) -> None:
        self.plant.y = value
        self._moved()

    def _moved(self) -> None:
        """The loop keeps the clearance of the state it is at: the state was written here."""
        if self.run is not None:
            self.run.clearance_here = self.run.clearance_at(self.plant.x, self.plant.y)

    @property
    def theta(self) -> float:
        """The plant's true heading, rad (goal frame, not wrapped)."""
        return self.plant.theta

    @theta.setter
    def theta(self, value: float) -> None:
        self.plant.theta = value

    @property
    def held(self) -> tuple[float, float]:
        """The body speeds ``(v, omega)`` over the ground of the last period (m/s, rad/s); writing
        them also writes them as the sent body speeds."""
        return self.plant.held

    @held.setter
    def held(self, value: tuple[float, float]) -> None:
        self.plant.held = value
        self._sync_sent()

    @property
    def wheels(self) -> tuple[float, float]:
        """The wheel speeds ``(left, right)`` sent over the last period, rad/s (0 without a
        drive)."""
        return self.plant.sent.left, self.plant.sent.right

    @wheels.setter
    def wheels(self, value: tuple[float, float]) -> None:
        sent = self.plant.sent
        self.plant.sent = Delivery(sent.v, sent.omega, value[0], value[1])
        self._sync_sent()

    def _sync_sent(self) -> None:
        """What was sent over the last period as the compiled loop left it: the held body
        speeds and the wheels' (the engine applies no body limits, for which the sent body speeds
        would matter)."""
        sent = self.plant.sent
        self.plant.sent = Delivery(self.plant.held[0], self.plant.held[1], sent.left, sent.right)

    @property
    def path_length(self) -> float:
        """The path length driven so far, m."""
        return self._run.path_length

    @path_length.setter
    def path_length(self, value: float) -> None:
        self._run.path_length = value

    @property
    def limited_steps(self) -> int:
        """The number of samples so far at which a motion limit was active."""
        return self._run.limited_steps

    @limited_steps.setter
    def limited_steps(self, value: int) -> None:
        self._run.limited_steps = value

    @property
    def contact(self) -> Any:
        """The controller's contact rule (:class:`besselnav.avoidance.contact.ContactRule`)."""
        return self.owner.reflex.contact

    @property
    def lowest(self) -> Any:
        """The loop's collision check (:class:`besselnav.loop.collision.LowestClearance` or
        :class:`besselnav.loop.collision.ImmediateCheck`): the run's lowest clearance."""
        return self._run.check

    @property
    def rows(self) -> Any:
        """The run's recorded rows (:class:`besselnav.loop.recorder.Rows`)."""
        return self._run.rows

    @property
    def heading_sensor(self) -> Any:
        """The heading sensor's parameters (:class:`besselnav.core.sensors.HeadingSensor`)."""
        return self.heading.sensor

    @property
    def heading_filter(self) -> HeadingKalman | None:
        """The heading sensor's Kalman filter, or None when the sensor is not filtered."""
        return self.heading.kalman

    @property
    def distance_sensor(self) -> Any:
        """The distance sensor's parameters (:class:`besselnav.core.sensors.DistanceSensor`)."""
        return self.distance.sensor

    @property
    def heading_noise(self) -> Any:
        """The heading sensor's normal draws by sample
        (:class:`besselnav.core.sensors.SampleNoise`)."""
        return self.heading.noise

    @property
    def distance_noise(self) -> Any:
        """The distance sensor's normal draws by sample
        (:class:`besselnav.core.sensors.SampleNoise`)."""
        return self.distance.noise

    @property
    def dropout_draws(self) -> Any:
        """The distance sensor's uniform dropout draws by sample
        (:class:`besselnav.core.sensors.SampleNoise`)."""
        return self.distance.dropout

    @property
    def drive(self) -> DifferentialDrive | None:
        """The plant's differential drive, or None when its limits have none."""
        return self.plant.limits.drive

    @property
    def a(self) -> float:
        """The controller's heading gain ``a``, 1/s."""
        return self.owner.controller.a

    @property
    def period(self) -> float:
        """The control period, s."""
        return self._run.period

    @property
    def theta_stop(self) -> float:
        """rad: the controller's ``theta_stop``: the run ends where ``|theta|`` reaches it, and no
        re-fit is made within it."""
        return self.owner.theta_stop

    @property
    def tolerance(self) -> float:
        """m: the loop's depth tolerance (an entry into a region shallower than this may go unseen
        between samples)."""
        return self._run.settings.depth_tolerance

    @property
    def stride(self) -> int:
        """A row is kept every this many samples (the loop's ``record_every``)."""
        return self._run.settings.record_every

    @property
    def has_regions(self) -> bool:
        """Whether the run's world has any regions."""
        return self._run.has_regions

    @property
    def problem(self) -> Any:
        """The run itself, read as the problem of the compiled loop (its :attr:`regions`)."""
        return self


__all__ = ["ClosedLoopParts", "SampledBessel", "SteppedRun"]
