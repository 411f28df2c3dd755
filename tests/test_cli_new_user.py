"""What a new user meets on trying every command (issue #30): missing optional dependencies,
option names, abbreviations, warnings, interrupts and re-exports, each one line and exit 2 where
it is a refusal."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

from besselnav import cli
from helpers import run_in_process

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "examples"
PAPER = str(EXAMPLES / "paper.toml")


def _one_line(done) -> str:
    """The single line on stderr of a refused command (exit 2, no traceback)."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]


# -- 1. the benchmark's dependencies ----------------------------------------------------------


def test_the_qp_solver_is_a_default_dependency() -> None:
    """polar-cbf runs in every `besselnav bench`: its solver comes with the default install."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert any(d.startswith("clarabel") for d in project["dependencies"])
    # What stays optional is named by one extra, which the test extra includes.
    bench = project["optional-dependencies"]["bench"]
    assert all(any(d == t for t in project["optional-dependencies"]["test"]) for d in bench)


def test_a_scheduler_without_dask_names_the_extra_in_one_line(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    out = tmp_path / "out"
    args = ["bench", "random-circles", "--controllers", "polar", "--cases", "1"]
    line = _one_line(run_in_process(*args, "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)))
    assert "--scheduler" in line and "Dask" in line
    assert "pip install 'besselnav[bench]'" in line and "pip install '.[bench]'" in line
    assert not out.exists()


def test_polar_cbf_without_its_solver_is_one_line(tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "clarabel", None)
    out = tmp_path / "out"
    args = ["bench", "random-circles", "--controllers", "polar-cbf", "--cases", "1"]
    line = _one_line(run_in_process(*args, "--out", str(out)))
    assert "polar-cbf" in line and "Clarabel" in line and "pip install" in line
    assert not out.exists()


# -- 6. option names, abbreviations, warnings, interrupts ---------------------------------------


@pytest.mark.parametrize(
    ("arguments", "start"),
    [
        (["bench", "random-circles", "--cases", "0"], "besselnav: error: --cases: "),
        (["bench", "random-circles", "--seed", "-1"], "besselnav: error: --seed: "),
        (["bench", "random-circles", "--max-speed", "0"], "besselnav: error: --max-speed: "),
        (["bench", "random-circles", "--rate", "-5"], "besselnav: error: --rate: "),
        (["study-rate", PAPER, "--rates", "0"], "besselnav: error: --rates: "),
        (["study-rate", PAPER, "--rates", "1e-5"], "besselnav: error: --rates: "),
        (["sweep", PAPER, "--random", "0"], "besselnav: error: --random: "),
        (["study-disturbance", PAPER, "--kinds", "kik"], "besselnav: error: --kinds: "),
        (["study-disturbance", PAPER, "--seeds", "0"], "besselnav: error: --seeds: "),
    ],
)
def test_errors_name_options_as_they_are_typed(tmp_path, arguments, start) -> None:
    line = _one_line(run_in_process(*arguments, "--out", str(tmp_path / "out")))
    assert line.startswith(start), line
    assert not (tmp_path / "out").exists()


def _subparsers(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    found = [parser]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found += _subparsers(sub)
    return found


def test_no_parser_takes_an_abbreviation() -> None:
    parsers = _subparsers(cli._parser())
    assert len(parsers) > 9  # the command and each of its sub-commands
    assert [p.prog for p in parsers if p.allow_abbrev] == []


def test_a_prefix_of_an_option_is_not_that_option(tmp_path) -> None:
    """`--robot jackal` once ran as `--robot-radius jackal` (and failed on the number); `--robot`
    is an option now (the physics plant's robot), and `--robot-rad` is still no `--robot-radius`."""
    done = run_in_process("bench", "random-circles", "--robot-rad", "0.3", "--out", str(tmp_path))
    assert done.returncode == 2 and "unrecognized arguments: --robot-rad 0.3" in done.stderr
    done = run_in_process("sweep", PAPER, "--rand", "5", "--out", str(tmp_path / "o"))
    assert done.returncode == 2 and "unrecognized arguments: --rand" in done.stderr


def test_run_warns_of_endless_switching_as_check_does(tmp_path, monkeypatch) -> None:
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "trajectory_figure", lambda _result: Blank())
    monkeypatch.setattr(plotting, "timeseries_figure", lambda _result: Blank())
    path = str(EXAMPLES / "goal-inside-region.toml")
    checked = run_in_process("check", path)
    ran = run_in_process("run", path, "--quiet", "--out", str(tmp_path / "out"))
    assert checked.returncode == 0 and ran.returncode == 0, ran.stderr
    warnings = [line for line in checked.stderr.splitlines() if "warning" in line]
    assert warnings and "without end" in warnings[0]
    assert [line for line in ran.stderr.splitlines() if "warning" in line] == warnings
    assert "warning" not in run_in_process("run", PAPER, "--out", str(tmp_path / "p")).stderr


def test_an_interrupted_bench_says_that_resume_continues_it(tmp_path, monkeypatch) -> None:
    from besselnav.bench import runner

    def interrupted(todo, *_args):
        raise KeyboardInterrupt
        yield  # pragma: no cover - a generator, as _execute is

    monkeypatch.setattr(runner, "_execute", interrupted)
    out = tmp_path / "out"
    done = run_in_process(
        "bench", "random-circles", "--controllers", "polar", "--cases", "2", "--out", str(out)
    )
    assert done.returncode == 130 and "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("besselnav: interrupted") and "--resume" in line and str(out) in line


def test_the_default_output_directories_are_ignored(tmp_path) -> None:
    """Every default ``--out`` of the parser matches a line of .gitignore."""
    import fnmatch

    patterns = [p.rstrip("/") for p in (ROOT / ".gitignore").read_text().split() if p]
    defaults = []
    for parser in _subparsers(cli._parser())[1:]:
        for action in parser._actions:
            if action.dest == "out" and action.help and "default: ./" in action.help:
                default = action.help.split("default: ./")[1].rstrip(")")
                defaults.append(default.replace("<scenario name>", "paper"))
    assert len(defaults) >= 8
    missing = [d for d in defaults if not any(fnmatch.fnmatch(d, p) for p in patterns)]
    assert missing == []


# -- 5. the examples, from any directory ---------------------------------------------------------


def test_the_package_ships_every_example_of_the_repository() -> None:
    """The installed package's examples are the repository's files (CI installs a wheel-built
    copy, so this reads what a wheel holds)."""
    from besselnav.cli.examples import example_files

    shipped = example_files()
    root = sorted(EXAMPLES.glob("*.toml"), key=lambda path: path.stem)
    assert [p.stem for p in root] == sorted(shipped) and len(root) >= 8
    for path in root:
        assert shipped[path.stem].read_bytes() == path.read_bytes(), path.name


def _stub_run_figures(monkeypatch) -> None:
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "trajectory_figure", lambda _result: Blank())
    monkeypatch.setattr(plotting, "timeseries_figure", lambda _result: Blank())


def test_commands_name_the_examples_from_any_directory(tmp_path, monkeypatch) -> None:
    import json

    _stub_run_figures(monkeypatch)
    by_path = run_in_process("run", PAPER, "--quiet", "--out", str(tmp_path / "by-path"))
    assert by_path.returncode == 0, by_path.stderr
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for name in ("paper", "paper.toml"):
        done = run_in_process("run", name, "--quiet", cwd=elsewhere)
        assert done.returncode == 0 and done.stderr == "", done.stderr
    summary = json.loads((elsewhere / "paper-run" / "summary.json").read_text())
    assert summary == json.loads((tmp_path / "by-path" / "summary.json").read_text())
    # The README's paths, where there is no examples/ folder: the example, with a note.
    done = run_in_process("check", "examples/two-circles.toml", cwd=elsewhere)
    assert done.returncode == 0 and "valid scenario 'two-circles'" in done.stdout
    assert done.stderr.startswith("besselnav: note: examples/two-circles.toml is not here")
    # A file of that name here wins over the example.
    (elsewhere / "paper").write_text((EXAMPLES / "two-circles.toml").read_text())
    assert "'two-circles'" in run_in_process("check", "paper", cwd=elsewhere).stdout


def test_an_unknown_name_is_one_line_with_the_closest_example(tmp_path) -> None:
    line = _one_line(run_in_process("run", "papr", cwd=tmp_path))
    assert "papr: no such file, nor an example of that name (did you mean 'paper'?)" in line
    assert "besselnav examples" in line
    assert list(tmp_path.iterdir()) == []


def test_examples_lists_and_copies_them(tmp_path) -> None:
    listed = run_in_process("examples")
    assert listed.returncode == 0
    names = [line.split()[0] for line in listed.stdout.splitlines()[:-1]]
    assert names == sorted(p.stem for p in EXAMPLES.glob("*.toml"))
    copied = run_in_process("examples", "--copy", cwd=tmp_path)
    assert copied.returncode == 0, copied.stderr
    for path in EXAMPLES.glob("*.toml"):
        assert (tmp_path / "examples" / path.name).read_bytes() == path.read_bytes()
    assert "0 of " in run_in_process("examples", "--copy", cwd=tmp_path).stdout
    # An edited copy is not overwritten unless forced.
    edited = tmp_path / "examples" / "paper.toml"
    edited.write_text(edited.read_text() + "# mine\n")
    line = _one_line(run_in_process("examples", "--copy", cwd=tmp_path))
    assert "paper.toml" in line and "--force" in line
    assert edited.read_text().endswith("# mine\n")
    assert run_in_process("examples", "--copy", "--force", cwd=tmp_path).returncode == 0
    assert edited.read_bytes() == (EXAMPLES / "paper.toml").read_bytes()


def test_bench_examples_runs_from_any_directory(tmp_path) -> None:
    import json

    done = run_in_process(
        "bench",
        "examples",
        "--controllers",
        "polar",
        "--time-limit",
        "2",
        "--workers",
        "1",
        "--quiet",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    runs = json.loads((tmp_path / "bench-output" / "bench.json").read_text())["runs"]
    skipped = json.loads((tmp_path / "bench-output" / "bench.json").read_text())["settings"]
    assert len(runs) + len(skipped["skipped"]) == len(list(EXAMPLES.glob("*.toml")))


# -- 4. statuses and codes, explained in one place --------------------------------------------

STATUSES_DOC = ROOT / "docs" / "statuses.md"
POINTER = "statuses: docs/statuses.md"


def _table_names(text: str) -> set[str]:
    """The names in backticks in the first column of every table row of ``text``."""
    import re

    names: set[str] = set()
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| ---"):
            first = line.split("|")[1]
            second = line.split("|")[2] if first.strip().lstrip("-").isdigit() else ""
            names |= set(re.findall(r"`([A-Za-z_]+)`", first + second))
    return names


def test_every_status_and_code_has_a_row_in_the_statuses_page() -> None:
    import re

    from besselnav.core.statuses import BENCH_STATUSES, MEANINGS, STATUS_NAMES
    from besselnav.embedded.export_c import export_spec, render

    header = render(export_spec(None))["besselnav_ctrl.h"]
    codes = re.findall(
        r"^#define (BN_(?:OK|RUNNING|SWITCHED|ARRIVED|ERR_\w+)) \(?-?\d+\)?", header, re.M
    )
    named = _table_names(STATUSES_DOC.read_text())
    missing = (set(STATUS_NAMES) | set(BENCH_STATUSES) | {"other"} | set(codes)) - named
    assert missing == set() and len(codes) == 10
    # The one vocabulary: every status a run can end with has its meaning spelled in the core.
    assert set(STATUS_NAMES) | set(BENCH_STATUSES) == set(MEANINGS)


def test_what_prints_a_status_points_to_the_statuses_page(tmp_path, monkeypatch) -> None:
    from functools import partial

    from besselnav.plots import trajectory as plotting
    from besselnav.studies import comparison

    _stub_run_figures(monkeypatch)

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "run_figure", lambda *_a, **_k: Blank())
    small = partial(comparison.compare_controllers, headings=(0.5,), distances=(5.22,))
    monkeypatch.setattr(comparison, "compare_controllers", small)
    # The paper's start with a = -2 at 400 Hz: a sampled run of some 1,500 steps.
    fast = tmp_path / "fast.toml"
    text = (EXAMPLES / "paper.toml").read_text().replace("a = -0.0001", "a = -2.0")
    fast.write_text(text.replace("[simulation]", "[simulation]\nrate = 400.0\ntheta_stop = 1e-3"))
    assert "a = -2.0" in fast.read_text() and "rate = 400.0" in fast.read_text()
    commands = {
        "paper": ["paper"],
        "run": ["run", PAPER],
        "compare": ["compare"],
        "sweep": ["sweep", PAPER, "--grid", "2", "2"],
        "study-rate": ["study-rate", str(fast), "--rates", "400"],
        "study-disturbance": [
            "study-disturbance",
            str(fast),
            "--kinds",
            "kick",
            "--kick",
            "0.1",
            "--seeds",
            "1",
            "--workers",
            "1",
        ],
        "bench": [
            "bench",
            "random-circles",
            "--cases",
            "1",
            "--controllers",
            "polar",
            "--time-limit",
            "5",
            "--workers",
            "1",
        ],
    }
    for name, args in commands.items():
        out = tmp_path / name
        done = run_in_process(*args, "--quiet", "--out", str(out))
        assert done.returncode == 0, (name, done.stderr)
        assert POINTER in done.stdout, (name, done.stdout)
    for written in ("study-disturbance/study.md", "bench/bench.md"):
        assert POINTER in (tmp_path / written).read_text(), written
