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
PLANNED_SAMPLED = (
    '[controller]\navoidance = "planned"\nterms = 4\n[[obstacles]]\nshape = "circle"\nx = 0.3\n'
    'y = -1.2\nradius = 0.3\n[simulation]\nengine = "sampled"\n'
)
LIMITS = "[robot.limits]\nmax_speed = 2.0\nmax_turn_rate = 3.0\nmax_acceleration = 4.0\n" + (
    "max_turn_acceleration = 8.0\n"
)


def _dense_lowest(result: bn.SimulationResult, every: int = 16) -> tuple[float, float]:
    """The lowest true clearance along the driven path: every row's arc (its held speeds over the
    time to the next row) sampled at ``every`` points, against each region one by one; and the
    largest spacing of those points (m), within half of which the true lowest lies below it (the
    clearance is 1-Lipschitz)."""
    x, y, theta = result.x, result.y, result.theta
    lowest, spacing = math.inf, 0.0
    for i in range(len(x) - 1):
        duration = result.t[i + 1] - result.t[i]
        if duration <= 0.0:  # a switch's row pair
            continue
        spacing = max(spacing, abs(result.u1[i]) * duration / (every - 1))
        for f in np.linspace(0.0, 1.0, every):
            px, py, _ = arc(x[i], y[i], theta[i], result.u1[i], result.u2[i], f * duration)
            lowest = min(
                lowest, *(float(r.clearance(np.array([px, py]))) for r in result.scenario.regions)
            )
    return lowest, spacing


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
    dense, spacing = _dense_lowest(sampled)
    assert dense > 0.0
    # The engine's lowest is certified to its depth tolerance (1e-9 m); the dense sampling can
    # miss at most half its spacing below it.
    assert dense - 0.5 * spacing - 1e-9 <= sampled.min_clearance <= dense + 1e-9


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
    assert _dense_lowest(result)[0] > 0.0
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
            "[robot.limits]\nmax_speed = 2.0\n[[obstacles]]\nshape = 'circle'\nx = 0.3\n"
            "y = -1.2\nradius = 0.3\n",
            r": robot\.limits: the body's limits are applied by the sampled engine only; the "
            "'analytic' engine",
        ),
        (
            PLANNED_SAMPLED + "[sensors.heading]\nnoise = 0.05\n",
            r": sensors\.heading: avoidance 'planned' on the sampled engine is given its true "
            "pose with the map: it reads no heading sensor",
        ),
        (
            PLANNED_SAMPLED + "[sensors.position]\nnoise = 0.01\n",
            r": sensors\.position: avoidance 'planned' on the sampled engine is given its true "
            "pose: it reads no position sensor",
        ),
        (
            '[controller]\navoidance = "sensed"\nfeedback = "refit"\n'
            + LIMITS
            + '[simulation]\nengine = "sampled"\n[sensors.position]\nnoise = 0.01\n',
            r": controller\.feedback: avoidance 'sensed' on the sampled engine re-plans \(it "
            r"integrates its odometry\); it has no re-fit",
        ),
        (
            '[controller]\navoidance = "sensed"\n' + LIMITS + '[simulation]\nengine = "sampled"\n'
            "[sensors.position]\nnoise = 0.01\n",
            r": sensors\.position: avoidance 'sensed' on the sampled engine integrates its "
            "odometry: it reads no position sensor",
        ),
        (
            "[robot.limits]\nmax_sped = 2.0\n",
            r": robot\.limits\.max_sped: unknown key \(did you mean 'max_speed'\?\)",
        ),
    ],
    ids=[
        "no-limits",
        "analytic",
        "zero-limit",
        "limits-on-analytic",
        "planned-heading-sensor",
        "planned-position-sensor",
        "sensed-refit",
        "sensed-position-sensor",
        "unknown-key",
    ],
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


SENSED_SLOW = (
    'version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n[controller]\navoidance = "sensed"\n'
    'a = {a}\n[[obstacles]]\nshape = "circle"\nx = 0.3\ny = -1.2\nradius = 0.3\n'
    '[robot.limits]\nmax_speed = 0.3\nmax_acceleration = 0.5\n[simulation]\nengine = "sampled"\n'
    "rate = 10.0\nseed = 3\n"
)


def test_a_run_timed_by_the_limits_is_not_cut_short_by_the_gain_a(tmp_path) -> None:
    # At a = -5 the ideal controller takes ln(2 / 1e-4) / 5 = 2 s to theta_stop, and ten times
    # that (the engine's time limit for a run timed by a) would end this run at 19.8 s; timed by
    # its limits (0.3 m/s), the robot needs about 90 s.  Its time limit comes from the gain of its
    # first planned segment instead.
    path = tmp_path / "slow.toml"
    path.write_text(SENSED_SLOW.format(a=-5.0))
    result = bn.simulate(bn.load_scenario(path))
    assert result.status == "converged"
    assert result.final_t > 10 * math.log(2.0 / 1e-4) / 5.0


def test_the_first_plan_time_limit_is_ten_ideal_times_at_the_first_segments_gain() -> None:
    from types import SimpleNamespace

    from besselnav.engines.sampled_planned import FirstPlanTimeLimit

    ending = FirstPlanTimeLimit(rate=10.0, theta_stop=1e-4, fallback=7)
    segment = SimpleNamespace(theta0=-2.0)
    waiting = SimpleNamespace(pieces=SimpleNamespace(plans=[]), controller=None)
    assert ending.check(SimpleNamespace(k=6, controller=waiting)) is None
    assert ending.check(SimpleNamespace(k=7, controller=waiting)) == "time_limit"
    planned = SimpleNamespace(
        pieces=SimpleNamespace(plans=[(segment, 0.0, 0)]),
        controller=SimpleNamespace(a=-0.05),
    )
    steps = math.ceil(10.0 * 10.0 * math.log(2.0 / 1e-4) / 0.05) + 1  # 19808
    assert ending.check(SimpleNamespace(k=steps - 1, controller=planned)) is None
    # Fixed at the first plan: a later, faster segment does not move it.
    planned.controller.a = -5.0
    assert ending.check(SimpleNamespace(k=steps, controller=planned)) == "time_limit"
    ending.reset()
    assert ending.check(SimpleNamespace(k=steps - 1, controller=planned)) == "time_limit"


def test_the_kicks_a_planned_robot_takes_are_in_its_summary() -> None:
    planned = bn.load_scenario(EXAMPLES / "planned-clutter.toml")
    kick = bn.core.disturbances.Kick(2.0, dx=0.05)
    kicked = dataclasses.replace(
        _fast(planned, a=-0.5, rate=10.0),
        disturbances=bn.core.disturbances.Disturbances(kicks=[kick]),
    )
    result = bn.simulate(kicked)
    applied = result.to_dict()["applied"]
    assert applied["kick_count"] == 1 and applied["refits"] == 0
    # The kick moved the robot: the run differs from the same run without it.
    calm = bn.simulate(_fast(planned, a=-0.5, rate=10.0))
    assert calm.closed_loop is None
    index = int(np.searchsorted(result.t, 2.0)) + 2
    assert abs(result.x[index] - calm.x[index]) > 0.01


def test_the_rate_and_disturbance_studies_refuse_a_mode_they_cannot_compare(
    tmp_path, capsys, monkeypatch
) -> None:
    from besselnav import cli

    path = tmp_path / "sensed.toml"
    path.write_text(SENSED_SLOW.format(a=-0.01))
    monkeypatch.chdir(tmp_path)
    for command, message in (
        ("study-rate", "sensed.toml: controller.avoidance: the rate study compares sampled runs"),
        (
            "study-disturbance",
            "sensed.toml: controller.avoidance: the disturbance study compares the open loop "
            "with the re-fit",
        ),
    ):
        assert cli.main([command, str(path), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sensed.toml"]


def test_the_batch_engine_names_an_unknown_mode_and_the_closest_known() -> None:
    from besselnav.engines.batch import simulate_batch
    from besselnav.studies.paper import paper_scenario

    scenario = dataclasses.replace(paper_scenario(), avoidance="plannd")
    one = np.array([1.0])
    with pytest.raises(ValueError, match=r"avoidance: unknown mode 'plannd' \(did you mean"):
        simulate_batch(scenario, one, -5.0 * one, 2.0 * one)
