"""The robot's sensors: a distance sensor and a heading sensor, and the noise they draw.

The paper's point is that the avoidance law needs nothing but the distance to the obstacle (a
cheap ultrasonic or optical sensor) and the heading, which the controller needs anyway.  These are
the models the sampled engine reads at every sample:

* :class:`DistanceSensor`: the distance from the robot to the nearest region boundary (the regions'
  signed clearance, eq. 4 with ``phi = -clearance``), plus a bias and Gaussian noise; a reading
  farther than ``max_range`` comes back as ``+inf`` ("nothing in range"); with probability
  ``dropout`` there is no reading at all (``nan``).
* :class:`HeadingSensor`: the heading plus a bias and Gaussian noise, optionally filtered
  (:mod:`besselnav.core.heading_filter`).

Randomness.  Every random number comes from a :class:`numpy.random.Generator` seeded from the
scenario's ``seed``.  The draws are organised by sample: :class:`SampleNoise` gives the value for
sample ``k`` of a named stream from a generator dedicated to the block of samples ``k`` falls in
(seeded by ``(seed, stream, block)``), so sample ``k``'s noise depends on nothing but the seed and
``k``.  A run therefore repeats exactly, and it does not matter how an engine splits its work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validation as check
from .basis import FloatArray
from .heading_filter import heading_filter_name
from .lidar import LaserScanner
from .odometry import OdometryNoise

#: Samples per block of random numbers (a generator is created per block).
NOISE_BLOCK = 1 << 15
#: The hysteresis of a noisy distance sensor, in standard deviations, unless given.
DEFAULT_HYSTERESIS_SIGMAS = 5.0


def _probability(name: str, value: float) -> float:
    number = check.finite(name, value)
    if not 0.0 <= number <= 1.0:
        raise check.ParameterError(name, f"must be in [0, 1], got {number}")
    return number


def _range(name: str, value: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise check.ParameterError(name, f"must be a number > 0, got {value!r}") from None
    if not number > 0.0:
        raise check.ParameterError(name, f"must be > 0, got {number}")
    return number


@dataclass(frozen=True, slots=True, init=False)
class DistanceSensor:
    """A range sensor returning the distance to the nearest avoidance region's boundary.

    Parameters
    ----------
    noise : float
        Standard deviation of the Gaussian error, m, ``>= 0``.
    bias : float
        Constant error added to every reading, m (positive: reads long, so contacts are seen late).
    max_range : float
        Readings beyond this, m, are reported as ``+inf``; ``math.inf`` (default) for no limit.
    dropout : float
        Probability in ``[0, 1]`` that a sample has no reading at all.
    hysteresis : float or None
        After a switch, the reading that must be exceeded before another contact can switch, m,
        ``>= 0`` (see :mod:`besselnav.engines.sampled`).  Default: ``5 * noise`` (0 without noise).
    """

    noise: float
    bias: float
    max_range: float
    dropout: float
    hysteresis: float

    def __init__(
        self,
        noise: float = 0.0,
        bias: float = 0.0,
        max_range: float = math.inf,
        dropout: float = 0.0,
        hysteresis: float | None = None,
    ) -> None:
        noise = check.non_negative("distance_sensor.noise", noise)
        object.__setattr__(self, "noise", noise)
        object.__setattr__(self, "bias", check.finite("distance_sensor.bias", bias))
        object.__setattr__(self, "max_range", _range("distance_sensor.max_range", max_range))
        object.__setattr__(self, "dropout", _probability("distance_sensor.dropout", dropout))
        if hysteresis is None:
            hysteresis = DEFAULT_HYSTERESIS_SIGMAS * noise
        object.__setattr__(
            self, "hysteresis", check.non_negative("distance_sensor.hysteresis", hysteresis)
        )

    @property
    def ideal(self) -> bool:
        """True when every reading is the true distance."""
        return (
            self.noise == 0.0
            and self.bias == 0.0
            and self.dropout == 0.0
            and math.isinf(self.max_range)
        )

    def read(self, distance: FloatArray, normal: FloatArray, uniform: FloatArray) -> FloatArray:
        """Readings (m) for true distances ``distance`` (m), shape ``(n,)``.

        ``normal`` and ``uniform`` are the sample's standard normal and uniform ``[0, 1)`` draws
        (same shape).  ``+inf`` means out of range, ``nan`` no reading (dropout).
        """
        reading = distance + self.bias
        if self.noise:
            reading = reading + self.noise * normal
        reading = np.where(reading > self.max_range, np.inf, reading)
        if self.dropout:
            reading = np.where(uniform < self.dropout, np.nan, reading)
        return np.asarray(reading, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[sensors.distance]`` table (``max_range`` only when
        finite)."""
        data: dict[str, Any] = {"noise": self.noise, "bias": self.bias}
        if math.isfinite(self.max_range):
            data["max_range"] = self.max_range
        data["dropout"] = self.dropout
        data["hysteresis"] = self.hysteresis
        return data


@dataclass(frozen=True, slots=True)
class HeadingSensor:
    """The heading as measured: ``theta + bias + noise * N(0, 1)``, and how it is filtered.

    Parameters
    ----------
    noise : float
        Standard deviation, rad, ``>= 0``.
    bias : float
        Constant error, rad.
    filter : str
        ``"none"`` (default: the controller uses the reading, as in the paper) or ``"kalman"``
        (it uses the estimate of :mod:`besselnav.core.heading_filter`, sampled engine).
    process_noise : float
        ``"kalman"``: the heading's random walk the filter allows for beyond the commanded turn,
        rad per square root of second, ``>= 0`` (default 0: the model is exact).
    """

    noise: float = 0.0
    bias: float = 0.0
    filter: str = "none"
    process_noise: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", check.non_negative("heading_sensor.noise", self.noise))
        object.__setattr__(self, "bias", check.finite("heading_sensor.bias", self.bias))
        object.__setattr__(self, "filter", heading_filter_name(self.filter))
        process_noise = check.non_negative("heading_sensor.process_noise", self.process_noise)
        object.__setattr__(self, "process_noise", process_noise)

    @property
    def ideal(self) -> bool:
        """Whether every reading is the true heading (no noise, no bias)."""
        return self.noise == 0.0 and self.bias == 0.0

    @property
    def filtered(self) -> bool:
        """Whether the readings go through a filter (``filter != "none"``)."""
        return self.filter != "none"

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[sensors.heading]`` table (the filter's only when
        filtered)."""
        data: dict[str, Any] = {"noise": self.noise, "bias": self.bias}
        if self.filtered:  # shown only when configured: the paper's summaries keep their layout
            data["filter"] = self.filter
            data["process_noise"] = self.process_noise
        return data


@dataclass(frozen=True, slots=True)
class PositionSensor:
    """A position fix in the goal's frame: ``X + drift + noise N(0, I)``, read at ``rate`` Hz.

    The paper's robot has none (its controller never measures the position); the feedback re-fit
    (:mod:`besselnav.core.feedback`) needs one.

    Parameters
    ----------
    noise : float
        Standard deviation of each coordinate's error, m, ``>= 0``.
    rate : float or None
        Readings per second, ``> 0``; None (default): at every control sample.  A rate above the
        control rate reads at every sample.  Sample ``k`` has a reading when
        ``floor(k rate / control_rate)`` steps up there (and at ``k = 0``).
    drift : float
        Odometry-like random walk of the error, m per square root of second, ``>= 0``: the error
        ``w`` grows by ``drift sqrt(T) N(0, I)`` every control period ``T``, whether read or not.
    """

    noise: float = 0.0
    rate: float | None = None
    drift: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", check.non_negative("position_sensor.noise", self.noise))
        if self.rate is not None:
            object.__setattr__(self, "rate", check.positive("position_sensor.rate", self.rate))
        object.__setattr__(self, "drift", check.non_negative("position_sensor.drift", self.drift))

    @property
    def ideal(self) -> bool:
        """Whether every fix is the true position (no noise, no drift; the rate may still thin
        them)."""
        return self.noise == 0.0 and self.drift == 0.0

    def to_dict(self) -> dict[str, Any]:
        """The keys of a scenario file's ``[sensors.position]`` table (``rate`` only when set)."""
        data: dict[str, Any] = {"noise": self.noise, "drift": self.drift}
        if self.rate is not None:
            data["rate"] = self.rate
        return data


@dataclass(frozen=True, slots=True)
class Sensors:
    """The sensors of a robot; the defaults are ideal (every reading exact), no position sensor,
    no laser scanner, exact odometry.

    ``lidar``: a laser scanner, whose nearest return is then the distance reading (the sampled
    engine; :mod:`besselnav.core.lidar`).  ``odometry``: the wheel odometry's drift (the sampled
    engine's ``sensed`` mode reads its odometry; with it, ``planned`` reads the odometry's
    estimate of its pose instead of the true pose; :mod:`besselnav.core.odometry`).
    """

    distance: DistanceSensor = field(default_factory=DistanceSensor)
    heading: HeadingSensor = field(default_factory=HeadingSensor)
    position: PositionSensor | None = None
    lidar: LaserScanner | None = None
    odometry: OdometryNoise | None = None

    @property
    def ideal(self) -> bool:
        """Whether every reading is exact: ideal distance, heading, position (or none) and
        odometry (or none) sensors, and no laser scanner."""
        position_ideal = self.position is None or self.position.ideal
        return (
            self.distance.ideal
            and self.heading.ideal
            and position_ideal
            and self.lidar is None
            and (self.odometry is None or self.odometry.ideal)
        )

    def to_dict(self) -> dict[str, Any]:
        """The sensors in the layout of a scenario file's ``[sensors]`` tables."""
        data = {"distance": self.distance.to_dict(), "heading": self.heading.to_dict()}
        if self.position is not None:
            data["position"] = self.position.to_dict()
        if self.lidar is not None:
            data["lidar"] = self.lidar.to_dict()
        if self.odometry is not None:
            data["odometry"] = self.odometry.to_dict()
        return data


#: Stream numbers of :class:`SampleNoise`: one per random quantity, so they never share draws
#: (:mod:`besselnav.core.disturbances` uses 8 and up).
HEADING_STREAM, DISTANCE_STREAM, DROPOUT_STREAM = 0, 1, 2
POSITION_X_STREAM, POSITION_Y_STREAM, ODOMETRY_X_STREAM, ODOMETRY_Y_STREAM = 3, 4, 5, 6


class SampleNoise:
    """Standard normal or uniform draws indexed by sample number, from a seed.

    The draw for sample ``k`` of stream ``s`` is element ``k mod NOISE_BLOCK`` of the block drawn by
    ``Generator(PCG64(SeedSequence(seed, spawn_key=(s, k // NOISE_BLOCK))))``: it depends on
    ``(seed, s, k)`` only.

    Parameters
    ----------
    seed : int
        The scenario's seed, ``>= 0``.
    stream : int
        Which quantity the draws are for.
    uniform : bool
        Uniform ``[0, 1)`` draws instead of standard normal ones.
    """

    def __init__(self, seed: int, stream: int, uniform: bool = False) -> None:
        self.seed, self.stream, self.uniform = seed, stream, uniform
        self._blocks: dict[int, FloatArray] = {}

    def _block(self, index: int) -> FloatArray:
        block = self._blocks.get(index)
        if block is None:
            sequence = np.random.SeedSequence(self.seed, spawn_key=(self.stream, index))
            generator = np.random.Generator(np.random.PCG64(sequence))
            block = (
                generator.random(NOISE_BLOCK)
                if self.uniform
                else generator.standard_normal(NOISE_BLOCK)
            )
            if len(self._blocks) >= 4:  # samples are read in order: keep only the recent blocks
                self._blocks.pop(min(self._blocks))
            self._blocks[index] = block
        return block

    def draws(self, start: int, count: int) -> FloatArray:
        """The draws of samples ``start .. start + count - 1``, shape ``(count,)``."""
        if count <= 0:
            return np.empty(0)
        first, last = start // NOISE_BLOCK, (start + count - 1) // NOISE_BLOCK
        offset = start - first * NOISE_BLOCK
        if first == last:
            return self._block(first)[offset : offset + count]
        pieces = [self._block(b) for b in range(first, last + 1)]
        return np.concatenate(pieces)[offset : offset + count]
