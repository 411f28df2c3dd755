"""Figures drawn in forked processes (besselnav.cli.figures): the same files as drawn one after
another, and the output directory's promises kept when a child fails or the command is stopped."""

from __future__ import annotations

import errno
import os
import time
from pathlib import Path

import pytest

from besselnav.cli import figures
from besselnav.cli.figures import write_drawings
from besselnav.cli.progress import Progress
from besselnav.io.output import MANIFEST, OutputError, output_directory

QUIET = Progress(False)

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="forks its figures only on POSIX")


@pytest.fixture
def forking(monkeypatch) -> None:
    # pytest-xdist's workers run a thread of their own, so the command's rule (no fork while
    # another thread runs) would draw these serially; the children here touch no shared lock.
    monkeypatch.setattr(figures, "_may_fork", lambda: True)


def _writes(text: str, delay: float = 0.0):
    def write(path: Path) -> None:
        time.sleep(delay)
        Path(path).write_text(f"{text} by {os.getpid()}")

    return write


def test_children_write_what_the_command_stages(tmp_path, forking) -> None:
    out = tmp_path / "o"
    drawings = [(f"{k}.png", _writes(f"figure {k}")) for k in range(3)]
    with output_directory(out, "test") as outputs:
        write_drawings(outputs, QUIET, drawings)
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "0.png", "1.png", "2.png"]
    writers = {(out / f"{k}.png").read_text().split(" by ")[1] for k in range(3)}
    # The first figure is the command's own, each other one a different child's.
    assert str(os.getpid()) in writers and len(writers) == 3


def test_paper_forks_its_figures_while_it_shows_progress(tmp_path) -> None:
    # In a process of its own (an xdist worker runs a thread): the bars' clocks are threads, and
    # a figure forked while one ticks would be drawn serially instead.
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-m", "besselnav", "paper", "--progress", "--out", str(tmp_path / "p")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert "2 more side by side" in run.stderr


def test_forked_paper_figures_equal_serial_ones(tmp_path, monkeypatch) -> None:
    from besselnav import cli

    monkeypatch.setattr(figures, "_may_fork", lambda: True)
    assert cli.main(["paper", "--out", str(tmp_path / "forked"), "--quiet"]) == 0
    monkeypatch.setattr(figures, "_may_fork", lambda: False)
    assert cli.main(["paper", "--out", str(tmp_path / "serial"), "--quiet"]) == 0
    names = sorted(p.name for p in (tmp_path / "serial").glob("*.png"))
    assert len(names) == 3
    for name in names:
        forked = (tmp_path / "forked" / name).read_bytes()
        assert forked == (tmp_path / "serial" / name).read_bytes(), name


def test_a_childs_bad_input_is_the_commands_and_leaves_nothing(tmp_path, forking) -> None:
    def refuses(_path: Path) -> None:
        raise ValueError("figure 1: nothing to draw")

    out = tmp_path / "o"
    with pytest.raises(ValueError, match="figure 1: nothing to draw"):
        with output_directory(out, "test") as outputs:
            write_drawings(outputs, QUIET, [("0.png", _writes("0")), ("1.png", refuses)])
    assert list(tmp_path.iterdir()) == []


def test_a_childs_write_error_names_the_file(tmp_path, forking) -> None:
    def disk_full(path: Path) -> None:
        Path(path).write_bytes(b"half a figure")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "o"
    with pytest.raises(OutputError, match=r"cannot write .*2\.png: No space left"):
        with output_directory(out, "test") as outputs:
            drawings = [("0.png", _writes("0")), ("1.png", _writes("1")), ("2.png", disk_full)]
            write_drawings(outputs, QUIET, drawings)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_kills_the_children_before_the_clean_up(tmp_path, forking) -> None:
    def interrupted(_path: Path) -> None:
        raise KeyboardInterrupt

    out = tmp_path / "o"
    late = 0.5
    began = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        with output_directory(out, "test") as outputs:
            drawings = [("0.png", interrupted), ("1.png", _writes("1", delay=late))]
            write_drawings(outputs, QUIET, drawings)
    assert time.perf_counter() - began < late  # the child was not waited for
    time.sleep(2 * late)  # a child left alive would write its file by now
    assert list(tmp_path.iterdir()) == []


def test_no_fork_while_another_thread_runs() -> None:
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not figures._may_fork()
    finally:
        stop.set()
        other.join()
