"""A complete problem: start pose, goal, controller, avoidance regions and simulation settings.

Everything is validated here, once, so the engines can trust what they are given.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from . import _validation as check
from .controller import BesselController
from .drive import DifferentialDrive
from .engines import ENGINES
from .frames import Goal, Pose
from .obstacles import Region
from .sensors import Sensors


@dataclass(frozen=True, slots=True)
class SimulationSettings:
    """How a run is carried out and when it ends.

    Parameters
    ----------
    engine : str
        ``"analytic"`` (closed form, exact bases only), ``"ode"`` (integrates eq. 2) or
        ``"sampled"`` (the controller run at ``rate`` with zero-order hold, sensors and wheels).
    theta_stop : float
        The run ends when ``|theta - theta_goal|`` has decayed to this, rad.
    max_switches : int
        The run ends at the boundary hit that would be switch number ``max_switches + 1``.
    samples : int
        Output samples over the whole run (at least 2 per segment).
    depth_tolerance : float
        Hits shallower than this (m) may go unseen; deeper ones never do.
    rtol, atol : float
        Tolerances of the ode engine's integrator (``atol`` in metres and radians).
    rate : float
        Sampled engine: controller rate, Hz, > 0 (and above ``|a|``, see :class:`Scenario`).
    seed : int
        Sampled engine: seed of every random number the sensors draw, ``>= 0``.
    """

    engine: str = "analytic"
    theta_stop: float = 1e-4
    max_switches: int = 200
    samples: int = 1000
    depth_tolerance: float = 1e-9
    rtol: float = 1e-11
    atol: float = 1e-13
    rate: float = 50.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            known = ", ".join(repr(e) for e in ENGINES)
            raise check.ParameterError("engine", f"must be one of {known}, got {self.engine!r}")
        object.__setattr__(self, "theta_stop", check.positive("theta_stop", self.theta_stop))
        check.integer_at_least("max_switches", self.max_switches, 0)
        check.integer_at_least("samples", self.samples, 2)
        object.__setattr__(
            self, "depth_tolerance", check.positive("depth_tolerance", self.depth_tolerance)
        )
        object.__setattr__(self, "rtol", check.positive("rtol", self.rtol))
        object.__setattr__(self, "atol", check.positive("atol", self.atol))
        object.__setattr__(self, "rate", check.positive("rate", self.rate))
        check.integer_at_least("seed", self.seed, 0)


@dataclass(frozen=True, slots=True)
class Scenario:
    """One navigation problem.

    Parameters
    ----------
    start : Pose
        Start pose in the world frame.
    controller : BesselController
        Gains, number of terms and basis.
    regions : tuple of Region
        Avoidance regions (eq. 4), world frame.
    goal : Goal
        Goal pose and tolerance; the paper's is the origin with heading 0.
    settings : SimulationSettings
    name : str
        Used for output file names.
    drive : DifferentialDrive or None
        The robot's wheels (``[robot.drive]``); the sampled engine applies their limits, the
        others only report the wheel speeds they would need.
    sensors : Sensors
        Distance and heading sensors, read by the sampled engine; ideal by default.
    """

    start: Pose
    controller: BesselController = field(default_factory=BesselController)
    regions: tuple[Region, ...] = ()
    goal: Goal = field(default_factory=Goal)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    name: str = "scenario"
    drive: DifferentialDrive | None = None
    sensors: Sensors = field(default_factory=Sensors)

    def __post_init__(self) -> None:
        object.__setattr__(self, "regions", tuple(self.regions))
        engine = ENGINES[self.settings.engine]
        if engine.sampled and not self.settings.rate > -self.controller.a:
            # theta_(k+1) = (1 + a / rate) theta_k under zero-order hold: at rate <= |a| the held
            # turn rate overshoots theta = 0 within one period.
            raise check.ParameterError(
                "rate",
                f"must be > |a| = {-self.controller.a:g} Hz (one sample period must not turn the "
                f"robot past the goal heading), got {self.settings.rate}",
            )
        relative_heading = self.start.theta - self.goal.theta
        if relative_heading == 0.0:
            raise check.ParameterError(
                "start.theta",
                "must differ from goal.theta: with a zero relative heading the controller "
                "cannot turn (u2 = a theta = 0); turn in place first",
            )
        if abs(relative_heading) <= self.settings.theta_stop:
            raise check.ParameterError(
                "start.theta",
                f"|start.theta - goal.theta| must be > theta_stop ({self.settings.theta_stop}), "
                f"got {abs(relative_heading)}",
            )
        if self.regions and self.controller.terms < 3:
            raise check.ParameterError(
                "terms",
                "must be >= 3 when there are avoidance regions (eq. 6 adds a third equation), "
                f"got {self.controller.terms}",
            )
        for index, region in enumerate(self.regions):
            clearance = float(region.clearance(self.start.position))
            if not clearance > 0.0:
                raise check.ParameterError(
                    "start",
                    f"must lie outside every avoidance region, but it is {-clearance:.6g} m "
                    f"inside obstacles[{index}]",
                )
        if engine.needs_motion_model and not self.controller.basis.models_motion:
            raise check.ParameterError(
                "engine",
                f"{engine.name!r} needs a basis whose G(theta) C is the path it drives; basis "
                f"{self.controller.basis.name!r} is not (use engine 'ode')",
            )

    def to_dict(self) -> dict[str, Any]:
        """The scenario in the layout of a scenario file (``docs/scenarios.md``), with defaults."""
        settings = self.settings
        robot: dict[str, Any] = {"x": self.start.x, "y": self.start.y, "theta": self.start.theta}
        if self.drive is not None:
            robot["drive"] = self.drive.to_dict()
        # Sensors are shown where they matter: for the sampled engine, or when not ideal.
        shown = ENGINES[settings.engine].sampled or not self.sensors.ideal
        hardware = {"sensors": self.sensors.to_dict()} if shown else {}
        return {
            "version": 1,
            "name": self.name,
            "robot": robot,
            "goal": {
                "x": self.goal.x,
                "y": self.goal.y,
                "theta": self.goal.theta,
                "tolerance": self.goal.tolerance,
            },
            "controller": {
                "a": self.controller.a,
                "beta": self.controller.beta,
                "terms": self.controller.terms,
                "basis": self.controller.basis.name,
            },
            "obstacles": [region.to_dict() for region in self.regions],
            # Every setting is a key of the file's [simulation] table, under the same name.
            "simulation": {
                setting.name: getattr(settings, setting.name)
                for setting in dataclasses.fields(SimulationSettings)
            },
            **hardware,
        }

    def replace_settings(self, **changes: Any) -> Scenario:
        """A copy with some simulation settings changed (validated again)."""
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings, **changes))
