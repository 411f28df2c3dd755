"""What a controller of the benchmark is given at each sample.

The loop (:mod:`.loop`) hands every controller a :class:`Sensing` along with the pose:

* the **baselines** (``senses = "regions"``) see the true pose and :class:`Surroundings`, every
  region whose clearance from the robot is within the sensing range, circles packed in arrays so
  that rollouts and barrier constraints are vectorised;
* **Bessel's controller** (``senses = "distance"``) sees only its heading (the loop hides the
  position: ``x = y = nan``) and the distance reading, ``world.clearance(position)``, the paper's
  one range sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..core.basis import FloatArray
from ..core.obstacles import Circle, Region, circle_clearance
from .world import World

#: Step of the central differences that give the gradient of a non-circular region's clearance, m.
_GRADIENT_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class Surroundings:
    """Inflated regions near the robot: circles as arrays, other shapes as regions.

    Parameters
    ----------
    centres : ndarray, shape (n, 2)
        Centres of the circles, m, world frame.
    radii : ndarray, shape (n,)
        Their radii, m.
    others : tuple of Region
        The regions that are not circles (polygons, walls).
    """

    centres: FloatArray
    radii: FloatArray
    others: tuple[Region, ...] = ()

    @classmethod
    def around(cls, world: World, point: ArrayLike, sensing_range: float) -> Surroundings:
        """The regions of ``world`` whose clearance from ``point`` (m) is at most
        ``sensing_range`` (m): the selection of :meth:`World.within`, circles kept as arrays."""
        p = np.asarray(point, dtype=np.float64)
        centres, radii = world.circles
        d = np.hypot(p[0] - centres[:, 0], p[1] - centres[:, 1]) - radii
        seen = d <= sensing_range
        others = tuple(
            r
            for r in world.regions
            if not isinstance(r, Circle) and float(r.clearance(p)) <= sensing_range
        )
        return cls(centres[seen], radii[seen], others)

    def __len__(self) -> int:
        return len(self.radii) + len(self.others)

    def near(self, point: ArrayLike, distance: float) -> Surroundings:
        """The subset whose clearance from ``point`` is at most ``distance`` (m)."""
        p = np.asarray(point, dtype=np.float64)
        d = np.hypot(p[0] - self.centres[:, 0], p[1] - self.centres[:, 1]) - self.radii
        keep = d <= distance
        others = tuple(r for r in self.others if float(r.clearance(p)) <= distance)
        return Surroundings(self.centres[keep], self.radii[keep], others)

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Smallest signed clearance (m) of points ``(..., 2)`` to these regions; +inf if none."""
        p = np.asarray(points, dtype=np.float64)
        best = circle_clearance(p, self.centres, self.radii)
        for region in self.others:
            best = np.minimum(best, region.clearance(p))
        return np.asarray(best, dtype=np.float64)

    def barriers(self, point: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Clearance of ``point`` to each region (m, shape ``(len(self),)``, circles first) and
        its gradient, the unit vector pointing away from the nearest boundary point (shape
        ``(len(self), 2)``).

        For a circle the gradient is ``(p - c) / |p - c|``; for a wall its normal; for other
        shapes central differences of the clearance (a signed distance, whose gradient has unit
        length wherever it is differentiable), normalised.
        """
        p = np.asarray(point, dtype=np.float64)
        offset = p - self.centres
        norm = np.hypot(offset[:, 0], offset[:, 1])
        h = [norm - self.radii]
        safe = np.where(norm > 0.0, norm, 1.0)
        grad = [offset / safe[:, None]]
        for region in self.others:
            h.append(np.atleast_1d(np.asarray(region.clearance(p), dtype=np.float64)))
            grad.append(_gradient(region, p)[None, :])
        return np.concatenate(h), np.concatenate(grad).reshape(-1, 2)


def _gradient(region: Region, p: FloatArray) -> FloatArray:
    # Central differences: exact for a wall's linear clearance, a 1e-12 m-order error elsewhere.
    step = _GRADIENT_STEP
    points = p + step * np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    d = np.asarray(region.clearance(points), dtype=np.float64)
    g = np.array([d[0] - d[1], d[2] - d[3]]) / (2 * step)
    length = math.hypot(g[0], g[1])
    return g / length if length > 0.0 else g


@dataclass(frozen=True)
class Sensing:
    """What a controller is given at one sample, besides the pose.

    Parameters
    ----------
    k : int
        Sample index (time ``k / rate``).
    period : float
        Sample period, s.
    applied : (v, omega)
        What the loop applied over the previous period after its limits (m/s, rad/s); ``(0, 0)``
        at the first sample: the robot starts at rest.
    reading : float
        The distance sensor's reading, the clearance of the robot's position to the nearest
        region, m (+inf in an empty world).
    surroundings : Surroundings or None
        The regions within sensing range (baselines); None for a distance-only controller.
    """

    k: int
    period: float
    applied: tuple[float, float]
    reading: float
    surroundings: Surroundings | None = None
