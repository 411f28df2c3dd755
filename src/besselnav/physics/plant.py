"""A physics plant: the robot's MJCF model moved by MuJoCo, behind the loop's plant protocol.

:class:`MujocoPlant` carries out each period's command as a robot does:

1. the loop's limits model (:class:`besselnav.loop.MotionLimits`) turns the command into the body
   speeds sent, as it does for the kinematic plant;
2. the robot's drive turns them into wheel speed targets, ``(v -+ omega b / 2) / r`` on its
   effective track ``b`` (:meth:`.robots.RobotModel.wheel_speeds`),
   held over the period (zero-order hold) by velocity servos with the motors' torque limits;
3. MuJoCo steps the model at its own time step, the one its MJCF file states (the Jackal's
   2 ms, 500 Hz: 25 steps per period at the benchmark's 20 Hz; the Burger's 1 ms, 1 kHz: its
   5 g caster on a 5.5 mm sphere needs it, see ``docs/physics.md``) with the wheels' friction on
   the ground and the obstacles' contacts;
4. the pose the loop reads is the chassis body's: its position and its yaw, unwrapped (the
   heading is continuous, as the loop's state always is).

The body speeds the loop records for the period (``Actuation.v, omega``) are those of the arc of
eq. (2) that joins the period's first pose to its last: ``omega = (theta_1 - theta_0) / T`` and
``v`` the chord's projection on the mean heading over ``T sinc(omega T / 2)``.

**Contacts.**  After every physics step the plant reads MuJoCo's contact sensor between the
robot's bodies and the obstacles' (:func:`.world.add_obstacles`); the first contact is kept
(:class:`Contact`: the sample whose period it fell in, the time, the contact point, the region).
A plant that reports contacts has ``reports_contact = True``: the loop then ends a run
``collision`` at the end of the period of the first contact (with ``stop_on_collision``), instead
of asking whether the pose's point entered an inflated region.

MuJoCo loads only when a plant is built (the ``physics`` extra: :func:`besselnav.physics.require`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as check
from ..core.obstacles import Region, RegionSet
from ..loop.limits import Delivery, MotionLimits
from ..loop.plants import Actuation, Disturbed
from ..loop.sensors import Pose3
from .robots import ROBOTS, RobotModel
from .world import OBSTACLES, add_obstacles, shrunk


@dataclass(frozen=True, slots=True)
class Contact:
    """The first contact of a run between the robot and an obstacle.

    ``k``: the sample whose period it fell in (the run ends at sample ``k + 1``); ``t``: the
    physics time, s; ``x, y``: the contact point, m; ``region``: the index of the obstacle's
    region in the plant's ``regions``; ``pose``: the robot's pose then ``(x, y, theta)``.
    """

    k: int
    t: float
    x: float
    y: float
    region: int
    pose: Pose3

    def to_dict(self) -> dict[str, Any]:
        """Its fields as plain JSON values (the pose as a list)."""
        return {
            "k": self.k,
            "t": self.t,
            "x": self.x,
            "y": self.y,
            "region": self.region,
            "pose": list(self.pose),
        }


def _robot(robot: str | RobotModel) -> RobotModel:
    if isinstance(robot, RobotModel):
        return robot
    if robot not in ROBOTS:
        raise check.ParameterError(
            "robot", f"must be one of {', '.join(ROBOTS)} for a physics plant, got {robot!r}"
        )
    return ROBOTS[robot]


def _yaw(quat: np.ndarray[Any, Any]) -> float:
    w, x, y, z = (float(c) for c in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoPlant:
    """The robot ``robot`` among ``regions``, moved by MuJoCo (module docstring).

    Parameters
    ----------
    limits : MotionLimits
        Applied to every command, as by :class:`besselnav.loop.KinematicPlant`.
    robot : str or RobotModel
        ``"jackal"`` or ``"turtlebot3"`` (:data:`.robots.ROBOTS`).
    regions : RegionSet or sequence of Region
        The obstacles, in the run's frame.
    inflation : float
        m: by how much ``regions`` were inflated (the benchmark's robot radius), taken back
        (:func:`besselnav.core.obstacles.shrunk`): the body meets the obstacles themselves.
    timestep : float or None
        The physics step, s (None: the model's); the control period must be a whole number of
        them.
    friction : float or None
        The wheels' sliding friction coefficient (None: the model's).
    """

    name = "mujoco"
    #: The loop ends a run at the first contact this plant reports (module docstring).
    reports_contact = True
    #: Kicks, slip and drift are the kinematic plant's; a closed loop's bookkeeping may set an
    #: empty :class:`besselnav.loop.Disturbed` here (the sampled engine's re-fit).
    disturbances: Disturbed | None = None

    def __init__(
        self,
        limits: MotionLimits,
        robot: str | RobotModel = "jackal",
        regions: RegionSet | Sequence[Region] = (),
        inflation: float = 0.0,
        timestep: float | None = None,
        friction: float | None = None,
    ) -> None:
        from . import require

        mujoco = require()
        self._mujoco = mujoco
        self.limits = limits
        self.robot = _robot(robot)
        listed = regions.regions if isinstance(regions, RegionSet) else tuple(regions)
        inflation = check.non_negative("inflation", inflation)
        self.regions = tuple(shrunk(r, inflation) for r in listed)
        spec = mujoco.MjSpec.from_file(str(self.robot.path))
        if timestep is not None:
            spec.option.timestep = check.positive("timestep", timestep)
        self.timestep = float(spec.option.timestep)
        if friction is not None:
            mu = check.positive("friction", friction)
            for geom in spec.geoms:  # the models name their wheels' geoms "...wheel..."
                if "wheel" in geom.name:
                    geom.friction = [mu, geom.friction[1], geom.friction[2]]
        owners = add_obstacles(spec, self.regions)
        # MuJoCo's contact sensor counts the contacts between the robot and the obstacles at
        # every step (the wheels' contacts with the ground are always there; it leaves them out).
        spec.add_sensor(
            name="obstacle_contact",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_XBODY,  # the chassis' subtree: the whole robot
            objname="chassis",
            reftype=mujoco.mjtObj.mjOBJ_BODY,
            refname=OBSTACLES,
            intprm=[1, 0, 1],  # data "found", no reduction, one slot
        )
        self.model = model = spec.compile()
        self.data = mujoco.MjData(model)
        # Geom id -> region index (-1: not an obstacle).
        self._owner = np.full(model.ngeom, -1, dtype=np.int64)
        for geom, index in owners.items():
            self._owner[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)] = index
        self._chassis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._height = float(spec.body("chassis").pos[2])
        self._actuators = [
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in side]
            for side in (self.robot.left, self.robot.right)
        ]
        self._encoders = [
            [int(model.jnt_qposadr[model.actuator_trnid[a, 0]]) for a in side]
            for side in self._actuators
        ]
        gyro = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "gyro")
        self._gyro = int(model.sensor_adr[gyro])
        found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "obstacle_contact")
        self._found = int(model.sensor_adr[found])
        self.reset((0.0, 0.0, 0.0))

    # -- the protocol ---------------------------------------------------------------------------

    def reset(self, pose: Pose3) -> None:
        """Place the robot's body at ``pose`` (m, m, rad), at rest (MuJoCo's data
        reset), with no contact and the gyro's integral at zero."""
        mujoco, model, data = self._mujoco, self.model, self.data
        mujoco.mj_resetData(model, data)
        x, y, theta = (float(c) for c in pose)
        data.qpos[:7] = (x, y, self._height, math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta))
        mujoco.mj_forward(model, data)
        self.x, self.y, self.theta = x, y, theta
        self.held: tuple[float, float] = (0.0, 0.0)
        self.sent = Delivery(0.0, 0.0)
        self.contact: Contact | None = None
        self._end: Pose3 = (x, y, theta)
        #: The gyro's yaw rate integrated at every physics step since the reset, rad.
        self.gyro_turn = 0.0

    def disturb(self, k: int, t: float) -> bool:
        """Nothing: the physics plant applies no kicks (False)."""
        return False

    def actuate(self, k: int, command: tuple[float, float], period: float) -> Actuation:
        """Send the limits' delivery of ``command`` ``(v, omega)`` (m/s, rad/s) to the wheels as
        speeds and step the physics over ``period`` (s), keeping the end pose and the first contact;
        the body speeds returned are those of the arc from the pose to the end pose (its turn over
        ``period``, its chord), which slip and contact may make differ from what was sent.

        Raises
        ------
        ParameterError
            Naming ``timestep`` when ``period`` is not a whole number of physics steps.
        """
        sent = self.limits.deliver(
            command, (self.sent.v, self.sent.omega), (self.sent.left, self.sent.right), period
        )
        left, right = self.robot.wheel_speeds(sent.v, sent.omega)
        ctrl = self.data.ctrl
        for a in self._actuators[0]:
            ctrl[a] = left
        for a in self._actuators[1]:
            ctrl[a] = right
        self._simulate(k, period)
        x1, y1, theta1 = self._end
        omega = (theta1 - self.theta) / period
        half = 0.5 * omega * period
        middle = self.theta + half
        chord = (x1 - self.x) * math.cos(middle) + (y1 - self.y) * math.sin(middle)
        v = chord / (period * (math.sin(half) / half if half else 1.0))
        return Actuation(sent, v, omega)

    def move(self, actuation: Actuation, period: float) -> None:
        """Take the end pose the physics reached in :meth:`actuate`, and hold its speeds."""
        self.x, self.y, self.theta = self._end
        self.held, self.sent = (actuation.v, actuation.omega), actuation.sent

    # -- the physics ----------------------------------------------------------------------------

    def steps(self, period: float) -> int:
        """The physics steps in one control period (it must hold a whole number of them)."""
        count = round(period / self.timestep)
        if count < 1 or abs(count * self.timestep - period) > 1e-9 * period:
            raise check.ParameterError(
                "timestep",
                f"the control period {period:g} s must be a whole number of physics steps "
                f"({self.timestep:g} s)",
            )
        return count

    def _simulate(self, k: int, period: float) -> None:
        """Step the physics over one period from sample ``k``; keep the end pose and the first
        contact with an obstacle."""
        mujoco, model, data = self._mujoco, self.model, self.data
        watching = self.contact is None and bool(self.regions)
        theta = self.theta
        gyro, found, dt, sensed = self._gyro + 2, self._found, self.timestep, data.sensordata
        turn = self.gyro_turn
        for _ in range(self.steps(period)):
            mujoco.mj_step(model, data)
            turn += float(sensed[gyro]) * dt
            if watching and sensed[found]:
                hit = self._obstacle_contact()
                if hit is not None:
                    point, region = hit
                    pose = self._pose(theta)
                    self.contact = Contact(
                        k, float(data.time), float(point[0]), float(point[1]), region, pose
                    )
                    watching = False
        self.gyro_turn = turn
        self._end = self._pose(theta)

    def _obstacle_contact(self) -> tuple[np.ndarray[Any, Any], int] | None:
        """The point and the region of a contact between an obstacle and the robot, if any."""
        contacts = self.data.contact
        owners = self._owner[contacts.geom]  # (ncon, 2)
        rows = np.flatnonzero((owners >= 0).any(axis=1) & (contacts.dist <= 0.0))
        if not rows.size:
            return None
        row = int(rows[0])
        return contacts.pos[row], int(owners[row].max())

    def _pose(self, previous: float) -> Pose3:
        """The chassis' pose, its yaw unwrapped next to ``previous`` (rad)."""
        data = self.data
        position = data.xpos[self._chassis]
        yaw = _yaw(data.xquat[self._chassis])
        theta = previous + math.remainder(yaw - previous, math.tau)
        return float(position[0]), float(position[1]), theta

    # -- what the sensors read ------------------------------------------------------------------

    @property
    def encoders(self) -> tuple[float, float]:
        """The wheels' angles, rad: the mean of each side's joints (the left and the right)."""
        qpos = self.data.qpos
        left, right = (sum(float(qpos[i]) for i in side) / len(side) for side in self._encoders)
        return left, right

    @property
    def yaw_rate(self) -> float:
        """The gyro's rate about the chassis' vertical axis, rad/s."""
        return float(self.data.sensordata[self._gyro + 2])

    @property
    def time(self) -> float:
        """The physics time since the last reset, s."""
        return float(self.data.time)


__all__ = ["Contact", "MujocoPlant"]
