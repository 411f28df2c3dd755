"""A command's figures, drawn side by side in forked processes.

Drawing is matplotlib's Python code (artists, ticks, text layout) and PNG encoding, all under one
interpreter lock: a thread would not help, a process does.  A process started afresh would first
import matplotlib (about a second), so the figures are drawn in children *forked* from the
command, which already holds the results and the imported modules; each child builds one figure
and saves it to the temporary name its :class:`besselnav.io.output.OutputSet` staged, while the
command draws the first figure itself.

What the output directory promises still holds.  A child's failure comes back through a pipe as
one line and is raised in the command like a failure of its own (an :class:`OSError` as the
output's error, naming the file).  On an error, Ctrl-C or SIGTERM in the command, the children
still running are killed and reaped *before* the output set removes the staged temporaries, so
no child can create a file after the clean-up.  A child restores the default SIGINT and SIGTERM
actions (Ctrl-C reaches the whole process group: the children die at once, the command reports
the interrupt) and ends with :func:`os._exit`, so that it never runs the command's clean-up or
flushes its buffers.

Forking is safe only while the process runs no other Python thread (a child would inherit a
lock another thread may hold): the figures are forked before the drawing bar starts its clock
thread, and drawn one after another whenever another thread is alive, on a single core, or where
there is no ``fork``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

from ..io.output import OutputError, OutputSet, Writer
from .progress import Progress

#: Builds a figure (a :class:`matplotlib.figure.Figure`), to be saved under its file's name.
FigureMaker = Callable[[], Any]

#: How a child reports its failure: the first byte says which kind, the rest is the message.
_OUTPUT_FAILURE, _INPUT_FAILURE, _OTHER_FAILURE = b"O", b"V", b"R"


def write_figures(
    outputs: OutputSet, progress: Progress, figures: Sequence[tuple[str, FigureMaker]]
) -> None:
    """Draw and save ``(file name, figure maker)`` pairs into ``outputs``, under one bar."""
    write_drawings(outputs, progress, [(name, figure_writer(make)) for name, make in figures])


def figure_writer(make: FigureMaker) -> Writer:
    """The writer that builds ``make``'s figure and saves it to the path it is given."""
    return partial(_save_figure, make)


def write_drawings(
    outputs: OutputSet, progress: Progress, drawings: Sequence[tuple[str, Writer]]
) -> None:
    """Stage ``(file name, writer)`` pairs whose writers draw and save a figure to the path they
    are given, side by side where possible (module docstring)."""
    with SideBySide(outputs, progress) as figures:
        for name, write in drawings[1:]:
            figures.fork(name, write)
        if drawings:
            figures.finish(*drawings[0])


class SideBySide:
    """Figures drawn in forked children, each as soon as it is given, and the last one by the
    command itself (:meth:`finish`) while the children draw; one after another in the command
    where forking is not possible (:func:`_may_fork`).

    A command may hand a figure over as soon as its result exists and compute the next result
    while the child draws (``besselnav paper`` does).  Leaving the ``with`` block, by an error or
    an interrupt as well, kills and reaps the children still running, before the output set
    removes what they staged.
    """

    def __init__(self, outputs: OutputSet, progress: Progress) -> None:
        self.outputs, self.progress = outputs, progress
        self.forking = True  # until fork() finds it unsafe (then the rest are drawn here)
        self.children: dict[int, tuple[int, Path]] = {}  # pid -> (pipe to read, final path)
        self.later: list[tuple[str, Writer]] = []  # what the command draws itself
        self.count = 0  # figures given

    def __enter__(self) -> SideBySide:
        return self

    def __exit__(self, *_: object) -> None:
        for pid, (readable, _final) in self.children.items():
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(OSError):
                os.waitpid(pid, 0)
            with contextlib.suppress(OSError):  # already closed if its report was read
                os.close(readable)
        self.children.clear()

    def fork(self, name: str, write: Writer) -> None:
        """Draw ``name`` in a child from now on (or in the command, at :meth:`finish`)."""
        self.count += 1
        self.forking = self.forking and _may_fork()  # no thread may have started since
        if not self.forking:
            self.later.append((name, write))
            return
        temporary, final = self.outputs.stage(name)
        readable, writable = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(readable)
            _draw_in_child(write, temporary, writable)
        os.close(writable)
        self.children[pid] = (readable, final)

    def finish(self, name: str, write: Writer) -> None:
        """Draw ``name`` (and any figure not forked) here, then wait for every child: a child's
        failure is raised here, as the command's own."""
        self.count += 1
        drawn_here = [(name, write), *self.later]
        total = self.count
        with self.progress.bar("drawing figures") as bar:
            side = f" and {len(self.children)} more side by side" if self.children else ""
            for number, (here, draw) in enumerate(drawn_here):
                bar.describe(f"drawing {here}{side}")
                self.outputs.add(here, draw)
                bar((number + 1) / total)
            for pid in list(self.children):
                readable, final = self.children[pid]
                report = _read_all(readable)
                os.waitpid(pid, 0)
                del self.children[pid]
                if report:
                    _raise(report, final)
                bar((total - len(self.children)) / total)


def _may_fork() -> bool:
    if not hasattr(os, "fork") or threading.active_count() > 1:
        return False
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (cores or 1) > 1


def _save_figure(make: FigureMaker, path: Path) -> None:
    make().savefig(path)


def _draw_in_child(write: Writer, path: Path, pipe: int) -> None:
    report = b""
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        write(path)
    except OSError as error:
        report = _OUTPUT_FAILURE + str(error.strerror or error).encode()
    except ValueError as error:
        report = _INPUT_FAILURE + str(error).encode()
    except BaseException as error:
        report = _OTHER_FAILURE + (str(error) or type(error).__name__).encode()
    finally:
        with contextlib.suppress(OSError):
            os.write(pipe, report[:4096])
        os._exit(1 if report else 0)


def _read_all(readable: int) -> bytes:
    chunks = []
    while chunk := os.read(readable, 4096):
        chunks.append(chunk)
    os.close(readable)
    return b"".join(chunks)


def _raise(report: bytes, final: Path) -> None:
    kind, message = report[:1], report[1:].decode(errors="replace")
    if kind == _OUTPUT_FAILURE:
        raise OutputError(f"cannot write {final}: {message}")
    if kind == _INPUT_FAILURE:
        raise ValueError(message)
    raise RuntimeError(f"drawing {final.name}: {message}")
