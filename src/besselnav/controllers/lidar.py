"""Bessel's controller on planned segments over the map its laser scans build: ``bessel-lidar``.

It is given no map.  It reads what a robot with a laser scanner and odometry has (the benchmark's
``--sensing lidar``, :mod:`besselnav.bench.sensing`): its pose as the odometry estimates it, the
circles about the scan's returns within the sensing range (the robot's radius plus two sigma of
the range noise about each return a rolling costmap holds), the distance to the nearest return,
and the costmap.  Its parts (``docs/avoidance.md``): the map **sensed** (from scans), segments
**planned** (:class:`.planned.PlannedBessel`'s: each certified clear of the map by the planner's
margin), the **paper's** reflex (eq. 6) at a contact, and:

* **The map, from the returns.**  A return's circle joins the map unless one is centred within
  ``spacing`` of it (:class:`CentreGrid`): every return then has a circle within ``spacing``,
  neighbouring circles stand at most about twice ``spacing`` apart (the returns themselves are
  closer: 3.3 cm at 5 m), and the union of their discs holds the inflated obstacle between two of
  them once each radius is grown by the sagitta of a chord of twice ``spacing``
  (:func:`sagitta`: 1.1 cm with the default spacing, 7 cm, and the benchmark's radius).  A circle
  that joins re-plans the segment only if it breaks the current certificate: the rest of the
  segment (its ``X(theta) = G(theta) C`` from the current heading to the via-pose) comes within
  the planner's margin of it, by the planner's own certified search.  The route is kept while
  the new circles keep the route margin from it.
* **Unseen space is not free for the speed.**  The command of eq. (3) is scaled down (``u1`` and
  ``u2`` by one factor: the same path, travelled more slowly) so that the robot can stop, after
  one period and braking at ``max_acceleration``, within the length ``l`` of its predicted path
  along which the robot's whole disc lies in space its scans have shown (no unknown cell's centre
  within the robot's radius of the point's cell: :meth:`RollingCostmap.unseen_within`; only the
  start pose's disc counts as seen without a scan, where the robot stands at the start) and
  which keeps half the planner's margin from every circle of the map:
  ``v T + v^2 / (2 a_max) <= l``.  The planner plans through unseen space (the route to a goal
  not yet seen must go somewhere); the robot drives into it only as fast as its scans let it
  stop short of what they have not shown.
* **A look.**  Held at rest by unseen space (the 90 degrees a 270-degree scanner leaves behind
  the robot, into which a segment of the closed form often starts, backwards), it turns in place
  by :data:`LOOK_ANGLE` at half the turn-rate limit, which sweeps that space into view, and plans
  again from there.

Gains: :class:`.planned.PlannedBessel`'s (``N = 4``, ``beta = -5``, the planner's defaults),
``spacing`` 0.07 m (a third of the robot's radius).  Not tuned.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import spatial

from ..core.obstacles import Circle, Region, RegionSet
from ..loop.protocols import Task
from ..loop.sensors import Readings
from ..mapping.costmap import RollingCostmap
from ..planning.planner import PlannerSettings
from ..planning.segment import certify
from .free_space import path_ahead, run_until, stopping_speed
from .planned import PlannedBessel

#: A return adds a circle to the map unless one is centred within this of it, m.
SPACING = 0.07
#: Headings and samples of the predicted path ahead (its first metre about 1 cm apart).
AHEAD_COARSE, AHEAD_FINE = 120, 100
#: Below this speed (m/s), held back by space it has not seen, it turns in place to look.
LOOK_BELOW = 0.05
#: How far it turns to look, rad (what a 270-degree scanner leaves unseen behind, and as much
#: again: the turn sweeps the rear into view).
LOOK_ANGLE = math.pi
#: The planner's margin, m: twice the planner's default (0.04 m), so that the lowest of a scan's
#: noisy returns (some two sigma low, 2 cm with the benchmark's scanner) does not read as a contact
#: where the certified path keeps its margin.
LIDAR_MARGIN = 0.08


class LidarBessel(PlannedBessel):
    """Planned segments of Bessel's controller over the map of its scans (module docstring).

    Parameters
    ----------
    spacing : float
        How far apart (m, ``> 0``) the map's return circles may stand: a return whose circle's
        centre lies within this of a circle's centre of the map adds nothing.
    margin : float
        The planner's margin, m (:data:`LIDAR_MARGIN`), when ``options`` gives no ``settings``.
    **options
        :class:`.planned.PlannedBessel`'s.
    """

    name = "bessel-lidar"
    map_given = False

    def __init__(
        self, spacing: float = SPACING, margin: float = LIDAR_MARGIN, **options: object
    ) -> None:
        if "settings" not in options:
            options["settings"] = PlannerSettings(margin=margin)
        # On the time-optimal timing it reached the goal in fewer worlds (docs/timing.md, "What
        # is not done yet": 7 and 11 of 15 against 13 and 14, stuck where its speed cap stopped
        # it too close to what its scans then showed).
        options.setdefault("timing", "exponential")
        super().__init__(**options)  # type: ignore[arg-type]
        self.spacing = spacing
        self.speed_capped = 0
        self._centres = CentreGrid(spacing)
        self.looks = 0
        self._start = (0.0, 0.0)
        self._costmap: RollingCostmap | None = None
        self._look_left = 0.0
        self._look_turn = 0.0
        self._blocked_by_unseen = False
        self._ahead_key: tuple[float, bytes, int] | None = None
        self._ahead_cache: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 2)), np.zeros(0))

    def reset(self, task: Task) -> None:
        """Prepare for a run of ``task``: an empty map of return circles, the look and the speed-cap
        count cleared, then :meth:`besselnav.controllers.planned.PlannedBessel.reset` (the first
        segment, over the map the scans have not yet built).

        Parameters
        ----------
        task : Task
            The run's start pose, goal, limits and rate.
        """
        self._start = (task.start[0], task.start[1])
        self._centres = CentreGrid(self.spacing)
        self.speed_capped = self.looks = 0
        self._look_left = 0.0
        super().reset(task)

    def compute_command(self, sensing: Readings) -> tuple[float, float]:
        """The command at the sample of ``sensing`` (module docstring): a look under way goes on;
        else the command of :meth:`besselnav.controllers.planned.PlannedBessel.compute_command`,
        scaled down to the speed from which the robot stops within the seen and clear length of its
        predicted path, or a look started where that holds it at rest.

        Parameters
        ----------
        sensing : Readings
            The sample's readings: its pose (the odometry's estimate, m, m, rad), distance
            reading (m), surroundings (the scan's return circles) and costmap.

        Returns
        -------
        tuple of float
            ``(u1, u2)``: forward speed, m/s, and turn rate, rad/s.
        """
        self._costmap = sensing.costmap
        pose = sensing.pose
        if self._look_left > 0.0 and pose is not None:
            return self._look(sensing)
        u1, u2 = super().compute_command(sensing)
        if u1 == 0.0 or self.segment is None or pose is None or self.ending is not None:
            return u1, u2
        safe = self._safe_speed(pose[2] - self.psi)
        if abs(u1) <= safe:
            return u1, u2
        self.speed_capped += 1
        if safe < LOOK_BELOW and self._blocked_by_unseen and abs(sensing.applied[0]) < LOOK_BELOW:
            # At rest before space it has not seen: turn in place to scan it (the rear of a
            # 270-degree scanner's view), then plan again from there.
            self.looks += 1
            self._look_left = LOOK_ANGLE
            self._look_turn = math.copysign(0.5 * self.limits.max_turn_rate, u2 or 1.0)
            return self._look(sensing)
        factor = safe / abs(u1)
        return u1 * factor, u2 * factor

    def _look(self, sensing: Readings) -> tuple[float, float]:
        """One sample of the look: turning in place; at its end, a new plan."""
        self._look_left -= abs(self._look_turn) / self.rate
        if self._look_left <= 0.0:
            assert sensing.pose is not None
            self._look_left = 0.0
            self._progress = 0.0
            self._plan(sensing.pose, 0.0)
            return 0.0, 0.0
        return 0.0, self._look_turn

    def _new_regions(self, sensing: Readings) -> bool:
        """Add the return circles the map lacks (module docstring); True when one breaks the
        current segment's certificate (or there is no segment), so that it is re-planned."""
        seen = sensing.surroundings
        assert seen is not None and self.planner is not None
        centres, radii = seen.centres, seen.radii
        if not len(centres):
            return False
        spacing = self.spacing
        new: list[Region] = []
        # Most returns fall near a circle already on the map; only the rest are taken in turn.
        fresh = self._centres.unmatched(centres)
        for (x, y), r in zip(centres[fresh].tolist(), radii[fresh].tolist(), strict=True):
            if self._centres.near((x, y), spacing):
                continue
            self._centres.add((x, y))
            # Neighbouring centres stand at most the spacing plus the returns' own spacing apart,
            # below twice the spacing: the union of their discs dips by that chord's sagitta.
            new.append(Circle(x, y, r + sagitta(r, 2.0 * spacing)))
        if not new:
            return False
        self.appeared += len(new)
        route = self.planner.route
        self.planner.add_regions(tuple(new))
        if route is not None and _route_clear(route.points, new, self.settings.route_margin):
            # The route stands: searching it again among hundreds of return circles is the
            # planner's dearest step, and would give it back.
            self.planner.route = route
        return self._breaks_certificate(new, sensing)

    def _breaks_certificate(self, new: list[Region], sensing: Readings) -> bool:
        """Whether the rest of the current segment, from the heading now to its via-pose, comes
        within the planner's margin of a circle that has just joined the map (the planner's own
        certified search, :func:`besselnav.planning.segment.certify`).  The whole rest, not the
        predicted path's first metre: a circle joins once, when it is first seen, and a circle
        first seen 2 m ahead is no longer new when the robot comes within a metre of it."""
        if self.segment is None or sensing.pose is None:
            return True
        theta = sensing.pose[2] - self.psi
        if theta == 0.0:
            return True
        basis = self.controller.basis
        # Every point of the rest lies within its length of the robot, which the slope's bound
        # over the headings left bounds: circles farther than that (and the margin) cannot meet it.
        reach = float(basis.slope_bound(self.coefficients, abs(theta))) * abs(theta)
        x, y = sensing.pose[0], sensing.pose[1]
        margin = self.settings.margin
        within = reach + margin
        near = tuple(
            c
            for c in new
            if not isinstance(c, Circle) or math.hypot(c.x - x, c.y - y) - c.radius <= within
        )
        if not near:
            return False
        return not certify(
            basis, self.terms, theta, self.coefficients, self.segment.via, RegionSet(near), margin
        )

    def _ahead(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """The predicted path ahead (:func:`.free_space.path_ahead`, 1 cm apart over its first
        metre), kept while the heading, the coefficients and the segment are the same."""
        assert self.segment is not None
        key = (theta, self.coefficients.tobytes(), id(self.segment))
        if self._ahead_key != key:
            self._ahead_key = key
            self._ahead_cache = path_ahead(
                self.controller.basis,
                self.terms,
                self.coefficients,
                theta,
                self.segment.via,
                coarse_points=AHEAD_COARSE,
                fine_points=AHEAD_FINE,
            )
        return self._ahead_cache

    def _safe_speed(self, theta: float) -> float:
        """The largest speed (m/s) from which the robot stops within the seen-free length of its
        predicted path (module docstring)."""
        costmap = self._costmap
        if theta == 0.0 or self.segment is None:
            return math.inf
        assert self.planner is not None
        ahead, along = self._ahead(theta)
        if costmap is None:  # no scans (the oracle's regions): the map's circles still count
            unseen = np.zeros(len(ahead), dtype=bool)
        else:
            unseen = costmap.unseen_within(ahead, costmap.settings.robot_radius, self._start)
        blocked = unseen.copy()
        if self.planner.regions:
            blocked |= self.planner.known_map.clearance(ahead) < 0.5 * self.settings.margin
        reach = run_until(blocked, along)
        first = np.flatnonzero(blocked)
        self._blocked_by_unseen = bool(first.size and unseen[first[0]])
        return stopping_speed(reach, self.limits.max_acceleration, 1.0 / self.rate)

    def counters(self) -> dict[str, int]:
        """:meth:`besselnav.controllers.planned.PlannedBessel.counters`, and the samples whose speed
        was capped by the space seen (``speed_capped``)."""
        return {**super().counters(), "speed_capped": self.speed_capped}


def sagitta(radius: float, chord: float) -> float:
    """How far (m) the union of two discs of ``radius`` (m) whose centres are ``chord`` (m)
    apart falls short of ``radius`` from the line joining the centres, midway between them."""
    return radius - math.sqrt(max(radius * radius - 0.25 * chord * chord, 0.0))


class CentreGrid:
    """The centres of the map's return circles, hashed by cells of the spacing's side, so that
    whether a centre stands within the spacing of a point is found among 9 cells."""

    #: :meth:`unmatched` passes a point on whose nearest centre lies within the spacing less
    #: this share of it: far beyond the rounding by which the tree's distance and ``hypot`` differ.
    SURE = 1e-9

    def __init__(self, spacing: float) -> None:
        self.spacing = spacing
        self.cells: dict[tuple[int, int], list[tuple[float, float]]] = {}
        self._added: list[tuple[float, float]] = []
        self._tree: spatial.cKDTree | None = None

    def _cell(self, point: tuple[float, float]) -> tuple[int, int]:
        return math.floor(point[0] / self.spacing), math.floor(point[1] / self.spacing)

    def add(self, point: tuple[float, float]) -> None:
        """Add the centre ``point`` ``(x, y)``, m, to its cell."""
        self.cells.setdefault(self._cell(point), []).append(point)
        self._added.append(point)
        self._tree = None

    def unmatched(self, points: np.ndarray) -> np.ndarray:
        """The indices of ``points (n, 2)`` (m) that :meth:`near` may find without a centre
        within the spacing: all but those whose nearest centre is surely within it (a k-d tree's
        distance below ``spacing (1 - SURE)``), in order; :meth:`near` decides the rest."""
        if not self._added or not len(points):
            return np.arange(len(points))
        if self._tree is None:
            self._tree = spatial.cKDTree(np.asarray(self._added))
        nearest, _ = self._tree.query(points, distance_upper_bound=self.spacing)
        return np.flatnonzero(nearest >= self.spacing * (1.0 - self.SURE))

    def near(self, point: tuple[float, float], distance: float) -> bool:
        """Whether a centre stands within ``distance`` (m, at most the spacing) of ``point``."""
        i, j = self._cell(point)
        x, y = point
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                for cx, cy in self.cells.get((i + di, j + dj), ()):
                    if math.hypot(x - cx, y - cy) < distance:
                        return True
        return False


def _route_clear(points: np.ndarray, new: list[Region], margin: float) -> bool:
    """Whether the route's polyline ``points (n, 2)`` keeps ``margin`` (m) from the new circles
    (checked on samples 1 cm apart)."""
    circles = [c for c in new if isinstance(c, Circle)]
    if not circles:
        return True
    steps = np.hypot(*np.diff(points, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    fine = np.arange(0.0, along[-1] + 0.01, 0.01)
    path = np.column_stack(
        [np.interp(fine, along, points[:, 0]), np.interp(fine, along, points[:, 1])]
    )
    centres = np.array([(c.x, c.y) for c in circles])
    radii = np.array([c.radius for c in circles])
    near = np.hypot(path[:, None, 0] - centres[None, :, 0], path[:, None, 1] - centres[None, :, 1])
    return bool((near - radii[None, :]).min() >= margin)


__all__ = ["CentreGrid", "LidarBessel", "sagitta"]
