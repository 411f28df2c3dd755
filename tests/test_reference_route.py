"""The planner's route (planning/route.py) against hand derivations: which growth of the map
``route_path`` settles on and the length of its path (tangents and arcs written out), the
corners ``corners`` keeps, and the samples ``resampled`` takes (counted and placed by hand)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav.core.obstacles import Circle, Region, Wall
from besselnav.planning.route import SAME_POINT, STRAIGHT, corners, resampled, route_path

#: A corridor ``|y| < 1`` with a circle of radius 0.75 in its middle: two gaps of 0.25 m, which
#: a growth of 0.125 m or more closes (the walls and the circle each grow).
CORRIDOR: tuple[Region, ...] = (
    Wall((0.0, 1.0), (0.0, -1.0)),
    Wall((0.0, -1.0), (0.0, 1.0)),
    Circle(0.0, 0.0, 0.75),
)


def round_a_circle(radius: float, start: float, goal: float) -> float:
    """The shortest length from ``(-start, 0)`` to ``(goal, 0)`` round a circle of ``radius`` at
    the origin: the two tangents and the arc between their feet."""
    arc = math.pi - math.acos(radius / start) - math.acos(radius / goal)
    return math.sqrt(start**2 - radius**2) + math.sqrt(goal**2 - radius**2) + radius * arc


def test_the_route_is_found_on_the_map_grown_by_the_whole_margin_when_that_leaves_a_way() -> None:
    regions = (Circle(0.0, 0.0, 1.0),)
    found = route_path(regions, (-3.0, 0.0), (3.0, 0.0), 0.4)
    assert found is not None
    path, grown, grow = found
    assert grow == 0.4
    assert grown.regions == (Circle(0.0, 0.0, 1.4),)
    assert path.length == pytest.approx(round_a_circle(1.4, 3.0, 3.0), rel=1e-12)


@pytest.mark.parametrize(
    ("margin", "grow"),
    [(0.4, 0.1), (0.2, 0.1), (0.1, 0.1), (0.6, 0.0), (2.0, 0.0)],
)
def test_the_growth_is_halved_then_quartered_then_dropped_while_it_closes_the_way(
    margin: float, grow: float
) -> None:
    """The corridor's gaps close at a growth of 0.125 m: a margin of 0.4 m is tried at 0.4, 0.2
    and 0.1 m (open), one of 0.6 m at 0.6, 0.3, 0.15 and then none.  The route goes through the
    top gap (the tie break's side), round the grown circle and clear of the grown wall."""
    found = route_path(CORRIDOR, (-3.0, 0.0), (3.0, 0.0), margin)
    assert found is not None
    path, grown, used = found
    assert used == grow
    assert grown.regions == tuple(r.grown(grow) for r in CORRIDOR)
    assert path.length == pytest.approx(round_a_circle(0.75 + grow, 3.0, 3.0), rel=1e-12)


def test_a_start_within_the_margin_is_routed_on_the_map_grown_less() -> None:
    """A start 0.3 m from the circle lies inside it grown by 0.4 m: the route is found on the
    map grown by 0.2 m."""
    found = route_path((Circle(0.0, 0.0, 1.0),), (-1.3, 0.0), (3.0, 0.0), 0.4)
    assert found is not None
    path, _, grow = found
    assert grow == 0.2
    assert path.length == pytest.approx(round_a_circle(1.2, 1.3, 3.0), rel=1e-12)


def test_a_goal_walled_in_by_circles_has_no_route() -> None:
    """Eight circles of radius 0.5 on a ring of radius 1 about the goal, each overlapping the
    next (0.77 m apart): no route even with no growth."""
    ring = tuple(
        Circle(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4), 0.5) for k in range(8)
    )
    assert route_path(ring, (4.0, 0.0), (0.0, 0.0), 0.1) is None


def test_the_samples_are_every_spacing_along_each_piece_by_hand() -> None:
    """Pieces of 3 m and 4 m at a spacing of 0.7 m: ``ceil(3 / 0.7) = 5`` steps of 0.6 m, then
    ``ceil(4 / 0.7) = 6`` of 2/3 m; the corner is a sample; a piece shorter than the spacing is
    one step."""
    route = resampled(np.array([(0.0, 0.0), (3.0, 0.0), (3.0, 4.0), (3.5, 4.0)]), 0.7)
    along = [0.6 * k for k in range(6)] + [3.0 + 4.0 * k / 6 for k in range(1, 7)] + [7.5]
    assert route.along == pytest.approx(along, abs=1e-12)
    expected = [(0.6 * k, 0.0) for k in range(6)]
    expected += [(3.0, 4.0 * k / 6) for k in range(1, 7)] + [(3.5, 4.0)]
    assert route.points == pytest.approx(np.array(expected), abs=1e-12)
    assert route.length == 7.5


def test_a_polyline_s_vertices_where_it_goes_straight_on_are_not_sampled() -> None:
    """Three points along the direction (1, 2), 0.5 m apart (shorter than 1 m: the test of a
    turn is relative to the pieces' lengths), then a right angle: the middle one is no corner,
    so the first metre is one step at a spacing of 1 m, not two."""
    d = np.array([1.0, 2.0]) / math.sqrt(5.0)
    points = np.array([(0.0, 0.0), 0.5 * d, d, d + np.array([2.0, -1.0])])
    route = resampled(points, 1.0)
    third = math.sqrt(5.0) / 3  # the last piece, sqrt 5 m, in ceil(sqrt 5) = 3 steps
    assert route.along == pytest.approx([0.0, 1.0, 1 + third, 1 + 2 * third, 1 + 3 * third])
    assert route.points[1] == pytest.approx(d, abs=1e-15)


def turned(angle: float, length: float) -> np.ndarray:
    """Two pieces of ``length`` m, the second turned by ``angle`` rad from the first."""
    return np.array(
        [(0.0, 0.0), (length, 0.0), (length * (1 + math.cos(angle)), length * math.sin(angle))]
    )


@pytest.mark.parametrize("length", [1.0, 10.0, 0.1])
def test_a_vertex_is_a_corner_when_it_turns_by_more_than_straight(length: float) -> None:
    """A turn of twice :data:`STRAIGHT` is a corner, one of half of it is not, whatever the
    pieces' lengths; a right angle and a turn back on itself are corners."""
    assert len(corners(turned(2 * STRAIGHT, length))) == 3
    assert len(corners(turned(0.5 * STRAIGHT, length))) == 2
    assert len(corners(turned(math.pi / 2, length))) == 3
    back = np.array([(0.0, 0.0), (2.0, 0.0), (1.0, 0.0)])
    assert corners(back).tolist() == back.tolist()
    assert corners(np.array([(0.0, 0.0), (0.25, 0.0), (0.5, 0.0)])).tolist() == [
        [0.0, 0.0],
        [0.5, 0.0],
    ]
    # Away from the origin, each turn measured from the last corner kept.
    offset = np.array([5.0, 3.0])
    assert len(corners(offset + turned(2 * STRAIGHT, length))) == 3
    assert len(corners(offset + turned(0.5 * STRAIGHT, length))) == 2
    bend = offset + length * np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (1.0, 2.0)])
    assert corners(bend).tolist() == bend[[0, 1, 3]].tolist()


def test_a_turn_of_exactly_straight_is_no_corner() -> None:
    """Pieces (1, 0) and (1, 1e-9): the cross product is 1e-9 and the product of the lengths
    1 (``hypot(1, 1e-9)`` rounds to 1), a turn of exactly :data:`STRAIGHT`: no corner."""
    points = np.array([(0.0, 0.0), (1.0, 0.0), (2.0, 1e-9)])
    assert corners(points).tolist() == [[0.0, 0.0], [2.0, 1e-9]]


def test_points_within_same_point_of_the_last_one_kept_are_dropped() -> None:
    """Repeated points, and points up to :data:`SAME_POINT` from the last kept (exactly at it
    included), are the same point; twice as far is another."""
    assert SAME_POINT == 1e-9
    points = np.array([(0.0, 0.0), (0.0, 0.0), (1e-9, 0.0), (2.0, 1.0)])
    assert corners(points).tolist() == [[0.0, 0.0], [2.0, 1.0]]
    points = np.array([(0.0, 0.0), (0.0, 2e-9), (2.0, 1.0)])
    assert corners(points).tolist() == points.tolist()
    points = np.array([(0.0, 0.0), (0.0, 0.5e-9), (2.0, 1.0)])
    assert corners(points).tolist() == [[0.0, 0.0], [2.0, 1.0]]
    points = np.array([(4.0, -1.0), (4.0, -1.0), (4.0 + 0.5e-9, -1.0), (6.0, 0.0)])
    assert corners(points).tolist() == [[4.0, -1.0], [6.0, 0.0]]


@pytest.mark.parametrize(
    "points",
    [
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (1.0, 1.0 + 5e-10)],
        # The goal where the route was before (a plan that comes back, as nav2's can).
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (1.0, 5e-10), (1.0, 0.0)],
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 5e-10), (0.0, 0.0)],
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0), (5e-10, 0.0)],
        [(0.0, 1.0), (3e-10, 0.0), (-3e-10, 0.0)],
    ],
)
def test_the_last_point_is_the_goal_itself(points: list[tuple[float, float]]) -> None:
    """The last point kept is replaced by the goal a rounding from it: the route ends at the
    goal to the bit."""
    out = corners(np.array(points))
    assert out[-1].tolist() == list(points[-1])
    assert np.all(np.hypot(*np.diff(out, axis=0).T) > SAME_POINT)


def test_a_polyline_shorter_than_same_point_is_its_first_point() -> None:
    """All within :data:`SAME_POINT` of the first point: that point alone, once."""
    assert corners(np.array([(0.0, 0.0), (5e-10, 0.0)])).tolist() == [[0.0, 0.0]]
    assert corners(np.array([(1.0, 2.0)])).tolist() == [[1.0, 2.0]]
    route = resampled(np.array([(1.0, 2.0), (1.0, 2.0)]), 0.5)
    assert route.points.tolist() == [[1.0, 2.0]]
    assert route.along.tolist() == [0.0]
    assert route.length == 0.0


def test_a_piece_is_one_step_at_least_however_short_against_the_spacing() -> None:
    """A last piece of 2e-16 m (the goal 1e-9 m short of a point 1.0000001e-9 m from the start)
    at a spacing of 1e308 m: ``2e-16 / 1e308`` rounds to 0, and the piece is still one step,
    the goal its sample."""
    points = np.array([(0.0, 0.0), (1.0000001e-9, 0.0), (2e-16, 0.0)])
    route = resampled(points, 1e308)
    assert route.points.tolist() == [[0.0, 0.0], [2e-16, 0.0]]
    assert route.along.tolist() == [0.0, 2e-16]
