"""A complete problem: start pose, goal, controller, avoidance regions and simulation settings.

Every field is validated here, once, at construction; what an engine or an avoidance mode needs of
a scenario on top (a basis that models its motion, a rate above ``|a|``, a map to plan over) is
asked by :func:`besselnav.engines.check`, which :func:`besselnav.simulate` and the scenario-file
reader call.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _validation as check
from .core.controller import BesselController
from .core.disturbances import Disturbances
from .core.drive import DifferentialDrive
from .core.feedback import Feedback
from .core.frames import Goal, Pose
from .core.obstacles import Region
from .core.sensors import Sensors
from .loop.limits import BodyLimits
from .physics.robots import PlantSettings

if TYPE_CHECKING:
    from .core.timing import TimingLimits

#: Largest start or goal coordinate, m: beyond it, sums and squares along the path (clearances,
#: speed bounds, path lengths) leave double precision's range before the fit's coefficients do.
MAX_COORDINATE = 1e100
#: Most output samples of a run: 10^7 rows of trajectory.csv are about 1.5 GB already.
MAX_SAMPLES = 10_000_000
#: Smallest theta_stop, rad: the terms of G(theta) go like theta^(2i+1) and must stay in range.
MIN_THETA_STOP = 1e-30
#: The heading laws of ``[controller] timing`` (docs/timing.md): the paper's ``u2 = a theta``, or
#: the path of each segment driven as fast as the robot's limits allow.
TIMINGS = ("exponential", "time-optimal")
#: Smallest depth_tolerance, m: below double precision's resolution of a position of 1 m.
MIN_DEPTH_TOLERANCE = 1e-16


@dataclass(frozen=True, slots=True)
class SimulationSettings:
    """How a run is carried out and when it ends.

    Parameters
    ----------
    engine : str
        ``"analytic"`` (closed form, exact bases only), ``"ode"`` (integrates eq. 2) or
        ``"sampled"`` (the controller run at ``rate`` with zero-order hold, sensors and wheels):
        a name in :data:`besselnav.engines.ENGINES` (:func:`besselnav.engines.check` asks).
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
        Sampled engine: controller rate, Hz, > 0 (and above ``|a|`` under the paper's timing,
        see :func:`besselnav.engines.check`).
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
        if not isinstance(self.engine, str) or not self.engine:
            raise check.ParameterError("engine", f"must be an engine's name, got {self.engine!r}")
        object.__setattr__(self, "theta_stop", check.positive("theta_stop", self.theta_stop))
        if self.theta_stop < MIN_THETA_STOP:
            raise check.ParameterError(
                "theta_stop", f"must be >= {MIN_THETA_STOP:g} rad, got {self.theta_stop}"
            )
        check.integer_at_least("max_switches", self.max_switches, 0)
        check.integer_at_least("samples", self.samples, 2)
        if self.samples > MAX_SAMPLES:
            raise check.ParameterError(
                "samples", f"must be an integer <= {MAX_SAMPLES}, got {self.samples}"
            )
        object.__setattr__(
            self, "depth_tolerance", check.positive("depth_tolerance", self.depth_tolerance)
        )
        if self.depth_tolerance < MIN_DEPTH_TOLERANCE:
            raise check.ParameterError(
                "depth_tolerance",
                f"must be >= {MIN_DEPTH_TOLERANCE:g} m, got {self.depth_tolerance}",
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
        Distance, heading and (optional) position sensors, read by the sampled engine; ideal by
        default, no position sensor.
    disturbances : Disturbances
        Slip, kicks and drift (``[disturbances]``), applied by the sampled engine; none by default.
    feedback : Feedback
        ``[controller] feedback``: the sampled engine's use of the position sensor (the analytic
        and ode engines are the paper's open loop and ignore it, as they ignore the sensors).
    avoidance : str
        ``[controller] avoidance``: what happens at a boundary, a name in
        :data:`besselnav.engines.AVOIDANCE` (``docs/avoidance.md``): ``"paper"`` (eq. 6 as the
        paper states it, default), ``"guarded"`` (the speed after a switch capped, cascades
        broken), ``"planned"`` (segments certified clear on the map of ``regions``, chained
        along the shortest route) or ``"sensed"`` (segments planned over a map the robot senses
        with its distance sensor: the benchmark's ``bessel-guarded``; sampled engine).
    limits : BodyLimits
        ``[robot.limits]``: the body's speed, turn-rate and acceleration limits, which the
        sampled engine applies before the drive's (none by default).
    plant : PlantSettings
        ``[robot.plant]``: what moves the robot in the sampled engine, the exact unicycle
        (default) or a physics robot (:mod:`besselnav.physics`, ``docs/physics.md``).
    """

    start: Pose
    controller: BesselController = field(default_factory=BesselController)
    regions: tuple[Region, ...] = ()
    goal: Goal = field(default_factory=Goal)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    name: str = "scenario"
    drive: DifferentialDrive | None = None
    sensors: Sensors = field(default_factory=Sensors)
    disturbances: Disturbances = field(default_factory=Disturbances)
    feedback: Feedback = field(default_factory=Feedback)
    avoidance: str = "paper"
    limits: BodyLimits = field(default_factory=BodyLimits)
    plant: PlantSettings = field(default_factory=PlantSettings)
    timing: str = "exponential"

    def __post_init__(self) -> None:
        object.__setattr__(self, "regions", tuple(self.regions))
        if self.timing not in TIMINGS:
            close = difflib.get_close_matches(str(self.timing), TIMINGS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise check.ParameterError(
                "timing", f"must be 'exponential' or 'time-optimal', got {self.timing!r}{hint}"
            )
        if self.timing == "time-optimal":
            self.timing_limits()  # a speed or turn-rate limit, or the timing cannot be computed
        if not isinstance(self.avoidance, str) or not self.avoidance:
            raise check.ParameterError(
                "avoidance", f"must be an avoidance mode's name, got {self.avoidance!r}"
            )
        if self.feedback.refit and self.sensors.position is None:
            raise check.ParameterError(
                "feedback",
                "'refit' needs a position sensor ([sensors.position]): the re-fit compares a "
                "measured position with the controller's prediction",
            )
        if self.plant.position == "odometry" and not self.plant.physics:
            raise check.ParameterError(
                "plant.position",
                "'odometry' reads a physics plant's wheel encoders ([robot.plant] name = "
                '"mujoco")',
            )
        if self.plant.physics and self.disturbances.active:
            raise check.ParameterError(
                "disturbances",
                "the physics plant has its own slip; kicks, slip and drift are the kinematic "
                'plant\'s ([robot.plant] name = "kinematic")',
            )
        if self.disturbances.slip.active and self.drive is None:
            raise check.ParameterError(
                "disturbances.slip",
                "needs a differential drive ([robot.drive]): slip acts on each wheel's speed",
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
        self._check_in_range(relative_heading)
        if self.regions and self.controller.terms < 3:
            raise check.ParameterError(
                "terms",
                "must be >= 3 when there are avoidance regions (eq. 6 adds a third equation), "
                f"got {self.controller.terms}",
            )
        for index, region in enumerate(self.regions):
            clearance = float(region.clearance(self.start.position))
            if not clearance > 0.0:
                where = (
                    f"on the boundary of obstacles[{index}]"
                    if clearance == 0.0
                    else f"{-clearance:.6g} m inside obstacles[{index}]"
                )
                raise check.ParameterError(
                    "start", f"must lie outside every avoidance region, but it is {where}"
                )

    def timing_limits(self) -> TimingLimits:
        """The limits the time-optimal timing keeps: ``[robot.limits]`` and, with a drive, its
        wheels' (``[robot.drive]``).

        Raises
        ------
        ParameterError
            Naming ``timing`` when none of ``max_speed``, ``max_turn_rate`` and the drive's
            ``max_wheel_speed`` is finite (the heading would turn infinitely fast).
        """
        # Here: the timing's passes are compiled (numba), which `import besselnav` should not load.
        from .core.timing import TimingLimits

        limits = self.limits
        try:
            return TimingLimits(
                limits.max_speed,
                limits.max_turn_rate,
                limits.max_acceleration,
                limits.max_turn_acceleration,
                self.drive,
            )
        except check.ParameterError:
            raise check.ParameterError(
                "timing",
                "'time-optimal' needs a speed or turn-rate limit: [robot.limits] max_speed or "
                "max_turn_rate, or [robot.drive] max_wheel_speed",
            ) from None

    def _check_in_range(self, relative_heading: float) -> None:
        """Refuse numbers the run could not compute with (overflow, underflow), by name."""
        for name, value in (
            ("start.x", self.start.x),
            ("start.y", self.start.y),
            ("goal.x", self.goal.x),
            ("goal.y", self.goal.y),
        ):
            if abs(value) > MAX_COORDINATE:
                raise check.ParameterError(
                    name, f"must be within +-{MAX_COORDINATE:g} m, got {value:g}"
                )
        a = self.controller.a
        duration = math.log(abs(relative_heading) / self.settings.theta_stop) / -a
        if not math.isfinite(duration) or not math.isfinite(a * relative_heading):
            raise check.ParameterError(
                "a",
                f"{a:g} 1/s with a start heading of {relative_heading:g} rad leaves double "
                f"precision's range (the run would last {duration:g} s)",
            )
        local = self.goal.to_goal_frame(self.start.position)
        with np.errstate(all="ignore"):  # overflow is what is looked for here, and refused
            try:
                coefficients = self.controller.fit(
                    float(local[0]), float(local[1]), relative_heading
                )
                speed = float(self.controller.forward_speed(relative_heading, coefficients))
            except (ArithmeticError, ValueError, np.linalg.LinAlgError):
                coefficients, speed = np.array([math.inf]), math.inf
            except RuntimeError as error:  # a singular fit: no C(0) places the path at the start
                raise check.ParameterError("start", f"cannot be fitted: {error}") from None
        if not (np.all(np.isfinite(coefficients)) and math.isfinite(speed)):
            raise check.ParameterError(
                "start",
                f"cannot be fitted: the coefficients C(0) (or the start speed H C) of the start "
                f"({self.start.x:g}, {self.start.y:g}, heading {self.start.theta:g}) overflow "
                "double precision",
            )

    def to_dict(self) -> dict[str, Any]:
        """The scenario in the layout of a scenario file (``docs/scenarios.md``), with defaults."""
        settings = self.settings
        robot: dict[str, Any] = {"x": self.start.x, "y": self.start.y, "theta": self.start.theta}
        if self.drive is not None:
            robot["drive"] = self.drive.to_dict()
        if self.limits.any:
            robot["limits"] = self.limits.to_dict()
        if self.plant.physics:
            robot["plant"] = self.plant.to_dict()
        # Sensors are shown where they matter: for the sampled engine, which reads them, or
        # when not ideal.
        shown = (
            settings.engine == "sampled"
            or not self.sensors.ideal
            or self.sensors.position is not None
        )
        hardware = {"sensors": self.sensors.to_dict()} if shown else {}
        controller = {
            "a": self.controller.a,
            "beta": self.controller.beta,
            "terms": self.controller.terms,
            "basis": self.controller.basis.name,
        }
        extra: dict[str, Any] = {}
        # Shown only when set, so the summaries of the paper's open loop keep their layout.
        if self.feedback != Feedback():
            controller.update(self.feedback.to_dict())
        if self.avoidance != "paper":
            controller["avoidance"] = self.avoidance
        if self.timing != "exponential":
            controller["timing"] = self.timing
        if self.disturbances.active:
            extra["disturbances"] = self.disturbances.to_dict()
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
            "controller": controller,
            "obstacles": [region.to_dict() for region in self.regions],
            # Every setting is a key of the file's [simulation] table, under the same name.
            "simulation": {
                setting.name: getattr(settings, setting.name)
                for setting in dataclasses.fields(SimulationSettings)
            },
            **hardware,
            **extra,
        }

    def replace_settings(self, **changes: Any) -> Scenario:
        """A copy with some simulation settings changed (its fields validated again)."""
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings, **changes))


def goal_warnings(scenario: Scenario) -> list[str]:
    """What a scenario's regions will do near its goal, one sentence each (empty: nothing).

    A goal inside a region is Theorem 1's infinite-switching case: every approach to the goal
    hits the region, so the switches never end and the run ends at ``max_switches`` or
    ``precision_lost``, far from the goal (the excursions between switches grow; see
    docs/paper-verification.md).  A goal on a region's boundary, or outside but within its
    tolerance of one, is reached only by touching the region, with the same risk (a path that
    reaches the boundary point from outside still converges).
    """
    goal = scenario.goal.position
    warnings = []
    for index, region in enumerate(scenario.regions):
        clearance = float(region.clearance(goal))
        if clearance == 0.0:
            warnings.append(
                f"the goal lies on the boundary of obstacles[{index}]: the robot reaches it only "
                "by touching the region; the switching law may switch without end (Theorem 1's "
                "infinite-switching case) and the run end at max_switches "
                f"({scenario.settings.max_switches}) or precision_lost; the planned mode cannot "
                "keep its margin there and ends stuck"
            )
        elif clearance < 0.0:
            warnings.append(
                f"the goal lies inside obstacles[{index}] ({-clearance:.3g} m deep): the robot "
                "cannot reach it; the switching law switches without end (Theorem 1's "
                "infinite-switching case) and the run will end at max_switches "
                f"({scenario.settings.max_switches}) or precision_lost, not converged"
            )
        elif clearance <= scenario.goal.tolerance:
            warnings.append(
                f"the goal lies {clearance:.3g} m from obstacles[{index}], within its tolerance "
                f"({scenario.goal.tolerance:g} m): the last approach may touch the region and "
                "switch again and again instead of converging"
            )
    return warnings
