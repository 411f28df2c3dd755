"""The disturbance study (``besselnav study-disturbance``): its numbers against direct runs.

Every configuration is rebuilt here by hand, as scenario-file text (the keys of
``docs/scenarios.md``), and simulated directly: the study must report exactly what those runs
give.  The scenario is a short one (``a = -2`` at 400 Hz, about 1,500 steps) so that even the
wheel-slip runs, a Python step per sample, take a fraction of a second.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import tomllib

from besselnav import cli, simulate
from besselnav.io.output import MANIFEST
from besselnav.io.scenario_file import parse_scenario
from besselnav.studies.disturbance import Variant, study_disturbance

FAST = """\
version = 1
name = "fast"

[robot]
x = 1.5
y = -5.0
theta = 2.0

[robot.drive]
wheel_diameter = 0.105
track_width = 0.015
max_wheel_speed = 100000.0
max_wheel_acceleration = 1e9

[controller]
a = -2.0
beta = -5.0
terms = 3
{controller}
[simulation]
engine = "sampled"
rate = 400.0
seed = {seed}
theta_stop = 1e-3
{sections}"""

POSITION = "\n[sensors.position]\nnoise = 0.002\nrate = 50.0\n"
#: The study's rule for the tolerance: 8 times the position sensor's noise.
TOLERANCE = 8 * 0.002
SIZES = {"slip": [0.02], "kick": [0.05], "drift": [0.01], "heading": [1e-3]}
#: (feedback, heading filter): the study's default variants, written out.
VARIANT_PAIRS = [("none", "none"), ("refit", "none"), ("none", "kalman"), ("refit", "kalman")]


def scenario_text(
    kind: str, size: float, feedback: str, seed: int, kick_t: float, heading_filter: str = "none"
) -> str:
    """The configuration of one run of the study, written as a user would write it."""
    controller = ""
    if feedback == "refit":
        controller = f'feedback = "refit"\nrefit_tolerance = {TOLERANCE!r}\n'
    sections = POSITION
    if kind == "slip":
        sections += f"\n[disturbances.slip]\nnoise = {size!r}\n"
    elif kind == "kick":
        sections += f"\n[[disturbances.kicks]]\nt = {kick_t!r}\ndx = {size!r}\n"
    elif kind == "drift":
        sections += f"\n[disturbances]\ndrift = [{size!r}, 0.0]\n"
    if kind == "heading" or heading_filter != "none":
        noise = size if kind == "heading" else 0.0
        sections += f'\n[sensors.heading]\nnoise = {noise!r}\nfilter = "{heading_filter}"\n'
    return FAST.format(controller=controller, seed=seed, sections=sections)


def load(text: str):
    return parse_scenario(tomllib.loads(text), "fast.toml", "fast")


@pytest.fixture(scope="module")
def study():
    return study_disturbance(load(scenario_text("none", 0.0, "none", 3, 0.0)), sizes=SIZES, seeds=2)


@pytest.fixture(scope="module")
def direct(study):
    """Every run of the study, simulated from its hand-written configuration: by (kind, size,
    feedback, seed)."""
    free = simulate(load(scenario_text("none", 0.0, "none", 3, 0.0)))
    kick_t = 0.5 * free.final_t
    runs = {}
    for kind, sizes in [("none", [0.0]), *SIZES.items()]:
        for size in sizes:
            for feedback, heading_filter in VARIANT_PAIRS:
                for seed in (3, 4):
                    text = scenario_text(kind, size, feedback, seed, kick_t, heading_filter)
                    runs[kind, size, feedback, heading_filter, seed] = simulate(load(text))
    return free, runs


def test_every_run_of_the_json_is_the_direct_run_of_its_configuration(study, direct) -> None:
    free, runs = direct
    data = json.loads(json.dumps(study.to_dict(), allow_nan=False))
    assert data["settings"]["kick"]["t"] == 0.5 * free.final_t
    assert data["settings"]["refit_tolerance"] == pytest.approx(TOLERANCE, rel=1e-15)
    assert data["settings"]["position_sensor"] == {"noise": 0.002, "drift": 0.0, "rate": 50.0}
    recorded = data["undisturbed"] + data["runs"]
    assert len(recorded) == len(runs) == 40

    def key(r):
        return r["kind"], r["size"], r["feedback"], r["filter"], r["seed"]

    assert {key(r) for r in recorded} == set(runs)
    for record in recorded:
        result = runs[key(record)]
        assert record["status"] == result.status
        assert record["final_distance"] == result.final_distance
        assert (record["final_x"], record["final_y"]) == (result.final_x, result.final_y)
        assert record["steps"] == result.steps
        assert record["refits"] == result.refits
    # The re-fit acted somewhere (else the two variants would not be told apart), and the filter
    # changed the heading-noise runs.
    assert any(r["refits"] > 0 for r in data["runs"] if r["feedback"] == "refit")
    noisy = {
        (r["feedback"], r["filter"], r["seed"]): r for r in data["runs"] if r["kind"] == "heading"
    }
    assert all(
        noisy["none", "kalman", seed]["final_distance"]
        != noisy["none", "none", seed]["final_distance"]
        for seed in (3, 4)
    )


def _table_rows(table: str) -> dict[tuple[str, str, str, str], list[str]]:
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        rows[cells[0], cells[1], cells[2], cells[3]] = cells[4:]
    return rows


def test_the_table_is_the_median_min_and_max_of_the_direct_runs(study, direct) -> None:
    free, runs = direct
    rows = _table_rows(study.table())
    # The sizes as a reader reads them: SI prefixes, and a drift with what it carries the robot
    # over the undisturbed run (0.01 m/s for about 3.8 s here: tens of millimetres).
    carried = SIZES["drift"][0] * free.final_t * 1e3
    assert 1.0 <= carried < 1000.0
    shown = {
        ("none", 0.0): "0",
        ("slip", 0.02): "0.02",
        ("kick", 0.05): "50 mm",
        ("drift", 0.01): f"10 mm/s ({carried:.3g} mm over the run)",
        ("heading", 1e-3): "1 mrad",
    }
    assert len(rows) == len(VARIANT_PAIRS) * (1 + len(SIZES))
    for kind, sizes in [("none", [0.0]), *SIZES.items()]:
        for size in sizes:
            for feedback, heading_filter in VARIANT_PAIRS:
                results = [runs[kind, size, feedback, heading_filter, seed] for seed in (3, 4)]
                finals = [r.final_distance for r in results]
                cell = (kind, shown[kind, size], feedback, heading_filter)
                median, low, high, refits, statuses = rows[cell]
                assert median == f"{np.median(finals):.3g}"
                assert (low, high) == (f"{min(finals):.3g}", f"{max(finals):.3g}")
                assert float(refits) == np.median([r.refits for r in results])
                counted = {
                    s: [r.status for r in results].count(s) for s in {r.status for r in results}
                }
                assert statuses == ", ".join(f"{s} {n}" for s, n in sorted(counted.items()))


def test_a_kick_moves_the_open_loop_end_point_by_the_kick() -> None:
    # No region: after the kick the controller, which measures only the heading, drives the same
    # turns from the kicked position, so the end point moves by the kick (first order: exactly).
    sizes = [1e-3, 1e-2, 1e-1]
    scenario = load(scenario_text("none", 0.0, "none", 3, 0.0))
    study = study_disturbance(
        scenario, kinds=["kick"], sizes={"kick": sizes}, seeds=1, variants=[Variant("none")]
    )
    (free,) = study.undisturbed
    for size, run in zip(sizes, study.runs, strict=True):
        assert run.size == size
        moved = (run.final_x - free.final_x, run.final_y - free.final_y)
        assert math.hypot(moved[0] - size, moved[1]) <= 1e-3 * size
    # In the table's numbers: the final distance is the kick's, give or take the undisturbed one.
    for point in study.points():
        assert abs(point.median - point.size) <= free.final_distance * (1 + 1e-9)


# -- the command ---------------------------------------------------------------------------------


def test_the_command_writes_the_table_the_runs_and_the_figure(tmp_path, capsys, monkeypatch):
    (tmp_path / "fast.toml").write_text(FAST.format(controller="", seed=0, sections=""))
    monkeypatch.chdir(tmp_path)
    arguments = ["--kinds", "kick,drift", "--kick", "0.1", "--drift", "0.001", "0.01"]
    code = cli.main(
        ["study-disturbance", "fast.toml", *arguments, "--seeds", "2", "--workers", "2", "--quiet"]
    )
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert printed.err == ""
    out = tmp_path / "fast-disturbance-study"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "study.json",
        "study.md",
        "study.png",
    ]
    assert (out / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((out / "study.json").read_text())
    # No [sensors.position] in the file: the re-fit reads the documented default, 1 cm at 1 Hz,
    # with a tolerance of 8 times its noise.
    assert data["settings"]["position_sensor"] == {"noise": 0.01, "drift": 0.0, "rate": 1.0}
    assert data["settings"]["refit_tolerance"] == pytest.approx(0.08, rel=1e-15)
    assert data["settings"]["sizes"] == {"kick": [0.1], "drift": [0.001, 0.01]}
    assert len(data["runs"]) == 3 * 4 * 2 and len(data["undisturbed"]) == 4 * 2
    assert data["scenario"]["name"] == "fast"
    table = (out / "study.md").read_text()
    assert table.splitlines()[0].startswith("| disturbance | size | feedback | filter | median")
    assert table in printed.out
    # The same configuration in this process, one worker: the runs do not depend on the pool.
    serial = study_disturbance(
        load(FAST.format(controller="", seed=0, sections="")),
        kinds=["kick", "drift"],
        sizes={"kick": [0.1], "drift": [0.001, 0.01]},
        seeds=2,
    )
    assert [r["final_distance"] for r in data["runs"]] == [r.final_distance for r in serial.runs]


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--kick", "-0.1"], "--kick: must be > 0, got -0.1"),
        (["--heading", "0"], "--heading: must be > 0, got 0.0"),
        (["--seeds", "0"], "--seeds: must be an integer >= 1, got 0"),
        (["--workers", "0"], "--workers: must be an integer >= 1, got 0"),
        (["--refit-tolerance", "-1"], "--refit-tolerance: must be > 0"),
        (["--kinds", "kik"], "--kinds: unknown disturbance 'kik' (did you mean 'kick'?)"),
    ],
)
def test_bad_options_are_one_line_exit_2_and_nothing_written(
    tmp_path, capsys, monkeypatch, arguments, message
) -> None:
    from besselnav.studies import disturbance

    monkeypatch.setattr(disturbance, "simulate", lambda *_a, **_k: pytest.fail("ran"))
    path = tmp_path / "fast.toml"
    path.write_text(FAST.format(controller="", seed=0, sections=""))
    out = tmp_path / "out"
    assert cli.main(["study-disturbance", str(path), *arguments, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.toml"]


def test_slip_without_a_drive_is_refused(tmp_path, capsys) -> None:
    text = FAST.format(controller="", seed=0, sections="")
    start, end = text.index("[robot.drive]"), text.index("[controller]")
    path = tmp_path / "nodrive.toml"
    path.write_text(text[:start] + text[end:])
    assert (
        cli.main(["study-disturbance", str(path), "--kinds", "slip", "--out", str(tmp_path / "o")])
        == 2
    )
    assert "--kinds: slip needs a differential drive" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nodrive.toml"]


def test_sizes_read_with_si_prefixes() -> None:
    from besselnav.studies.disturbance_records import readable_size

    # The default drift grid on the paper's run (1 mm over 99,036 s): once "1.00975e-08 m/s".
    assert readable_size(1e-3 / 99036.0, "m/s") == "10.1 nm/s"
    assert readable_size(0.3, "m") == "300 mm" and readable_size(2.5, "m") == "2.5 m"
    assert readable_size(5e-4, "rad") == "500 µrad" and readable_size(0.1, "") == "0.1"


def test_runs_that_end_farther_than_they_started_are_named_in_a_warning(
    tmp_path, capsys, monkeypatch
) -> None:
    """A re-fit run that ends precision_lost 191 m from the goal (as on the paper's robot under
    5 mrad of heading noise) is said on stderr and in study.md, not only counted."""
    from besselnav.studies import disturbance

    path = tmp_path / "fast.toml"
    path.write_text(FAST.format(controller="", seed=0, sections=""))
    real = disturbance.study_disturbance

    def astray(*args, **kwargs):
        study = real(*args, **kwargs)
        runs = list(study.runs)
        runs[-1] = dataclasses.replace(runs[-1], status="precision_lost", final_distance=191.0)
        return dataclasses.replace(study, runs=tuple(runs))

    monkeypatch.setattr(disturbance, "study_disturbance", astray)
    out = tmp_path / "out"
    args = ["--kinds", "kick", "--kick", "0.1", "--seeds", "1", "--workers", "1", "--quiet"]
    assert cli.main(["study-disturbance", str(path), *args, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    (line,) = err.strip().splitlines()
    assert line.startswith("besselnav: warning: 1 of 8 runs ended farther from the goal than")
    assert "precision_lost 1" in line and "191 m (kick 100 mm, feedback refit" in line
    assert "docs/hardware.md" in line  # why a re-fit can do that
    assert line.removeprefix("besselnav: warning: ") in (out / "study.md").read_text()
    # Without such a run: no warning.
    monkeypatch.setattr(disturbance, "study_disturbance", real)
    assert cli.main(["study-disturbance", str(path), *args, "--out", str(out)]) == 0
    assert capsys.readouterr().err == ""


def test_the_bar_follows_the_measured_cost_of_the_readmes_study() -> None:
    """The guide's study on the paper's robot, as measured (tests/fixtures/disturbance-costs.json:
    every run's seconds, 34.6 minutes; three re-fit runs under 5 mrad of heading noise took 94 %
    of it): replayed on two workers in the study's order, with the bar's weights and each run
    under way counted by the share of its time gone (its progress reports), the bar stays within
    15 % of the share of the wall time elapsed.  The cost table summarises this same
    measurement, so what is held here is the bar's use of it (order, weights, runs under way);
    with one unit per run, as before, the bar read 96 % at a tenth of the time.
    """
    from pathlib import Path

    from besselnav.studies.disturbance import VARIANTS, relative_cost

    path = Path(__file__).parent / "fixtures" / "disturbance-costs.json"
    measured = json.loads(path.read_text())
    runs = [(k, s, Variant(f, h), seed, sec) for k, s, f, h, seed, sec in measured["runs"]]
    assert len(runs) == 228 and sum(r[4] for r in runs) > 1.5 * measured["wall_time"]
    # The undisturbed open loop of the first seed runs first, alone (it places the kick).
    (first,) = [r for r in runs if r[0] == "none" and r[2] == Variant("none") and r[3] == 0]
    kinds = ["none", "kick", "drift", "heading"]
    rank = {variant: n for n, variant in enumerate(VARIANTS)}
    made = sorted(
        (r for r in runs if r is not first),
        key=lambda r: (kinds.index(r[0]), r[1], rank[r[2]], r[3]),
    )

    def cost(run) -> float:
        return relative_cost(run[0], run[1], run[2])

    order = sorted(made, key=lambda r: -cost(r))  # the costliest first, as the study runs them
    free, spans = [first[4], first[4]], []
    for run in order:  # each of the two workers takes the next run when it is free
        worker = int(np.argmin(free))
        spans.append((free[worker], free[worker] + run[4], cost(run)))
        free[worker] += run[4]
    end, total = max(free), 1.0 + sum(weight for *_, weight in spans)
    worst = 0.0
    for t in np.linspace(first[4], end, 2000):
        done = 1.0 + sum(
            weight * min(1.0, max(0.0, (t - start) / (stop - start)))
            for start, stop, weight in spans
        )
        worst = max(worst, abs(done / total - t / end))
    assert worst < 0.15
