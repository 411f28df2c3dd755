"""Sweeps: one scenario from many start poses, by the batch engine.

The start positions cover the scenario's plot window (the start, the goal and every bounded
region, with a margin), either on a regular grid with one heading or as random poses.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as check
from ..core.basis import FloatArray
from ..engines.batch import STATUS_NAMES, BatchResult, simulate_batch
from ..scenario import Scenario

Window = tuple[float, float, float, float]


def scenario_window(scenario: Scenario, margin: float = 0.3) -> Window:
    """``(x_min, x_max, y_min, y_max)`` around the start, the goal and the bounded regions."""
    xs = [scenario.start.x, scenario.goal.x]
    ys = [scenario.start.y, scenario.goal.y]
    for bounds in (region.bounds() for region in scenario.regions):
        if bounds is not None:
            xs += bounds[:2]
            ys += bounds[2:]
    x_mid, y_mid = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys))
    half = max(0.5 * (max(xs) - min(xs)), 0.5 * (max(ys) - min(ys)), 1.0) * (1 + margin)
    return (x_mid - half, x_mid + half, y_mid - half, y_mid + half)


@dataclass(frozen=True, slots=True)
class Sweep:
    """A finished sweep: its settings, the batch result, the wall time of the cases (s) and the
    time it took before them to compile or load the kernel (s)."""

    scenario: Scenario
    settings: dict[str, Any]
    result: BatchResult
    seconds: float
    kernel_seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The sweep's summary as JSON-ready data: the scenario, the settings, the number of
        cases, the count of each status, the number of fallbacks, and the times (s;
        ``cases_per_second`` None when no time was measured)."""
        counts = self.result.counts()
        return {
            "scenario": self.scenario.to_dict(),
            "settings": self.settings,
            "cases": len(self.result.x),
            "counts": counts,
            "fallback": int(np.count_nonzero(self.result.fallback)),
            "wall_time": self.seconds,
            "cases_per_second": len(self.result.x) / self.seconds if self.seconds > 0 else None,
            "kernel_time": self.kernel_seconds,
        }


@dataclass(frozen=True, slots=True)
class Starts:
    """The start poses of a sweep (world frame, m and rad, each shape ``(n,)``) and the
    settings that made them (for ``sweep.json``)."""

    x: FloatArray
    y: FloatArray
    theta: FloatArray
    settings: dict[str, Any]


def grid_starts(window: Window, nx: int, ny: int, theta: float) -> tuple[FloatArray, ...]:
    """Start poses on an ``nx`` by ``ny`` grid over ``window = (x_min, x_max, y_min, y_max)`` (m),
    all at heading ``theta`` (rad): ``(x, y, theta)``, each of shape ``(nx * ny,)``.
    """
    check.integer_at_least("--grid NX", nx, 1)
    check.integer_at_least("--grid NY", ny, 1)
    gx, gy = np.meshgrid(
        np.linspace(window[0], window[1], nx), np.linspace(window[2], window[3], ny)
    )
    return gx.ravel(), gy.ravel(), np.full(nx * ny, check.finite("--theta", theta))


def random_starts(window: Window, count: int, seed: int) -> tuple[FloatArray, ...]:
    """``count`` start poses drawn uniformly over ``window`` (m) with headings uniform in
    ``[-pi, pi)`` (rad), from ``numpy.random.default_rng(seed)``: ``(x, y, theta)``, each of shape
    ``(count,)``.
    """
    check.integer_at_least("--random", count, 1)
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(window[0], window[1], count),
        rng.uniform(window[2], window[3], count),
        rng.uniform(-np.pi, np.pi, count),
    )


def sweep_starts(
    scenario: Scenario,
    grid: tuple[int, int] | None = None,
    theta: float | None = None,
    random: int | None = None,
    seed: int = 0,
) -> Starts:
    """The start poses of a sweep of ``scenario``: a grid of positions over
    :func:`scenario_window` (``grid = (nx, ny)``, heading ``theta``, default the scenario's) or
    ``random`` random poses (uniform over the window, heading uniform in [-pi, pi)).

    Raises
    ------
    ParameterError
        For neither or both of ``grid`` and ``random``, or a count below 1 (named by the
        command line's options).
    """
    window = scenario_window(scenario)
    if (grid is None) == (random is None):
        raise check.ParameterError("sweep", "give either --grid NX NY or --random N")
    heading = scenario.start.theta if theta is None else theta
    if grid is not None:
        xs, ys, ths = grid_starts(window, grid[0], grid[1], heading)
        settings: dict[str, Any] = {"mode": "grid", "grid": list(grid), "theta": heading}
    else:
        assert random is not None
        xs, ys, ths = random_starts(window, random, seed)
        settings = {"mode": "random", "random": random, "seed": seed}
    settings["window"] = list(window)
    return Starts(xs, ys, ths, settings)


def load_kernel(scenario: Scenario) -> float:
    """Compile the batch kernel (its first use after installation, about a minute) or load it
    from numba's cache, by a run of the scenario's own start; returns the seconds it took."""
    began = time.perf_counter()
    start = scenario.start
    simulate_batch(scenario, np.array([start.x]), np.array([start.y]), np.array([start.theta]))
    return time.perf_counter() - began


def sweep_from(
    scenario: Scenario,
    starts: Starts,
    progress: Callable[[float], None] | None = None,
    kernel_seconds: float = 0.0,
) -> Sweep:
    """Run ``scenario`` from ``starts`` with the batch engine, timed: call :func:`load_kernel`
    first, so that the wall time, and so the cases per second, are the cases' alone;
    ``kernel_seconds`` (what that took) is recorded beside them."""
    began = time.perf_counter()
    result = simulate_batch(scenario, starts.x, starts.y, starts.theta, progress=progress)
    return Sweep(scenario, starts.settings, result, time.perf_counter() - began, kernel_seconds)


def run_sweep(
    scenario: Scenario,
    grid: tuple[int, int] | None = None,
    theta: float | None = None,
    random: int | None = None,
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
    warmed: Callable[[], None] | None = None,
) -> Sweep:
    """Sweep ``scenario`` over a grid of start positions or random poses
    (:func:`sweep_starts`), the kernel compiled or loaded first (:func:`load_kernel`).

    Parameters
    ----------
    scenario : Scenario
        What every case runs (the batch engine's requirements: :func:`simulate_batch`).
    grid : (int, int), optional
        ``(nx, ny)`` start positions over :func:`scenario_window`; give this or ``random``.
    theta : float, optional
        The grid's start heading, rad (default the scenario's).
    random : int, optional
        This many random poses instead of a grid, uniform over the window and in heading.
    seed : int
        Seed of the random poses.
    progress : callable, optional
        Called with the fraction of the cases done.
    warmed : callable, optional
        Called once the kernel is compiled or loaded.

    Returns
    -------
    Sweep
        The settings, the :class:`BatchResult`, the wall time of the cases and the kernel's.
    """
    starts = sweep_starts(scenario, grid=grid, theta=theta, random=random, seed=seed)
    kernel_seconds = load_kernel(scenario)
    if warmed is not None:
        warmed()
    return sweep_from(scenario, starts, progress=progress, kernel_seconds=kernel_seconds)


def kernel_cached() -> bool | None:
    """Whether numba's cache holds the batch kernel for this Python (None: cannot tell).

    Read from numba's cache index for :func:`besselnav.engines.batch.hybrid.trace_cases` (not a
    public numba API, hence None when it is not there): a cold cache means a compilation of about
    a minute, which the command line announces.
    """
    from ..engines.batch.hybrid import trace_cases

    cache = getattr(trace_cases, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    if not isinstance(index, str):
        return None
    return os.path.exists(index)


__all__ = [
    "STATUS_NAMES",
    "Starts",
    "Sweep",
    "kernel_cached",
    "load_kernel",
    "run_sweep",
    "scenario_window",
    "sweep_from",
    "sweep_starts",
]
