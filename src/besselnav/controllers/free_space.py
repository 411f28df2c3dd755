"""How much of a predicted path the robot's own readings certify free: the sensed map's speed.

A distance reading ``r_i`` at ``p_i`` certifies the disk ``B(p_i, r_i)`` free of every region
(the clearance is the distance to the nearest one).  :func:`free_length` is the length of the
predicted path ``X(theta) = G(theta) C`` (eq. 1) from the robot's heading on that stays inside
the union of those disks, shrunk by a margin; :class:`besselnav.controllers.sensed.SensedBessel`
keeps a speed from which it can brake within it.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.basis import Basis, FloatArray

#: How far along the predicted path the certified free space is looked for, m (beyond the
#: braking distance at the speed limit, 0.5 m).
LOOKAHEAD = 1.0
#: Headings at which the path is first evaluated (``s = log|theta0 / theta|`` from 0 to 7).
_PROFILE_POINTS = 400
#: Samples of the path ahead for the free-space test (a few mm apart over LOOKAHEAD).
_FINE_POINTS = 300


def path_ahead(
    basis: Basis,
    terms: int,
    coefficients: FloatArray,
    theta: float,
    via: tuple[float, float, float],
    coarse_points: int = _PROFILE_POINTS,
    fine_points: int = _FINE_POINTS,
) -> tuple[FloatArray, FloatArray]:
    """Samples of the predicted path ``X(theta) = G(theta) C`` from heading ``theta`` (the
    via-pose's frame, ``via`` in the world) over its first :data:`LOOKAHEAD` m: the points
    ``(n, 2)`` in the world and their distance along the path ``(n,)``, m; ``fine_points`` of
    them over the stretch (a few mm apart by default), found on ``coarse_points`` headings."""
    # A coarse grid finds where the path has run LOOKAHEAD m; a fine one samples that stretch.
    s = np.linspace(0.0, 7.0, coarse_points)
    coarse = basis.position_matrix(theta * np.exp(-s), terms) @ coefficients
    run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(coarse, axis=0).T))])
    end = int(np.searchsorted(run, LOOKAHEAD))
    s = np.linspace(0.0, float(s[min(end + 1, len(s) - 1)]), fine_points)
    local = basis.position_matrix(theta * np.exp(-s), terms) @ coefficients  # (n, 2), via frame
    qx, qy, psi = via
    c, si = math.cos(psi), math.sin(psi)
    world = np.column_stack(
        [qx + c * local[:, 0] - si * local[:, 1], qy + si * local[:, 0] + c * local[:, 1]]
    )
    steps = np.hypot(*np.diff(world, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    keep = along <= LOOKAHEAD
    return world[keep], along[keep]


def free_length(
    basis: Basis,
    terms: int,
    coefficients: FloatArray,
    theta: float,
    via: tuple[float, float, float],
    here: tuple[float, float],
    disks: tuple[FloatArray, FloatArray],
    margin: float,
) -> float:
    """Length (m) of the predicted path from heading ``theta`` (the via-pose's frame, ``via``
    in the world) that stays within the free disks ``(centres (n, 2), radii (n,))`` shrunk by
    ``margin``, up to :data:`LOOKAHEAD` m; ``here`` is the robot's position (m)."""
    world, along = path_ahead(basis, terms, coefficients, theta, via)
    centres, readings = disks
    radii = readings - margin
    near = (np.hypot(*(centres - np.asarray(here)).T) <= LOOKAHEAD + radii) & (radii > 0.0)
    centres, radii = centres[near], radii[near]
    if radii.size == 0:
        return 0.0
    gap = np.hypot(world[:, None, 0] - centres[None, :, 0], world[:, None, 1] - centres[None, :, 1])
    inside = np.any(gap <= radii[None, :], axis=1)
    return run_until(~inside, along)


def run_until(stop: np.ndarray, along: FloatArray) -> float:
    """The distance along the path (m, ``along``) to the last sample before the first one
    where ``stop`` holds (all of it if none does; 0 if the first does)."""
    first = np.flatnonzero(stop)
    if first.size == 0:
        return float(along[-1])
    return float(along[first[0] - 1]) if first[0] > 0 else 0.0


def stopping_speed(reach: float, acceleration: float, period: float) -> float:
    """The largest speed (m/s) from which the robot stops within ``reach`` (m) after one period
    at that speed, braking at ``acceleration`` (m/s^2): ``v T + v^2 / (2 a) = reach``."""
    return acceleration * (-period + math.sqrt(period * period + 2.0 * reach / acceleration))
