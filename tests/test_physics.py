"""The MuJoCo plant (besselnav.physics): its models against the values they state, its geometry
against the regions' clearance, its contacts against the poses' geometry, its motion against
the kinematic plant and an independent slip model, its determinism."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import examples

mujoco = pytest.importorskip("mujoco")

from besselnav.core.obstacles import Circle, Polygon, Wall  # noqa: E402
from besselnav.loop import MotionLimits  # noqa: E402
from besselnav.physics import JACKAL, ROBOTS, TURTLEBOT3  # noqa: E402
from besselnav.physics.plant import MujocoPlant  # noqa: E402
from besselnav.physics.sensors import Gyro, WheelOdometry  # noqa: E402
from besselnav.physics.world import region_geoms, shrunk, triangles  # noqa: E402

PERIOD = 0.05  # the benchmark's 20 Hz


def drive(plant: MujocoPlant, command: tuple[float, float], samples: int, k0: int = 0) -> None:
    for k in range(k0, k0 + samples):
        plant.move(plant.actuate(k, command, PERIOD), PERIOD)


# -- the models -----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_model_compiles_and_steps_without_warnings(name: str, capfd: pytest.CaptureFixture[str]):
    plant = MujocoPlant(MotionLimits(), name, [Circle(5.0, 0.0, 0.5)])
    drive(plant, (0.1, 0.3), 40)
    assert all(w.number == 0 for w in plant.data.warning), plant.data.warning
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_model_matches_its_stated_values(name: str):
    robot = ROBOTS[name]
    model = MujocoPlant(MotionLimits(), name).model
    chassis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
    assert model.body_subtreemass[chassis] == pytest.approx(robot.mass, rel=1e-9)
    # The wheels: the geoms of the bodies the actuators' joints turn.
    driven = {int(model.jnt_bodyid[model.actuator_trnid[a, 0]]) for a in range(model.nu)}
    assert len(driven) == len(robot.left) + len(robot.right)
    for geom in range(model.ngeom):
        if model.geom_bodyid[geom] in driven:
            assert model.geom_size[geom, 0] == pytest.approx(robot.wheel_radius, rel=1e-12)
    # The track and the wheelbase from the wheel joints' bodies, and the footprint radius from
    # every colliding geom's outline seen from above (boxes' corners, the wheels' rectangles).
    hinge = [model.body_pos[model.jnt_bodyid[model.actuator_trnid[a, 0]]] for a in range(model.nu)]
    ys = sorted({round(float(p[1]), 9) for p in hinge})
    xs = sorted({round(float(p[0]), 9) for p in hinge})
    assert ys[-1] - ys[0] == pytest.approx(robot.track, abs=1e-9)
    assert xs[-1] - xs[0] == pytest.approx(robot.wheelbase, abs=1e-9)
    reach = 0.0
    for geom in range(model.ngeom):
        body = model.geom_bodyid[geom]
        if body == 0 or model.geom_contype[geom] == 0:
            continue
        offset = model.body_pos[body] if body != chassis else np.zeros(3)
        centre = offset + model.geom_pos[geom]
        size = model.geom_size[geom]
        kind = model.geom_type[geom]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            half = size[:2]
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:  # a wheel: its axis along y
            half = np.array([size[0], size[1]])
        else:  # the caster's sphere
            half = np.array([size[0], size[0]])
        corners = np.abs(centre[:2]) + half
        reach = max(reach, float(np.hypot(*corners)))
    assert reach == pytest.approx(robot.footprint_radius, abs=1e-9)


# -- the geometry ---------------------------------------------------------------------------------


def _inside_geoms(region, points: np.ndarray) -> np.ndarray:
    """Whether each point (n, 2) lies in the union of ``region``'s geoms seen from above."""
    inside = np.zeros(len(points), dtype=bool)
    for geom in region_geoms(region):
        if geom["type"] == "mesh":
            (ax, ay), (bx, by), (cx, cy) = geom["triangle"]
            px, py = points[:, 0], points[:, 1]
            sides = [
                (bx - ax) * (py - ay) - (by - ay) * (px - ax),
                (cx - bx) * (py - by) - (cy - by) * (px - bx),
                (ax - cx) * (py - cy) - (ay - cy) * (px - cx),
            ]
            inside |= (sides[0] >= 0) & (sides[1] >= 0) & (sides[2] >= 0)
            continue
        centre = np.array(geom["pos"][:2])
        offset = points - centre
        if geom["type"] == "cylinder":
            inside |= np.hypot(offset[:, 0], offset[:, 1]) <= geom["size"][0]
        else:
            w, _, _, z = geom["quat"]
            heading = 2.0 * math.atan2(z, w)
            c, s = math.cos(heading), math.sin(heading)
            along = offset[:, 0] * c + offset[:, 1] * s
            across = -offset[:, 0] * s + offset[:, 1] * c
            inside |= (np.abs(along) <= geom["size"][0]) & (np.abs(across) <= geom["size"][1])
    return inside


@pytest.mark.parametrize(
    "region",
    [
        Circle(0.3, -0.2, 0.4),
        Polygon([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1]], margin=0.15),  # not convex
        Polygon([[0, 0], [1, 0], [0.5, 0.8]], margin=0.0),
        Wall((0.5, 0.5), (1.0, 2.0), margin=0.1),
    ],
)
def test_geoms_cover_exactly_the_region(region):
    """Seen from above, the geoms cover exactly the points the region's own clearance puts
    inside it (the rounded polygon's Minkowski sum is exact), but for the wall's finite
    length and thickness."""
    points = np.random.default_rng(7).uniform(-1.5, 3.0, size=(40000, 2))
    clearance = region.clearance(points)
    inside = _inside_geoms(region, points)
    away = np.abs(clearance) > 1e-9
    if isinstance(region, Wall):
        away &= clearance > -0.2 + 1e-9  # the box is 0.2 m thick behind its face
    np.testing.assert_array_equal(inside[away], clearance[away] < 0)


def test_triangles_tile_the_polygon():
    vertices = np.array([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1], [-0.5, 0.5]], dtype=float)
    pieces = triangles(vertices)
    assert len(pieces) == len(vertices) - 2
    area = sum(
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) for a, b, c in pieces
    )
    assert all(
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0 for a, b, c in pieces
    )
    x, y = vertices[:, 0], vertices[:, 1]
    assert area == pytest.approx(0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def test_shrunk_takes_the_inflation_back():
    assert shrunk(Circle(1, 2, 0.5), 0.2) == Circle(1, 2, 0.3)
    assert shrunk(Polygon([[0, 0], [1, 0], [0, 1]], 0.3), 0.2).margin == pytest.approx(0.1)
    assert shrunk(Wall((0, 0), (1, 0), 0.25), 0.25).margin == 0.0
    with pytest.raises(ValueError, match="robot_radius"):
        shrunk(Circle(0, 0, 0.1), 0.2)


# -- contacts -------------------------------------------------------------------------------------


def _front_gap(pose, centre, radius, half_length, half_width) -> float:
    """Distance from the chassis box (the footprint rectangle about the pose) to a disc."""
    x, y, theta = pose
    dx, dy = centre[0] - x, centre[1] - y
    c, s = math.cos(theta), math.sin(theta)
    along, across = dx * c + dy * s, -dx * s + dy * c
    ox = max(abs(along) - half_length, 0.0)
    oy = max(abs(across) - half_width, 0.0)
    return math.hypot(ox, oy) - radius


def test_contact_is_reported_in_the_period_it_happens_with_its_position():
    """The Jackal drives at a thin cylinder straight ahead (thinner than its track: the
    chassis' front face meets it); the contact falls in the period whose start pose leaves the
    face clear and whose end pose does not, at a point on the cylinder and the face."""
    cylinder = Circle(2.0, 0.0, 0.1)
    plant = MujocoPlant(MotionLimits(), "jackal", [cylinder])
    plant.reset((0.0, 0.0, 0.0))
    poses = [(plant.x, plant.y, plant.theta)]
    for k in range(200):
        plant.move(plant.actuate(k, (0.5, 0.0), PERIOD), PERIOD)
        poses.append((plant.x, plant.y, plant.theta))
        if plant.contact is not None:
            break
    contact = plant.contact
    assert contact is not None
    gaps = [_front_gap(p, (2.0, 0.0), 0.1, 0.210, 0.155) for p in poses]
    k = contact.k
    assert gaps[k] > 0.0 > gaps[k + 1] - 2e-3  # clear at the period's start, touching at its end
    assert all(g > 0.0 for g in gaps[:k])
    assert math.hypot(contact.x - 2.0, contact.y) == pytest.approx(0.1, abs=2e-3)
    assert contact.x - contact.pose[0] == pytest.approx(0.210, abs=2e-3)
    assert contact.region == 0
    assert k * PERIOD < contact.t <= (k + 1) * PERIOD + 1e-12


@settings(max_examples=examples(4), deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    name=st.sampled_from(sorted(ROBOTS)),
)
def test_no_contact_in_free_space(seed: int, name: str):
    """Random worlds whose obstacles all stay beyond the robot's footprint radius: a robot held
    still reports no contact."""
    rng = np.random.default_rng(seed)
    robot = ROBOTS[name]
    clear = robot.footprint_radius + 0.01
    regions = []
    for _ in range(6):
        angle, radius = rng.uniform(0, 2 * math.pi), rng.uniform(0.05, 0.5)
        distance = clear + radius + rng.uniform(0.0, 1.0)
        regions.append(Circle(distance * math.cos(angle), distance * math.sin(angle), radius))
    angle = rng.uniform(0, 2 * math.pi)
    normal = (-math.cos(angle), -math.sin(angle))
    margin = rng.uniform(0.0, 0.2)
    point = (-(clear + margin + 0.1) * normal[0], -(clear + margin + 0.1) * normal[1])
    regions.append(Wall(point, normal, margin))
    cx, cy = 3.0 * math.cos(angle + 2.0), 3.0 * math.sin(angle + 2.0)
    regions.append(Polygon([[cx, cy], [cx + 0.5, cy], [cx, cy + 0.5]], margin=0.1))
    plant = MujocoPlant(MotionLimits(), name, regions)
    plant.reset((0.0, 0.0, float(rng.uniform(-math.pi, math.pi))))
    drive(plant, (0.0, 0.0), 20)
    assert plant.contact is None


# -- motion ---------------------------------------------------------------------------------------


def _yaw_ratio(robot, command: tuple[float, float]) -> float:
    """Achieved over commanded yaw rate, averaged over 2 s after 2 s of settling."""
    plant = MujocoPlant(MotionLimits(), robot)
    drive(plant, command, 40)
    theta, t = plant.theta, plant.time
    drive(plant, command, 40, 40)
    return (plant.theta - theta) / (plant.time - t) / command[1]


def _coulomb_ratio(half_wheelbase: float, half_track: float) -> float:
    """A skid-steer's yaw rate over its wheels' differential rate turning in place, four wheels
    under equal loads with isotropic Coulomb friction: the sliding contacts' moments balance
    where omega / omega_wheels = b^2 / (a^2 + b^2) (found here by bisection on the moment, not
    from that formula)."""
    a, b = half_wheelbase, half_track

    def moment(ratio: float) -> float:
        total = 0.0
        for x, y, u in ((a, b, -b), (-a, b, -b), (a, -b, b), (-a, -b, b)):
            sx, sy = -ratio * y - u, ratio * x  # the contact's slip over the ground
            n = math.hypot(sx, sy)
            total += x * (-sy / n) - y * (-sx / n)
        return total

    lo, hi = 1e-6, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if moment(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_skid_steer_slip_matches_the_coulomb_model_and_clearpaths_multiplier():
    """With the wheels driven as a differential drive on the true track, the Jackal turns at
    the Coulomb model's share of the wheels' rate (0.673; Clearpath's own controller assumes
    1 / 1.5 = 0.667): measured 0.64 turning in place, 0.64 at 0.5 m/s.  With the multiplier of
    Clearpath's controller, the achieved yaw rate is within 5 % of the command."""
    expected = _coulomb_ratio(0.5 * JACKAL.wheelbase, 0.5 * JACKAL.track)
    assert expected == pytest.approx(0.6727, abs=1e-3)
    true_track = dataclasses.replace(JACKAL, track_multiplier=1.0)
    for command in ((0.0, 1.0), (0.5, 0.5)):
        assert _yaw_ratio(true_track, command) == pytest.approx(expected, abs=0.05)
    assert _yaw_ratio(JACKAL, (0.0, 1.0)) == pytest.approx(1.0, abs=0.05)


def test_differential_drive_turns_as_commanded():
    """The Burger's two wheels and frictionless caster: measured 0.974 of the commanded yaw rate
    (the wheels' two rim contacts 18 mm apart; the same at 1 ms and 0.5 ms steps)."""
    ratio = _yaw_ratio(TURTLEBOT3, (0.0, 1.0))
    assert 0.95 < ratio <= 1.0


def test_sensors_read_the_physics():
    """The encoders' odometry and the gyro's heading of a diff-drive that does not slip follow
    the true pose: the gyro to a milliradian, the odometry within the yaw shortfall."""
    from besselnav.loop.sensors import Readings, Sample

    plant = MujocoPlant(MotionLimits(), "turtlebot3")
    odometry, gyro = WheelOdometry(plant), Gyro(plant)
    plant.reset((1.0, 2.0, 0.5))
    odometry.reset((1.0, 2.0, 0.5))
    gyro.reset((1.0, 2.0, 0.5))
    for k in range(101):
        readings = Readings(k, k * PERIOD, PERIOD, plant.held)
        pose = (plant.x, plant.y, plant.theta)
        sample = Sample(k, k * PERIOD, *pose, math.inf, plant.sent, None)  # type: ignore[arg-type]
        odometry.read(sample, readings)
        gyro.read(sample, readings)
        plant.move(plant.actuate(k, (0.15, 0.6), PERIOD), PERIOD)
    assert readings.imu_heading == pytest.approx(pose[2], abs=1e-3)  # type: ignore[attr-defined]
    assert readings.yaw_rate == pytest.approx(0.6 * 0.974, abs=0.02)  # type: ignore[attr-defined]
    assert readings.odometry is not None
    x, y, theta = readings.odometry
    # The odometry assumes the wheels' kinematics; the robot turns 2.6 % less (above).
    turned = pose[2] - 0.5
    assert theta - pose[2] == pytest.approx(0.026 * turned, abs=0.01 * turned)
    assert math.hypot(x - pose[0], y - pose[1]) < 0.05 * 0.15 * 100 * PERIOD


# -- determinism ----------------------------------------------------------------------------------

_RUN = """
import sys
from besselnav.core.obstacles import Circle
from besselnav.loop import MotionLimits
from besselnav.physics.plant import MujocoPlant
p = MujocoPlant(MotionLimits(max_speed=1.0), "jackal", [Circle(1.5, 0.4, 0.2)])
p.reset((0.0, 0.0, 0.3))
for k in range(60):
    p.move(p.actuate(k, (0.8, 0.4 - 0.01 * k), 0.05), 0.05)
sys.stdout.write(repr((p.x, p.y, p.theta, p.held, p.contact and p.contact.to_dict())))
"""


def test_same_run_same_bits_in_one_process_and_across_processes():
    here = {}
    exec(_RUN.replace("sys.stdout.write(", "here['out'] = ("), {"here": here})
    again = {}
    exec(_RUN.replace("sys.stdout.write(", "here['out'] = ("), {"here": again})
    assert here["out"] == again["out"]
    other = subprocess.run(
        [sys.executable, "-c", _RUN], capture_output=True, text=True, check=True, timeout=120
    )
    assert other.stdout == here["out"]


def test_a_plant_reset_runs_again_to_the_bit():
    plant = MujocoPlant(MotionLimits(), "turtlebot3", [Circle(1.0, 0.0, 0.2)])
    runs = []
    for _ in range(2):
        plant.reset((0.0, 0.1, 0.0))
        drive(plant, (0.2, 0.1), 30)
        runs.append((plant.x, plant.y, plant.theta, plant.encoders, plant.gyro_turn))
    assert runs[0] == runs[1]


# -- the laser ------------------------------------------------------------------------------------


def test_ray_laser_ranges_are_the_analytic_distances_to_the_geometry():
    """Rays from (0.3, -0.2) at heading 0.4 against two cylinders and a wall: each range is the
    ray's analytic first intersection (a quadratic for a circle, a line for the wall's face), or
    inf beyond the maximum range; the robot's own body and the ground are not seen."""
    from besselnav.physics.laser import RayLaser

    circles = [Circle(2.0, 0.5, 0.4), Circle(-1.0, 1.5, 0.3)]
    wall = Wall((0.0, -3.0), (0.0, 1.0), margin=0.1)  # its face on y = -2.9
    plant = MujocoPlant(MotionLimits(), "jackal", [*circles, wall])
    pose = (0.3, -0.2, 0.4)
    plant.reset(pose)
    laser = RayLaser(plant, beams=90, max_range=8.0)
    ranges = laser.ranges(pose)
    expected = np.full(90, math.inf)
    for i, angle in enumerate(pose[2] + laser.angles):
        d = np.array([math.cos(angle), math.sin(angle)])
        best = math.inf
        for c in circles:
            f = np.array([pose[0] - c.x, pose[1] - c.y])
            b, q = float(f @ d), float(f @ f) - c.radius**2
            if b * b - q >= 0.0 and -b - math.sqrt(b * b - q) > 0.0:
                best = min(best, -b - math.sqrt(b * b - q))
        if d[1] < 0.0:
            best = min(best, (-2.9 - pose[1]) / d[1])
        expected[i] = best if best <= 8.0 else math.inf
    assert np.isfinite(expected).sum() > 20 and np.isinf(expected).sum() > 10
    np.testing.assert_array_equal(np.isinf(ranges), np.isinf(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(ranges[finite], expected[finite], atol=1e-9)


def test_friction_is_set_on_the_wheels_only():
    for name, robot in ROBOTS.items():
        model = MujocoPlant(MotionLimits(), name, friction=0.77).model
        driven = {int(model.jnt_bodyid[model.actuator_trnid[a, 0]]) for a in range(model.nu)}
        for geom in range(model.ngeom):
            wheel = model.geom_bodyid[geom] in driven
            assert (model.geom_friction[geom, 0] == 0.77) == wheel, (name, geom)
        assert robot.name == name
