"""The robots a physics plant can move: their MJCF models (package data) and the values stated
for them, which the tests check against the compiled models.

* ``jackal``: a Jackal-like four-wheel skid-steer robot (Clearpath Robotics' ``jackal_description``,
  ``urdf/jackal.urdf.xacro``: wheelbase 0.262 m, track 0.37559 m, wheel radius 0.098 m, chassis
  16.523 kg and four wheels of 0.477 kg: 18.431 kg).  Clearpath's own drive controller
  (``jackal_control/config/control.yaml``) turns a command into wheel speeds, and wheel speeds
  into odometry, with the track multiplied by ``wheel_separation_multiplier: 1.5``: the slip of a
  skid-steer turn, measured on the robot.  Its speed limits there: 2.0 m/s, 4.0 rad/s.
* ``turtlebot3``: a TurtleBot3-Burger-like differential drive with a ball caster (ROBOTIS'
  ``turtlebot3_description``, ``urdf/turtlebot3_burger.urdf``: wheel radius 0.033 m, wheel
  separation 0.160 m, 1.00173 kg with the laser's housing and the caster).  Its speed limits are
  the Burger's specification (ROBOTIS e-manual): 0.22 m/s, 2.84 rad/s; its Dynamixel XL430-W250
  wheel motors stall at 1.4 N m (11.1 V, the same manual).

What the descriptions do not give, and is assumed here (``docs/physics.md``): the wheel servos'
gain ``kv`` (the torque per rad/s of speed error: 100 and 2 N m s/rad, velocity loops of about a
millisecond on each wheel's share of the robot's inertia, so that a wheel tracks its target until
its torque limit), the Jackal's torque limit (5 N m per wheel, about twice what the wheel's
friction passes to the ground, 0.5 x 45 N x 0.098 m = 2.2 N m: the wheels, not the motors, limit
a turn) and the motors' inertia seen at the wheels through their gearboxes (armature: 0.05 and
0.0005 kg m^2; without it MuJoCo's skid-steer turn depends on the time step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from .. import _validation as check


@dataclass(frozen=True, slots=True)
class RobotModel:
    """One robot: its MJCF file and the values stated for it (module docstring).

    Parameters
    ----------
    name : str
    file : str
        The MJCF file's name under ``besselnav/physics/models``.
    mass : float
        Total mass, kg.
    wheel_radius : float
        m.
    track : float
        Distance between the left and right wheels' mid-planes, m.
    wheelbase : float
        Distance between the front and rear axles, m (0 for one axle).
    track_multiplier : float
        The command ``(v, omega)`` is turned into wheel speeds, and the encoders into odometry,
        with the track times this (the skid-steer's effective track; 1 for a differential drive).
    left, right : tuple of str
        The actuators (and the hinge joints of the same names' wheels) of each side.
    footprint_radius : float
        Radius of the smallest disc about the pose's point that holds the robot's outline seen
        from above (the body and the wheels), m.
    max_speed : float
        m/s, from the robot's own drive configuration.
    max_turn_rate : float
        rad/s.
    """

    name: str
    file: str
    mass: float
    wheel_radius: float
    track: float
    wheelbase: float
    track_multiplier: float
    left: tuple[str, ...]
    right: tuple[str, ...]
    footprint_radius: float
    max_speed: float
    max_turn_rate: float

    @property
    def path(self) -> Path:
        """The MJCF file."""
        return Path(str(resources.files("besselnav.physics") / "models" / self.file))

    @property
    def effective_track(self) -> float:
        """``track * track_multiplier``, m."""
        return self.track * self.track_multiplier

    def wheel_speeds(self, v: float, omega: float) -> tuple[float, float]:
        """``(left, right)`` wheel speeds (rad/s) for the body speeds ``(v, omega)`` (m/s,
        rad/s), on the effective track: ``(v -+ omega b / 2) / r``."""
        spin = 0.5 * omega * self.effective_track
        return (v - spin) / self.wheel_radius, (v + spin) / self.wheel_radius


def _corner(x: float, y: float) -> float:
    return math.hypot(x, y)


#: Jackal: the chassis box 0.420 x 0.310 m about the wheels' centre; the wheels (radius 0.098 m,
#: width 0.040 m) at x = +-0.131 m, y = +-0.187795 m reach x = 0.229 m, y = 0.207795 m.
JACKAL = RobotModel(
    name="jackal",
    file="jackal.xml",
    mass=16.523 + 4 * 0.477,
    wheel_radius=0.098,
    track=0.37559,
    wheelbase=0.262,
    track_multiplier=1.5,
    left=("front_left", "rear_left"),
    right=("front_right", "rear_right"),
    footprint_radius=max(_corner(0.210, 0.155), _corner(0.131 + 0.098, 0.187795 + 0.020)),
    max_speed=2.0,
    max_turn_rate=4.0,
)

#: TurtleBot3 Burger: the base box 0.140 x 0.140 m centred 0.032 m behind the wheel axle, its
#: far corners at (-0.102, +-0.070) m; the wheels (radius 0.033 m, width 0.018 m) at y = +-0.080.
TURTLEBOT3 = RobotModel(
    name="turtlebot3",
    file="turtlebot3.xml",
    mass=0.82573504 + 2 * 0.02849894 + 0.005 + 0.114,
    wheel_radius=0.033,
    track=0.160,
    wheelbase=0.0,
    track_multiplier=1.0,
    left=("left",),
    right=("right",),
    footprint_radius=max(_corner(0.102, 0.070), _corner(0.033, 0.080 + 0.009)),
    max_speed=0.22,
    max_turn_rate=2.84,
)

#: Every robot by name.
ROBOTS: dict[str, RobotModel] = {"jackal": JACKAL, "turtlebot3": TURTLEBOT3}


#: The plants a scenario file may name (``[robot.plant] name``).
PLANT_NAMES = ("kinematic", "mujoco")


@dataclass(frozen=True, slots=True)
class PlantSettings:
    """``[robot.plant]`` of a scenario file: what moves the robot in the sampled engine.

    Parameters
    ----------
    name : str
        ``"kinematic"`` (the exact unicycle, the default) or ``"mujoco"`` (the physics plant).
    robot : str
        A physics robot (:data:`ROBOTS`), with ``name = "mujoco"``.
    friction : float or None
        The wheels' sliding friction coefficient, > 0 (None: the model's).
    timestep : float or None
        The physics step, s, > 0 (None: the robot's MJCF file's).
    position : str
        What the position sensor (``[sensors.position]``) reads: ``"true"`` (the true
        position, the default) or ``"odometry"`` (the wheel encoders' odometry,
        :class:`besselnav.physics.sensors.OdometryPosition`).
    """

    name: str = "kinematic"
    robot: str = "jackal"
    friction: float | None = None
    timestep: float | None = None
    position: str = "true"

    def __post_init__(self) -> None:
        if self.position not in ("true", "odometry"):
            raise check.ParameterError(
                "plant.position", f"must be 'true' or 'odometry', got {self.position!r}"
            )
        if self.name not in PLANT_NAMES:
            raise check.ParameterError(
                "plant.name", f"must be one of {', '.join(PLANT_NAMES)}, got {self.name!r}"
            )
        if self.robot not in ROBOTS:
            raise check.ParameterError(
                "plant.robot", f"must be one of {', '.join(ROBOTS)}, got {self.robot!r}"
            )
        for name in ("friction", "timestep"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check.positive(f"plant.{name}", value))

    @property
    def physics(self) -> bool:
        """Whether a physics plant moves the robot."""
        return self.name != "kinematic"

    def to_dict(self) -> dict[str, Any]:
        """As ``[robot.plant]`` (what is None left out)."""
        data: dict[str, Any] = {"name": self.name, "robot": self.robot}
        data.update({k: getattr(self, k) for k in ("friction", "timestep") if getattr(self, k)})
        if self.position != "true":
            data["position"] = self.position
        return data


__all__ = ["JACKAL", "PLANT_NAMES", "ROBOTS", "TURTLEBOT3", "PlantSettings", "RobotModel"]
