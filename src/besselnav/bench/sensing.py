"""What a controller of the benchmark is given at each sample: the loop's readings, from an
oracle or from a laser scanner and odometry (``besselnav bench --sensing oracle|lidar``).

**Oracle** (the default; :func:`besselnav.bench.loop.sensors_for`, the sensors of
:mod:`besselnav.loop.sensors`):

* the **baselines** and ``bessel-planned`` see the true pose (``readings.pose``) and
  :class:`Surroundings`, every region whose clearance from the robot is within the sensing range,
  even behind other regions, circles packed in arrays so that rollouts and barrier constraints
  are vectorised;
* **Bessel's distance-only controllers** see only the heading (``readings.heading``) and the
  distance reading (``readings.distance``), the paper's one range sensor (``bessel-guarded`` also
  its odometry).

Either may be made noisy (:class:`besselnav.bench.noise.NoiseSettings`, ``noise``; ``besselnav
bench --noise``): a Gaussian error on the distance reading, a white one on the heading, and an
odometry's drift in the pose, the pose-based controllers then seeing the regions placed by the
pose they believe (:mod:`besselnav.bench.noise`).  All zero by default: exact.

**Lidar** (:class:`SensingSettings` with ``mode = "lidar"``): every controller gets what a robot
has, a 2D laser scan of the physical obstacles (the regions less the robot's radius) and the
odometry's estimate of its pose, never the truth: ``readings.pose`` and ``readings.odometry``
are the estimate (:class:`besselnav.loop.onboard.OdometryReader`, the wheels' distance drifting
by :class:`besselnav.core.odometry.OdometryNoise`'s defaults and the heading from a
:class:`besselnav.core.odometry.Gyro`, unless ``odometry`` says otherwise), and
``readings.surroundings``, ``readings.distance`` and ``readings.heading`` are built from the
scans and the estimate (:class:`besselnav.loop.scan_map.ScanMapReader`: a rolling costmap, its
occupied cells covered by circles).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from .. import _validation as check
from .._moved import moved
from ..core.lidar import LaserScanner
from ..core.odometry import Gyro, OdometryNoise
from ..loop.sensors import Readings, Surroundings
from .noise import NoiseSettings

SensingMode = Literal["oracle", "lidar"]
#: The modes of ``--sensing``.
SENSING_MODES = ("oracle", "lidar")
#: The odometry of ``--odometry`` (lidar sensing): the wheels' distance with a gyro's heading
#: (what the standard benchmarks' Jackal gives its controllers, its wheel odometry fused with its
#: IMU), the wheels alone, or exact.
ODOMETRY_MODES = ("fused", "wheels", "exact")


@dataclass(frozen=True)
class SensingSettings:
    """How the benchmark's controllers sense (module docstring).

    Parameters
    ----------
    mode : {"oracle", "lidar"}
    scanner : LaserScanner
        Lidar: the scanner (default: :class:`LaserScanner`'s, 270 degrees, 720 beams, 30 m, 1 cm).
    odometry : {"fused", "wheels", "exact"}
        Lidar: the wheels' errors at :class:`OdometryNoise`'s defaults with the heading from a
        :class:`Gyro` at its defaults (``fused``), the wheels' alone (``wheels``), or none.
    noise : NoiseSettings
        Oracle: the readings' noise (default: none, every reading exact); the lidar sensing has
        its own (the scanner's and the odometry's), and refuses this.
    """

    mode: SensingMode = "oracle"
    scanner: LaserScanner = field(default_factory=LaserScanner)
    odometry: str = "fused"
    noise: NoiseSettings = field(default_factory=NoiseSettings)

    def __post_init__(self) -> None:
        if self.mode not in SENSING_MODES:
            raise check.ParameterError(
                "sensing", f"must be one of {', '.join(SENSING_MODES)}, got {self.mode!r}"
            )
        if self.odometry not in ODOMETRY_MODES:
            raise check.ParameterError(
                "odometry", f"must be one of {', '.join(ODOMETRY_MODES)}, got {self.odometry!r}"
            )
        if self.mode == "lidar" and not self.noise.zero:
            raise check.ParameterError(
                "noise",
                "applies to the oracle sensing; the lidar sensing has its own "
                "(--lidar-noise, --odometry)",
            )

    @property
    def odometry_noise(self) -> OdometryNoise | None:
        """The wheels' errors (None: exact)."""
        return None if self.odometry == "exact" else OdometryNoise()

    @property
    def gyro(self) -> Gyro | None:
        """The gyro whose heading the odometry takes (None: the wheels')."""
        return Gyro() if self.odometry == "fused" else None

    def describe(self) -> str:
        """One line for a table's caption: what every controller is given."""
        if self.mode == "oracle" and self.noise.zero:
            return (
                "oracle: the true pose; the baselines and bessel-planned every region within "
                "the sensing range, Bessel's distance-only controllers the exact distance"
            )
        if self.mode == "oracle":
            noise = self.noise
            believed = noise.odometry or noise.heading
            pose = "the pose they believe" if believed else "the true pose"
            placed = " placed by that pose" if believed else ""
            return (
                f"noisy oracle ({noise.describe()}): the baselines and bessel-planned {pose} "
                f"and every region within the sensing range{placed}, Bessel's distance-only "
                "controllers the heading and distance readings"
            )
        s = self.scanner
        return (
            f"lidar: a {s.field_of_view:g}-degree scan of {s.beams} beams ({s.max_range:g} m, "
            f"{100 * s.noise:g} cm noise) and the {self.odometry} odometry's pose estimate, "
            "never the true pose nor the map"
        )


__all__ = [
    "ODOMETRY_MODES",
    "SENSING_MODES",
    "NoiseSettings",
    "Readings",
    "SensingMode",
    "SensingSettings",
    "Surroundings",
]


if not TYPE_CHECKING:  # the old Sensing is gone: besselnav._moved.GONE says what replaced it
    __getattr__ = moved(__name__, {})
