"""The command line, end to end, in fresh processes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from besselnav import __version__
from besselnav.io.output import MANIFEST
from helpers import run_besselnav, run_in_process

RUN_KEYS = {
    "basis",
    "engine",
    "status",
    "switches",
    "events",
    "final",
    "final_distance",
    "min_clearance",
    "path_length",
    "coefficients",
}
EVENT_KEYS = {"t", "theta", "x", "y", "u1_before", "u1_after", "obstacle"}


@pytest.fixture(scope="module")
def paper_output(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    # Without --out: the default directory is part of what is tested (one run of `paper` for all).
    where = tmp_path_factory.mktemp("cli")
    return where / "paper-output", run_in_process("paper", cwd=where)


def test_paper_writes_figures_and_a_summary(paper_output) -> None:
    out, completed = paper_output
    assert completed.returncode == 0, completed.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "fig4_approx.png",
        "fig5_exact.png",
        "fig_polynomial.png",
        "summary.json",
    ]
    for figure in ("fig4_approx.png", "fig5_exact.png", "fig_polynomial.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / figure).stat().st_size > 20_000
    assert "exact" in completed.stdout and "approx" in completed.stdout


def test_paper_summary_matches_the_schema(paper_output) -> None:
    out, _ = paper_output
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"exact", "approx", "polynomial"}
    for run in summary.values():
        assert set(run) == RUN_KEYS
        assert set(run["final"]) == {"t", "x", "y", "theta"}
        assert run["status"] in {"converged", "stopped", "max_switches", "precision_lost"}
        assert run["switches"] == len(run["events"]) == len(run["coefficients"]) - 1
        for event in run["events"]:
            assert set(event) == EVENT_KEYS
            assert event["u1_after"] / event["u1_before"] == pytest.approx(-5.0)
    assert summary["exact"]["basis"] == "bessel" and summary["exact"]["engine"] == "analytic"
    assert summary["approx"]["basis"] == "small-angle" and summary["approx"]["engine"] == "ode"
    assert summary["exact"]["status"] == "converged"
    # Corollary 2's speed with its exact position model reaches the goal; its model-free twin
    # (the small-angle run) does not.
    assert summary["polynomial"]["basis"] == "polynomial"
    assert summary["polynomial"]["status"] == "converged"
    assert summary["polynomial"]["final_distance"] < 1e-9 < summary["approx"]["final_distance"]


def test_paper_default_output_directory(paper_output) -> None:
    out, completed = paper_output
    assert completed.returncode == 0, completed.stderr
    assert sorted(p.name for p in out.parent.iterdir()) == ["paper-output"]
    assert (out / "summary.json").exists()


def test_version() -> None:
    completed = run_besselnav("--version")
    assert completed.returncode == 0
    assert completed.stdout.strip() == f"besselnav {__version__}"


def test_output_path_that_is_a_file_is_bad_input(tmp_path) -> None:
    target = tmp_path / "taken"
    target.write_text("not a directory")
    completed = run_in_process("paper", "--out", str(target))
    assert completed.returncode == 2
    assert completed.stderr.count("\n") == 1 and "Traceback" not in completed.stderr
    assert "--out" in completed.stderr
    assert target.read_text() == "not a directory"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_unknown_command_exits_2() -> None:
    completed = run_besselnav("fly")
    assert completed.returncode == 2
    assert "Traceback" not in completed.stderr


def test_failed_write_leaves_nothing_behind(tmp_path, monkeypatch) -> None:
    """A failure while writing removes the staged files and the directory it created."""
    from besselnav import cli
    from besselnav.plots import trajectory as plotting
    from besselnav.studies.paper import PAPER_RUNS

    real_figure = plotting.run_figure
    second_title = PAPER_RUNS[1][4]

    def broken_figure(result, title, **options):
        # By name, not by a count of calls: the figures may be drawn in forked processes
        # (besselnav.cli.figures), and the first one is staged on disk by then either way.
        if title == second_title:
            raise ValueError("figure: simulated failure")
        return real_figure(result, title, **options)

    monkeypatch.setattr(plotting, "run_figure", broken_figure)
    out = tmp_path / "out"
    assert cli.main(["paper", "--out", str(out)]) == 2
    assert not out.exists()


def test_failed_write_into_an_existing_directory_keeps_it_as_it_was(tmp_path, monkeypatch):
    from besselnav import cli
    from besselnav.plots import trajectory as plotting

    def broken_figure(*_args, **_kwargs):
        raise ValueError("figure: simulated failure")

    monkeypatch.setattr(plotting, "run_figure", broken_figure)
    (tmp_path / "keep.txt").write_text("mine")
    # --force: the figure's failure, not the foreign file, is what ends the command.
    assert cli.main(["paper", "--out", str(tmp_path), "--force"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_import_leaves_matplotlib_out() -> None:
    code = "import sys, besselnav; sys.exit(3 if 'matplotlib' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_building_the_parser_leaves_numba_and_the_benchmark_out() -> None:
    # Every command builds the whole parser (the bench's help lists its suites and controllers):
    # numba's import (about 0.5 s) belongs to the commands that compile, and the benchmark's
    # controllers (the planner, scipy's solvers) to `bench`, not to `paper`.
    code = (
        "import contextlib, sys\nfrom besselnav import cli\n"
        "with contextlib.suppress(SystemExit): cli.main(['--version'])\n"
        "loaded = [m for m in ('numba', 'besselnav.bench.controllers', 'besselnav.bench.suites',"
        " 'besselnav.planning') if m in sys.modules]\n"
        "sys.exit(f'imported {loaded}' if loaded else 0)"
    )
    run = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_the_benchmark_names_are_its_registries() -> None:
    from besselnav.bench.controllers import CONTROLLERS
    from besselnav.bench.names import CONTROLLER_NAMES, SUITE_NAMES, VARIANT_NAMES
    from besselnav.bench.suites import BUILT_IN

    assert tuple(CONTROLLERS) == CONTROLLER_NAMES + VARIANT_NAMES
    assert BUILT_IN == SUITE_NAMES


def test_compare_writes_table_json_and_figure(tmp_path, monkeypatch, capsys) -> None:
    # The full grid's numbers are tested with the library (tests/test_polynomial.py); here the
    # command's files, on a grid of two headings and one distance (a tenth of the time).
    from functools import partial

    from besselnav import cli
    from besselnav.studies import comparison

    small = partial(comparison.compare_controllers, headings=(0.5, 2.0), distances=(5.22,))
    monkeypatch.setattr(comparison, "compare_controllers", small)
    assert cli.main(["compare", "--out", str(tmp_path / "c")]) == 0
    assert "wrote" in capsys.readouterr().out
    out = tmp_path / "c"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "compare.json",
        "compare.md",
        "compare.png",
    ]
    table = (out / "compare.md").read_text()
    assert "small-angle" in table and "polynomial" in table and "bessel" in table
    assert json.loads((out / "compare.json").read_text())
