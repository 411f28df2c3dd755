"""A planar laser scanner by MuJoCo's ray casting against the physics plant's own geometry.

:class:`RayLaser` casts ``beams`` horizontal rays from the scanner's point on the chassis
(``height`` above the ground, ``offset`` ahead of the pose's point) at the sample's pose, evenly
spread over the field of view ``fov`` about the heading (from ``-fov / 2``, counter-clockwise;
the last beam short of ``+fov / 2`` for a full turn), against the obstacles' geoms only (they
are in geom group :data:`besselnav.physics.world.OBSTACLE_GROUP`: the ground and the robot's own
body are not seen), with MuJoCo's ``mj_multiRay``.  It writes ``readings.scan`` as the loop's
laser scanner does (:class:`besselnav.core.lidar.Scan`): the beams' angles in the robot's
frame, rad, and their ranges, m, ``inf`` where no obstacle lies within ``max_range``.

A ray meets the geoms as MuJoCo models them: a polygon's margin as its rounded outline, a
wall's box; the scan is exact for that geometry (a test holds it to the analytic distance to a
cylinder).  No noise of its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from ..core.lidar import LaserScanner, Scan
from ..loop.sensors import Pose3, Readings, Sample
from .plant import MujocoPlant
from .world import OBSTACLE_GROUP


class RayLaser:
    """The scan of ``plant``'s obstacles from its chassis (module docstring).

    Parameters
    ----------
    plant : MujocoPlant
    beams : int
        Rays per scan, >= 1.
    fov : float
        Field of view, rad, in ``(0, 2 pi]``.
    max_range : float
        m, > 0.
    height : float
        The scanner's height above the ground, m (the Jackal's deck, the Burger's laser).
    offset : float
        How far ahead of the pose's point the scanner sits, m.
    angles : array_like or None
        The beams' angles in the robot's frame, rad, shape ``(beams,)``, instead of the even
        spread over ``fov`` (a :class:`besselnav.core.lidar.LaserScanner`'s own, its mounting yaw
        included: :func:`scanner_rays`).
    """

    name = "scan"

    def __init__(
        self,
        plant: MujocoPlant,
        beams: int = 360,
        fov: float = 2.0 * math.pi,
        max_range: float = 10.0,
        height: float = 0.25,
        offset: float = 0.0,
        angles: ArrayLike | None = None,
    ) -> None:
        self.plant = plant
        self.beams = check.integer_at_least("beams", beams, 1)
        fov = check.positive("fov", fov)
        if fov > 2.0 * math.pi + 1e-12:
            raise check.ParameterError("fov", f"must be at most 2 pi, got {fov}")
        self.max_range = check.positive("max_range", max_range)
        self.height = check.positive("height", height)
        self.offset = check.finite("offset", offset)
        full = fov >= 2.0 * math.pi - 1e-12
        step = fov / self.beams if full else (fov / (self.beams - 1) if self.beams > 1 else 0.0)
        self.angles = -0.5 * fov + step * np.arange(self.beams, dtype=np.float64)
        if angles is not None:
            given = np.asarray(angles, dtype=np.float64)
            if given.shape != (self.beams,) or not np.isfinite(given).all():
                raise check.ParameterError(
                    "angles", f"must be {self.beams} finite angles, got shape {given.shape}"
                )
            self.angles = given
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[OBSTACLE_GROUP] = 1
        self._ids = np.empty(self.beams, dtype=np.int32)
        self._dist = np.empty(self.beams, dtype=np.float64)

    def reset(self, start: Pose3) -> None:
        """Nothing to clear."""

    def ranges(self, pose: Pose3) -> np.ndarray[Any, np.dtype[np.float64]]:
        """The ranges from ``pose`` (m, shape ``(beams,)``, inf beyond ``max_range``)."""
        x, y, theta = pose
        c, s = math.cos(theta), math.sin(theta)
        point = np.array([x + self.offset * c, y + self.offset * s, self.height])
        heading = theta + self.angles
        vectors = np.stack([np.cos(heading), np.sin(heading), np.zeros(self.beams)], axis=1)
        plant = self.plant
        plant._mujoco.mj_multiRay(
            plant.model,
            plant.data,
            point,
            vectors.ravel(),
            self._groups,
            1,  # the obstacles are static
            -1,  # no body excluded: the groups leave the robot out
            self._ids,
            self._dist,
            None,
            self.beams,
            self.max_range,
        )
        out = self._dist.copy()
        out[(self._ids < 0) | (out > self.max_range)] = math.inf
        return out

    def read(self, sample: Sample, readings: Readings) -> None:
        """Write ``readings.scan``: a new scan from the true pose at every sample
        (:meth:`ranges`)."""
        ranges = self.ranges((sample.x, sample.y, sample.theta))
        readings.scan = Scan(sample.k, self.angles, ranges, (self.offset, 0.0), self.max_range)


def scanner_rays(
    plant: MujocoPlant, scanner: LaserScanner, height: float = 0.25
) -> Callable[[float, float, float], np.ndarray[Any, np.dtype[np.float64]]]:
    """The exact ranges of ``scanner``'s beams (its angles, mounting offset and yaw, maximum
    range) from a robot at ``(x, y, theta)`` (m, m, rad), cast by MuJoCo against ``plant``'s
    obstacles at ``height`` (m) above the ground: what a
    :class:`besselnav.loop.onboard.LidarReader` on the physics plant reads before its noise."""
    laser = RayLaser(
        plant,
        beams=scanner.beams,
        max_range=scanner.max_range,
        height=height,
        angles=scanner.angles(),
    )

    def ranges(x: float, y: float, theta: float) -> np.ndarray[Any, np.dtype[np.float64]]:
        ox, oy = scanner.origin(x, y, theta)
        return laser.ranges((ox, oy, theta))

    return ranges


__all__ = ["RayLaser", "scanner_rays"]
