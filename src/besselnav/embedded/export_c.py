"""Generate the C99 controller: ``besselnav_ctrl.h`` (constants, state, API), ``besselnav_ctrl.c``,
``example_main.c`` and a ``Makefile``.

The C source is fixed text (``c/besselnav_ctrl.c``, package data); only the header changes with
the scenario, so that every export compiles the code the test suite checked.  The header holds
the scenario's values as constants: the basis, ``N``, ``a``, ``beta`` (eqs. 3 and 6), the sampled
engine's rate, ``theta_stop``, switch limit, the distance sensor's hysteresis and the depth
tolerance behind ``precision_lost``, the goal pose (the change of frame), and the drive.

With ``timing="time-optimal"`` the export also carries the time-optimal schedule of the
scenario's first segment (:mod:`besselnav.core.timing`, under the scenario's ``[robot.limits]``
and drive) in a fifth file, ``besselnav_schedule.h`` (:mod:`.schedule_table`), and the header
says ``BN_HAS_SCHEDULE 1``.

Nothing here imports matplotlib: the numerical core and this generator stay light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from .. import _validation as check
from ..core.controller import BesselController
from ..core.drive import DifferentialDrive
from ..core.rules import SINGULAR_CONDITION
from ..core.timing import DEFAULT_INTERVALS, MIN_INTERVALS, TimingLimits, time_optimal
from ..scenario import Scenario, SimulationSettings
from .schedule_table import (
    MAX_INDEX,
    ScheduleTable,
    render_schedule_header,
    schedule_macros,
    schedule_table,
)

#: The generated files, in the order they are written.
FILES = ("besselnav_ctrl.h", "besselnav_ctrl.c", "example_main.c", "Makefile")
#: The fifth file, written with the time-optimal timing: the schedule's arrays.
SCHEDULE_FILE = "besselnav_schedule.h"
#: The heading laws the export offers (``--timing``): the paper's ``u2 = a theta``, or the
#: time-optimal schedule of the first segment (docs/timing.md).
TIMINGS = ("exponential", "time-optimal")
#: What the generated Makefile builds from them (``make clean`` removes these): a new export into
#: the same directory removes them too, since they were built from the files it replaces.
BUILD_PRODUCTS = ("example", "example_main.o", "besselnav_ctrl.o")
#: Fewest terms: the switching law (eq. 6) has three equations.
MIN_TERMS = 3
#: Most terms the C export offers: the test suite checks N = 3..8; beyond 20 the fixed-size
#: arrays and the float build's powers theta^(2N+1) are not checked at all.
MAX_TERMS = 20
#: Headings (rad, from the goal's) the C Bessel functions are compiled for, at least: one turn.
DEFAULT_THETA_MAX = 2.0 * math.pi
#: Largest heading range the C export compiles: its Bessel table grows with it (one order per
#: radian), and no start beyond ten turns from the goal heading is a sensible one.
LARGEST_THETA_MAX = 64.0
#: The C types the export computes in (``--precision``).
PRECISIONS = ("float", "double")
#: A float build cannot resolve a system of condition beyond about 1/eps = 8e6: it calls one
#: of 1e6 singular (its solution would carry no correct digit beyond the first).
FLOAT_SINGULAR_CONDITION = 1e6


class ExportError(ValueError):
    """A request the C export cannot carry out: ``"<part>: <why>"``, one line."""


@dataclass(frozen=True, slots=True)
class ExportSpec:
    """Everything the generated header states, validated.

    ``goal`` is the world pose of the goal (the change of frame); ``start`` the world start pose
    the example program begins at.  ``theta_max`` (rad, from the goal's heading) bounds the
    headings ``bn_fit`` and ``bn_switch`` accept.
    """

    name: str
    basis: str
    terms: int
    a: float
    beta: float
    precision: str
    rate: float
    theta_stop: float
    theta_max: float
    max_switches: int
    hysteresis: float
    depth_tolerance: float
    goal: tuple[float, float, float]
    start: tuple[float, float, float]
    drive: DifferentialDrive | None
    schedule: ScheduleTable | None = None


def export_spec(
    scenario: Scenario | None,
    *,
    basis: str | None = None,
    terms: int | None = None,
    a: float | None = None,
    beta: float | None = None,
    precision: str = "double",
    timing: str = "exponential",
    intervals: int | None = None,
) -> ExportSpec:
    """The export of ``scenario`` (or of the defaults) with the given values overriding its own.

    ``timing`` is ``"exponential"`` (the paper's ``u2 = a theta``) or ``"time-optimal"``: the
    time-optimal schedule of the first segment, from the scenario's start to its goal at rest,
    under its ``[robot.limits]`` and drive, with ``intervals`` knots' intervals (default
    :data:`besselnav.core.timing.DEFAULT_INTERVALS`).

    Raises
    ------
    ExportError, besselnav.ParameterError
        For anything the export cannot represent, naming the part.
    """
    if precision not in PRECISIONS:
        raise ExportError(f"--precision: must be 'float' or 'double', got {precision!r}")
    if timing not in TIMINGS:
        raise ExportError(f"--timing: must be 'exponential' or 'time-optimal', got {timing!r}")
    if intervals is not None and timing != "time-optimal":
        raise ExportError("--intervals: only with --timing time-optimal")
    if intervals is not None and not MIN_INTERVALS <= intervals <= MAX_INDEX:
        raise ExportError(
            f"--intervals: must be between {MIN_INTERVALS} and {MAX_INDEX} (the C index table's "
            f"range), got {intervals}"
        )
    base = scenario.controller if scenario is not None else BesselController()
    chosen_terms = base.terms if terms is None else terms
    if chosen_terms < MIN_TERMS:
        raise ExportError(
            f"--terms: must be >= {MIN_TERMS} (the switching law, eq. 6, has three equations), "
            f"got {chosen_terms}"
        )
    if chosen_terms > MAX_TERMS:
        raise ExportError(f"--terms: the C export offers at most {MAX_TERMS}, got {chosen_terms}")
    try:
        controller = BesselController(
            a=base.a if a is None else a,
            beta=base.beta if beta is None else beta,
            terms=chosen_terms,
            basis=base.basis.name if basis is None else basis,
        )
    except check.ParameterError as error:
        # Only an option can be wrong here: the scenario's own values were checked on loading.
        raise error.renamed(f"--{error.parameter}") from None
    if scenario is None:
        if timing == "time-optimal":
            raise ExportError(
                "--timing: time-optimal needs a scenario, whose [robot.limits] and start it "
                "is computed for"
            )
        settings = SimulationSettings()
        return ExportSpec(
            name="besselnav",
            basis=controller.basis.name,
            terms=controller.terms,
            a=controller.a,
            beta=controller.beta,
            precision=precision,
            rate=settings.rate,
            theta_stop=settings.theta_stop,
            theta_max=DEFAULT_THETA_MAX,
            max_switches=settings.max_switches,
            hysteresis=0.0,
            depth_tolerance=settings.depth_tolerance,
            goal=(0.0, 0.0, 0.0),
            start=(1.5, -5.0, 2.0),
            drive=None,
        )
    settings = scenario.settings
    if not settings.rate > -controller.a:
        raise ExportError(
            f"--a: {controller.a:g} 1/s needs a rate above |a|, and the scenario's is "
            f"{settings.rate:g} Hz"
        )
    heading = abs(scenario.start.theta - scenario.goal.theta)
    if heading > LARGEST_THETA_MAX:
        raise ExportError(
            f"robot.theta: the start heading is {heading:g} rad from the goal's; the C export's "
            f"Bessel functions are compiled for at most {LARGEST_THETA_MAX:g} rad"
        )
    if scenario.feedback.refit:
        # bn_step is the paper's law, as the sampled engine runs it without a position sensor.
        raise ExportError(
            "controller.feedback: the C controller has no position input; export a scenario "
            'with feedback = "none"'
        )
    if scenario.avoidance != "paper":
        # bn_step switches by eq. (6) as the paper states it; the other modes are Python's.
        raise ExportError(
            f"controller.avoidance: the C controller switches by the paper's law; export a "
            f'scenario with avoidance = "paper" (this one says {scenario.avoidance!r})'
        )
    if scenario.sensors.heading.filtered:
        # bn_step takes the heading as measured; the filter is the sampled engine's, not C's.
        raise ExportError(
            "sensors.heading.filter: the C controller has no heading filter; export a scenario "
            'with filter = "none"'
        )
    goal, start = scenario.goal, scenario.start
    schedule = None
    if timing == "time-optimal":
        schedule = _first_schedule(scenario, controller, intervals or DEFAULT_INTERVALS)
    return ExportSpec(
        name=scenario.name,
        basis=controller.basis.name,
        terms=controller.terms,
        a=controller.a,
        beta=controller.beta,
        precision=precision,
        rate=settings.rate,
        theta_stop=settings.theta_stop,
        # Heading noise may take a reading past the start's: half a radian of margin.
        theta_max=min(LARGEST_THETA_MAX, max(DEFAULT_THETA_MAX, heading + 0.5)),
        max_switches=settings.max_switches,
        hysteresis=scenario.sensors.distance.hysteresis,
        depth_tolerance=settings.depth_tolerance,
        goal=(goal.x, goal.y, goal.theta),
        start=(start.x, start.y, start.theta),
        drive=scenario.drive,
        schedule=schedule,
    )


def _first_schedule(
    scenario: Scenario, controller: BesselController, intervals: int
) -> ScheduleTable:
    """The time-optimal schedule of the scenario's first segment: C(0) fitted at its start (goal
    frame), from the start heading to the goal at rest, under ``[robot.limits]`` and the drive."""
    body = scenario.limits
    try:
        limits = TimingLimits(
            max_speed=body.max_speed,
            max_turn_rate=body.max_turn_rate,
            max_acceleration=body.max_acceleration,
            max_turn_acceleration=body.max_turn_acceleration,
            drive=scenario.drive,
        )
    except check.ParameterError as error:
        # The only refusal left after the file's own checks: no speed or turn-rate limit at all.
        raise ExportError(
            f"robot.limits.{error.parameter}: the time-optimal timing needs max_speed, "
            "max_turn_rate or the drive's max_wheel_speed"
        ) from None
    goal = scenario.goal
    x, y = (float(v) for v in goal.to_goal_frame(scenario.start.position))
    theta = scenario.start.theta - goal.theta
    coefficients = controller.fit(x, y, theta)
    try:
        schedule = time_optimal(
            controller.basis, controller.terms, coefficients, theta, 0.0, limits,
            intervals=intervals,
        )  # fmt: skip
    except check.ParameterError as error:
        raise ExportError(f"robot.limits: {error.parameter}: {error.requirement}") from None
    return schedule_table(schedule, 1.0 / scenario.settings.rate, (x, y))


def _literal(value: float, precision: str) -> str:
    """``value`` as a C constant of ``bn_real``: ``repr`` round-trips a double exactly."""
    if not math.isfinite(value):
        raise ExportError(f"internal: no C literal for {value!r}")  # pragma: no cover
    text = repr(float(value))
    return f"({text}f)" if precision == "float" else f"({text})"


_BASIS_IDS = {"bessel": 1, "polynomial": 2, "small-angle": 3}


def render_header(spec: ExportSpec) -> str:
    """The text of ``besselnav_ctrl.h`` for ``spec``."""
    p = spec.precision

    def real(value: float) -> str:
        return _literal(value, p)

    drive = spec.drive
    condition = SINGULAR_CONDITION if p == "double" else FLOAT_SINGULAR_CONDITION
    lines = [
        "/* besselnav_ctrl.h: Bessel's controller for one robot, generated by `besselnav export-c`",
        f" * from scenario {spec.name!r}: {spec.basis} basis, N = {spec.terms}, {p}.",
        " *",
        " * FRAME: every function works in the goal's frame: the origin is the goal position, the",
        " * x axis the goal heading, headings are measured from the goal heading and never wrapped",
        " * (pass the continuous angle).  bn_to_goal_frame and bn_to_world change frames with the",
        " * goal below: X' = R(theta_g) (X - X_g), theta' = theta - theta_g.",
        " *",
        " * UNITS: metres, radians, seconds; wheel speeds in rad/s.  bn_step is the sampled",
        " * controller of besselnav's sampled engine: call it once per period BN_PERIOD.",
        " */",
        "#ifndef BESSELNAV_CTRL_H",
        "#define BESSELNAV_CTRL_H",
        "",
        f"typedef {p} bn_real;",
        f"#define BN_PRECISION_FLOAT {1 if p == 'float' else 0}",
        "",
        "/* The basis: 1 Bessel (eq. 1), 2 polynomial (Corollary 2's speed, exact position),",
        " * 3 small-angle (Corollary 2). */",
        "#define BN_BASIS_BESSEL 1",
        "#define BN_BASIS_POLYNOMIAL 2",
        "#define BN_BASIS_SMALL_ANGLE 3",
        f"#define BN_BASIS {_BASIS_IDS[spec.basis]}",
        f"#define BN_TERMS {spec.terms}",
        f"#define BN_A {real(spec.a)}             /* heading gain, 1/s: u2 = a theta (eq. 3) */",
        f"#define BN_BETA {real(spec.beta)}       /* speed factor at a switch (eq. 6) */",
        "",
        "/* The sampled controller (bn_step) */",
        f"#define BN_RATE {real(spec.rate)}       /* Hz */",
        f"#define BN_PERIOD {real(1.0 / spec.rate)}",
        f"#define BN_THETA_STOP {real(spec.theta_stop)}  /* arrived at |theta| <= this, rad */",
        f"#define BN_MAX_SWITCHES {spec.max_switches}",
        f"#define BN_HYSTERESIS {real(spec.hysteresis)}  /* of the distance reading, m */",
        f"#define BN_DEPTH_TOLERANCE {real(spec.depth_tolerance)}  /* m, see BN_ERR_PRECISION */",
        f"#define BN_SINGULAR_CONDITION {real(condition)}",
        "/* bn_fit and bn_switch accept |theta| <= BN_THETA_MAX (rad): the Bessel functions are",
        " * compiled for that range. */",
        f"#define BN_THETA_MAX {real(spec.theta_max)}",
        f"#define BN_THETA_MAX_INT {math.ceil(spec.theta_max)}",
        "",
        "/* The goal (world frame) and the start the example program uses */",
        f"#define BN_GOAL_X {real(spec.goal[0])}",
        f"#define BN_GOAL_Y {real(spec.goal[1])}",
        f"#define BN_GOAL_THETA {real(spec.goal[2])}",
        f"#define BN_START_X {real(spec.start[0])}",
        f"#define BN_START_Y {real(spec.start[1])}",
        f"#define BN_START_THETA {real(spec.start[2])}",
        "",
    ]
    if drive is None:
        lines += [
            "/* No drive in the scenario: bn_step returns the forward speed u1 (m/s) in",
            " * *wheel_left and the turn rate u2 (rad/s) in *wheel_right. */",
            "#define BN_HAS_DRIVE 0",
            "#define BN_HAS_SPEED_LIMIT 0",
            "#define BN_HAS_ACCELERATION_LIMIT 0",
        ]
    else:
        speed_limited = math.isfinite(drive.max_wheel_speed)
        accel_limited = math.isfinite(drive.max_wheel_acceleration)
        lines += [
            "/* The differential drive: wheel speeds (rad/s) are bn_step's output */",
            "#define BN_HAS_DRIVE 1",
            f"#define BN_WHEEL_RADIUS {real(drive.wheel_radius)}  /* m */",
            f"#define BN_TRACK_WIDTH {real(drive.track_width)}   /* m */",
            f"#define BN_HALF_TRACK {real(0.5 * drive.track_width)}",
            f"#define BN_HAS_SPEED_LIMIT {int(speed_limited)}",
            f"#define BN_HAS_ACCELERATION_LIMIT {int(accel_limited)}",
        ]
        if speed_limited:
            lines.append(f"#define BN_MAX_WHEEL_SPEED {real(drive.max_wheel_speed)}  /* rad/s */")
        if accel_limited:
            lines.append(
                f"#define BN_MAX_WHEEL_ACCELERATION {real(drive.max_wheel_acceleration)}"
                "  /* rad/s^2 */"
            )
    lines.append("")
    if spec.schedule is None:
        lines.append("#define BN_HAS_SCHEDULE 0  /* the paper's u2 = a theta (--timing) */")
    else:
        lines += schedule_macros(spec.schedule, real)
    lines.append(_HEADER_API)
    return "\n".join(lines)


_HEADER_API = """
/* Return codes.  >= 0: the controller runs (bn_step); < 0: an error, and bn_step has set both
 * outputs to 0 (stop the robot).  bn_code_name names them; besselnav's docs/statuses.md
 * explains each beside the Python statuses. */
#define BN_OK 0
#define BN_RUNNING 0          /* bn_step: nothing special at this sample */
#define BN_SWITCHED 1         /* bn_step: a switch by eq. (6) at this sample */
#define BN_ARRIVED 2          /* bn_step: |theta| <= BN_THETA_STOP, outputs 0: stop the loop */
#define BN_ERR_HEADING (-1)   /* theta = 0: the controller cannot turn; turn in place first */
#define BN_ERR_SINGULAR (-2)  /* [G; H] has lost rank (Corollary 1 fails there) */
#define BN_ERR_ZENO (-3)      /* contacts come faster than the samples resolve them */
#define BN_ERR_RANGE (-4)     /* |theta| > BN_THETA_MAX, or nan */
#define BN_ERR_MAX_SWITCHES (-5)
#define BN_ERR_PRECISION (-6) /* C(k+1) is beyond what bn_real resolves (precision_lost) */

/* The name of a return code ("BN_ARRIVED"), "unknown" for another number. */
const char *bn_code_name(int code);

/* The minimum-norm C(0) with G(theta) C = (x, y) (eq. 1); 0 = ok. */
int bn_fit(bn_real x, bn_real y, bn_real theta, bn_real c[BN_TERMS]);
/* (u1, u2) = (H(theta) C, a theta) (eq. 3): forward speed m/s, turn rate rad/s. */
void bn_command(bn_real theta, const bn_real c[BN_TERMS], bn_real *u1, bn_real *u2);
/* C(k+1) after a boundary hit at heading theta (eq. 6, Corollary 1's pseudo-inverse, solved
 * with rows and columns equilibrated); 0 = ok. */
int bn_switch(bn_real theta, const bn_real c[BN_TERMS], bn_real c_next[BN_TERMS]);
/* X(theta) = G(theta) C (eq. 1), m. */
void bn_position(bn_real theta, const bn_real c[BN_TERMS], bn_real *x, bn_real *y);

/* The change of frame: world pose to the goal's frame, and goal-frame points to the world. */
void bn_to_goal_frame(bn_real x, bn_real y, bn_real theta, bn_real *x_goal, bn_real *y_goal,
                      bn_real *theta_goal);
void bn_to_world(bn_real x_goal, bn_real y_goal, bn_real *x, bn_real *y);

/* The sampled controller of besselnav's sampled engine: switching on the distance reading with
 * its hysteresis (besselnav.avoidance.contact), wheel speeds with saturation (DifferentialDrive.
 * deliver).  All of its state; read v and omega for the body speeds the wheels give. */
typedef struct bn_state bn_state;
struct bn_state {
    bn_real c[BN_TERMS];  /* coefficients of the current segment */
    bn_real wheels[2];    /* wheel speeds commanded at the last sample, rad/s */
    bn_real v, omega;     /* the body speeds they give, m/s and rad/s */
    bn_real braking;      /* while a switch's reversal waits: sign of the speed before it */
    bn_real peak, floor;  /* contact rule: highest reading since the reversal; lowest in contact */
    long k;               /* samples taken */
    long reversed_at;     /* sample at which the last reversal took effect */
    int switches;
    int armed;            /* contact rule: the next contact switches */
    int scheduled;        /* on the schedule (BN_HAS_SCHEDULE): started at its start, no switch */
};
/* Start at the goal-frame pose (x, y, theta), at rest; the codes of bn_fit.  With a schedule,
 * bn_step follows it if this is its start (BN_SCHEDULE_X, _Y, _THETA_START), else the paper's
 * law u2 = a theta. */
int bn_init(bn_state *s, bn_real x, bn_real y, bn_real theta);
/* One sample: theta_measured (rad, goal frame), distance_measured (m, to the nearest region
 * boundary; <= 0 at or inside it; INFINITY out of range or without regions; NAN for no
 * reading).  Writes the wheel speeds to hold until the next sample. */
int bn_step(bn_state *s, bn_real theta_measured, bn_real distance_measured, bn_real *wheel_left,
            bn_real *wheel_right);

#if BN_HAS_SCHEDULE
/* The schedule (besselnav.core.timing.Schedule), at a heading theta (rad, goal frame; clipped to
 * the schedule's headings).  |theta'| (rad/s) there, as besselnav.core.timing.table_rate: */
bn_real bn_schedule_rate(bn_real theta);
/* The schedule's mean (u1, u2) (m/s, rad/s) over the coming BN_PERIOD from heading theta, as
 * Schedule.sample_command: held for the period, it keeps every limit the schedule keeps.
 * previous: the command (u1, u2) applied over the last period, or NULL; if given, the change
 * from it is scaled down to the acceleration limits times BN_PERIOD (off schedule only). */
void bn_schedule_command(bn_real theta, const bn_real previous[2], bn_real *u1, bn_real *u2);
#endif

#endif
"""


def _source(name: str) -> str:
    return files("besselnav.embedded").joinpath("c", name).read_text(encoding="utf-8")


def render(spec: ExportSpec) -> dict[str, str]:
    """The generated files: name to text."""
    texts = {
        "besselnav_ctrl.h": render_header(spec),
        "besselnav_ctrl.c": _source("besselnav_ctrl.c"),
        "example_main.c": _source("example_main.c"),
        "Makefile": _source("Makefile"),
    }
    if spec.schedule is not None:
        texts[SCHEDULE_FILE] = render_schedule_header(spec.schedule, spec.precision)
    return texts


def write_export(spec: ExportSpec, out: Path, force: bool = False) -> list[Path]:
    """Write the files of ``spec`` into ``out`` (whole or not at all, besselnav.io.output)."""
    from ..io.output import output_directory

    texts = render(spec)
    with output_directory(out, "export-c", force, products=BUILD_PRODUCTS) as outputs:
        for name, text in texts.items():
            outputs.add_text(name, text)
    return outputs.written


__all__ = [
    "BUILD_PRODUCTS",
    "FILES",
    "SCHEDULE_FILE",
    "TIMINGS",
    "ExportError",
    "ExportSpec",
    "export_spec",
    "render",
    "write_export",
]
