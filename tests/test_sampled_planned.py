"""The sampled engine on planned segments: ``avoidance = "planned"`` (the map given) and
``"sensed"`` (a map the robot fits to its distance readings: the benchmark's ``bessel-guarded``),
each the library's controller through the loop, from a scenario file.

Checked against what does not come from the loop: the analytic engine's planned run of the same
file (the route), the true regions at dense points along each driven arc (the collision check),
the goal (the status), and what the controller was given (the map and the readings)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import besselnav as bn
from besselnav.controllers.sensed import SensedBessel
from besselnav.loop.limits import BodyLimits
from besselnav.loop.sensors import arc
from helpers import refused_by_check_and_run

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LIMITS = "[robot.limits]\nmax_speed = 2.0\nmax_turn_rate = 3.0\nmax_acceleration = 4.0\n" + (
    "max_turn_acceleration = 8.0\n"
)


def _dense_lowest(result: bn.SimulationResult, every: int = 16) -> float:
    """The lowest true clearance along the driven path: every row's arc (its held speeds over the
    time to the next row) sampled at ``every`` points, against each region one by one."""
    x, y, theta = result.x, result.y, result.theta
    lowest = math.inf
    for i in range(len(x) - 1):
        duration = result.t[i + 1] - result.t[i]
        if duration <= 0.0:  # a switch's row pair
            continue
        for f in np.linspace(0.0, 1.0, every):
            px, py, _ = arc(x[i], y[i], theta[i], result.u1[i], result.u2[i], f * duration)
            lowest = min(
                lowest, *(float(r.clearance(np.array([px, py]))) for r in result.scenario.regions)
            )
    return lowest


def _fast(scenario: bn.Scenario, a: float, rate: float) -> bn.Scenario:
    controller = dataclasses.replace(scenario.controller, a=a)
    # Every sample kept: the dense check above follows each arc.
    return dataclasses.replace(scenario, controller=controller).replace_settings(
        engine="sampled", rate=rate, samples=10**6
    )


def test_a_planned_scenario_runs_on_the_sampled_engine_along_the_analytic_route() -> None:
    planned = bn.load_scenario(EXAMPLES / "planned-clutter.toml")
    analytic = bn.simulate(planned)
    sampled = bn.simulate(_fast(planned, a=-0.1, rate=20.0))
    assert analytic.status == sampled.status == "converged"
    assert sampled.switches == 0 and len(sampled.planned["segments"]) >= 2
    # The same route: the path's length to a few per cent, the end at the goal.
    assert sampled.path_length == pytest.approx(analytic.path_length, rel=0.03)
    assert math.hypot(sampled.final_x, sampled.final_y) <= planned.goal.tolerance
    # Clear of every region between the samples too, and the engine's lowest clearance agrees.
    dense = _dense_lowest(sampled)
    assert dense > 0.0
    assert sampled.min_clearance == pytest.approx(dense, abs=2e-3)
    assert sampled.min_clearance <= dense + 1e-9


def test_the_sensed_mode_from_a_file_is_the_benchmarks_bessel_guarded(
    tmp_path, monkeypatch
) -> None:
    text = (EXAMPLES / "two-circles.toml").read_text()
    text = text.replace("[controller]\n", '[controller]\navoidance = "sensed"\n', 1)
    text = text.replace("a = -0.01\n", "")
    path = tmp_path / "sensed.toml"
    path.write_text(
        text + LIMITS + '\n[simulation]\nengine = "sampled"\nrate = 20.0\nsamples = 100000\n'
    )
    scenario = bn.load_scenario(path)
    given = []
    reset = SensedBessel.reset

    def spy(self, task):  # what the controller is told: no map
        given.append(task)
        return reset(self, task)

    monkeypatch.setattr(SensedBessel, "reset", spy)
    result = bn.simulate(scenario)
    assert [task.regions for task in given] == [None]
    assert result.status == "converged"
    assert _dense_lowest(result) > 0.0
    # Its limits held at every sample (the plant applies them: [robot.limits]).  One row per
    # sample: where a new segment or a switch starts, the time's second row (what was applied
    # over the period after it); the final row is the state after the last.
    last_of_time = np.append(result.t[1:] != result.t[:-1], True)[:-1]
    v, omega = result.u1[:-1][last_of_time], result.u2[:-1][last_of_time]
    assert len(v) == result.steps
    assert np.max(np.abs(v)) <= 2.0 + 1e-9 and np.max(np.abs(omega)) <= 3.0 + 1e-9
    assert np.max(np.abs(np.diff(v, prepend=0.0))) <= 4.0 / 20.0 + 1e-9
    assert np.max(np.abs(np.diff(omega, prepend=0.0))) <= 8.0 / 20.0 + 1e-9


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '[controller]\navoidance = "sensed"\nterms = 4\n[simulation]\nengine = "sampled"\n',
            r": robot\.limits: avoidance 'sensed' needs the robot's max_speed and max_acceleration",
        ),
        (
            '[controller]\navoidance = "sensed"\nterms = 4\n' + LIMITS,
            r": simulation\.engine: avoidance 'sensed' is not run by the 'analytic' engine",
        ),
        ("[robot.limits]\nmax_speed = 0.0\n", r": robot\.limits\.max_speed: must be > 0"),
        (
            "[robot.limits]\nmax_sped = 2.0\n",
            r": robot\.limits\.max_sped: unknown key \(did you mean 'max_speed'\?\)",
        ),
    ],
    ids=["no-limits", "analytic", "zero-limit", "unknown-key"],
)
def test_bad_sensed_input_is_one_line_exit_2(tmp_path, capsys, monkeypatch, text, message) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text("version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n" + text)
    monkeypatch.chdir(tmp_path)
    refused_by_check_and_run(path, capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_robot_limits_round_trip_through_the_summary() -> None:
    limits = BodyLimits(max_speed=2.0, max_acceleration=4.0)
    scenario = bn.Scenario(bn.Pose(1.5, -5.0, 2.0), limits=limits)
    assert scenario.to_dict()["robot"]["limits"] == {"max_speed": 2.0, "max_acceleration": 4.0}
    assert "limits" not in bn.Scenario(bn.Pose(1.5, -5.0, 2.0)).to_dict()["robot"]
