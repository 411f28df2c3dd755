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
    """`--robot jackal` once ran as `--robot-radius jackal` (and failed on the number)."""
    done = run_in_process("bench", "random-circles", "--robot", "jackal", "--out", str(tmp_path))
    assert done.returncode == 2 and "unrecognized arguments: --robot jackal" in done.stderr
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
