"""The rectangular footprint (:mod:`besselnav.loop.footprint`): its clearance against GEOS's
distances (shapely), its Lipschitz bound along driven arcs, and the loop's collision check judging
it (a corner that a disc of the rectangle's half-width would never bring into contact)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav import Circle, Polygon, Wall
from besselnav.bench.loop import run_case
from besselnav.bench.runner import BenchSettings
from besselnav.bench.world import Case, Limits, World, inflate
from besselnav.cli import main
from besselnav.core.drive import unicycle_arc
from besselnav.core.obstacles import RegionSet
from besselnav.loop.footprint import Rectangle
from helpers import examples

JACKAL = Rectangle()
#: Distances are compared to this, m (GEOS and the footprint round differently).
CLOSE = 1e-9


def body(footprint: Rectangle, x: float, y: float, theta: float) -> shapely.Polygon:
    """The footprint at a pose as GEOS's polygon, built from the rectangle's definition."""
    hl, hw = footprint.length / 2, footprint.width / 2
    c, s = math.cos(theta), math.sin(theta)
    local = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
    return shapely.Polygon([(x + c * a - s * b, y + s * a + c * b) for a, b in local])


def geos_clearance(footprint: Rectangle, region, x: float, y: float, theta: float) -> float:
    """The distance from the footprint to ``region`` (0 where they overlap), by GEOS."""
    shape = body(footprint, x, y, theta)
    if isinstance(region, Circle):
        return max(0.0, shape.distance(shapely.Point(region.x, region.y)) - region.radius)
    if isinstance(region, Polygon):
        return max(0.0, shape.distance(shapely.Polygon(region.vertices)) - region.margin)
    # A wall: its half-plane as a large box behind the line.
    (px, py), (nx, ny) = region.point, region.normal
    tx, ty = -ny, nx
    far = 1e3
    behind = shapely.Polygon(
        [
            (px + tx * far, py + ty * far),
            (px - tx * far, py - ty * far),
            (px - tx * far - nx * far, py - ty * far - ny * far),
            (px + tx * far - nx * far, py + ty * far - ny * far),
        ]
    )
    return max(0.0, shape.distance(behind) - region.margin)


coordinate = st.floats(-2.0, 2.0)
heading = st.floats(-math.pi, math.pi)
circles = st.builds(Circle, coordinate, coordinate, st.floats(0.01, 0.8))
walls = st.builds(
    Wall, st.tuples(coordinate, coordinate), st.tuples(heading.map(math.cos), heading.map(math.sin))
)


@st.composite
def polygons(draw) -> Polygon:
    """A convex or star-shaped polygon about a point, with a margin."""
    cx, cy = draw(coordinate), draw(coordinate)
    n = draw(st.integers(3, 7))
    angles = np.sort(draw(st.lists(st.floats(0, 2 * math.pi), min_size=n, max_size=n, unique=True)))
    gaps = np.diff(np.r_[angles, angles[0] + 2 * math.pi])
    if np.min(gaps) < 0.05 or np.max(gaps) > 3.0:  # a sliver, or a fan that may cross itself
        angles = np.linspace(0, 2 * math.pi, n, endpoint=False)
    radii = draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n))
    vertices = [
        (cx + r * math.cos(a), cy + r * math.sin(a)) for a, r in zip(angles, radii, strict=True)
    ]
    return Polygon(vertices, draw(st.floats(0.0, 0.3)))


regions = st.one_of(circles, walls, polygons())


@settings(max_examples=examples(200), deadline=None)
@given(regions, coordinate, coordinate, heading)
def test_the_clearance_is_geos_distance_when_apart_and_negative_when_overlapping(
    region, x, y, theta
) -> None:
    ours = float(JACKAL.clearance(RegionSet((region,)), [x], [y], [theta])[0])
    geos = geos_clearance(JACKAL, region, x, y, theta)
    if geos > CLOSE:
        assert ours == pytest.approx(geos, abs=CLOSE)
    else:  # overlapping or touching
        assert ours <= CLOSE


@settings(max_examples=examples(50), deadline=None)
@given(st.lists(regions, min_size=1, max_size=4), st.lists(st.tuples(coordinate, coordinate,
       heading), min_size=2, max_size=6))  # fmt: skip
def test_many_poses_at_once_are_each_poses_own(obstacles, poses) -> None:
    # The collision check's search asks for the clearance of many poses in one call.
    world = RegionSet(tuple(obstacles))
    x, y, theta = (np.array(column) for column in zip(*poses, strict=True))
    together = JACKAL.clearance(world, x, y, theta)
    alone = [JACKAL.clearance(world, [a], [b], [c])[0] for a, b, c in poses]
    assert np.array_equal(together, alone)


@settings(max_examples=examples(100), deadline=None)
@given(st.lists(regions, min_size=1, max_size=4), coordinate, coordinate, heading)
def test_the_body_lies_between_its_inscribed_and_its_enclosing_disc(obstacles, x, y, theta) -> None:
    # The rectangle holds the disc of its half-width and lies within the disc of its
    # half-diagonal: a robot planned for the larger disc keeps the body clear.
    world = RegionSet(tuple(obstacles))
    ours = float(JACKAL.clearance(world, [x], [y], [theta])[0])
    centre = float(world.clearance_at(x, y))
    assert ours >= centre - JACKAL.reach - 1e-12
    if centre - JACKAL.inscribed > 0.0:
        assert ours <= centre - JACKAL.inscribed + 1e-12


def test_hand_derived_clearances() -> None:
    # Heading along x: half-length 0.254 m ahead, half-width 0.215 m to the side.
    at = ([0.0], [0.0], [0.0])
    side = RegionSet((Circle(0.0, 0.215 + 0.1 + 0.03, 0.1),))
    assert JACKAL.clearance(side, *at)[0] == pytest.approx(0.03, abs=1e-15)
    # A corner: the circle's centre on the diagonal, 0.05 m beyond the corner.
    reach = math.hypot(0.254, 0.215)
    u = np.array([0.254, 0.215]) / reach
    corner = RegionSet((Circle(*(u * (reach + 0.05 + 0.02)), 0.02),))
    assert JACKAL.clearance(corner, *at)[0] == pytest.approx(0.05, abs=1e-15)
    # Turned a quarter: the side is now the front.
    assert JACKAL.clearance(side, [0.0], [0.0], [math.pi / 2])[0] == pytest.approx(
        0.215 + 0.03 - 0.254, abs=1e-15
    )
    # A wall 1 m ahead with a margin of 0.2: the front corners are 1 - 0.254 - 0.2 from it.
    wall = RegionSet((Wall((1.0, 0.0), (-1.0, 0.0), 0.2),))
    assert JACKAL.clearance(wall, *at)[0] == pytest.approx(1.0 - 0.254 - 0.2, abs=1e-15)
    # A square whose corner points at the robot's side: vertex-to-edge, 0.1 m.
    square = RegionSet((Polygon([(0.0, 0.315), (0.1, 0.415), (0.0, 0.515), (-0.1, 0.415)]),))
    assert JACKAL.clearance(square, *at)[0] == pytest.approx(0.1, abs=1e-15)
    assert JACKAL.clearance(RegionSet(()), *at)[0] == math.inf
    assert JACKAL.reach == pytest.approx(reach) and JACKAL.inscribed == 0.215


@settings(max_examples=examples(60), deadline=None)
@given(
    st.lists(st.one_of(circles, polygons()), min_size=1, max_size=4),
    st.floats(-2.0, 2.0),
    st.floats(-3.0, 3.0),
    heading,
)
def test_the_clearance_along_an_arc_keeps_the_collision_checks_bound(
    obstacles, v, omega, theta
) -> None:
    # Between two poses of an arc held for T, the footprint's points move at most
    # (|v| + reach |omega|) T: the check's lower bound (d_a + d_b - L) / 2 holds everywhere between.
    world, period = RegionSet(tuple(obstacles)), 0.1
    t = np.linspace(0.0, period, 2001)
    x, y, th = unicycle_arc(3.0, 0.0, theta, v, omega, t)
    d = JACKAL.clearance(world, x, y, th)
    bound = 0.5 * (d[0] + d[-1] - (abs(v) + JACKAL.reach * abs(omega)) * period)
    assert np.min(d) >= bound - 1e-12


class TurnInPlace:
    """Turns on the spot at ``omega`` for ever (a controller of the benchmark's loop)."""

    name, sensors, map_given, ending = "turn", (), False, None

    def __init__(self, omega: float) -> None:
        self.omega = omega

    def reset(self, task) -> None:
        pass

    def compute_command(self, readings) -> tuple[float, float]:
        return 0.0, self.omega

    def counters(self) -> dict[str, int]:
        return {}


def test_a_turning_rectangle_hits_what_its_disc_of_half_width_never_touches() -> None:
    # A post of radius 0.02 m whose nearest point is 0.29 m from the robot's centre: beyond the
    # half-width (0.215) and the half-length (0.254), within the half-diagonal (0.333).  Turning
    # on the spot, a disc of radius 0.215 never touches it; the rectangle's corner does.
    # (At once at full turn rate: the heading is omega t.)
    limits = Limits(robot_radius=0.215, max_turn_acceleration=1e6, time_limit=4.0, stuck_time=100.0)
    radius = limits.robot_radius
    post = Circle(0.0, 0.31, 0.02)
    world = World((inflate(post, radius),), (-2.0, 2.0, -2.0, 2.0))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (1.5, 1.5))
    omega = 1.0
    as_disc = run_case(TurnInPlace(omega), case, limits)
    assert as_disc.status == "timeout"
    assert as_disc.min_clearance == pytest.approx(0.31 - 0.02 - radius, abs=1e-4)
    as_body = run_case(TurnInPlace(omega), case, limits, footprint=JACKAL)
    assert as_body.status == "collision" and as_body.min_clearance < 0.0
    # The first contact, by GEOS on a dense grid of headings: the corner reaches the post.
    turns = np.linspace(0.0, 1.0, 200001)
    gaps = np.array([body(JACKAL, 0.0, 0.0, a).distance(shapely.Point(0.0, 0.31)) for a in
                     turns[::100]]) - 0.02  # fmt: skip
    coarse = int(np.argmax(gaps <= 0.0))
    assert gaps[coarse] <= 0.0 < gaps[coarse - 1]
    fine = turns[(coarse - 1) * 100 : coarse * 100 + 1]
    fine_gaps = [body(JACKAL, 0.0, 0.0, a).distance(shapely.Point(0.0, 0.31)) - 0.02 for a in fine]
    contact = float(fine[int(np.argmax(np.array(fine_gaps) <= 0.0))]) / omega
    # The run ends at the end of the period in which the corner first touched.
    period = limits.period
    assert as_body.time == pytest.approx(math.ceil(contact / period) * period, abs=1e-9)


def test_a_corner_that_grazes_a_post_between_two_samples_is_found() -> None:
    # Turning at 3 rad/s from heading 0, the corner (0.7023 rad off the heading) points at the
    # post at heading 0.525, halfway through the period from 0.15 to 0.2 s, and goes 1 mm into
    # it; at both ends of the period (0.075 rad either side) it is 12 mm clear.  Only the bound
    # with the body's reach, (|v| + reach |omega|) T, sends the check between the samples.
    limits = Limits(robot_radius=0.215, max_turn_acceleration=1e6, time_limit=1.0, stuck_time=9.0)
    reach, depth, r = JACKAL.reach, 0.001, 0.02
    direction = 0.525 + math.atan2(0.215, 0.254)
    centre = (reach + r - depth) * np.array([math.cos(direction), math.sin(direction)])
    post = Circle(float(centre[0]), float(centre[1]), r)
    world = World((inflate(post, limits.robot_radius),), (-2.0, 2.0, -2.0, 2.0))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (1.5, -1.5))
    at = np.array([0.0])
    for theta in (0.45, 0.6):
        ends = JACKAL.clearance(RegionSet((post,)), at, at, np.array([theta]))[0]
        assert 0.01 < ends < 0.013
    record = run_case(TurnInPlace(3.0), case, limits, footprint=JACKAL)
    assert record.status == "collision"
    assert record.time == pytest.approx(0.2, abs=1e-9)
    assert record.min_clearance == pytest.approx(-depth, abs=1e-4)


def test_no_footprint_is_the_disc_and_its_settings_are_unchanged() -> None:
    plain = BenchSettings(("random-circles",), ("polar",))
    with_rectangle = BenchSettings(("random-circles",), ("polar",), footprint=JACKAL)
    assert "footprint" not in plain.to_dict()
    assert with_rectangle.to_dict()["footprint"] == {
        "shape": "rectangle",
        "length": 0.508,
        "width": 0.43,
    }
    assert plain.fingerprint() != with_rectangle.fingerprint()


def test_the_footprint_option_is_parsed() -> None:
    assert Rectangle.parse("disc") is None
    assert Rectangle.parse("rectangle") == JACKAL
    assert Rectangle.parse("rectangle:0.6x0.4") == Rectangle(0.6, 0.4)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--footprint", "square"], "--footprint: must be disc, rectangle or rectangle:LxW"),
        (["--footprint", "rectangle:0.5"], "--footprint: give the size as LxW"),
        (["--footprint", "rectangle:0x0.4"], "--footprint: the length must be a number > 0"),
        (["--footprint", "rectangle:0.5xb"], "--footprint: the width must be a number > 0"),
        (["--footprint", "rectangle:0.5xinf"], "--footprint: the width must be a number > 0"),
        (
            ["--footprint", "rectangle", "--plant", "mujoco"],
            "--footprint: the mujoco plant's robot touches the obstacles with its own body",
        ),
    ],
)
def test_bad_footprints_are_refused_in_one_line(tmp_path, capsys, options, message) -> None:
    out = tmp_path / "out"
    code = main(["bench", "random-circles", "--cases", "1", "--out", str(out), *options])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()
