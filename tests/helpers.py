"""Helpers shared by the test modules (pytest puts this directory on sys.path)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hypothesis import settings


def run_besselnav(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The command line in a fresh process, as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "besselnav", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
        check=False,
    )


def run_in_process(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The command line called in this process (``besselnav.cli.main``), with the exit code and
    the output a fresh process would give: for the tests of what a command does, not of the
    process itself (a fresh interpreter's start, imports and numba's cache loads cost a second
    or more each; the tests that need a real process use :func:`run_besselnav`)."""
    from besselnav import cli

    out, err = io.StringIO(), io.StringIO()
    previous = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        with (
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(record=True) as caught,
        ):
            # A fresh process's filters (pytest's would record the warnings out of stderr's
            # sight): what it would print on stderr is printed there.
            warnings.resetwarnings()
            for quiet in (
                DeprecationWarning,
                PendingDeprecationWarning,
                ImportWarning,
                ResourceWarning,
            ):
                warnings.simplefilter("ignore", quiet)
            try:
                code = cli.main(list(args))
            except SystemExit as stop:  # argparse's own exits: --version, a usage error
                assert stop.code is None or isinstance(stop.code, int), stop.code
                code = stop.code or 0
    finally:
        os.chdir(previous)
    shown = "".join(
        warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line) for w in caught
    )
    return subprocess.CompletedProcess(
        ["besselnav", *args], code, out.getvalue(), err.getvalue() + shown
    )


def nearest_sample_distance(points: Any, samples: Any) -> Any:
    """``min_j |points[i] - samples[j]|`` for every point: the brute-force distance to a densely
    sampled boundary, one point at a time (the ``(points, samples, 2)`` array of all differences
    at once is gigabytes for the tests' sample counts, and several times slower)."""
    import numpy as np

    sx, sy = samples[:, 0], samples[:, 1]
    return np.sqrt(np.array([np.min((sx - px) ** 2 + (sy - py) ** 2) for px, py in points]))


def to_toml(data: dict[str, Any]) -> str:
    """A scenario summary (``Scenario.to_dict()``) written back as TOML, nested tables included."""

    def value(v: Any) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict | list)]

    def rows(v: Any) -> bool:  # an array of tables, e.g. [[disturbances.kicks]]
        return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

    def table(name: str, content: dict[str, Any]) -> None:
        lines.append(f"[{name}]")
        lines.extend(
            f"{k} = {value(v)}"
            for k, v in content.items()
            if not isinstance(v, dict) and not rows(v)
        )
        for key, sub in content.items():
            if isinstance(sub, dict):
                table(f"{name}.{key}", sub)
        for key, sub in content.items():
            if rows(sub):
                for row in sub:
                    lines.append(f"[[{name}.{key}]]")
                    lines.extend(f"{k} = {value(v)}" for k, v in row.items())

    for name in ("robot", "goal", "controller", "simulation", "sensors", "disturbances"):
        if name in data:
            table(name, data[name])
    for obstacle in data["obstacles"]:
        lines.append("[[obstacles]]")
        lines += [f"{k} = {value(v)}" for k, v in obstacle.items()]
    return "\n".join(lines) + "\n"


def examples(count: int) -> int:
    """``max_examples`` for a property test: ``count`` in CI, the profile's number when exploring.

    A test's own ``max_examples`` overrides the loaded profile's, so the per-test counts (chosen
    for CI's time) go through here: under ``--hypothesis-profile explore`` (not derandomized) the
    profile's larger number wins.
    """
    if settings.default.derandomize:
        return count
    return max(count, settings.default.max_examples)


def random_cases(count: int, exploring: int) -> int:
    """How many random cases a fixed-seed comparison draws: ``count`` in CI (chosen for its
    time), ``exploring`` under ``--hypothesis-profile explore`` (docs/testing.md)."""
    return count if settings.default.derandomize else max(count, exploring)


def refused_by_check_and_run(path: Path, capsys: Any, message: str) -> None:
    """``besselnav check PATH`` and ``besselnav run PATH``, in this process: each exit 2 with
    one line matching the regular expression ``message``, and no traceback."""
    import re

    from besselnav import cli

    for command in ("check", "run"):
        assert cli.main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert re.search(message, err), err


@contextlib.contextmanager
def at_most(seconds: int) -> Iterator[None]:
    """Fail (TimeoutError) if the block takes longer than ``seconds`` (POSIX alarm): a hang is a
    failure, not a stuck suite."""

    def expired(*_: object) -> None:
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


#: A Gazebo world of a post (a cylinder) and a crate (a box turned by 0.4 rad).
HALL_SDF = """<?xml version="1.0"?>
<sdf version="1.7"><world name="hall">
  <model name="post"><static>true</static><pose>2 0 0 0 0 0</pose>
    <link name="l"><collision name="c"><geometry><cylinder><radius>0.3</radius>
      <length>1</length></cylinder></geometry></collision></link></model>
  <model name="crate"><static>true</static><pose>4 1 0 0 0 0.4</pose>
    <link name="l"><collision name="c"><geometry><box><size>0.6 0.4 0.5</size></box>
      </geometry></collision></link></model>
</world></sdf>
"""


def readings_at(
    pose: tuple[float, float, float],
    applied: tuple[float, float],
    distance: float,
    seen: Any,
    period: float = 0.05,
) -> Any:
    """What the benchmark's loop gives a controller at its first sample: the pose, the last
    command, the distance reading and the regions in range (``seen``)."""
    from besselnav.loop.sensors import Readings

    readings = Readings(0, 0.0, period, applied)
    readings.pose, readings.distance, readings.surroundings = pose, distance, seen
    return readings
