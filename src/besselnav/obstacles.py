"""Avoidance regions: the constraint ``phi(X, X_obstacle) <= 0`` of eq. (4).

Each region gives a *signed clearance*, the distance from a point to the region's boundary,
positive outside and negative inside; the paper's constraint is ``phi = -clearance``.  The robot
only ever needs this distance (the paper's point: a cheap range sensor suffices).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from . import _validation as check
from .basis import FloatArray
from .frames import Goal


@runtime_checkable
class Region(Protocol):
    """An avoidance region, described by its signed clearance."""

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Signed distance (m) from points ``(..., 2)`` to the boundary; negative inside."""
        ...

    def in_goal_frame(self, goal: Goal) -> Region:
        """The same region expressed in ``goal``'s frame."""
        ...

    def to_dict(self) -> dict[str, Any]: ...


@dataclass(frozen=True, slots=True)
class Circle:
    """A disc of radius ``radius`` (the paper's ``delta``, m) centred at ``(x, y)``.

    ``phi(X) = delta - |X - X_obstacle|`` (eq. 4).
    """

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", check.finite("obstacle.x", self.x))
        object.__setattr__(self, "y", check.finite("obstacle.y", self.y))
        object.__setattr__(self, "radius", check.positive("obstacle.radius", self.radius))

    @property
    def centre(self) -> FloatArray:
        return np.array([self.x, self.y], dtype=np.float64)

    def clearance(self, points: ArrayLike) -> FloatArray:
        offset = np.asarray(points, dtype=np.float64) - self.centre
        return np.asarray(np.hypot(offset[..., 0], offset[..., 1]) - self.radius)

    def phi(self, points: ArrayLike) -> FloatArray:
        """The constraint function of eq. (4): ``<= 0`` outside the region."""
        return -self.clearance(points)

    def in_goal_frame(self, goal: Goal) -> Circle:
        cx, cy = goal.to_goal_frame(self.centre)
        return Circle(float(cx), float(cy), self.radius)

    def to_dict(self) -> dict[str, Any]:
        return {"shape": "circle", "x": self.x, "y": self.y, "radius": self.radius}


def clearances(regions: tuple[Region, ...], points: ArrayLike) -> FloatArray:
    """Clearance of ``points (..., 2)`` to each region, shape ``(len(regions), ...)``."""
    pts = np.asarray(points, dtype=np.float64)
    if not regions:
        return np.empty((0, *pts.shape[:-1]))
    return np.stack([region.clearance(pts) for region in regions])
