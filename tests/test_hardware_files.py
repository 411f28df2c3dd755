"""The hardware in scenario files, the rate study, its command and the figures."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from besselnav import load_scenario, simulate
from besselnav.core.drive import DifferentialDrive
from besselnav.core.sensors import DistanceSensor, HeadingSensor, Sensors
from besselnav.io.output import MANIFEST
from besselnav.io.scenario_file import ScenarioError
from besselnav.studies.rate_study import CSV_COLUMNS, study_rate
from helpers import run_in_process, to_toml

EXAMPLES = Path(__file__).parent.parent / "examples"

HARDWARE = """\
version = 1
name = "hw"

[robot]
x = 1.5
y = -5.0
theta = 2.0

[robot.drive]
wheel_diameter = 0.105
track_width = 0.015
max_wheel_speed = 2000.0
max_wheel_acceleration = 1e6

[sensors.distance]
noise = 0.001
bias = 0.0005
max_range = 4.0
dropout = 0.1
hysteresis = 0.004

[sensors.heading]
noise = 0.0001
bias = 0.0

[controller]
a = -1.0
beta = -5.0
terms = 3

[[obstacles]]
shape = "circle"
x = 0.3
y = -1.2
radius = 0.3

[simulation]
engine = "sampled"
rate = 400.0
seed = 7
"""


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_hardware_tables_are_read(tmp_path) -> None:
    scenario = load_scenario(write(tmp_path, HARDWARE))
    assert scenario.drive == DifferentialDrive(0.105, 0.015, 2000.0, 1e6)
    assert scenario.sensors.distance == DistanceSensor(0.001, 0.0005, 4.0, 0.1, 0.004)
    assert scenario.sensors.heading == HeadingSensor(0.0001, 0.0)
    assert scenario.settings.engine == "sampled"
    assert (scenario.settings.rate, scenario.settings.seed) == (400.0, 7)


def test_the_hardware_tables_are_optional_with_ideal_defaults(tmp_path) -> None:
    text = HARDWARE[: HARDWARE.index("[robot.drive]")] + HARDWARE[HARDWARE.index("[controller]") :]
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.drive is None and scenario.sensors.ideal
    partial = HARDWARE.replace("noise = 0.0001\nbias = 0.0\n", "").replace(
        "[sensors.heading]\n", ""
    )
    assert load_scenario(write(tmp_path, partial)).sensors.heading == HeadingSensor()


def test_the_summary_scenario_reads_back_as_the_same_scenario(tmp_path) -> None:
    scenario = load_scenario(write(tmp_path, HARDWARE))
    again = load_scenario(write(tmp_path, to_toml(scenario.to_dict()), "again.toml"))
    assert again == scenario and again.to_dict() == scenario.to_dict()


BAD = [
    (
        HARDWARE.replace("wheel_diameter = 0.105", "wheel_diamter = 0.105"),
        r"robot.drive.wheel_diamter: unknown key \(did you mean 'wheel_diameter'\?\)",
    ),
    (
        HARDWARE.replace("wheel_diameter = 0.105", "wheel_diameter = -0.105"),
        "robot.drive.wheel_diameter: must be > 0, got -0.105",
    ),
    (
        HARDWARE.replace("wheel_diameter = 0.105", "wheel_diameter = 0"),
        "robot.drive.wheel_diameter: must be > 0",
    ),
    (
        HARDWARE.replace("track_width = 0.015", "track_width = 0.0"),
        "robot.drive.track_width: must be > 0",
    ),
    (
        HARDWARE.replace("track_width = 0.015\n", ""),
        r"robot.drive.track_width: missing \(required\)",
    ),
    (
        HARDWARE.replace("max_wheel_speed = 2000.0", "max_wheel_speed = -1"),
        "robot.drive.max_wheel_speed: must be > 0",
    ),
    (
        HARDWARE.replace("max_wheel_speed = 2000.0", 'max_wheel_speed = "fast"'),
        "robot.drive.max_wheel_speed: must be a number, got a string",
    ),
    (
        HARDWARE.replace("[robot.drive]", "[robot.drive.x]"),
        r"robot.drive.x: unknown key",
    ),
    (
        HARDWARE.replace("noise = 0.001", "noise = -0.001"),
        "sensors.distance.noise: must be >= 0, got -0.001",
    ),
    (
        HARDWARE.replace("dropout = 0.1", "dropout = 1.5"),
        r"sensors.distance.dropout: must be in \[0, 1\], got 1.5",
    ),
    (
        HARDWARE.replace("dropout = 0.1", "dropout = -0.5"),
        r"sensors.distance.dropout: must be in \[0, 1\]",
    ),
    (
        HARDWARE.replace("max_range = 4.0", "max_range = 0"),
        "sensors.distance.max_range: must be > 0",
    ),
    (
        HARDWARE.replace("hysteresis = 0.004", "hysteresis = -1"),
        "sensors.distance.hysteresis: must be >= 0",
    ),
    (
        HARDWARE.replace("noise = 0.0001", "noise = -0.0001"),
        "sensors.heading.noise: must be >= 0",
    ),
    (
        HARDWARE.replace("[sensors.distance]", "[sensors.distanse]"),
        r"sensors.distanse: unknown key \(did you mean 'distance'\?\)",
    ),
    (
        HARDWARE.replace("bias = 0.0005", "biass = 0.0005"),
        r"sensors.distance.biass: unknown key \(did you mean 'bias'\?\)",
    ),
    (HARDWARE.replace("rate = 400.0", "rate = 0.0"), "simulation.rate: must be > 0, got 0.0"),
    (HARDWARE.replace("rate = 400.0", "rate = -5"), "simulation.rate: must be > 0"),
    (HARDWARE.replace("rate = 400.0", "rate = 0.5"), r"simulation.rate: must be > \|a\| = 1 Hz"),
    (HARDWARE.replace("seed = 7", "seed = 1.5"), "simulation.seed: must be an integer"),
    (HARDWARE.replace("seed = 7", "seed = -1"), "simulation.seed: must be an integer >= 0"),
    (
        HARDWARE.replace("rate = 400.0", "rat = 400.0"),
        r"simulation.rat: unknown key \(did you mean 'rate'\?\)",
    ),
    (
        HARDWARE.replace('engine = "sampled"', 'engine = "sample"'),
        "simulation.engine: must be one of 'analytic', 'ode', 'sampled'",
    ),
    ("version = 1\nsensors = 3\n[robot]\nx = 1\ny = 1\ntheta = 1\n", "sensors: must be a table"),
    (
        HARDWARE.replace(
            HARDWARE[HARDWARE.index("[robot.drive]") : HARDWARE.index("[sensors")], "drive = 5\n"
        ),
        "robot.drive: must be a table, got an integer",
    ),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_hardware_names_the_file_and_the_key(tmp_path, text, message) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=f"^{path}: {message}"):
        load_scenario(path)


def test_the_paper_diffdrive_example_has_the_papers_wheels() -> None:
    scenario = load_scenario(EXAMPLES / "paper-diffdrive.toml")
    assert scenario.drive is not None
    assert (scenario.drive.wheel_diameter, scenario.drive.track_width) == (0.105, 0.015)
    assert (scenario.start.x, scenario.start.y, scenario.start.theta) == (1.5, -5.0, 2.0)
    assert (scenario.controller.a, scenario.controller.beta) == (-0.0001, -5.0)
    # The ideal controller never needs more than the wheels give (docs/hardware.md: 0.148 rad/s).
    ideal = simulate(scenario.replace_settings(engine="analytic"))
    left, right = scenario.drive.wheel_speeds(ideal.u1, ideal.u2)
    fastest = max(abs(left).max(), abs(right).max())
    assert fastest == pytest.approx(fastest_wheel_just_after_the_switch(), rel=1e-9)
    assert fastest < scenario.drive.max_wheel_speed


def fastest_wheel_just_after_the_switch() -> float:
    """The paper-diffdrive example's fastest wheel, rad/s, from eqs. (1), (3) and (6) written out.

    Eq. (1) with scipy's J_n fits C(0) to the start (minimum norm); the switch heading is the root
    of the circle's clearance along that path; just after it eq. (6) gives
    ``u1 = beta H(theta_T) C(0)`` with ``u2 = a theta_T`` unchanged, and the wheels turn at
    ``(u1 -+ u2 b / 2) / r``.  That is where the ideal run needs its fastest wheel.
    """
    from scipy.optimize import brentq
    from scipy.special import jv

    a, beta, r, b = -1e-4, -5.0, 0.105 / 2, 0.015
    i = np.arange(1, 4)

    def g(theta: float) -> np.ndarray:
        columns = np.array(
            [theta ** (i + 1) * jv(i, theta), -(theta ** (i + 1)) * jv(i + 1, theta)]
        )
        c, s = np.cos(theta), np.sin(theta)
        return np.array([[c, -s], [s, c]]) @ columns

    c0 = np.linalg.pinv(g(2.0)) @ np.array([1.5, -5.0])

    def clearance(theta: float) -> float:
        return float(np.hypot(*(g(theta) @ c0 - np.array([0.3, -1.2]))) - 0.3)

    headings = np.linspace(2.0, 0.01, 2000)
    inside = next(k for k, theta in enumerate(headings) if clearance(theta) < 0.0)
    theta_t = brentq(clearance, headings[inside], headings[inside - 1], xtol=1e-15)
    u1 = beta * float(((2 * i + 1) * a * jv(i, theta_t) * theta_t ** (i + 1)) @ c0)
    u2 = a * theta_t
    return max(abs(u1 - u2 * b / 2), abs(u1 + u2 * b / 2)) / r


# -- the rate study --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hardware_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("hw") / "hw.toml"
    path.write_text(HARDWARE)
    return path


def test_the_rate_study_follows_one_period_of_travel(hardware_file) -> None:
    scenario = dataclasses.replace(load_scenario(hardware_file), sensors=Sensors())
    study = study_rate(scenario, [800.0, 100.0, 200.0, 100.0])
    assert list(study.rates) == [100.0, 200.0, 800.0]  # sorted, once each
    for point in study.points:
        assert point.penetration <= point.contact_step * (1 + 1e-9)
        assert point.steps == pytest.approx(9.9035 * point.rate, rel=0.01)
    deviations = study.column("final_deviation")
    assert deviations[0] > deviations[1] > deviations[2]
    assert study.reference.engine == "analytic"
    rows = study.csv_rows()
    assert rows[0] == list(CSV_COLUMNS) and len(rows) == 4
    json.dumps(study.to_dict(), allow_nan=False)


@pytest.mark.parametrize(
    ("rates", "message"),
    [([0.0], "rates: must be > 0"), ([-3.0, 10.0], "rates: must be > 0"), ([0.5], "rates: must")],
)
def test_bad_rates_are_refused_before_anything_runs(hardware_file, rates, message) -> None:
    with pytest.raises(ValueError, match=message):
        study_rate(load_scenario(hardware_file), rates)


def test_cli_study_rate_writes_the_figure_and_the_numbers(tmp_path, hardware_file) -> None:
    completed = run_in_process(
        "study-rate", str(hardware_file), "--rates", "100", "300", "--quiet", cwd=tmp_path
    )
    assert completed.returncode == 0, completed.stderr
    out = tmp_path / "hw-rate-study"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "rate-study.csv",
        "rate-study.json",
        "rate-study.png",
    ]
    assert (out / "rate-study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "rate-study.json").read_text())
    assert [p["rate"] for p in summary["rates"]] == [100.0, 300.0]
    assert summary["scenario"]["robot"]["drive"]["track_width"] == 0.015
    with (out / "rate-study.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert [float(r["rate"]) for r in rows] == [100.0, 300.0]
    assert float(rows[0]["penetration"]) == summary["rates"][0]["penetration"]
    assert "100" in completed.stdout and "wrote 3 files" in completed.stdout


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--rates", "0"], "rates: must be > 0"),
        (["--rates", "0.5", "10"], r"rates: must all be > \|a\|"),
    ],
)
def test_cli_study_rate_bad_input_is_one_line_exit_2_nothing_written(
    tmp_path, hardware_file, arguments, message
) -> None:
    completed = run_in_process("study-rate", str(hardware_file), *arguments, cwd=tmp_path)
    assert completed.returncode == 2
    assert completed.stderr.count("\n") == 1 and "Traceback" not in completed.stderr
    assert message.split(":")[0] in completed.stderr
    assert list(tmp_path.iterdir()) == []


def test_cli_study_rate_bad_scenario_names_the_key(tmp_path) -> None:
    path = write(tmp_path, HARDWARE.replace("dropout = 0.1", "dropout = 2"))
    completed = run_in_process("study-rate", str(path), "--rates", "10", cwd=tmp_path)
    assert completed.returncode == 2
    assert "sensors.distance.dropout: must be in [0, 1]" in completed.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_cli_run_of_a_sampled_scenario_writes_the_hardware_summary(tmp_path, hardware_file) -> None:
    completed = run_in_process("run", str(hardware_file), "--out", "o", "--quiet", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["engine"] == "sampled"
    assert {"penetration", "saturated_fraction", "sensors", "drive", "rate", "steps"} <= set(
        summary
    )
    assert summary["scenario"]["sensors"]["distance"]["dropout"] == 0.1
    assert summary["scenario"]["simulation"]["rate"] == 400.0


# -- figures ---------------------------------------------------------------------------------------


def test_timeseries_has_a_wheel_panel_with_a_drive_only(hardware_file) -> None:
    from besselnav.plots import trajectory as plotting

    scenario = load_scenario(hardware_file)
    run = simulate(scenario)
    figure = plotting.timeseries_figure(run)
    assert len(figure.axes) == 5
    wheels = figure.axes[4]
    lines = [line for line in wheels.get_lines() if len(line.get_xdata()) == len(run.t)]
    assert len(lines) == 2
    assert list(lines[0].get_ydata()) == list(run.wheel_left)
    assert "limit" in [text.get_text() for text in wheels.get_legend().get_texts()]
    plain = simulate(type(scenario)(start=scenario.start, controller=scenario.controller))
    assert len(plotting.timeseries_figure(plain).axes) == 4


def test_rate_study_figure_is_log_log(hardware_file) -> None:
    from besselnav.plots.hardware import rate_study_figure

    study = study_rate(load_scenario(hardware_file), [100.0, 400.0])
    figure = rate_study_figure(study)
    assert len(figure.axes) == 2
    for ax in figure.axes:
        assert ax.get_xscale() == "log"
        assert ax.get_yscale() == "log"
        assert math.isclose(min(ax.get_xlim()[0], 100.0), ax.get_xlim()[0])
