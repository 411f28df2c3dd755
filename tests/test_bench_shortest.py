"""The path ratio's denominator: the tangent visibility graph against closed forms and a grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from besselnav.bench.shortest import shortest_path
from besselnav.bench.world import World
from besselnav.core.obstacles import Circle, Polygon, Wall


def test_around_one_circle_is_two_tangents_and_an_arc() -> None:
    """Start and goal on opposite sides at distance d from the centre of a circle of radius r:
    2 sqrt(d^2 - r^2) + r (pi - 2 arccos(r / d))."""
    for d, r in ((3.0, 1.0), (1.5, 1.2), (10.0, 0.1)):
        world = World((Circle(0.0, 0.0, r),), (-d, d, -d, d))
        path = shortest_path(world, (-d, 0.0), (d, 0.0))
        expected = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
        assert path.length == pytest.approx(expected, rel=1e-12)


def test_a_free_line_is_the_distance_and_a_closed_wall_disconnects() -> None:
    assert shortest_path(World((), (0, 1, 0, 1)), (0.0, 0.0), (3.0, 4.0)).length == 5.0
    # Two half-planes that meet the circle close the way from left to right.
    blocked = World(
        (Circle(0.0, 0.0, 1.0), Wall((0.0, -0.5), (0.0, 1.0)), Wall((0.0, 0.5), (0.0, -1.0))),
        (-3, 3, -3, 3),
    )
    path = shortest_path(blocked, (-3.0, 0.0), (3.0, 0.0))
    assert not path.connected and path.length == math.inf


def test_around_a_square_with_a_margin() -> None:
    """Over the top of the square [-1, 1]^2 grown by 0.2: tangent to the rounded corner, along the
    top edge, tangent down (written out by hand)."""
    world = World((Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)], margin=0.2),), (-3, 3, -3, 3))
    length = shortest_path(world, (-3.0, 0.0), (3.0, 0.0)).length
    d2 = 2.0**2 + 1.0**2  # start to the corner (-1, 1)
    tangent = math.sqrt(d2 - 0.2**2)
    direction = math.atan2(1.0, 2.0) + math.asin(0.2 / math.sqrt(d2))  # the tangent line
    # The foot's normal points at direction + pi/2; the top edge's at pi/2: the arc between.
    arc = 0.2 * direction
    assert length == pytest.approx(2 * (tangent + arc) + 2.0, rel=1e-12)


def test_a_start_inside_a_region_is_refused() -> None:
    with pytest.raises(ValueError, match="start"):
        shortest_path(World((Circle(0, 0, 1),), (-2, 2, -2, 2)), (0.0, 0.0), (2.0, 0.0))


def grid_search(world: World, start, goal, h: float) -> float:
    """A brute-force upper bound: Dijkstra on a grid of spacing ``h`` with moves to every cell
    within 4 steps (directions every 14 degrees at most), each move kept only if it is free: for
    circles by the distance from each centre to the move, for other regions by samples h/4 apart
    that keep a clearance of h/8 (the clearance is 1-Lipschitz, so the whole move is free)."""
    x0, x1, y0, y1 = world.bounds
    xs = np.arange(x0, x1 + h / 2, h)
    ys = np.arange(y0, y1 + h / 2, h)
    nx, ny = len(xs), len(ys)
    circles = [r for r in world.regions if isinstance(r, Circle)]
    others = [r for r in world.regions if not isinstance(r, Circle)]
    moves = [
        (dx, dy)
        for dx in range(-4, 5)
        for dy in range(-4, 5)
        if (dx or dy) and math.gcd(abs(dx), abs(dy)) == 1
    ]
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    ix, iy = ix.ravel(), iy.ravel()
    rows, cols, weights = [], [], []
    for dx, dy in moves:
        jx, jy = ix + dx, iy + dy
        inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
        a = np.stack([xs[ix[inside]], ys[iy[inside]]], axis=1)
        b = np.stack([xs[jx[inside]], ys[jy[inside]]], axis=1)
        free = np.ones(len(a), dtype=bool)
        for c in circles:
            centre = np.array([c.x, c.y])
            t = np.clip(((centre - a) @ (b - a)[0]) / ((b - a)[0] @ (b - a)[0]), 0.0, 1.0)
            nearest = a + t[:, None] * (b - a)
            free &= np.hypot(*(nearest - centre).T) >= c.radius
        length = h * math.hypot(dx, dy)
        if others:
            for f in np.linspace(0.0, 1.0, math.ceil(length / (h / 4)) + 1):
                point = a + f * (b - a)
                free &= np.min([r.clearance(point) for r in others], axis=0) >= h / 8
        rows.append((ix * ny + iy)[inside][free])
        cols.append((jx * ny + jy)[inside][free])
        weights.append(np.full(int(free.sum()), length))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(nx * ny, nx * ny),
    ).tocsr()

    def index(p) -> int:
        return round((p[0] - x0) / h) * ny + round((p[1] - y0) / h)

    return float(dijkstra(graph, indices=index(start))[index(goal)])


@pytest.mark.parametrize("seed", range(4))
def test_against_a_grid_search_on_small_random_worlds(seed) -> None:
    rng = np.random.default_rng(seed)
    regions: list = [Circle(*rng.uniform(1.0, 5.0, 2), rng.uniform(0.3, 0.9)) for _ in range(4)]
    if seed % 2:
        centre = rng.uniform(2.0, 4.0, 2)
        regions.append(Polygon(centre + rng.uniform(-0.6, 0.6, (3, 2)), margin=0.15))
    world = World(tuple(regions), (0.0, 6.0, 0.0, 6.0))
    start, goal = (0.2, 0.2), (5.8, 5.8)
    exact = shortest_path(world, start, goal)
    h = 0.05  # start and goal lie on the grid
    grid = grid_search(world, start, goal, h)
    assert exact.connected and math.isfinite(grid)
    # The grid's path is free, so no shorter than the shortest; and no longer than it by more
    # than its directions (every 14 degrees at most: 1/cos(7 deg) - 1 < 0.8 %) and its margin.
    assert exact.length <= grid + 1e-9
    assert grid <= exact.length * 1.008 + 2 * h
    # The path's vertices are free.
    assert float(world.clearance(exact.points).min()) >= -1e-9
