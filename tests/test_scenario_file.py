"""Scenario files: reading, every bad input, and the command line around them."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from besselnav import Circle, Polygon, Wall, load_scenario, simulate
from besselnav.io.output import MANIFEST
from besselnav.io.scenario_file import ScenarioError
from helpers import run_besselnav, run_in_process, to_toml

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))

GOOD = """\
version = 1
name = "t"

[robot]
x = 1.5
y = -5.0
theta = 2.0

[controller]
a = -0.01
beta = -5.0
terms = 3

[[obstacles]]
shape = "circle"
x = 0.3
y = -1.2
radius = 0.3

[[obstacles]]
shape = "polygon"
vertices = [[2, 2], [3, 2], [3, 3]]
margin = 0.1

[[obstacles]]
shape = "wall"
point = [0, 5]
normal = [0, -1]
"""


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_full_scenario_is_read(tmp_path) -> None:
    scenario = load_scenario(write(tmp_path, GOOD))
    assert scenario.name == "t"
    assert (scenario.start.x, scenario.start.y, scenario.start.theta) == (1.5, -5.0, 2.0)
    assert scenario.controller.a == -0.01 and scenario.controller.terms == 3
    assert isinstance(scenario.regions[0], Circle)
    assert isinstance(scenario.regions[1], Polygon) and scenario.regions[1].margin == 0.1
    assert isinstance(scenario.regions[2], Wall) and scenario.regions[2].normal == (0.0, -1.0)
    assert scenario.goal.tolerance == 1e-3 and scenario.settings.engine == "analytic"


def test_the_default_name_is_the_file_stem(tmp_path) -> None:
    path = write(tmp_path, GOOD.replace('name = "t"\n', ""), "my-robot.toml")
    assert load_scenario(path).name == "my-robot"


def test_summary_scenario_reads_back_as_the_same_scenario(tmp_path) -> None:
    """to_dict() is in the file's layout: writing it as TOML and reading it gives it back."""
    scenario = load_scenario(write(tmp_path, GOOD))
    again = load_scenario(write(tmp_path, to_toml(scenario.to_dict()), "again.toml"))
    assert again.to_dict() == scenario.to_dict()


BAD_INPUTS = [
    ("version = 1\n[robot\nx = 1", "not valid TOML"),
    (GOOD.replace("version = 1\n", ""), "version: missing"),
    (GOOD.replace("version = 1", "version = 2"), "version: must be 1"),
    (GOOD.replace("x = 1.5\n", ""), r"robot.x: missing \(required\)"),
    (
        GOOD.replace("beta = -5.0", "bta = -5.0"),
        r"controller.bta: unknown key \(did you mean 'beta'\?\)",
    ),
    (GOOD.replace("[robot]", "[robott]"), r"robott: unknown key \(did you mean 'robot'\?\)"),
    (
        GOOD.replace("radius = 0.3", "radius = 0.3\nradios = 1"),
        r"obstacles\[0\].radios: unknown key",
    ),
    (GOOD.replace("theta = 2.0", 'theta = "2"'), "robot.theta: must be a number, got a string"),
    (GOOD.replace("terms = 3", "terms = 3.5"), "controller.terms: must be an integer"),
    (GOOD.replace("terms = 3", "terms = true"), "controller.terms: must be an integer"),
    (GOOD.replace("a = -0.01", "a = 0.01"), "controller.a: must be < 0"),
    (GOOD.replace("beta = -5.0", "beta = 1.0"), "controller.beta: must be < 0"),
    (GOOD.replace("terms = 3", "terms = 2"), "controller.terms: must be >= 3 when there are"),
    (GOOD.replace("radius = 0.3", "radius = -0.3"), r"obstacles\[0\].radius: must be > 0"),
    (
        GOOD.replace("vertices = [[2, 2], [3, 2], [3, 3]]", "vertices = [[2, 2], [3, 2]]"),
        r"obstacles\[1\].vertices: a polygon needs at least 3 vertices",
    ),
    (
        GOOD.replace(
            "vertices = [[2, 2], [3, 2], [3, 3]]", "vertices = [[2, 2], [3, 3], [3, 2], [2, 3]]"
        ),
        r"obstacles\[1\].vertices: the polygon crosses itself",
    ),
    (
        GOOD.replace(
            "vertices = [[2, 2], [3, 2], [3, 3]]", 'vertices = [[2, 2], [3, "a"], [3, 3]]'
        ),
        r"obstacles\[1\].vertices\[1\]: must be a pair",
    ),
    (GOOD.replace("margin = 0.1", "margin = -0.1"), r"obstacles\[1\].margin: must be >= 0"),
    (
        GOOD.replace("normal = [0, -1]", "normal = [0, 0]"),
        r"obstacles\[2\].normal: must be a non-zero",
    ),
    (GOOD.replace("point = [0, 5]", "point = [0]"), r"obstacles\[2\].point: must be a pair"),
    (
        GOOD.replace('shape = "circle"', 'shape = "circel"'),
        r"obstacles\[0\].shape: unknown shape 'circel' \(did you mean 'circle'\?\)",
    ),
    (
        GOOD.replace("x = 0.3\ny = -1.2", "x = 1.5\ny = -5.1"),
        r"robot: must lie outside every avoidance region, .* inside obstacles\[0\]",
    ),
    (GOOD + '[simulation]\nengine = "rk4"\n', "simulation.engine: must be one of"),
    (GOOD + "[simulation]\ntheta_stop = -1\n", "simulation.theta_stop: must be > 0"),
    (
        GOOD + "[simulation]\nmax_switches = -2\n",
        "simulation.max_switches: must be an integer >= 0",
    ),
    (GOOD + "[goal]\ntolerance = 0\n", "goal.tolerance: must be > 0"),
    (GOOD + "[goal]\ntheta = 2.0\n", "robot.theta: must differ from goal.theta"),
    (
        GOOD.replace("terms = 3", 'terms = 3\nbasis = "small-angle"'),
        "simulation.engine: 'analytic' needs a basis",
    ),
    (GOOD.replace("terms = 3", 'terms = 3\nbasis = "cheb"'), "controller.basis: must be one of"),
    (GOOD.replace("[robot]", "robot = 3\n[robo]"), "robo: unknown key"),
    ("version = 1\nrobot = 3\n", "robot: must be a table, got an integer"),
    (
        GOOD.replace('[[obstacles]]\nshape = "wall"', '[[obstacles]]\nkind = "wall"'),
        r"obstacles\[2\].shape: missing",
    ),
]


@pytest.mark.parametrize(("text", "message"), BAD_INPUTS)
def test_bad_scenarios_name_the_file_and_the_key(tmp_path, text, message) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=f"^{path}: {message}"):
        load_scenario(path)


def test_a_missing_file_is_a_scenario_error(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_scenario(tmp_path / "nowhere.toml")


def test_nothing_in_a_scenario_is_evaluated(tmp_path) -> None:
    marker = tmp_path / "evaluated"
    text = GOOD.replace('name = "t"', f"name = \"__import__('pathlib').Path('{marker}').touch()\"")
    scenario = load_scenario(write(tmp_path, text))
    assert not marker.exists() and scenario.name.startswith("__import__")


@pytest.mark.parametrize(("text", "message"), BAD_INPUTS[::3] + BAD_INPUTS[-6:])
def test_cli_bad_scenario_one_line_exit_2_and_nothing_written(
    tmp_path, monkeypatch, capsys, text, message
) -> None:
    # In this process (cli.main, as the console script calls it): a fresh process per input
    # cost seconds each; the one below checks that a fresh process behaves the same.
    from besselnav import cli

    path = write(tmp_path, text)
    monkeypatch.chdir(tmp_path)
    for command in ("run", "check"):
        assert cli.main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and str(path) in err, err
        assert re.search(message, err), err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_cli_bad_scenario_in_a_fresh_process_is_one_line(tmp_path) -> None:
    text, _ = BAD_INPUTS[0]
    path = write(tmp_path, text)
    for command in ("run", "check"):
        completed = run_besselnav(command, str(path), cwd=tmp_path)
        assert completed.returncode == 2
        assert completed.stderr.count("\n") == 1, completed.stderr
        assert "Traceback" not in completed.stderr and str(path) in completed.stderr
        assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_cli_run_writes_everything(tmp_path) -> None:
    path = write(tmp_path, GOOD)
    completed = run_in_process("run", str(path), "--animate", "--quiet", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    out = tmp_path / "t-run"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "summary.json",
        "timeseries.png",
        "trajectory.csv",
        "trajectory.gif",
        "trajectory.png",
    ]
    assert completed.stderr == ""  # --quiet, and not a terminal anyway
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["obstacles"][1]["shape"] == "polygon"
    assert summary["switches"] == len(summary["events"])
    rows = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    assert rows.dtype.names == ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment")
    assert len(rows) >= 1000 and rows["segment"][-1] == summary["switches"]
    assert math.hypot(rows["x"][-1], rows["y"][-1]) == pytest.approx(summary["final_distance"])
    with Image.open(out / "trajectory.gif") as gif:
        assert gif.n_frames > 50
    with Image.open(out / "trajectory.png") as png:
        assert png.size[0] > 400


@pytest.mark.parametrize("fmt", ["svg", "pdf"])
def test_cli_run_figure_formats(tmp_path, fmt) -> None:
    path = write(tmp_path, GOOD)
    completed = run_in_process("run", str(path), "--format", fmt, "--out", "o", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert (tmp_path / "o" / f"trajectory.{fmt}").stat().st_size > 1000
    assert (tmp_path / "o" / f"timeseries.{fmt}").exists()


def test_cli_check_describes_the_scenario(tmp_path) -> None:
    completed = run_in_process("check", str(write(tmp_path, GOOD)), cwd=tmp_path)
    assert completed.returncode == 0
    assert "valid scenario 't'" in completed.stdout
    assert "polygon of 3 vertices" in completed.stdout and "wall through (0, 5)" in completed.stdout
    assert list(tmp_path.iterdir()) == [tmp_path / "scenario.toml"]


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_runs_and_obeys_the_physics(example) -> None:
    scenario = load_scenario(example)
    result = simulate(scenario)
    beta = scenario.controller.beta
    if scenario.settings.engine == "sampled":
        # A sampled robot sees the boundary only at its samples: penetration is bounded by one
        # period's travel (tests/test_sampled.py), not zero, and its switch points lie within it.
        period_travel = float(np.max(np.abs(result.u1))) / scenario.settings.rate
        assert result.penetration <= period_travel
        assert result.status == "converged"
        return
    assert result.min_clearance > -1e-9  # analytic engine: no penetration
    for event in result.events:
        region = scenario.regions[event.obstacle]
        assert abs(float(region.clearance([event.x, event.y]))) < 1e-9
        assert event.u1_after / event.u1_before == pytest.approx(beta, rel=1e-9)
    if example.stem == "goal-pose":
        assert result.status == "converged"
        assert math.hypot(result.final_x - scenario.goal.x, result.final_y - scenario.goal.y) < 1e-3
    if example.stem == "goal-inside-region":
        assert result.status == "max_switches"
    if example.stem == "zeno-trap":
        assert result.status == "precision_lost"


@pytest.mark.parametrize("engine", ["analytic", "ode"])
def test_progress_is_reported_in_order_up_to_one(engine) -> None:
    fractions: list[float] = []
    simulate(load_scenario(EXAMPLES[0]), engine=engine, progress=fractions.append)
    assert len(fractions) >= 2
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and fractions[0] >= 0.0


@pytest.mark.parametrize(
    ("terminal", "quiet", "asked", "shown"),
    [
        (True, False, False, True),
        (False, False, False, False),
        (False, False, True, True),
        (True, True, False, False),
    ],
)
def test_progress_shows_on_a_terminal_or_when_asked_only(terminal, quiet, asked, shown) -> None:
    import argparse
    import io

    from besselnav.cli.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal() if terminal else io.StringIO()
    progress = Progress.from_args(argparse.Namespace(quiet=quiet, progress=asked), stream)
    progress.note("compiling")
    with progress.bar("work") as bar:
        for k in range(11):
            bar(k / 10)
    text = stream.getvalue()
    assert ("compiling" in text and "work: 100%" in text) == shown
    assert shown or text == ""
