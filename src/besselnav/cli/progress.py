"""What a command is doing, on stderr: stage lines and progress bars (tqdm)."""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

from tqdm import tqdm

# No tqdm monitor thread: each bar's own clock refreshes it (Bar), and a thread left running
# would keep the figures from being drawn in forked processes (cli/figures.py).
tqdm.monitor_interval = 0


class Progress:
    """What a command is doing, on stderr: stage lines and bars (tqdm).

    Shown on a terminal, or anywhere with ``--progress``; never with ``--quiet``.  A bar takes
    fractions done (0 to 1), so that the library's ``progress`` callbacks feed it directly.
    """

    def __init__(self, enabled: bool, stream: TextIO | None = None) -> None:
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr

    @classmethod
    def from_args(cls, args: argparse.Namespace, stream: TextIO | None = None) -> Progress:
        """Shown unless ``--quiet``, when ``--progress`` asks or ``stream`` (default stderr) is a
        terminal."""
        stream = stream if stream is not None else sys.stderr
        return cls(not args.quiet and (args.progress or stream.isatty()), stream)

    def note(self, text: str) -> None:
        """One line saying what comes next (a stage without a bar)."""
        if self.enabled:
            tqdm.write(text, file=self.stream)

    @contextmanager
    def bar(self, label: str) -> Iterator[Bar]:
        """A bar for one stage; it closes (and stops ticking) when the block ends."""
        bar = Bar(label, self.stream if self.enabled else None)
        try:
            yield bar
        finally:
            bar.close()


class Bar:
    """One progress bar, fed fractions done; its clock ticks between updates (a run's progress
    can come minutes apart, and a frozen bar looks like a hung program)."""

    _STEPS = 1000

    def __init__(self, label: str, stream: TextIO | None) -> None:
        self._bar: Any = None
        if stream is None:
            return
        self._bar = tqdm(
            total=self._STEPS,
            desc=label,
            file=stream,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            dynamic_ncols=True,
        )
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, daemon=True)
        self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self._bar.refresh()

    def __call__(self, fraction: float) -> None:
        if self._bar is None:
            return
        steps = int(self._STEPS * min(max(fraction, 0.0), 1.0))
        if steps > self._bar.n:
            self._bar.update(steps - self._bar.n)

    def describe(self, label: str) -> None:
        """Say which part of the stage runs now."""
        if self._bar is not None:
            self._bar.set_description_str(label)

    def close(self) -> None:
        """Stop the clock and close the bar (nothing to do when it is not shown)."""
        if self._bar is not None:
            self._stop.set()
            self._ticker.join()
            self._bar.close()
            self._bar = None
