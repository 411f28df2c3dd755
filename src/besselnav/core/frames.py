"""Poses, the goal, and the change of frame that lets the controller steer to any goal pose.

The paper's controller drives the robot to the origin with heading 0.  To reach a goal pose
``(x_g, y_g, theta_g)`` everything is expressed in the goal's frame, ``X' = R(theta_g) (X - X_g)``
and ``theta' = theta - theta_g`` (``R`` as printed under eq. 1), the controller runs there, and
results are mapped back.  Headings are never wrapped: the controller needs the continuous angle,
so ``theta - theta_g`` is used as given (pass a start heading within pi of the goal's for the
shortest turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation as check
from .basis import FloatArray


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position ``(x, y)`` in metres and heading ``theta`` in radians."""

    x: float
    y: float
    theta: float

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            object.__setattr__(self, name, check.finite(name, getattr(self, name)))

    @property
    def position(self) -> FloatArray:
        """``(x, y)``, m, shape ``(2,)``."""
        return np.array([self.x, self.y], dtype=np.float64)


@dataclass(frozen=True, slots=True)
class Goal:
    """The pose to reach and how close counts as reached.

    Parameters
    ----------
    x, y : float
        Goal position, m.
    theta : float
        Goal heading, rad.
    tolerance : float
        Final distance to the goal, m, at or below which a run is ``"converged"``.
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    tolerance: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            object.__setattr__(self, name, check.finite(f"goal.{name}", getattr(self, name)))
        object.__setattr__(self, "tolerance", check.positive("goal.tolerance", self.tolerance))

    @property
    def position(self) -> FloatArray:
        """``(x, y)``, m, shape ``(2,)``."""
        return np.array([self.x, self.y], dtype=np.float64)

    def _rotation(self) -> FloatArray:
        c, s = np.cos(self.theta), np.sin(self.theta)
        return np.array([[c, s], [-s, c]])  # R(theta_g) as printed under eq. (1)

    def to_goal_frame(self, points: ArrayLike) -> FloatArray:
        """World points ``(..., 2)`` to the goal frame."""
        return np.asarray((np.asarray(points, float) - self.position) @ self._rotation().T)

    def to_world(self, points: ArrayLike) -> FloatArray:
        """Goal-frame points ``(..., 2)`` to the world frame."""
        return np.asarray(np.asarray(points, float) @ self._rotation() + self.position)
