"""``[controller] timing = "time-optimal"`` in the scenario files and the engines (issue 24).

References, each independent of the engines' retiming:

* the path: the closed form ``X(theta) = G(theta) C`` of the exponential run's coefficients, at
  the timed run's headings (the exponential run's positions resampled by ``theta``);
* the time axis: schedules built here from the run's pieces with
  :func:`besselnav.core.timing.time_optimal` (itself tested against ``solve_ivp`` and
  ``toppra`` in ``test_timing.py``), and eq. (2) integrated over the run's own samples (its
  commands integrate to its positions and headings);
* the limits: every one, the wheels' included, from the samples alone (means over each sample
  interval, which no limit-respecting motion can exceed).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from besselnav import Circle, Scenario, simulate
from besselnav.core.controller import BesselController
from besselnav.core.drive import DifferentialDrive
from besselnav.core.frames import Pose
from besselnav.core.timing import TimingLimits, time_optimal
from besselnav.loop.limits import BodyLimits
from besselnav.scenario import SimulationSettings

#: The benchmark's limits, and a drive whose wheels bind briefly on the paper's example.
LIMITS = BodyLimits(2.0, 3.0, 4.0, 8.0)
DRIVE = DifferentialDrive(0.2, 0.5, max_wheel_speed=22.0, max_wheel_acceleration=50.0)
PAPER = Scenario(
    Pose(1.5, -5.0, 2.0),
    BesselController(a=-0.0001, beta=-5.0, terms=3),
    (Circle(0.3, -1.2, 0.3),),
    settings=SimulationSettings(samples=6000),
)


def timed(scenario: Scenario, engine: str = "analytic") -> Scenario:
    return dataclasses.replace(
        scenario.replace_settings(engine=engine),
        limits=LIMITS,
        drive=DRIVE,
        timing="time-optimal",
    )


@pytest.fixture(scope="module")
def runs():
    """The paper's example with its circle (one switch of eq. 6): exponential, and time-optimal
    on both traced engines."""
    return simulate(PAPER), simulate(timed(PAPER)), simulate(timed(PAPER, "ode"))


def test_the_path_is_the_exponential_runs(runs) -> None:
    exponential, fast, _ = runs
    assert len(fast.events) == len(exponential.events) == 1
    assert len(fast.coefficients) == len(exponential.coefficients)
    controller = PAPER.controller
    for k, c in enumerate(exponential.coefficients):
        np.testing.assert_array_equal(fast.coefficients[k], c)
        rows = fast.segment == k
        closed = controller.position(fast.theta[rows], c)  # X(theta) = G(theta) C, eq. (1)
        assert np.max(np.hypot(*(closed - np.c_[fast.x[rows], fast.y[rows]]).T)) < 1e-9
    assert (fast.events[0].x, fast.events[0].y) == pytest.approx(
        (exponential.events[0].x, exponential.events[0].y), abs=1e-12
    )
    assert fast.path_length == exponential.path_length


def test_the_time_axis_and_commands_are_the_schedules(runs) -> None:
    exponential, fast, _ = runs
    limits = TimingLimits(2.0, 3.0, 4.0, 8.0, DRIVE)
    c0, c1 = exponential.coefficients
    theta_hit = exponential.events[0].theta
    # To the switch at rest (eq. 6 scales u1 = f theta' by beta there), then from rest to the goal.
    first = time_optimal("bessel", 3, c0, 2.0, theta_hit, limits)
    second = time_optimal("bessel", 3, c1, theta_hit, 0.0, limits)
    assert fast.events[0].t == pytest.approx(first.total_time, rel=1e-12)
    rows = fast.segment == 1
    expected = first.total_time + second.time_at(fast.theta[rows])
    np.testing.assert_allclose(fast.t[rows], expected, rtol=0, atol=1e-9)
    u1, u2 = second.commands(fast.theta[rows])
    np.testing.assert_allclose(fast.u1[rows], u1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.u2[rows], u2, rtol=0, atol=1e-12)
    # Eq. (2): the commands integrate to the positions and headings on the run's time axis
    # (trapezoid rule over 6,000 samples: about 1e-6 m; a time axis 1 % off is centimetres off).
    for k in (0, 1):
        rows = fast.segment == k
        t, th = fast.t[rows], fast.theta[rows]
        for column, rate in (
            (fast.x, fast.u1 * np.cos(fast.theta)),
            (fast.y, fast.u1 * np.sin(fast.theta)),
            (fast.theta, fast.u2),
        ):
            integrated = column[rows][0] + cumulative_trapezoid(rate[rows], t, initial=0.0)
            assert np.max(np.abs(integrated - column[rows])) < 1e-5
        assert th[0] != th[-1]


def test_no_limit_is_exceeded_and_the_binding_ones_are_reached(runs) -> None:
    _, fast, _ = runs
    slack = 1.0 + 1e-9
    assert np.max(np.abs(fast.u1)) <= 2.0 * slack
    assert np.max(np.abs(fast.u2)) <= 3.0 * slack
    left, right = DRIVE.wheel_speeds(fast.u1, fast.u2)
    assert max(np.max(np.abs(left)), np.max(np.abs(right))) <= 22.0 * slack
    dt = np.diff(fast.t)
    moving = dt > 0.0
    # At the piece ends (repeated times) the robot is at rest on both sides: no jump (to the
    # rounding of the test below, of planned pieces).
    for column in (fast.u1, fast.u2):
        assert np.max(np.abs(np.diff(column)[~moving])) < 1e-7
    worst: dict[str, float] = {}
    for name, column, bound in (
        ("acceleration", fast.u1, 4.0),
        ("turn acceleration", fast.u2, 8.0),
        ("left wheel", left, 50.0),
        ("right wheel", right, 50.0),
    ):
        # The mean rate of change over each sample interval: within the limit, as the rate is.
        mean_rate = np.abs(np.diff(column)[moving] / dt[moving])
        worst[name] = float(np.max(mean_rate)) / bound
    assert max(worst.values()) <= slack, worst
    # Time-optimal, not merely admissible: the speed and both accelerations bind.
    assert np.max(np.abs(fast.u1)) > 2.0 * (1 - 1e-3)
    assert worst["acceleration"] > 0.99 and worst["turn acceleration"] > 0.99


def test_the_goal_is_reached_in_finite_time(runs) -> None:
    exponential, fast, ode = runs
    for run in (fast, ode):
        assert run.status == "converged"
        assert run.final_distance <= PAPER.goal.tolerance
        assert abs(run.final_theta - PAPER.goal.theta) <= PAPER.settings.theta_stop * (1 + 1e-6)
        assert run.final_t < 11.0  # about 10.2 s, against the paper's law's 99,000 s
    assert exponential.final_t > 9e4


def test_the_ode_engine_agrees_with_the_analytic(runs) -> None:
    _, fast, ode = runs
    assert ode.final_t == pytest.approx(fast.final_t, rel=1e-9)
    assert ode.events[0].t == pytest.approx(fast.events[0].t, rel=1e-9)
    # The same schedules' time axis (ode's samples fall at the same times), its own path.
    np.testing.assert_allclose(ode.t, fast.t, rtol=1e-9, atol=1e-9)
    assert np.max(np.hypot(ode.x - fast.x, ode.y - fast.y)) < 1e-7
    np.testing.assert_allclose(ode.u1, fast.u1, rtol=0, atol=1e-6)


def test_exponential_is_the_default_and_leaves_no_trace() -> None:
    assert PAPER.timing == "exponential"
    assert "timing" not in PAPER.to_dict()["controller"]
    assert timed(PAPER).to_dict()["controller"]["timing"] == "time-optimal"


SCENARIO = """\
version = 1

[robot]
x = 1.5
y = -5.0
theta = 2.0
{limits}
[controller]
a = -0.01
timing = {timing}
"""


@pytest.mark.parametrize(
    ("timing", "limits", "message"),
    [
        ('"fast"', "", r"controller\.timing: must be 'exponential' or 'time-optimal', got 'fast'"),
        ('"time_optimal"', "", r"got 'time_optimal' \(did you mean 'time-optimal'\?\)"),
        ("3", "", r"controller\.timing: must be a string, got an integer"),
        ('"time-optimal"', "", r"controller\.timing: 'time-optimal' needs a speed or turn-rate"),
        (
            '"time-optimal"',
            "[robot.limits]\nmax_acceleration = 4.0\n",
            r"controller\.timing: 'time-optimal' needs a speed or turn-rate limit",
        ),
        ('"time-optimal"', "[robot.limits]\nmax_speed = 0\n", r"robot\.limits\.max_speed: must"),
        (
            '"time-optimal"',
            "[robot.limits]\nmax_turn_rate = 3.0\nmax_turn_acceleration = -8\n",
            r"robot\.limits\.max_turn_acceleration: must be > 0",
        ),
        (
            '"time-optimal"',
            "[robot.drive]\nwheel_diameter = 0.2\ntrack_width = 0.5\nmax_wheel_speed = 0\n",
            r"robot\.drive\.max_wheel_speed: must be > 0",
        ),
    ],
)
def test_cli_bad_timing_one_line_exit_2(tmp_path, monkeypatch, capsys, timing, limits, message):
    from besselnav import cli

    path = tmp_path / "scenario.toml"
    path.write_text(SCENARIO.format(timing=timing, limits=limits))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(path) in err, err
    assert re.search(message, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_a_time_optimal_file_runs_with_its_limits_on_the_analytic_engine(tmp_path) -> None:
    from besselnav import load_scenario

    path = tmp_path / "scenario.toml"
    limits = "[robot.limits]\nmax_speed = 2.0\nmax_acceleration = 4.0\n"
    path.write_text(SCENARIO.format(timing='"time-optimal"', limits=limits))
    scenario = load_scenario(path)
    assert scenario.timing_limits() == TimingLimits(2.0, None, 4.0, None)
    run = simulate(scenario)
    assert run.status == "converged" and math.isfinite(run.final_t)
    assert np.max(np.abs(run.u1)) <= 2.0 * (1 + 1e-9)


# -- the sampled engine ----------------------------------------------------------------------

RATE = 20.0


def sampled(regions: tuple[Circle, ...]) -> Scenario:
    return dataclasses.replace(
        timed(dataclasses.replace(PAPER, regions=regions), "sampled"),
        settings=SimulationSettings(engine="sampled", rate=RATE, samples=100_000),
    )


def held_limits_excess(run) -> dict[str, float]:
    """The largest share of each limit the held commands used (every sample is a row here)."""
    period = 1.0 / RATE
    v, omega = np.append(0.0, run.u1), np.append(0.0, run.u2)  # from rest
    left, right = DRIVE.wheel_speeds(v, omega)
    shares = {
        "speed": np.max(np.abs(v)) / 2.0,
        "turn rate": np.max(np.abs(omega)) / 3.0,
        "acceleration": np.max(np.abs(np.diff(v))) / (4.0 * period),
        "turn acceleration": np.max(np.abs(np.diff(omega))) / (8.0 * period),
        "wheel speed": max(np.max(np.abs(left)), np.max(np.abs(right))) / 22.0,
        "wheel acceleration": max(np.max(np.abs(np.diff(w))) for w in (left, right))
        / (50.0 * period),
    }
    return {k: float(s) for k, s in shares.items()}


def test_sampled_time_optimal_keeps_every_limit_and_arrives() -> None:
    scenario = sampled(())
    run = simulate(scenario)
    period = 1.0 / RATE
    assert run.status == "converged" and run.final_distance < 1e-3
    assert np.allclose(np.diff(run.t), period)  # a row per sample
    shares = held_limits_excess(run)
    assert max(shares.values()) <= 1.0 + 1e-9, shares
    assert shares["acceleration"] > 0.99 and shares["turn acceleration"] > 0.99
    assert run.to_dict()["saturated_fraction"] == 0.0  # the plant's limiter never acted
    # On schedule: the heading at every sample is the schedule's, the arrival its time.
    c = run.coefficients[0]
    schedule = time_optimal("bessel", 3, c, 2.0, 0.0, scenario.timing_limits())
    np.testing.assert_allclose(run.theta, schedule.theta_at(run.t), rtol=0, atol=1e-9)
    assert abs(run.final_t - schedule.time_at(1e-4)) <= period
    # Held arcs leave the closed-form curve by the curvature of a period: under a millimetre.
    closed = PAPER.controller.position(run.theta, c)
    assert np.max(np.hypot(closed[:, 0] - run.x, closed[:, 1] - run.y)) < 1e-3


def test_sampled_reversal_at_a_switch_keeps_every_limit() -> None:
    # The paper's circle: the contact comes at full speed; the new schedule starts from rest and
    # sample_command brakes from the applied command within the limits (the robot enters the
    # region by its braking distance: docs/timing.md).
    run = simulate(sampled(PAPER.regions))
    assert len(run.events) >= 1
    switch = run.events[0]
    assert switch.u1_after == pytest.approx(PAPER.controller.beta * switch.u1_before, rel=1e-9)
    after = np.flatnonzero(run.t > switch.t)[0]
    # Braking at the acceleration limit towards the reversed path (u1 -> beta u1, eq. 6).
    assert abs(run.u1[after]) == pytest.approx(abs(switch.u1_before) - 4.0 / RATE, abs=1e-9)
    shares = held_limits_excess(run)
    assert max(shares.values()) <= 1.0 + 1e-9, shares
    assert run.to_dict()["saturated_fraction"] == 0.0


def test_the_gain_does_not_bound_the_rate_under_time_optimal() -> None:
    from besselnav._validation import ParameterError
    from besselnav.engines import check

    fast = dataclasses.replace(sampled(()), controller=BesselController(a=-100.0, terms=3))
    assert check(fast) is fast  # rate 20 Hz below |a|: the schedule, not a, sets the turn rate
    assert simulate(fast).status == "converged"
    with pytest.raises(ParameterError, match=r"^rate: must be > "):
        check(dataclasses.replace(fast, timing="exponential"))


def test_the_sampled_planned_mode_drives_its_segments_on_the_time_optimal_timing() -> None:
    """The planned controller takes the scenario's timing: it converges clear of the region, and
    within the limits, on the time-optimal timing as on the paper's."""
    planned = dataclasses.replace(sampled(PAPER.regions), avoidance="planned")
    for timing in ("time-optimal", "exponential"):
        result = simulate(dataclasses.replace(planned, timing=timing))
        assert result.status == "converged" and result.min_clearance > 0.0, timing
        u1, u2 = np.asarray(result.u1), np.asarray(result.u2)
        assert np.max(np.abs(u1)) <= 2.0 * (1 + 1e-9) and np.max(np.abs(u2)) <= 3.0 * (1 + 1e-9)
        steps = np.diff(result.t)[: u1.size - 1]
        moved = steps > 0.0  # the run's last sample repeats its end
        change = np.abs(np.diff(u1))[moved] / steps[moved]
        assert np.max(change) <= 4.0 * (1 + 1e-6), timing


def test_sampled_refits_after_a_kick_take_new_schedules_within_the_limits() -> None:
    from besselnav.core.disturbances import Disturbances, Kick
    from besselnav.core.feedback import Feedback
    from besselnav.core.sensors import PositionSensor, Sensors

    scenario = dataclasses.replace(
        sampled(()),
        disturbances=Disturbances(kicks=[Kick(t=1.0, dx=0.3, dy=-0.2)]),
        sensors=Sensors(position=PositionSensor()),
        feedback=Feedback(mode="refit", tolerance=0.01),
    )
    run = simulate(scenario)
    assert run.to_dict()["applied"]["refits"] >= 1
    assert run.status == "converged" and run.final_distance < 1e-3 and run.final_t < 5.0
    assert max(held_limits_excess(run).values()) <= 1.0 + 1e-9
    assert run.to_dict()["saturated_fraction"] == 0.0


def test_planned_pieces_keep_their_paths_and_every_limit() -> None:
    from pathlib import Path

    from besselnav import load_scenario
    from besselnav.core.frames import Goal

    example = Path(__file__).parent.parent / "examples" / "planned-clutter.toml"
    slow = simulate(load_scenario(example))
    fast = simulate(
        dataclasses.replace(load_scenario(example), limits=LIMITS, timing="time-optimal")
    )
    assert fast.status == slow.status == "converged"
    assert len(fast.coefficients) == len(slow.coefficients) > 5  # 13 pieces, each from rest
    assert fast.path_length == slow.path_length
    assert fast.final_t < 1e-2 * slow.final_t  # 8.8 s against 1,557 s
    # Each piece on G(theta) C in its segment's via frame (the summary's via poses).
    segments = fast.planned["segments"]
    controller = load_scenario(example).controller
    for k, c in enumerate(fast.coefficients):
        plan = max(j for j, s in enumerate(segments) if s["first_piece"] is not None
                   and s["first_piece"] <= k)  # fmt: skip
        via = Goal(*segments[plan]["via"])
        rows = fast.segment == k
        local = controller.position(fast.theta[rows] - via.theta, c)
        world = via.to_world(local)
        assert np.max(np.hypot(world[:, 0] - fast.x[rows], world[:, 1] - fast.y[rows])) < 1e-9
    dt = np.diff(fast.t)
    moving = dt > 0
    assert np.max(np.abs(fast.u1)) <= 2.0 * (1 + 1e-9)
    assert np.max(np.abs(fast.u2)) <= 3.0 * (1 + 1e-9)
    assert np.max(np.abs(np.diff(fast.u1)[moving] / dt[moving])) <= 4.0 * (1 + 1e-9)
    assert np.max(np.abs(np.diff(fast.u2)[moving] / dt[moving])) <= 8.0 * (1 + 1e-9)
    # At rest at every hand-over, to rounding: near rest theta' = sqrt(2 alpha_max |dtheta|), so
    # a heading an ulp (2e-16 rad) off the end reads as sqrt(2 * 8 * 2e-16) = 6e-8 rad/s.
    assert np.max(np.abs(np.diff(fast.u1)[~moving])) < 1e-7


def test_a_piece_that_did_not_move_takes_no_time() -> None:
    """A hit at a piece's start (nothing traced): at rest where it is, for no time."""
    from besselnav.core.frames import Goal
    from besselnav.engines.timed_pieces import time_optimal_pieces
    from besselnav.engines.traced_result import Piece, Segment

    def still(times):  # valid at its only time, 5 s, in the traced clock
        shift = np.asarray(times) - 5.0
        return np.c_[0.4 + shift, np.full(np.size(times), -1.0)], 1.2 + shift

    traced = Segment(np.ones(3), 5.0, 5.0, np.array([0.4, -1.0]), 1.2, True, 0.0, 1.0, still)
    (piece,), _ = time_optimal_pieces(timed(PAPER), [Piece(traced, Goal())], [])
    moved = piece.traced
    assert (moved.t_start, moved.t_end) == (0.0, 0.0)
    position, heading = moved.evaluate(np.array([0.0, 0.0]))
    np.testing.assert_array_equal(position, [[0.4, -1.0]] * 2)
    assert moved.commands is not None
    u1, u2 = moved.commands(heading)
    assert not np.any(u1) and not np.any(u2)
