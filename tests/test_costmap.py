"""The rolling costmap (besselnav.mapping.costmap) against the true geometry on its own grid:
marking (every occupied cell holds a boundary point), clearing (no cleared cell is inside an
obstacle, every cell a beam crossed is cleared), inflation (against a brute-force distance to the
occupied cells), rolling, and the clearance's lower bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav._validation import ParameterError
from besselnav.core.lidar import LaserScanner, Scan
from besselnav.core.obstacles import Circle, Polygon, RegionSet, Wall
from besselnav.mapping.costmap import (
    FREE,
    INSCRIBED,
    LETHAL,
    OCCUPIED,
    UNKNOWN,
    CostmapSettings,
    RollingCostmap,
)

WORLD = RegionSet(
    (
        Circle(2.0, 0.5, 0.4),
        Circle(-1.5, 2.0, 0.3),
        Polygon(np.array([[-3.0, -3.0], [-1.0, -3.0], [-1.0, -2.0], [-3.0, -2.0]]), 0.1),
        Wall((4.2, 0.0), (-1.0, 0.0)),
    )
)
SCANNER = LaserScanner(field_of_view=360.0, beams=1440, noise=0.0, max_range=8.0)


def scan_of(world: RegionSet, pose: tuple[float, float, float], k: int = 0) -> Scan:
    ranges = SCANNER.read(SCANNER.true_ranges(world, *pose), *SCANNER.draws(0, k))
    return Scan(k, SCANNER.angles(), ranges, SCANNER.offset, SCANNER.max_range)


def mapped(poses: list[tuple[float, float, float]], **options: float) -> RollingCostmap:
    costmap = RollingCostmap(CostmapSettings(**options))
    for k, pose in enumerate(poses):
        costmap.update(scan_of(WORLD, pose, k), pose)
    return costmap


def cell_centres(costmap: RollingCostmap) -> np.ndarray:
    n, r = costmap.settings.cells, costmap.settings.resolution
    ox, oy = costmap.origin
    xs = ox + (np.arange(n) + 0.5) * r
    ys = oy + (np.arange(n) + 0.5) * r
    return np.stack(np.meshgrid(xs, ys), -1)  # [row, col] -> (x, y)


def test_every_marked_cell_holds_an_obstacle_boundary() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)])
    r = costmap.settings.resolution
    centres = cell_centres(costmap)
    occupied = costmap.grid == OCCUPIED
    assert occupied.sum() > 100
    # A boundary point lies in the cell: the centre's clearance is within half the diagonal.
    truth = WORLD.clearance(centres[occupied])
    assert np.all(np.abs(truth) <= r * math.sqrt(2) / 2 + 1e-12)


def test_no_cleared_cell_is_inside_an_obstacle_and_the_free_space_seen_is_cleared() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)])
    r = costmap.settings.resolution
    centres = cell_centres(costmap)
    truth = WORLD.clearance(centres)
    free = costmap.grid == FREE
    # A beam stops at the boundary: a cell it cleared has part of it outside the obstacle.
    assert np.all(truth[free] > -r * math.sqrt(2) / 2)
    # Cells in open view (clear of everything by two cells, within 3 m, and seen: a beam from
    # the scanner to the centre meets nothing before it) are all free.
    distance = np.hypot(centres[..., 0], centres[..., 1])
    angle = np.arctan2(centres[..., 1], centres[..., 0])
    open_view = (truth > 2 * r) & (distance < 3.0) & (distance > 2 * r)
    ranges = SCANNER.true_ranges(WORLD, 0.0, 0.0, 0.0)
    index = np.round((angle - SCANNER.first) / SCANNER.step).astype(int) % SCANNER.beams
    seen = open_view & (ranges[index] > distance + 2 * r)
    assert seen.sum() > 1000
    assert np.all(costmap.grid[seen] == FREE)


def test_behind_an_obstacle_stays_unknown() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)])
    row, col = costmap.cell_of(np.array([3.0, 0.6]))  # behind the circle at (2, 0.5)
    assert costmap.grid[row, col] == UNKNOWN


def test_the_inflation_is_nav2s_on_the_distance_to_the_occupied_cells() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)], robot_radius=0.2, inflation_radius=0.55)
    centres = cell_centres(costmap)
    occupied = costmap.occupied_points()
    # Brute force: every cell's distance to every occupied cell's centre.
    sample = centres[::3, ::3].reshape(-1, 2)
    d = np.min(np.hypot(*(sample[:, None, :] - occupied[None, :, :]).transpose(2, 0, 1)), axis=1)
    np.testing.assert_allclose(costmap.distance[::3, ::3].ravel(), d, atol=1e-9)
    # The costs, on the distance field just checked (the brute force's may differ from it by an
    # ulp right at a threshold, 0.2 m being four cells).
    d = costmap.distance[::3, ::3].ravel()
    cost = costmap.cost()[::3, ::3].ravel()
    grid = costmap.grid[::3, ::3].ravel()
    assert np.all(cost[grid == OCCUPIED] == LETHAL)
    assert np.all(cost[(grid != OCCUPIED) & (d <= 0.2)] == INSCRIBED)
    decaying = (d > 0.2) & (d <= 0.55)
    expected = np.floor((INSCRIBED - 1) * np.exp(-3.0 * (d[decaying] - 0.2)))
    np.testing.assert_array_equal(cost[decaying], expected)
    assert np.all(cost[d > 0.55] == 0)


def test_the_clearance_is_a_lower_bound_of_the_true_one_near_what_was_seen() -> None:
    costmap = mapped([(0.0, 0.0, 0.0), (0.5, -0.5, 1.0)])
    rng = np.random.default_rng(2)
    points = rng.uniform(-3.0, 3.0, (4000, 2))
    points = points[WORLD.clearance(points) > 0.0]
    estimate = costmap.clearance(points)
    truth = WORLD.clearance(points)
    finite = np.isfinite(estimate)
    # Only against what the map holds: the distance to the returns, not to unseen boundary.
    returns = costmap.occupied_points()
    to_returns = np.min(np.hypot(*(points[:, None] - returns[None]).transpose(2, 0, 1)), axis=1)
    assert np.all(estimate[finite] <= to_returns[finite] + 1e-9)
    # Where a return lies within half a cell diagonal of the nearest boundary, it bounds the truth.
    near_seen = finite & (to_returns - truth <= costmap.settings.resolution * math.sqrt(2) / 2)
    assert near_seen.sum() > 500
    assert np.all(estimate[near_seen] <= truth[near_seen] + 1e-9)


def test_a_return_is_cleared_when_a_later_beam_passes_through_its_cell() -> None:
    # A circle seen, then gone (a person walked away): the next scan's beams clear it.
    costmap = RollingCostmap()
    pose = (0.0, 0.0, 0.0)
    there = RegionSet((Circle(1.0, 0.0, 0.2),))
    costmap.update(scan_of(there, pose), pose)
    row, col = costmap.cell_of(np.array([0.8, 0.0]))
    assert costmap.grid[row, col] == OCCUPIED
    costmap.update(scan_of(RegionSet((Wall((3.0, 0.0), (-1.0, 0.0)),)), pose, 1), pose)
    assert costmap.grid[row, col] == FREE


def test_the_window_rolls_with_the_robot_by_whole_cells() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)])
    before = costmap.grid.copy()
    corner = costmap.corner
    costmap.centre_on(0.5, -0.25)  # 10 cells right, 5 down
    assert costmap.corner == (corner[0] + 10, corner[1] - 5)
    n = costmap.settings.cells
    np.testing.assert_array_equal(costmap.grid[5:, : n - 10], before[: n - 5, 10:])
    assert np.all(costmap.grid[:5] == UNKNOWN) and np.all(costmap.grid[:, n - 10 :] == UNKNOWN)
    costmap.centre_on(100.0, 100.0)
    assert np.all(costmap.grid == UNKNOWN)


def test_unknown_space_costs_when_it_is_tracked() -> None:
    costmap = mapped([(0.0, 0.0, 0.0)], unknown_free=False)
    assert np.all(costmap.cost()[costmap.grid == UNKNOWN] == 255)
    assert not costmap.known(np.array([3.0, 0.6])) and costmap.known(np.array([0.5, 0.0]))


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"resolution": 0.0}, "costmap.resolution"),
        ({"width": -1.0}, "costmap.width"),
        ({"robot_radius": -0.1}, "costmap.robot_radius"),
        ({"robot_radius": 0.5, "inflation_radius": 0.3}, "costmap.inflation_radius"),
        ({"width": 0.05}, "costmap.width"),
    ],
)
def test_bad_settings_name_the_parameter(options: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        CostmapSettings(**options)
