"""The outcome of one simulation run: samples, switch events, coefficients and a summary.

One frozen object per run, like scipy's ``OdeResult``.  Arrays are read-only.  Everything is in
the world frame and SI units (m, s, rad) except the coefficient vectors, which belong to the
controller and so to the goal's frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .core.basis import FloatArray
from .scenario import Scenario


@dataclass(frozen=True, slots=True)
class SwitchEvent:
    """A boundary hit and the switch of eq. (6) it triggered.

    ``condition`` is the condition number of the (equilibrated) ``[G; H]`` system solved there.
    """

    t: float
    theta: float
    x: float
    y: float
    u1_before: float
    u1_after: float
    obstacle: int
    condition: float

    def to_dict(self) -> dict[str, Any]:
        """Its fields as JSON holds them, without ``condition``."""
        return {
            "t": self.t,
            "theta": self.theta,
            "x": self.x,
            "y": self.y,
            "u1_before": self.u1_before,
            "u1_after": self.u1_after,
            "obstacle": self.obstacle,
        }


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """One run of a scenario.

    Attributes
    ----------
    scenario : Scenario
        What was simulated.
    engine : str
        ``"analytic"``, ``"ode"`` or ``"sampled"``.
    status : str
        ``"converged"`` (final distance to the goal at most the goal tolerance), ``"stopped"``
        (``theta_stop`` reached farther away), ``"max_switches"``, or ``"precision_lost"`` (after
        many switches the coefficients grew so large, or the hits came so fast, that the path, and
        so a hit, could no longer be resolved to the depth tolerance; the run ends at the last
        switch it could resolve; with the feedback re-fit also when the state left double
        precision's range, after re-fits near ``theta = 0``), or,
        sampled engine only, ``"time_limit"`` (``theta_stop`` not reached within ten times the
        ideal controller's time, e.g. because a biased heading sensor holds the heading off) and
        ``"zeno"`` (the contacts with a region came faster than the samples could resolve them,
        and the robot stopped rather than drive on into it; :mod:`besselnav.avoidance.contact`);
        with ``avoidance = "guarded"`` also ``"cascade"``, with ``avoidance = "planned"`` also
        ``"stuck"`` (no segment could be certified from the robot's pose;
        :mod:`besselnav.engines.planned`).
    t, x, y, theta, u1, u2, clearance : ndarray, shape (n,)
        Samples: time (s), position (m), heading (rad, not wrapped), forward speed (m/s), turn rate
        (rad/s), smallest signed clearance to any region (m; +inf without regions).  At a switch the
        time appears twice, once with ``u1`` before and once after.
    segment : ndarray of int, shape (n,)
        Index of the trajectory piece (between switches; under ``planned`` also between
        segments) each sample belongs to.
    events : tuple of SwitchEvent
    coefficients : tuple of ndarray
        ``C(k)`` of each segment, goal frame (under ``planned``: the frame of the piece's
        via-pose, listed in ``planned``; there ``u2 = a (theta - psi)``, ``psi`` its via heading).
    final_t, final_x, final_y, final_theta : float
        The last state.
    final_distance : float
        Distance from the last position to the goal, m.
    min_clearance : float
        Smallest clearance met along the path, m; negative where a region was entered.
    path_length : float
        Distance travelled, m.
    saturated_fraction : float or None
        Sampled engine with a drive: fraction of the controller steps in which a limit bound (a
        wheel limit, speed or acceleration, or a body limit of the robot's ``limits``); None
        otherwise.
    wheel_left, wheel_right : ndarray, shape (n,), or None
        Sampled engine with a drive: the wheel speeds applied from each sample on, rad/s.
    steps : int or None
        Sampled engine: the number of controller steps taken.
    closed_loop : dict or None
        Sampled engine with disturbances, a position sensor or feedback: what was applied (kicks
        with their times, world frame, and their count; the slip's sample mean and standard
        deviation; the drift's displacement) and the re-fits (count and times; the lists hold at
        most the first 1000); None otherwise.
    heading_reading, heading_estimate : ndarray, shape (n,), or None
        Sampled engine with a heading filter (``[sensors.heading] filter = "kalman"``): the heading
        sensor's raw reading at each sample and the filter's estimate, at which the controller
        commanded and switched (rad, world frame; ``nan`` in the last row, which has no reading);
        None otherwise (the controller used the reading).
    planned : dict or None
        ``avoidance = "planned"``: the segments as planned (via-pose, ``theta0``, hand-over
        heading, certified clearance, predicted length, first piece, planning time in ms), the
        planning times' median, largest and total (ms), the route's length and the map's size;
        None otherwise.
    """

    scenario: Scenario
    engine: str
    status: str
    t: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    u1: FloatArray
    u2: FloatArray
    clearance: FloatArray
    segment: np.ndarray[Any, np.dtype[np.int_]]
    events: tuple[SwitchEvent, ...]
    coefficients: tuple[FloatArray, ...]
    final_t: float
    final_x: float
    final_y: float
    final_theta: float
    final_distance: float
    min_clearance: float
    path_length: float
    saturated_fraction: float | None = None
    wheel_left: FloatArray | None = None
    wheel_right: FloatArray | None = None
    steps: int | None = None
    closed_loop: dict[str, Any] | None = None
    heading_reading: FloatArray | None = None
    heading_estimate: FloatArray | None = None
    planned: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment"):
            getattr(self, name).flags.writeable = False
        for optional in (
            self.wheel_left,
            self.wheel_right,
            self.heading_reading,
            self.heading_estimate,
        ):
            if optional is not None:
                optional.flags.writeable = False
        for c in self.coefficients:
            c.flags.writeable = False

    @property
    def basis(self) -> str:
        """The name of the scenario's basis (``"bessel"``, ``"small-angle"``, ``"polynomial"``)."""
        return self.scenario.controller.basis.name

    @property
    def switches(self) -> int:
        """The number of switches of eq. (6) (one per event)."""
        return len(self.events)

    @property
    def refits(self) -> int:
        """The number of feedback re-fits (0 for the paper's open loop)."""
        return 0 if self.closed_loop is None else int(self.closed_loop["refits"])

    @property
    def penetration(self) -> float:
        """Deepest entry into any region, m: ``max(0, -min_clearance)`` (0 without regions)."""
        return max(0.0, -self.min_clearance) if np.isfinite(self.min_clearance) else 0.0

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary of the run (SI units, radians)."""
        return {
            "basis": self.basis,
            "engine": self.engine,
            "status": self.status,
            "switches": self.switches,
            "events": [event.to_dict() for event in self.events],
            "final": {
                "t": self.final_t,
                "x": self.final_x,
                "y": self.final_y,
                "theta": self.final_theta,
            },
            "final_distance": self.final_distance,
            "min_clearance": _json_number(self.min_clearance),
            "path_length": self.path_length,
            "coefficients": [c.tolist() for c in self.coefficients],
            # Shown only for a mode other than the paper's, so its summaries keep their layout.
            **(
                {} if self.scenario.avoidance == "paper" else {"avoidance": self.scenario.avoidance}
            ),
            **({} if self.planned is None else {"planned": self.planned}),
            **self._hardware_summary(),
        }

    def _hardware_summary(self) -> dict[str, Any]:
        """The sampled engine's extra keys (a run with steps); the other engines' summaries keep
        their schema."""
        if self.steps is None:
            return {}
        scenario = self.scenario
        closed_loop: dict[str, Any] = {}
        if self.closed_loop is not None:
            # Shown only when configured, so the open loop's summaries keep their layout.
            closed_loop = {
                "feedback": scenario.feedback.to_dict(),
                "disturbances": scenario.disturbances.to_dict(),
                "applied": self.closed_loop,
            }
        return {
            "penetration": self.penetration if scenario.regions else None,
            "saturated_fraction": self.saturated_fraction,
            "rate": scenario.settings.rate,
            "steps": self.steps,
            "seed": scenario.settings.seed,
            "sensors": scenario.sensors.to_dict(),
            "drive": None if scenario.drive is None else scenario.drive.to_dict(),
            **closed_loop,
        }


def _json_number(value: float) -> float | None:
    # JSON has no infinity: a run without regions has no clearance to report.
    return value if np.isfinite(value) else None
