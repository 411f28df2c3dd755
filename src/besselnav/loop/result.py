"""The record of one run through the loop: its status, its metrics and its samples.

One type for every run: the benchmark returns it as it is (``bench.json`` holds its
:meth:`LoopResult.to_dict`), and the sampled engine turns it into a
:class:`besselnav.SimulationResult` (:mod:`besselnav.result`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.basis import FloatArray


@dataclass
class LoopResult:
    """One run of one controller: its status, metrics and path.

    Times in s, lengths in m.  ``time`` is the time to the goal for a success, else the time at
    which the run ended.  ``effort`` is ``int (v^2 + omega^2) dt`` (units m^2/s + rad^2/s, summed
    as numbers); ``mean_abs_dv`` is the mean of ``|dv/dt|`` over the run, the total variation of
    the piecewise-constant applied speed (from rest) divided by ``time``, m/s^2.  ``near_share`` is
    the share of samples whose clearance is below :data:`besselnav.loop.run.NEAR`.
    ``compute_us_median``, ``compute_us_p99`` and ``compute_us_max`` are the controller's time per
    call, µs; ``deadline_misses`` counts the calls longer than the control period (all measured on
    the machine, as the settings' clock tells them).
    ``switches`` (Bessel's controllers), ``qp_solves`` and ``qp_infeasible`` (``polar-cbf``) are
    None for controllers without them.  ``final_distance`` is the distance to the goal (nan where
    the run was not given one).

    ``samples`` holds the kept rows by column (:data:`besselnav.loop.recorder.COLUMNS`, the last
    row the final state).  ``t, x, y, theta`` (shape ``(steps + 1,)``) are the states of every
    sample and ``v, omega`` (shape ``(steps,)``) the speeds applied over each period, where every
    sample was kept (the benchmark's runs); empty otherwise.  ``limited_steps`` counts the samples
    at which a limit of the plant was active; ``switch_states`` holds ``(k, x, y, theta)``, the
    true state at every sample where the controller's segment changed.
    """

    controller: str
    status: str
    time: float
    path_length: float
    min_clearance: float
    near_share: float
    effort: float
    mean_abs_dv: float
    compute_us_median: float
    compute_us_p99: float
    steps: int
    final_distance: float
    switches: int | None = None
    qp_solves: int | None = None
    qp_infeasible: int | None = None
    compute_us_max: float = math.nan
    deadline_misses: int = 0
    counters: dict[str, int] = field(default_factory=dict)
    t: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    x: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    y: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    theta: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    v: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    omega: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    samples: dict[str, FloatArray] = field(default_factory=dict, repr=False)
    limited_steps: int = 0
    switch_states: list[tuple[int, float, float, float]] = field(default_factory=list, repr=False)

    @property
    def success(self) -> bool:
        """Whether the run ended ``success``."""
        return self.status == "success"

    def with_path(self, period: float) -> LoopResult:
        """Itself with ``t, x, y, theta, v, omega`` taken from ``samples`` (every sample kept)."""
        samples = self.samples
        self.t = np.arange(self.steps + 1, dtype=np.float64) * period
        self.x, self.y, self.theta = samples["x"], samples["y"], samples["theta"]
        self.v, self.omega = samples["u1"][:-1], samples["u2"][:-1]
        return self

    def to_dict(self, arrays: bool = False) -> dict[str, Any]:
        """JSON-ready: plain floats and ints, non-finite numbers as None (JSON has no inf),
        the path samples only with ``arrays``."""
        data: dict[str, Any] = {}
        for name in (
            "controller",
            "status",
            "time",
            "path_length",
            "min_clearance",
            "near_share",
            "effort",
            "mean_abs_dv",
            "compute_us_median",
            "compute_us_p99",
            "compute_us_max",
            "deadline_misses",
            "steps",
            "final_distance",
            "switches",
            "qp_solves",
            "qp_infeasible",
        ):
            value = getattr(self, name)
            if isinstance(value, float) and not math.isfinite(value):
                value = None
            data[name] = value
        data["counters"] = dict(self.counters)
        if arrays:
            for name in ("t", "x", "y", "theta", "v", "omega"):
                data[name] = [float(c) for c in getattr(self, name)]
        return data


__all__ = ["LoopResult"]
