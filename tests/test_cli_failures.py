"""What a user sees when things go wrong: unwritable outputs, interrupts, hostile scenario files,
and output directories shared between runs."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from besselnav import cli
from besselnav.io.output import MANIFEST
from helpers import run_besselnav, run_in_process
from hostile_scenarios import hostile_files

EXAMPLES = Path(__file__).parent.parent / "examples"
PAPER = str(EXAMPLES / "paper.toml")
COMMANDS = {
    "paper": ["paper"],
    "run": ["run", PAPER],
    "compare": ["compare"],
    "sweep": ["sweep", PAPER, "--grid", "3", "3"],
    "study-rate": ["study-rate", str(EXAMPLES / "paper-diffdrive.toml"), "--rates", "10"],
    "study-disturbance": ["study-disturbance", str(EXAMPLES / "paper-diffdrive.toml")],
}

#: A small disturbance study: 7 runs of the paper's, one here and six on two worker processes.
STUDY_KICKS = ["--kinds", "kick", "--kick", "0.1", "--seeds", "2", "--workers", "2"]


@pytest.fixture
def no_computation(monkeypatch):
    """Every command's computation, replaced by a failure: the test fails if one starts."""
    from besselnav.studies import comparison, disturbance, rate_study, sweep

    def computed(*_args, **_kwargs):
        raise AssertionError("computed before the output directory was checked")

    monkeypatch.setattr(cli.commands, "simulate", computed)
    monkeypatch.setattr(comparison, "compare_controllers", computed)
    monkeypatch.setattr(sweep, "run_sweep", computed)
    monkeypatch.setattr(sweep, "load_kernel", computed)
    monkeypatch.setattr(sweep, "sweep_from", computed)
    monkeypatch.setattr(rate_study, "study_rate", computed)
    monkeypatch.setattr(disturbance, "study_disturbance", computed)


def unwritable_places(tmp_path: Path) -> list[Path]:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    places = [blocker / "out"]  # a parent that is a file: mkdir fails whoever runs the tests
    if Path("/proc/self").exists():
        places.append(Path("/proc/besselnav-out"))  # exists for root too, and takes no writes
    return places


@pytest.mark.parametrize("command", list(COMMANDS))
def test_unwritable_out_is_refused_before_computing(tmp_path, capsys, no_computation, command):
    for place in unwritable_places(tmp_path):
        assert cli.main([*COMMANDS[command], "--out", str(place)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(place) in err and "--out" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_unwritable_out_in_a_fresh_process_is_one_line(tmp_path) -> None:
    (tmp_path / "f").write_text("")
    completed = run_besselnav("compare", "--out", str(tmp_path / "f" / "o"), cwd=tmp_path)
    assert completed.returncode == 2 and completed.stderr.count("\n") == 1
    assert "Traceback" not in completed.stderr and "f/o" in completed.stderr


def test_an_io_error_while_writing_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    from besselnav.io import output

    def disk_full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(output, "trajectory_rows", disk_full)
    out = tmp_path / "o"
    assert cli.main(["run", PAPER, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trajectory.csv" in err and "No space left" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


#: Printed by :data:`HOLD` once the command is held inside its stage.
HELD = "besselnav-test: held inside the stage"
#: The command line, run as ``python -c HOLD MARKER ARGS...``, with one test hook: the first
#: progress update (fraction above 0) of a bar whose description holds MARKER, in the command's
#: own process (not a forked child, not a worker), prints :data:`HELD` and then waits for a
#: signal.  So the signal arrives inside the stage, whatever the machine's load: after the first
#: part of the stage has been done (a figure drawn by the command while its forked children draw
#: the others, a run of a study back from its worker processes, a frame of an animation), never
#: after the stage has ended.  A fixed delay after the marker (0.1 s) let a loaded machine finish
#: the paper's figures first, and the test failed by chance.
HOLD = """
import os, sys, time
from besselnav import cli
from besselnav.cli import progress
marker, command = sys.argv[1], os.getpid()
update = progress.Bar.__call__
def held(bar, fraction):
    update(bar, fraction)
    if bar._bar is not None and fraction > 0 and marker in bar._bar.desc and os.getpid() == command:
        sys.stderr.write("%s\\n" % HELD)
        sys.stderr.flush()
        time.sleep(600)  # until the signal: KeyboardInterrupt, or the CLI's SIGTERM handler
        raise SystemExit("no signal came")
progress.Bar.__call__ = held
sys.exit(cli.main(sys.argv[2:]))
""".replace("HELD", repr(HELD))


def _start(args: list[str], cwd: Path, marker: str, held: bool = False) -> subprocess.Popen[bytes]:
    """Start a command with its progress on a pipe and return once ``marker`` has appeared (with
    ``held``, under :data:`HOLD`: once the command is held inside the stage ``marker`` names)."""
    # Started as from a terminal: a test run started in the background (`.ci/run &`) has SIGINT
    # ignored, a child would inherit that, and Python would then never raise KeyboardInterrupt.
    # A handled signal is reset to its default at exec, an ignored one is not.
    ignoring = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        launch = ["-c", HOLD, marker] if held else ["-m", "besselnav"]
        process = subprocess.Popen(
            [sys.executable, *launch, *args, "--progress"],
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
    finally:
        signal.signal(signal.SIGINT, ignoring)
    seen = threading.Event()
    captured = bytearray()
    marker = HELD if held else marker

    def read() -> None:
        assert process.stderr is not None
        while chunk := os.read(process.stderr.fileno(), 4096):
            captured.extend(chunk)
            if marker.encode() in captured:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    process.captured = captured  # type: ignore[attr-defined]
    process.reader = reader  # type: ignore[attr-defined]
    assert seen.wait(300), bytes(captured).decode(errors="replace")
    return process


@pytest.mark.parametrize(
    ("args", "marker"),
    [
        (["compare"], "comparing controllers"),
        (["run", PAPER, "--animate"], "animation"),
        # While forked children draw the paper's figures (besselnav.cli.figures).
        (["paper"], "side by side"),
        # Interrupted while its worker processes run: they are stopped too.
        (
            ["study-disturbance", str(EXAMPLES / "paper-diffdrive.toml"), *STUDY_KICKS],
            "runs in 2 processes",
        ),
    ],
    ids=["compare", "run-animate", "paper-figures", "study-disturbance"],
)
@pytest.mark.parametrize(
    ("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["INT", "TERM"]
)
def test_an_interrupt_leaves_nothing_behind(tmp_path, args, marker, signum, code) -> None:
    out = tmp_path / "out"
    # Held inside the stage until the signal comes (HOLD): a state, not a delay.
    process = _start([*args, "--out", str(out)], tmp_path, marker, held=True)
    process.send_signal(signum)
    assert process.wait(120) == code
    process.reader.join(10)  # type: ignore[attr-defined]
    err = bytes(process.captured).decode()  # type: ignore[attr-defined]
    assert "Traceback" not in err
    assert (
        err.rstrip()
        .splitlines()[-1]
        .endswith("besselnav: interrupted" + (" (terminated)" if signum == signal.SIGTERM else ""))
    )
    assert list(tmp_path.rglob("*")) == []  # no output directory, no hidden partial file


def _stub_figures(monkeypatch) -> None:
    """Figures are not what these tests are about: an empty file stands for each."""
    from besselnav.plots import animation
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "trajectory_figure", lambda _result: Blank())
    monkeypatch.setattr(plotting, "timeseries_figure", lambda _result: Blank())
    monkeypatch.setattr(animation, "write_gif", lambda _r, path, **_k: Path(path).write_bytes(b""))


@pytest.mark.parametrize("name", list(hostile_files()))
def test_check_and_run_agree_on_hostile_files(tmp_path, capsys, monkeypatch, name) -> None:
    _stub_figures(monkeypatch)
    path = tmp_path / f"{name}.toml"
    path.write_bytes(hostile_files()[name])
    checked = cli.main(["check", str(path)])
    check_err = capsys.readouterr().err
    ran = cli.main(["run", str(path), "--out", str(tmp_path / "out")])
    run_err = capsys.readouterr().err
    assert (checked == 0) == (ran == 0), (check_err, run_err)
    assert ran in (0, 2), run_err  # a refusal is the input's fault, never a failure
    for code, err in ((checked, check_err), (ran, run_err)):
        assert "Traceback" not in err and "Warning" not in err
        if code:
            assert err.count("\n") == 1 and str(path) in err, err
    if ran:
        assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_check_names_the_key_of_a_start_too_far_for_the_fit(tmp_path, capsys) -> None:
    path = tmp_path / "far.toml"
    path.write_bytes(hostile_files()["y-minus-1e308"])
    assert cli.main(["check", str(path)]) == 2
    assert f"{path}: robot.y: must be within" in capsys.readouterr().err


def test_check_warns_of_endless_switching_when_the_goal_is_inside_a_region(capsys) -> None:
    assert cli.main(["check", str(EXAMPLES / "goal-inside-region.toml")]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "inside obstacles[0]" in err and "without end" in err
    assert cli.main(["check", PAPER]) == 0
    assert capsys.readouterr().err == ""


def test_check_warns_when_the_goal_is_within_a_regions_reach(tmp_path, capsys) -> None:
    text = (EXAMPLES / "paper.toml").read_text()
    text = text.replace("x = 0.3\ny = -1.2\nradius = 0.3", "x = 0.0\ny = -0.3005\nradius = 0.3")
    path = tmp_path / "near.toml"
    path.write_text(text)
    assert cli.main(["check", str(path)]) == 0
    assert "within its tolerance" in capsys.readouterr().err


def test_check_summarises_thousands_of_regions(tmp_path, capsys) -> None:
    path = tmp_path / "many.toml"
    path.write_bytes(hostile_files()["regions-10000"])
    assert cli.main(["check", str(path)]) == 0
    short = capsys.readouterr().out
    assert len(short.splitlines()) < 20 and "10000 circles" in short and "--verbose" in short
    assert cli.main(["check", str(path), "--verbose"]) == 0
    assert "[9999] circle" in capsys.readouterr().out


def _files(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_a_rerun_leaves_exactly_the_new_runs_files(tmp_path, capsys, monkeypatch) -> None:
    _stub_figures(monkeypatch)
    out = tmp_path / "o"
    assert cli.main(["run", PAPER, "--out", str(out), "--format", "svg", "--animate"]) == 0
    assert "trajectory.gif" in _files(out) and "trajectory.svg" in _files(out)
    (out / ".trajectory.4242.partial.csv").write_text("left by a killed run")
    assert cli.main(["run", PAPER, "--out", str(out)]) == 0
    new = [MANIFEST, "summary.json", "timeseries.png", "trajectory.csv", "trajectory.png"]
    assert _files(out) == new
    # Another command's output is replaced whole, too.
    assert (
        cli.main(
            [
                "study-rate",
                str(EXAMPLES / "paper-diffdrive.toml"),
                "--rates",
                "5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert _files(out) == [MANIFEST, "rate-study.csv", "rate-study.json", "rate-study.png"]


def test_a_directory_of_foreign_files_is_refused_unless_forced(tmp_path, capsys, monkeypatch):
    _stub_figures(monkeypatch)
    (tmp_path / "thesis.tex").write_text("mine")
    assert cli.main(["run", PAPER, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "thesis.tex" in err and "--force" in err and err.count("\n") == 1
    assert _files(tmp_path) == ["thesis.tex"]
    assert cli.main(["run", PAPER, "--out", str(tmp_path), "--force"]) == 0
    assert "thesis.tex" in _files(tmp_path) and "summary.json" in _files(tmp_path)
    assert (tmp_path / "thesis.tex").read_text() == "mine"


def test_paper_and_running_the_paper_file_do_not_collide(tmp_path, capsys, monkeypatch) -> None:
    _stub_figures(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", PAPER]) == 0
    from besselnav.plots import trajectory as plotting

    class Blank:
        def savefig(self, path: Path) -> None:
            Path(path).write_bytes(b"figure")

    monkeypatch.setattr(plotting, "run_figure", lambda *_a, **_k: Blank())
    assert cli.main(["paper"]) == 0
    assert _files(tmp_path) == ["paper-output", "paper-run"]


def test_sweep_rate_leaves_compilation_out(monkeypatch) -> None:
    """The kernel is compiled (or loaded) before the clock starts: a slow first call is not
    counted in the sweep's wall time."""
    from besselnav.io.scenario_file import load_scenario
    from besselnav.studies import sweep

    calls = []
    real = sweep.simulate_batch

    def slow_first(*args, **kwargs):
        calls.append(len(args[1]))
        if len(calls) == 1:
            time.sleep(1.0)  # as a compilation would
        return real(*args, **kwargs)

    monkeypatch.setattr(sweep, "simulate_batch", slow_first)
    warmed = []
    result = sweep.run_sweep(load_scenario(PAPER), grid=(2, 2), warmed=lambda: warmed.append(1))
    assert calls == [1, 4] and warmed == [1]
    assert result.seconds < 0.5


def test_sweep_announces_a_cold_kernel_cache(monkeypatch, capsys) -> None:
    from besselnav.studies import sweep

    monkeypatch.setattr(sweep, "kernel_cached", lambda: False)
    monkeypatch.setattr(
        sweep,
        "load_kernel",
        lambda *_a, **_k: (_ for _ in ()).throw(ValueError("sweep: stopped here")),
    )
    assert cli.main(["sweep", PAPER, "--grid", "2", "2", "--progress", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert cli.commands.KERNEL_STAGES[False] in err and "stopped here" in err


def _stages(err: str) -> list[str]:
    """The stages a command's bars showed on stderr (``--progress``), in order: each bar's
    description, once per change (tqdm redraws a bar after a carriage return)."""
    import re

    stages: list[str] = []
    for frame in err.replace("\r", "\n").splitlines():
        bar = re.match(r"(.*?): +\d+%\|", frame)  # the bars' format: "{desc}: {percentage}%|"
        if bar and (not stages or stages[-1] != bar.group(1)):
            stages.append(bar.group(1))
    return stages


def test_sweep_shows_the_kernel_as_a_stage_and_reports_its_time(tmp_path, monkeypatch) -> None:
    """The compilation (or the cache's load) is a stage of its own before the cases, with its
    elapsed time, and the result line reports it beside the cases' time."""
    from besselnav.studies import sweep

    real = sweep.load_kernel

    def slow(scenario):
        began = time.perf_counter()
        time.sleep(1.2)  # as a compilation would, a minute on a cold cache
        real(scenario)
        return time.perf_counter() - began

    monkeypatch.setattr(sweep, "kernel_cached", lambda: False)
    monkeypatch.setattr(sweep, "load_kernel", slow)
    args = ["sweep", PAPER, "--grid", "3", "3", "--progress", "--out", str(tmp_path / "o")]
    done = run_in_process(*args)
    assert done.returncode == 0, done.stderr
    stages = _stages(done.stderr)
    assert stages[:2] == [cli.commands.KERNEL_STAGES[False], "sweep"], stages
    assert stages[2].startswith("drawing")
    kernel_frames = [f for f in done.stderr.replace("\r", "\n").splitlines() if "kernel" in f]
    assert any("00:01<" in frame for frame in kernel_frames)  # its elapsed time is shown
    import re

    line = done.stdout.splitlines()[0]
    shown = re.search(r"^9 cases in \S+ s \(\d+ cases/s\), after (\S+) s compiling the ", line)
    assert shown is not None and "kernel (first use; cached now): converged 9" in line, line
    kernel_time = json.loads((tmp_path / "o" / "sweep.json").read_text())["kernel_time"]
    assert kernel_time >= 1.2 and shown.group(1) == f"{kernel_time:.1f}"


def test_missing_parents_are_created_and_removed_again_after_an_interrupt(
    tmp_path, capsys, monkeypatch
) -> None:
    _stub_figures(monkeypatch)
    assert cli.main(["run", PAPER, "--out", str(tmp_path / "a" / "b" / "c")]) == 0
    assert (tmp_path / "a" / "b" / "c" / "summary.json").exists()

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli.commands, "simulate", interrupted)
    assert cli.main(["run", PAPER, "--out", str(tmp_path / "x" / "y")]) == 130
    assert capsys.readouterr().err.endswith("besselnav: interrupted\n")
    assert _files(tmp_path) == ["a"]
