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
* **Or the map, from features** (``map_from="features"``, not the default: as safe, but fewer
  goals reached and dearer steps on the benchmark's suites, ``docs/avoidance.md``).  At each
  new scan the returns the map does not yet hold (no region holds the robot's disc about them,
  no return or cover circle is centred within ``spacing`` of them, no chain's band holds them)
  are clustered and fitted (:mod:`besselnav.mapping.features`): circles grown by three sigma
  of their fit, a cover circle about a thin cylinder's few returns, segments as chains of
  circles on grids along their lines, each holding the inflated disc about every return it
  explains; the returns no feature explains get return circles as above.  A wall seen again
  continues its chain's grid (no copies), a cover seen again is merged with the nearest cover
  into the least circle holding both (the planner's canonical map drops the one nested in it).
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
from dataclasses import replace

import numpy as np
from scipy import spatial

from .. import _validation as check
from ..core.obstacles import Circle, Region, RegionSet
from ..loop.protocols import Task
from ..loop.scan_map import NOISE_SIGMAS
from ..loop.sensors import Readings
from ..mapping.costmap import RollingCostmap
from ..mapping.features import (
    FeatureCover,
    FeatureSettings,
    SegmentChains,
    scan_features,
    scan_points,
)
from ..mapping.fits import LineFit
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
#: What the map is built from: every return's circle, or the features fitted to the scan's
#: clusters (:mod:`besselnav.mapping.features`), return circles where none explains a return.
MAP_FROM = ("returns", "features")


class LidarBessel(PlannedBessel):
    """Planned segments of Bessel's controller over the map of its scans (module docstring).

    Parameters
    ----------
    spacing : float
        How far apart (m, ``> 0``) the map's return circles may stand: a return whose circle's
        centre lies within this of a circle's centre of the map adds nothing.
    margin : float
        The planner's margin, m (:data:`LIDAR_MARGIN`), when ``options`` gives no ``settings``.
    map_from : {"returns", "features"}
        What the map is built from (:data:`MAP_FROM`, module docstring).
    features : FeatureSettings or None
        The fits' settings for ``map_from="features"``; by default :class:`FeatureSettings`'s,
        with the robot's radius and the range noise read off the readings (the costmap's robot
        radius; the return circles' radius is that plus two sigma of the noise).
    **options
        :class:`.planned.PlannedBessel`'s.
    """

    name = "bessel-lidar"
    map_given = False

    def __init__(
        self,
        spacing: float = SPACING,
        margin: float = LIDAR_MARGIN,
        map_from: str = "returns",
        features: FeatureSettings | None = None,
        **options: object,
    ) -> None:
        if map_from not in MAP_FROM:
            raise check.ParameterError(
                "map_from", f"must be one of {', '.join(MAP_FROM)}, got {map_from!r}"
            )
        if "settings" not in options:
            options["settings"] = PlannerSettings(margin=margin)
        # On the time-optimal timing it reached the goal in fewer worlds (docs/timing.md, "What
        # is not done yet": 7 and 11 of 15 against 13 and 14, stuck where its speed cap stopped
        # it too close to what its scans then showed).
        options.setdefault("timing", "exponential")
        super().__init__(**options)  # type: ignore[arg-type]
        self.spacing = spacing
        self.map_from = map_from
        self.feature_settings = features
        self.speed_capped = 0
        self._centres = CentreGrid(spacing)
        self._cover = FeatureCover()
        self._covers: list[Circle] = []
        self._chains: SegmentChains | None = None
        self._scan_k = -1
        self.fitted = {"circle": 0, "segment": 0, "cover": 0, "return": 0}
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
        self._cover = FeatureCover()
        self._covers = []
        self._chains = None
        self._scan_k = -1
        self.fitted = {"circle": 0, "segment": 0, "cover": 0, "return": 0}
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
        if self.map_from == "features" and sensing.scan is not None and sensing.pose is not None:
            return self._new_features(sensing)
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
        return self._add(new, sensing)

    def _add(self, new: list[Region], sensing: Readings) -> bool:
        """Add ``new`` to the planner's map, keeping the route where they keep the route margin
        from it; whether they break the current certificate."""
        if not new:
            return False
        assert self.planner is not None
        self.appeared += len(new)
        route = self.planner.route
        self.planner.add_regions(tuple(new))
        if route is not None and _route_clear(route.points, new, self.settings.route_margin):
            # The route stands: searching it again among hundreds of return circles is the
            # planner's dearest step, and would give it back.
            self.planner.route = route
        return self._breaks_certificate(new, sensing)

    def _new_features(self, sensing: Readings) -> bool:
        """``map_from="features"``: at a new scan, the features (module docstring) of its
        clusters holding a return the map does not yet cover, and return circles for the
        returns no feature explains; True when one breaks the current certificate."""
        scan, pose = sensing.scan, sensing.pose
        assert scan is not None and pose is not None
        if scan.k == self._scan_k:
            return False
        self._scan_k = scan.k
        costmap = sensing.costmap
        within = costmap.settings.obstacle_range if costmap is not None else math.inf
        settings = self.feature_settings or self._feature_settings(sensing)
        points = scan_points(scan, pose, within)[0]
        if not len(points):
            return False
        # A return is covered when a region of the map holds the robot's disc about it (no
        # robot outside the map touches it).
        covered = self._cover.covered(points, settings.robot_radius)
        # And held as the return circles hold them: a centre of a return or cover circle
        # within the spacing (what would add nothing anyway).
        near = np.ones(len(points), dtype=bool)
        near[self._centres.unmatched(points)] = False
        covered |= near
        if self._chains is not None:
            covered[~covered] = self._chains.holds(points[~covered], settings.robot_radius)
        if covered.all():
            return False
        found = scan_features(scan, pose, settings, within, skip=covered)
        new: list[Region] = []
        grow = settings.return_grow
        radius = grow + sagitta(grow, 2.0 * self.spacing)
        for feature in found.features:
            if feature.kind == "cover":
                # Held as the return circles are (module docstring): skipped where a circle of
                # the map is centred within the spacing of each of its returns, and at least a
                # return circle's size, so that its centre holds later returns as theirs do.
                run = points[feature.explains].tolist()
                if all(self._centres.near((x, y), self.spacing) for x, y in run):
                    continue
                # On a wall's line (a glimpse of it, or its end coming into range): its chain.
                on_chain = self._chains.extend(points[feature.explains]) if self._chains else None
                if on_chain is not None:
                    new.extend(on_chain)
                    self.fitted["segment"] += 1
                    continue
                (circle,) = feature.regions
                assert isinstance(circle, Circle)
                circle = self._merged_cover(
                    Circle(circle.x, circle.y, max(circle.radius, radius)),
                    radius + 2.0 * settings.cover_radius,
                )
                self._centres.add((circle.x, circle.y))
                feature = replace(feature, regions=(circle,))
            elif feature.kind == "segment":
                assert isinstance(feature.fit, LineFit)
                if self._chains is None:
                    self._chains = SegmentChains(settings)
                chained = self._chains.add(points[feature.explains], feature.fit)
                feature = replace(feature, regions=tuple(chained))
            new.extend(feature.regions)
            self.fitted[feature.kind] += 1
        for i in found.unexplained[~covered[found.unexplained]].tolist():
            x, y = (float(v) for v in points[i])
            if self._centres.near((x, y), self.spacing):
                continue
            self._centres.add((x, y))
            new.append(Circle(x, y, radius))
            self.fitted["return"] += 1
        self._cover.add(new)
        return self._add(new, sensing)

    def _merged_cover(self, circle: Circle, largest: float) -> Circle:
        """``circle``, a new cover circle, or the least circle holding it and the nearest cover
        circle of the map centred within twice the spacing of it, if that is no larger than
        ``largest`` (m): the map's canonical writing then drops the old one, nested in the new
        (a thin cylinder seen from a new side is one circle still, not two)."""
        covers = self._covers
        if covers:
            centres = np.asarray([(c.x, c.y) for c in covers])
            gaps = np.hypot(centres[:, 0] - circle.x, centres[:, 1] - circle.y)
            j = int(np.argmin(gaps))
            old, gap = covers[j], float(gaps[j])
            if gap <= 2.0 * self.spacing:
                radius = 0.5 * (gap + circle.radius + old.radius)
                if radius <= max(circle.radius, old.radius):
                    bigger = circle if circle.radius >= old.radius else old
                    if gap + min(circle.radius, old.radius) <= bigger.radius:
                        covers[j] = bigger
                        return bigger
                elif radius <= largest:
                    # The least circle holding both: on the line of their centres.
                    t = (radius - old.radius) / gap
                    x, y = old.x + t * (circle.x - old.x), old.y + t * (circle.y - old.y)
                    covers[j] = Circle(x, y, radius)
                    return covers[j]
        covers.append(circle)
        return circle

    def _feature_settings(self, sensing: Readings) -> FeatureSettings:
        """The fits' settings read off the readings: the costmap's robot radius, and the range
        noise from the return circles' radius (the robot's radius plus ``NOISE_SIGMAS`` sigma,
        :mod:`besselnav.loop.scan_map`)."""
        costmap, seen = sensing.costmap, sensing.surroundings
        robot = costmap.settings.robot_radius if costmap is not None else 0.0
        noise = 0.0
        if seen is not None and len(seen.radii):
            noise = max(float(seen.radii[0]) - robot, 0.0) / NOISE_SIGMAS
        self.feature_settings = FeatureSettings(noise=noise, robot_radius=robot)
        return self.feature_settings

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
        """:meth:`besselnav.controllers.planned.PlannedBessel.counters`, the samples whose speed
        was capped by the space seen (``speed_capped``), the regions of the planner's map
        (``map_regions``) and, on features, the features added by kind (``fitted_circles``,
        ``fitted_segments``, ``fitted_returns``: return circles)."""
        out = {**super().counters(), "speed_capped": self.speed_capped}
        out["map_regions"] = len(self.planner.known_map.regions) if self.planner else 0
        if self.map_from == "features":
            out.update({f"fitted_{kind}s": count for kind, count in self.fitted.items()})
        return out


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
    """Whether the route's polyline ``points (n, 2)`` keeps ``margin`` (m) from the new regions
    (checked on samples 1 cm apart)."""
    if not new:
        return True
    steps = np.hypot(*np.diff(points, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    fine = np.arange(0.0, along[-1] + 0.01, 0.01)
    path = np.column_stack(
        [np.interp(fine, along, points[:, 0]), np.interp(fine, along, points[:, 1])]
    )
    return bool(_nearest(path, new) >= margin)


def _nearest(points: np.ndarray, regions: list[Region]) -> float:
    """The least clearance (m) of ``points (n, 2)`` from ``regions`` (``inf`` without any):
    the circles in one array expression, the rest by their own clearance."""
    circles = [c for c in regions if isinstance(c, Circle)]
    others = [r for r in regions if not isinstance(r, Circle)]
    nearest = math.inf
    if circles:
        centres = np.array([(c.x, c.y) for c in circles])
        radii = np.array([c.radius for c in circles])
        near = np.hypot(
            points[:, None, 0] - centres[None, :, 0], points[:, None, 1] - centres[None, :, 1]
        )
        nearest = float((near - radii[None, :]).min())
    if others:
        nearest = min(nearest, float(RegionSet(tuple(others)).clearance(points).min()))
    return nearest


__all__ = ["MAP_FROM", "CentreGrid", "LidarBessel", "sagitta"]
