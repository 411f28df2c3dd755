"""The compiled loops of :mod:`.mppi` (numba): the rollouts, the capped clearance of many points
to many circles, and the two path searches of nav2's critics that run per trajectory.

Each is a scalar loop over the batch written after nav2's own C++ loop (named in its docstring);
the vectorised critics are in :mod:`.mppi_critics`.  Its own module so that importing the
controllers (which the runner does for every controller) loads numba only when MPPI runs.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ...core.basis import FloatArray

#: A circle whose squared distance exceeds ``(best + r)^2`` by this factor is not nearer.
_NOT_NEARER = 1.0 + 1e-9
#: Below this half-turn ``|omega dt / 2|`` (rad) its sine and cosine come from their series.
_SERIES_TURN = 0.5


@numba.njit(cache=True, nogil=True)
def _half_turn(h: float) -> tuple[float, float, float]:
    """``cos h``, ``sin h`` and ``sin(h) / h``; from their series (to below 1e-7) where
    ``|h| < 0.5``, which is nearly always, so a step costs no transcendental function."""
    if abs(h) < _SERIES_TURN:
        h2 = h * h
        cos_h = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0 * (1.0 - h2 / 56.0)))
        sinc = 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0)))
        return cos_h, h * sinc, sinc
    return math.cos(h), math.sin(h), math.sin(h) / h


@numba.njit(cache=True, nogil=True)
def rollout(
    pose: FloatArray,
    speed: FloatArray,
    sequence: FloatArray,
    noise: FloatArray,
    stds: FloatArray,
    dt: float,
    accel: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The batch's speeds and poses: nav2's ``DiffDriveMotionModel::predict`` and
    ``Optimizer::integrateStateVelocities``, each step on the exact arc.

    Parameters
    ----------
    pose : ndarray, shape (3,)
        ``(x, y, yaw)`` now, m, m, rad.
    speed : ndarray, shape (2,)
        ``(v, omega)`` now, m/s, rad/s.
    sequence : ndarray, shape (2, T)
        The control sequence ``u`` (speeds, turn rates).
    noise : ndarray, shape (2, B, T)
        Standard normal draws: sample ``k`` is ``u + stds * noise[:, k]``.
    stds : ndarray, shape (2,)
        m/s, rad/s.
    dt : float
        The model's step, s.
    accel : ndarray, shape (3,)
        ``(ax_max, ax_min, az_max)``: speed-up and (negative) slow-down of ``|v|``, m/s^2, and the
        turn-rate change, rad/s^2.

    Returns
    -------
    vx, x, y, yaw : ndarray, shape (B, T)
        The speed held over step ``t`` (the sample clamped to what the accelerations reach from
        the step before, as nav2 does: by ``ax_max`` away from zero, by ``ax_min`` towards it; the
        turn rate likewise by ``az_max``), and the pose at its end: the arc of chord
        ``v dt sin(h)/h`` along the heading ``yaw + h``, ``h = omega dt / 2``.
    """
    _, batch, steps = noise.shape
    vx = np.empty((batch, steps))
    x = np.empty((batch, steps))
    y = np.empty((batch, steps))
    yaw = np.empty((batch, steps))
    up, down, turn = accel[0] * dt, accel[1] * dt, accel[2] * dt
    c0, s0 = math.cos(pose[2]), math.sin(pose[2])
    for b in range(batch):
        v_prev, w_prev = speed[0], speed[1]
        px, py, th = pose[0], pose[1], pose[2]
        c, s = c0, s0  # cos and sin of the heading, turned step by step
        for t in range(steps):
            if v_prev > 0.0:
                lo, hi = v_prev + down, v_prev + up
            else:
                lo, hi = v_prev - up, v_prev - down
            v = min(max(sequence[0, t] + stds[0] * noise[0, b, t], lo), hi)
            w = sequence[1, t] + stds[1] * noise[1, b, t]
            w = min(max(w, w_prev - turn), w_prev + turn)
            h = 0.5 * w * dt
            cos_h, sin_h, sinc = _half_turn(h)
            cm, sm = c * cos_h - s * sin_h, s * cos_h + c * sin_h  # the mean heading
            chord = v * dt * sinc
            px += chord * cm
            py += chord * sm
            c, s = cm * cos_h - sm * sin_h, sm * cos_h + cm * sin_h
            th += 2.0 * h
            vx[b, t] = v
            x[b, t], y[b, t], yaw[b, t] = px, py, th
            v_prev, w_prev = v, w
    return vx, x, y, yaw


@numba.njit(cache=True, nogil=True)
def capped_clearance(
    points: FloatArray,
    centres: FloatArray,
    radii: FloatArray,
    walls: FloatArray,
    polygons: tuple[FloatArray, np.ndarray, FloatArray],
    cap: float,
    cell: float,
) -> FloatArray:
    """The clearance (m) of points ``(N, 2)`` to circles (``centres (n, 2)``, ``radii (n,)``),
    walls (rows ``(px, py, nx, ny, margin)``: clearance ``n . (p - q) - margin``) and polygons
    (``vertices (V, 2)`` of all of them in turn, ``starts (P + 1,)`` where each begins, ``margins
    (P,)``: the signed distance to the polygon, by the even-odd rule, less the margin, as
    :meth:`besselnav.core.obstacles.Polygon.clearance`) where it is below ``cap``; ``+inf`` where
    it is not.

    A grid of ``cell`` m over the points' bounding box lists, for each cell, the circles whose
    ``cap``-neighbourhood reaches into it, so a point is compared with those few circles only:
    the costmap's inflation radius is all the critics need to know of the distance.
    """
    count = len(points)
    out = np.full(count, np.inf)
    for p in range(count):
        for k in range(len(walls)):
            d = (
                walls[k, 2] * (points[p, 0] - walls[k, 0])
                + walls[k, 3] * (points[p, 1] - walls[k, 1])
                - walls[k, 4]
            )
            if d < out[p]:
                out[p] = d
    vertices, starts, margins = polygons
    for g in range(len(margins)):
        first, last = starts[g], starts[g + 1]
        reach = margins[g] + cap
        lo_x, hi_x = vertices[first:last, 0].min() - reach, vertices[first:last, 0].max() + reach
        lo_y, hi_y = vertices[first:last, 1].min() - reach, vertices[first:last, 1].max() + reach
        for p in range(count):
            px, py = points[p, 0], points[p, 1]
            if px < lo_x or px > hi_x or py < lo_y or py > hi_y:
                continue  # at least ``cap`` clear of it
            nearest, inside = np.inf, False
            for e in range(first, last):
                ax, ay = vertices[e, 0], vertices[e, 1]
                nxt = e + 1 if e + 1 < last else first
                bx, by = vertices[nxt, 0], vertices[nxt, 1]
                ex, ey = bx - ax, by - ay
                ox, oy = px - ax, py - ay
                t = min(max((ox * ex + oy * ey) / (ex * ex + ey * ey), 0.0), 1.0)
                dx, dy = ox - t * ex, oy - t * ey
                nearest = min(nearest, dx * dx + dy * dy)
                if (ay > py) != (by > py) and px < ax + (py - ay) * ex / ey:
                    inside = not inside
            d = (-1.0 if inside else 1.0) * math.sqrt(nearest) - margins[g]
            if d < out[p]:
                out[p] = d
    if count == 0 or len(radii) == 0:
        return np.where(out < cap, out, np.inf)
    x0, y0 = points[0, 0], points[0, 1]
    x1, y1 = x0, y0
    for i in range(count):
        x0, x1 = min(x0, points[i, 0]), max(x1, points[i, 0])
        y0, y1 = min(y0, points[i, 1]), max(y1, points[i, 1])
    nx = int((x1 - x0) / cell) + 1
    ny = int((y1 - y0) / cell) + 1
    # Cells each circle reaches, as index ranges; a compressed table cell -> circles.
    n = len(radii)
    lo_i = np.empty(n, dtype=np.int64)
    hi_i = np.empty(n, dtype=np.int64)
    lo_j = np.empty(n, dtype=np.int64)
    hi_j = np.empty(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(n):
        reach = radii[k] + cap
        lo_i[k] = max(0, math.floor((centres[k, 0] - reach - x0) / cell))
        hi_i[k] = min(nx - 1, math.floor((centres[k, 0] + reach - x0) / cell))
        lo_j[k] = max(0, math.floor((centres[k, 1] - reach - y0) / cell))
        hi_j[k] = min(ny - 1, math.floor((centres[k, 1] + reach - y0) / cell))
        for i in range(lo_i[k], hi_i[k] + 1):
            for j in range(lo_j[k], hi_j[k] + 1):
                start[i * ny + j + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int64)
    for k in range(n):
        for i in range(lo_i[k], hi_i[k] + 1):
            for j in range(lo_j[k], hi_j[k] + 1):
                c = i * ny + j
                items[fill[c]] = k
                fill[c] += 1
    for p in range(count):
        px, py = points[p, 0], points[p, 1]
        c = min(nx - 1, int((px - x0) / cell)) * ny + min(ny - 1, int((py - y0) / cell))
        best = min(out[p], cap)
        for q in range(start[c], start[c + 1]):
            k = items[q]
            dx, dy = px - centres[k, 0], py - centres[k, 1]
            squared = dx * dx + dy * dy
            # No square root for a circle that cannot be nearer (with room for rounding, so
            # that the circles compared are those that could change the result).
            reach = best + radii[k]
            if reach <= 0.0 or squared > reach * reach * _NOT_NEARER:
                continue
            d = math.sqrt(squared) - radii[k]
            if d < best:
                best = d
        out[p] = best if best < cap else np.inf
    return out


@numba.njit(cache=True, nogil=True)
def furthest_reached(x: FloatArray, y: FloatArray, path: FloatArray, along: FloatArray) -> int:
    """nav2's ``utils::findPathFurthestReachedPoint``: the largest index, over the batch, of the
    path point nearest to a trajectory's end among the points the trajectory's own length can
    reach along the path.

    Parameters
    ----------
    x, y : ndarray, shape (B, T)
        The trajectories, m.
    path : ndarray, shape (n, 2)
        The local path, m.
    along : ndarray, shape (n,)
        Path length from its first point, m.
    """
    batch, steps = x.shape
    n = len(along)
    furthest = 0
    for b in range(batch):
        length = 0.0
        for t in range(1, steps):
            dx, dy = x[b, t] - x[b, t - 1], y[b, t] - y[b, t - 1]
            length += math.sqrt(dx * dx + dy * dy)
        reach = min(int(np.searchsorted(along, length)), n - 1)  # std::lower_bound
        ex, ey = x[b, steps - 1], y[b, steps - 1]
        best, index = np.inf, 0
        for i in range(reach + 1):
            dx, dy = path[i, 0] - ex, path[i, 1] - ey
            d = dx * dx + dy * dy
            if d < best:
                best, index = d, i
        furthest = max(furthest, index)
        if furthest == n - 1:
            break
    return furthest


@numba.njit(cache=True, nogil=True)
def _closest_path_point(along: FloatArray, count: int, dist: float, init: int) -> int:
    """nav2's ``utils::findClosestPathPt`` over ``along[:count]``."""
    previous = along[init] if init != 0 else 0.0
    for i in range(init + 1, count):
        current = along[i]
        if current > dist:
            if dist - previous < current - dist:
                return i - 1
            return i
        previous = current
    return count - 1


@numba.njit(cache=True, nogil=True)
def path_align(
    x: FloatArray,
    y: FloatArray,
    path: FloatArray,
    along: FloatArray,
    valid: np.ndarray,
    count: int,
    stride: int,
) -> FloatArray:
    """nav2's ``PathAlignCritic::score`` loop: for every ``stride``-th point of a trajectory, the
    distance to the path point (among the first ``count``, and valid) at the same length along
    the path as the trajectory has come; their mean per trajectory, m (0 where no point counts).
    """
    batch, steps = x.shape
    out = np.zeros(batch)
    for b in range(batch):
        total, samples, travelled, point = 0.0, 0, 0.0, 0
        px, py = x[b, 0], y[b, 0]
        for t in range(stride, steps, stride):
            tx, ty = x[b, t], y[b, t]
            travelled += math.sqrt((tx - px) ** 2 + (ty - py) ** 2)
            px, py = tx, ty
            point = _closest_path_point(along, count, travelled, point)
            if valid[point]:
                total += math.sqrt((path[point, 0] - tx) ** 2 + (path[point, 1] - ty) ** 2)
                samples += 1
        if samples > 0:
            out[b] = total / samples
    return out
