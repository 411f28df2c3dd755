"""Disturbances, the position sensor and the feedback re-fit of the sampled engine (issue #14).

The references are independent of the engine's code where they can be: the exact translation
invariance of the unicycle (a position kick or a drift, with no region, moves the whole rest of
the path by itself), the time rescaling of a common wheel slip, a per-step loop of the closed-form
feedback ``u1 = H(theta) G(theta)^-1 X`` for N = 2, and the open-loop run itself.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from besselnav import load_scenario, simulate
from besselnav.core.controller import BesselController
from besselnav.core.disturbances import Disturbances, Kick, RandomKicks, Slip
from besselnav.core.drive import DifferentialDrive
from besselnav.core.feedback import Feedback
from besselnav.core.sensors import PositionSensor, Sensors
from besselnav.engines import stretches
from besselnav.scenario import Scenario
from helpers import run_in_process, to_toml

EXAMPLES = Path(__file__).parent.parent / "examples"


def paper_robot(regions: bool = False) -> Scenario:
    """The paper's robot (examples/paper-diffdrive.toml) with a = -0.01: 50,000 steps at 50 Hz
    instead of 5 million, the same ideal path (the sampled one departs by a T).  At this gain the
    wheel limits would act after the switch (see the example file), and a limited wheel is a
    departure from the command like a disturbance: the drive here has none."""
    base = load_scenario(EXAMPLES / "paper-diffdrive.toml")
    return dataclasses.replace(
        base,
        controller=BesselController(a=-0.01, beta=-5.0, terms=3),
        regions=base.regions if regions else (),
        drive=DifferentialDrive(0.105, 0.015),
    )


def with_position(scenario: Scenario, noise: float = 0.0, tolerance: float = 0.01, **sensor):
    sensors = Sensors(
        scenario.sensors.distance, scenario.sensors.heading, PositionSensor(noise, **sensor)
    )
    return dataclasses.replace(scenario, sensors=sensors, feedback=Feedback("refit", tolerance))


def path(result) -> np.ndarray:
    return np.stack([result.t, result.x, result.y, result.theta, result.u1, result.u2])


# -- no disturbance, no noise: the re-fit changes nothing ------------------------------------------


def sampling_error(result) -> float:
    """The largest distance between the open loop's samples and the closed form G(theta) C of
    their segment (eq. 1): the zero-order hold's own departure (goal at the origin, heading 0)."""
    controller = result.scenario.controller
    worst = 0.0
    for segment, coefficients in enumerate(result.coefficients):
        rows = result.segment == segment
        predicted = controller.position(result.theta[rows], coefficients)
        off = np.hypot(result.x[rows] - predicted[:, 0], result.y[rows] - predicted[:, 1])
        worst = max(worst, float(off.max()))
    return worst


@pytest.mark.parametrize("regions", [False, True])
@pytest.mark.parametrize("reading_rate", [None, 2.0])
def test_an_undisturbed_noise_free_refit_run_is_the_open_loop_run(regions, reading_rate) -> None:
    open_loop = paper_robot(regions)
    a = simulate(open_loop.replace_settings(samples=200_000))  # every sample, for its error
    error = sampling_error(a)
    assert 1e-4 < error < 1e-2  # at a T = -2e-4: about a millimetre
    a = simulate(open_loop)
    b = simulate(with_position(open_loop, tolerance=2 * error, rate=reading_rate))
    assert b.refits == 0 and b.closed_loop is not None and a.closed_loop is None
    assert a.switches == b.switches == (1 if regions else 0)
    assert a.steps == b.steps and a.status == b.status
    np.testing.assert_allclose(path(b), path(a), rtol=0, atol=1e-12)
    assert abs(b.final_x - a.final_x) <= 1e-12 and abs(b.final_y - a.final_y) <= 1e-12
    # The counterpart, so that the check can fail: below the sampling error, re-fits happen
    # without any disturbance (they correct the sampling error itself).
    assert simulate(with_position(open_loop, tolerance=0.5 * error)).refits > 0


# -- kicks ---------------------------------------------------------------------------------------


def test_a_position_kick_moves_the_open_loop_end_point_by_the_kick() -> None:
    """Without regions the sampled heading recurrence ignores the position, and a kick translates
    the rest of the path (the unicycle is translation-invariant): the end point moves by the kick,
    as far as rounding."""
    scenario = paper_robot()
    free = simulate(scenario)
    middle = 0.5 * free.final_t
    kicked = simulate(
        dataclasses.replace(scenario, disturbances=Disturbances(kicks=[Kick(middle, 0.1, -0.05)]))
    )
    assert kicked.steps == free.steps
    assert abs(kicked.final_x - free.final_x - 0.1) <= 1e-9
    assert abs(kicked.final_y - free.final_y + 0.05) <= 1e-9
    applied = kicked.closed_loop["kicks"]
    assert len(applied) == 1 and applied[0]["dx"] == pytest.approx(0.1)
    assert middle <= applied[0]["t"] < middle + 1.0 / scenario.settings.rate


def test_refit_recovers_a_kick_with_noisy_position_readings() -> None:
    """The issue's target on the fast robot: a 0.1 m kick at mid-run, 1 cm position noise.  The
    open loop ends about 0.1 m away; the re-fit within 3 cm in every seed (what remains is the
    last re-fit's reading error, about 1 cm)."""
    scenario = paper_robot()
    middle = 0.5 * simulate(scenario).final_t
    kicked = dataclasses.replace(scenario, disturbances=Disturbances(kicks=[Kick(middle, 0.1)]))
    assert abs(simulate(kicked).final_distance - 0.1) < 0.005
    closed = with_position(kicked, noise=0.01, tolerance=0.06)
    for seed in range(5):
        result = simulate(closed.replace_settings(seed=seed))
        assert result.refits >= 1 and result.closed_loop["refit_times"][0] >= middle
        assert result.final_distance < 0.03, (seed, result.final_distance)


def test_a_heading_kick_is_recovered_by_the_refit() -> None:
    """A heading kick early in the run (0.1 rad at 5 % of it) sends the open loop about 6 cm off:
    the rest of the path is G(theta) C from the new heading.  One re-fit (noise-free readings)
    puts the end back within the sampling error."""
    scenario = paper_robot()
    early = 0.05 * simulate(scenario).final_t
    kicked = dataclasses.replace(
        scenario, disturbances=Disturbances(kicks=[Kick(early, dtheta=0.1)])
    )
    open_loop, closed = simulate(kicked), simulate(with_position(kicked, tolerance=0.01))
    assert open_loop.final_distance > 0.05
    assert closed.refits == 1 and closed.final_distance < 0.005


def test_random_kicks_do_not_depend_on_the_chunk_sizes(monkeypatch) -> None:
    scenario = dataclasses.replace(
        paper_robot(regions=True),
        disturbances=Disturbances(random_kicks=RandomKicks(rate=0.02, position=0.01)),
    )
    first = simulate(scenario)
    monkeypatch.setattr(stretches, "MIN_CHUNK", 7)
    monkeypatch.setattr(stretches, "MAX_CHUNK", 301)
    second = simulate(scenario)
    assert first.closed_loop["kicks"] == second.closed_loop["kicks"]
    assert first.closed_loop["kick_count"] == len(first.closed_loop["kicks"])
    np.testing.assert_allclose(path(second), path(first), rtol=0, atol=1e-9)
    # A Poisson count: mean rate * duration (about 20 here), within 5 standard deviations.
    expected = 0.02 * first.final_t
    assert abs(len(first.closed_loop["kicks"]) - expected) < 5 * math.sqrt(expected)


# -- the position sensor ---------------------------------------------------------------------------


def test_a_slow_position_sensor_refits_only_at_its_readings() -> None:
    """Readings at 2 Hz of a 50 Hz controller: sample k is read when floor(k / 25) steps up, so a
    kick between readings is seen, and re-fitted, at the next reading."""
    scenario = paper_robot()
    kicked = dataclasses.replace(scenario, disturbances=Disturbances(kicks=[Kick(100.01, 0.1)]))
    result = simulate(with_position(kicked, tolerance=0.01, rate=2.0))
    assert result.refits == 1
    assert result.closed_loop["refit_times"][0] == pytest.approx(100.5)
    every = simulate(with_position(kicked, tolerance=0.01))
    assert every.closed_loop["refit_times"] == [pytest.approx(100.02)]


def test_an_odometry_drift_alone_triggers_refits() -> None:
    """A random walk of 1 mm per sqrt(s) over the run's 990 s is about 3 cm per coordinate: a
    2 cm tolerance is crossed and re-fits follow the (wrong) readings, so the robot ends farther
    off than without the walk, where nothing happens."""
    scenario = paper_robot()
    walking = simulate(with_position(scenario, tolerance=0.02, drift=1e-3))
    still = simulate(with_position(scenario, tolerance=0.02))
    assert still.refits == 0 and walking.refits >= 1
    assert walking.final_distance > still.final_distance


# -- drift ---------------------------------------------------------------------------------------


def test_a_drift_moves_the_end_point_by_its_velocity_times_the_duration() -> None:
    scenario = paper_robot()
    free = simulate(scenario)
    drifting = simulate(dataclasses.replace(scenario, disturbances=Disturbances(drift=(1e-4, 0))))
    assert drifting.steps == free.steps
    shift = 1e-4 * drifting.steps / scenario.settings.rate
    assert abs(drifting.final_x - free.final_x - shift) <= 1e-9
    assert abs(drifting.final_y - free.final_y) <= 1e-9
    assert drifting.closed_loop["drift_displacement"] == pytest.approx([shift, 0.0])
    refit = simulate(
        with_position(
            dataclasses.replace(scenario, disturbances=Disturbances(drift=(1e-4, 0))),
            tolerance=0.005,
        )
    )
    assert refit.refits >= 1 and refit.final_distance < 0.5 * drifting.final_distance


# -- slip ----------------------------------------------------------------------------------------


def test_a_common_slip_bias_scales_the_speed_not_the_path() -> None:
    """With equal wheels multiplied by 1 + b, every held arc is the unslipped arc held for
    (1 + b) T: the slipped run at rate f is the unslipped run at rate f / (1 + b), with time
    divided by 1 + b.  No acceleration limit (it acts per period, which differs)."""
    bias = 0.2
    base = paper_robot()
    scenario = dataclasses.replace(
        base,
        drive=DifferentialDrive(0.105, 0.015),
        settings=dataclasses.replace(base.settings, samples=200_000),
    )
    slipped = simulate(
        dataclasses.replace(scenario, disturbances=Disturbances(slip=Slip(bias=bias)))
    )
    reference = simulate(scenario.replace_settings(rate=50.0 / (1 + bias)))
    plain = simulate(scenario)
    assert slipped.steps == reference.steps and slipped.steps != plain.steps
    for name in ("x", "y", "theta"):
        np.testing.assert_allclose(
            getattr(slipped, name), getattr(reference, name), rtol=0, atol=1e-9
        )
    np.testing.assert_allclose(slipped.t * (1 + bias), reference.t, rtol=1e-12)
    np.testing.assert_allclose(slipped.u1, reference.u1 * (1 + bias), rtol=1e-9, atol=1e-15)
    assert slipped.closed_loop["slip"]["mean"] == pytest.approx(bias)


def test_slip_noise_is_drawn_per_wheel_and_sample() -> None:
    scenario = dataclasses.replace(paper_robot(), disturbances=Disturbances(slip=Slip(noise=0.05)))
    result = simulate(scenario)
    slip = result.closed_loop["slip"]
    count = 2 * slip["samples"]
    assert slip["samples"] == result.steps
    # The sample mean and standard deviation of ~10^5 draws of N(0, 0.05^2), within 5 sigma.
    assert abs(slip["mean"]) < 5 * 0.05 / math.sqrt(count)
    assert abs(slip["std"] - 0.05) < 5 * 0.05 / math.sqrt(2 * count)
    assert result.final_distance > simulate(paper_robot()).final_distance


# -- the time-invariant feedback of Garcia (2020), item 4 -----------------------------------------


def test_n2_refit_at_every_sample_is_the_closed_form_feedback() -> None:
    """With N = 2 the fit is unique, C = G(theta)^-1 X: re-fitted at every sample (a tolerance
    below any residual) the controller is ``u1 = a H(theta) G(theta)^-1 X``, run here as a plain
    per-step loop of eq. (2) under zero-order hold."""
    base = paper_robot()
    scenario = dataclasses.replace(
        base,
        controller=BesselController(a=-0.01, beta=-5.0, terms=2),
        drive=None,
        # From theta = 2 to 0.5 only: 6,931 steps, each with a fit (the loop below is as slow).
        settings=dataclasses.replace(base.settings, samples=10_000_000, theta_stop=0.5),
    )
    closed = with_position(scenario, tolerance=1e-300)
    result = simulate(closed)
    assert result.refits > 0.99 * result.steps
    assert len(result.closed_loop["refit_times"]) == 1000  # the summary lists the first 1000
    basis, a, period = (
        scenario.controller.basis,
        scenario.controller.a,
        1.0 / scenario.settings.rate,
    )
    x, y, theta = scenario.start.x, scenario.start.y, scenario.start.theta
    xs = [x]
    for _ in range(result.steps):
        g = basis.position_matrix(theta, 2)
        u1 = a * float(basis.velocity_row(theta, 2) @ np.linalg.solve(g, [x, y]))
        u2 = a * theta
        half = 0.5 * u2 * period
        chord = u1 * period * math.sin(half) / half
        x, y = x + chord * math.cos(theta + half), y + chord * math.sin(theta + half)
        theta += u2 * period
        xs.append(x)
    assert abs(result.final_x - x) < 1e-9 and abs(result.final_y - y) < 1e-9
    np.testing.assert_allclose(result.x[:-1], np.array(xs)[: len(result.x) - 1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("terms", [3, 4, 5])
def test_a_refit_keeping_the_speed_solves_position_and_speed_with_minimum_norm(terms) -> None:
    """``G(theta) C' = X`` and ``H(theta) C' = H(theta) C`` (the rows of eq. 6 with beta = 1 at
    the measured position), checked with the basis's own matrices, and ``C'`` in the row space
    of ``[G; H]`` (minimum norm, checked against numpy's least-squares solve); without
    ``keep_speed`` it is the start's fit."""
    controller = BesselController(a=-0.01, beta=-5.0, terms=terms)
    rng = np.random.default_rng(terms)
    basis = controller.basis
    for theta in (1.7, -0.9, 0.3, 0.05):
        coefficients = rng.normal(size=terms)
        x, y = rng.uniform(-2.0, 2.0, size=2)
        refitted = controller.refit(x, y, theta, coefficients, keep_speed=True)
        g, h = basis.position_matrix(theta, terms), basis.velocity_row(theta, terms)
        matrix = np.vstack([g, h])
        rhs = np.array([x, y, float(h @ coefficients)])
        # Each row to rounding times the system's condition (equilibrated, as the solve judges
        # rank), the precision the switch tests hold eq. (6) to.
        rows, columns = np.linalg.norm(matrix, axis=1), np.linalg.norm(matrix, axis=0)
        condition = np.linalg.cond(matrix / rows[:, None] / columns[None, :])
        bound = 1e-12 * condition * np.abs(matrix) @ np.abs(refitted)
        assert np.all(np.abs(matrix @ refitted - rhs) <= bound), (theta, matrix @ refitted - rhs)
        np.testing.assert_allclose(
            refitted, np.linalg.lstsq(matrix, rhs, rcond=None)[0], rtol=1e-8, atol=1e-10
        )
        np.testing.assert_array_equal(
            controller.refit(x, y, theta, coefficients, keep_speed=False),
            controller.fit(x, y, theta),
        )


def test_a_refit_where_the_speed_cannot_be_kept_is_the_start_fit() -> None:
    """Where ``[G; H]`` loses rank (for N = 3 near 6.69 rad: a root of its determinant, found
    here by scipy's brentq) the speed row cannot be kept; the re-fit is the position's fit
    instead of an error that would end the command."""
    from scipy.optimize import brentq

    controller = BesselController(a=-0.01, beta=-5.0, terms=3)
    basis = controller.basis

    def determinant(theta: float) -> float:
        rows = [basis.position_matrix(theta, 3), basis.velocity_row(theta, 3)[None, :]]
        return float(np.linalg.det(np.vstack(rows)))

    theta = brentq(determinant, 6.5, 6.9, xtol=1e-15)
    coefficients = controller.fit(1.0, -1.0, theta + 0.1)
    np.testing.assert_array_equal(
        controller.refit(1.0, 1.0, theta, coefficients, keep_speed=True),
        controller.fit(1.0, 1.0, theta),
    )


def test_a_refit_after_a_switch_keeps_its_reversed_speed(monkeypatch) -> None:
    """A 2 cm kick 1 s after the switch, noise-free readings: one re-fit.  Keeping the speed, the
    robot goes on round the region as the switch sent it (one switch, and the end within the
    undisturbed run's sampling error of the goal).  A re-fit of the position alone forgets the
    reversal: its path is the start's kind, back into the region, and the robot switches a second
    time (this is what kept the slip target's re-fits at the obstacle, docs/hardware.md)."""
    scenario = paper_robot(regions=True)
    free = simulate(scenario)
    assert free.switches == 1
    t_switch = free.events[0].t
    kicked = dataclasses.replace(
        scenario, disturbances=Disturbances(kicks=[Kick(t_switch + 1.0, 0.02)])
    )
    closed = with_position(kicked, tolerance=0.01)
    kept = simulate(closed)
    assert kept.refits == 1 and kept.closed_loop["refit_times"][0] > t_switch
    assert kept.switches == 1
    assert kept.final_distance < 1.5 * free.final_distance
    real = BesselController.refit
    monkeypatch.setattr(
        BesselController,
        "refit",
        lambda self, x, y, theta, coefficients, keep_speed: real(
            self, x, y, theta, coefficients, keep_speed=False
        ),
    )
    forgetting = simulate(closed)
    assert forgetting.refits >= 1 and forgetting.switches == 2


# -- the analytic engine stays open loop; summaries; scenario files --------------------------------


def test_the_analytic_engine_ignores_the_feedback() -> None:
    scenario = paper_robot(regions=True).replace_settings(engine="analytic")
    closed = with_position(scenario, noise=0.01, tolerance=0.01)
    a, b = simulate(scenario), simulate(closed)
    np.testing.assert_array_equal(path(a), path(b))
    assert "feedback" not in b.to_dict()


def test_the_summary_reports_what_was_applied() -> None:
    scenario = dataclasses.replace(
        paper_robot(), disturbances=Disturbances(kicks=[Kick(100.0, 0.1)], drift=(0.0, 1e-5))
    )
    summary = simulate(with_position(scenario, noise=0.001, tolerance=0.05)).to_dict()
    assert summary["feedback"] == {"feedback": "refit", "refit_tolerance": 0.05}
    assert summary["disturbances"]["kicks"] == [{"t": 100.0, "dx": 0.1, "dy": 0.0, "dtheta": 0.0}]
    applied = summary["applied"]
    assert applied["refits"] == len(applied["refit_times"]) >= 1
    assert applied["kicks"][0]["t"] == pytest.approx(100.0)
    assert summary["sensors"]["position"] == {"noise": 0.001, "drift": 0.0}


CLOSED_LOOP_FILE = """\
version = 1

[robot]
x = 1.5
y = -5.0
theta = 2.0

[robot.drive]
wheel_diameter = 0.105
track_width = 0.015

[controller]
a = -0.01
feedback = "refit"
refit_tolerance = 0.05

[sensors.position]
noise = 0.01
rate = 5.0
drift = 0.0001

[disturbances]
drift = [0.0, 1e-5]

[disturbances.slip]
noise = 0.01
bias = 0.001

[[disturbances.kicks]]
t = 400.0
dx = 0.1

[disturbances.random_kicks]
rate = 0.001
position = 0.01
heading = 0.001

[simulation]
engine = "sampled"
"""


def test_a_closed_loop_file_is_read_and_reads_back(tmp_path) -> None:
    path = tmp_path / "closed.toml"
    path.write_text(CLOSED_LOOP_FILE)
    scenario = load_scenario(path)
    assert scenario.feedback == Feedback("refit", 0.05)
    assert scenario.sensors.position == PositionSensor(0.01, 5.0, 0.0001)
    assert scenario.disturbances.kicks == (Kick(400.0, 0.1),)
    assert scenario.disturbances.slip == Slip(0.01, 0.001)
    again = tmp_path / "again.toml"
    again.write_text(to_toml(scenario.to_dict()))
    assert load_scenario(again).to_dict() == scenario.to_dict()


def test_a_run_whose_refits_overflow_ends_precision_lost_on_finite_values(tmp_path) -> None:
    """The file above re-fits on 5-sigma noise late in the run (docs/hardware.md: near theta = 0 a
    lateral error asks for coefficients without bound) until the state overflows: the run ends
    precision_lost on the last finite state, and its summary is valid JSON."""
    import json

    path = tmp_path / "closed.toml"
    path.write_text(CLOSED_LOOP_FILE)
    result = simulate(load_scenario(path))
    assert result.status == "precision_lost" and result.refits > 1
    assert np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.y))
    assert math.isfinite(result.final_distance) and math.isfinite(result.path_length)
    json.dumps(result.to_dict(), allow_nan=False)


BAD = [
    ("noise = 0.01\nbias", "noise = -0.01\nbias", r"disturbances.slip.noise: must be >= 0"),
    ("bias = 0.001", "bias = -1.5", r"disturbances.slip.bias: must be > -1"),
    ("noise = 0.01\nrate", "noise = -0.01\nrate", r"sensors.position.noise: must be >= 0"),
    ("rate = 5.0", "rate = 0", r"sensors.position.rate: must be > 0"),
    ("drift = 0.0001", "drift = -1", r"sensors.position.drift: must be >= 0"),
    ("refit_tolerance = 0.05", "refit_tolerance = 0", r"controller.refit_tolerance: must be > 0"),
    ("refit_tolerance = 0.05", "refit_tolerance = -1", r"controller.refit_tolerance: must be > 0"),
    ('feedback = "refit"', 'feedback = "kalman"', r"controller.feedback: must be one of"),
    ("rate = 0.001", "rate = -0.001", r"disturbances.random_kicks.rate: must be >= 0"),
    ("t = 400.0", "t = -1.0", r"disturbances.kicks\[0\].t: must be >= 0"),
    ("dx = 0.1", "dz = 0.1", r"disturbances.kicks\[0\].dz: unknown key"),
    ("drift = [0.0, 1e-5]", "drift = [0.0]", r"disturbances.drift: must be a pair"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD)
def test_bad_closed_loop_input_names_the_key(tmp_path, old, new, message) -> None:
    from besselnav.io.scenario_file import ScenarioError

    assert CLOSED_LOOP_FILE.count(old) >= 1
    path = tmp_path / "scenario.toml"
    path.write_text(CLOSED_LOOP_FILE.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=f"^{path}: {message}"):
        load_scenario(path)


def _without(text: str, section: str) -> str:
    start = text.index(section)
    end = text.index("\n\n", start)
    return text[:start] + text[end + 2 :]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            _without(CLOSED_LOOP_FILE, "[sensors.position]"),
            "controller.feedback: 'refit' needs a position sensor",
        ),
        (
            _without(CLOSED_LOOP_FILE, "[robot.drive]"),
            "disturbances.slip: needs a differential drive",
        ),
        (CLOSED_LOOP_FILE.replace("rate = 5.0", "rate = 0"), "sensors.position.rate: must be > 0"),
        (
            CLOSED_LOOP_FILE.replace("noise = 0.01\nbias", "noise = -0.01\nbias"),
            "disturbances.slip.noise: must be >= 0",
        ),
        (
            CLOSED_LOOP_FILE.replace("refit_tolerance = 0.05", "refit_tolerance = 0"),
            "controller.refit_tolerance: must be > 0",
        ),
    ],
)
def test_cli_bad_closed_loop_input_one_line_exit_2(tmp_path, text, message) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    completed = run_in_process("run", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert completed.returncode == 2
    assert completed.stderr.count("\n") == 1, completed.stderr
    assert message in completed.stderr and "Traceback" not in completed.stderr
    assert not (tmp_path / "out").exists()
