"""``mppi`` and ``mppi-planned`` (nav2's MPPI controller) against hand computations, independent
formulas and their behaviour in the benchmark's loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import savgol_coeffs
from scipy.special import softmax

from besselnav import Circle, Polygon, Wall
from besselnav._validation import ParameterError
from besselnav.bench.controllers import Mppi, MppiPlanned, MppiSettings
from besselnav.bench.controllers import mppi_critics as critics
from besselnav.bench.controllers._mppi_kernel import (
    capped_clearance,
    furthest_reached,
    path_align,
    rollout,
)
from besselnav.bench.controllers.mppi import task_generator
from besselnav.bench.controllers.mppi_critics import CriticSettings
from besselnav.bench.controllers.mppi_update import (
    SAVITZKY_GOLAY,
    constrained,
    savitzky_golay,
    weighted_update,
)
from besselnav.bench.loop import run_case, task_for
from besselnav.bench.sensing import Surroundings
from besselnav.bench.world import Case, Limits, World
from besselnav.core.drive import unicycle_arc
from besselnav.core.obstacles import circle_clearance
from besselnav.loop import MotionLimits, Task
from helpers import readings_at

EMPTY = World((), (-10.0, 10.0, -10.0, 10.0))
#: One circle on the straight line from the start to the goal (inflated radius 0.6 m).
ONE = World((Circle(4.0, 0.0, 0.6),), (-1.0, 9.0, -4.0, 4.0))
S = CriticSettings()


# -- in the loop ----------------------------------------------------------------------------------


@pytest.mark.parametrize("controller", [Mppi, MppiPlanned])
def test_on_an_empty_world_it_reaches_the_goal(controller) -> None:
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.5), (6.0, 1.0))
    record = run_case(controller(), case, Limits(time_limit=20.0))
    assert record.status == "success"
    # Nearly straight: nothing to go round.
    assert record.path_length < 1.1 * math.dist((0.0, 0.0), (6.0, 1.0))


def test_with_one_obstacle_on_the_line_it_goes_round() -> None:
    case = Case("t", 0, ONE, (0.0, 0.0, 0.0), (8.0, 0.0))
    record = run_case(Mppi(), case, Limits(time_limit=20.0))
    assert record.status == "success" and record.min_clearance > 0.0
    beside = np.abs(record.x - 4.0) < 0.1
    assert np.all(np.abs(record.y[beside]) > 0.6)  # passed the circle on one side


def test_a_run_is_reproducible_by_seed() -> None:
    case = Case("t", 3, ONE, (0.0, 0.0, 0.0), (8.0, 0.0))
    limits = Limits(time_limit=2.0)
    small = MppiSettings(batch_size=400)
    controller = Mppi(small)
    first = run_case(controller, case, limits)
    again = run_case(controller, case, limits)  # the same controller, reset by the loop
    fresh = run_case(Mppi(small), case, limits)
    assert np.array_equal(first.x, again.x) and np.array_equal(first.x, fresh.x)
    other = run_case(Mppi(MppiSettings(batch_size=400, seed=1)), case, limits)
    assert not np.array_equal(first.x, other.x)
    # The task, not the order of runs, seeds it: its start and goal, and the seed.
    task = task_for(controller, case, limits)
    controller.reset(task)
    draws = task_generator(task, 0).standard_normal(4)
    assert np.array_equal(controller.rng.standard_normal(4), draws)
    moved = task_for(controller, Case("t", 3, ONE, (0.0, 0.0, 0.0), (8.0, 0.01)), limits)
    assert not np.array_equal(task_generator(moved, 0).standard_normal(4), draws)


def test_when_every_sample_collides_it_resets_retries_once_and_stops() -> None:
    # Inside a region every trajectory collides: nav2 resets the sequence, tries again
    # (retry_attempt_limit = 1), then fails; the controller commands a stop.
    case = Case("t", 0, ONE, (0.0, 0.0, 0.0), (8.0, 0.0))
    controller = Mppi(MppiSettings(batch_size=50))
    limits = Limits()
    controller.reset(task_for(controller, case, limits))
    pose = (3.5, 0.0, 0.0)  # 0.1 m inside the circle
    seen = Surroundings.around(ONE, pose[:2], limits.sensing_range)
    assert controller.compute_command(readings_at(pose, (1.0, 0.0), -0.1, seen)) == (0.0, 0.0)
    assert controller.counters() == {"fallbacks": 2, "failures": 1}


def test_the_validator_refuses_a_sequence_that_enters_a_region_within_two_seconds() -> None:
    # nav2's default validator: the optimal sequence's first 2 s, from the pose and speed now.
    controller = Mppi()
    limits = Limits()
    controller.reset(task_for(controller, Case("t", 0, ONE, (0.0, 0.0, 0.0), (8.0, 0.0)), limits))
    seen = Surroundings.around(ONE, (0.0, 0.0), limits.sensing_range)
    controller.sequence = np.stack([np.full(56, 1.5), np.zeros(56)])
    # Towards the circle (its boundary 3.4 m ahead): reached after 2.27 s at 1.5 m/s.
    assert controller._valid((0.0, 0.0, 0.0), (1.5, 0.0), seen)
    assert not controller._valid((0.5, 0.0, 0.0), (1.5, 0.0), seen)  # after 1.93 s
    assert controller._valid((0.5, 0.0, math.pi), (1.5, 0.0), seen)  # away from it


# -- the optimiser's parts ------------------------------------------------------------------------


def test_the_weighted_update_is_the_softmax_average_of_the_samples() -> None:
    rng = np.random.default_rng(7)
    batch, steps = 6, 4
    costs = rng.uniform(0.0, 3.0, batch)
    u = rng.normal(0.0, 1.0, (2, steps))
    noise = rng.standard_normal((2, batch, steps))
    stds, temperature, gamma = (0.8, 0.6), 0.3, 0.015
    got = weighted_update(costs, u, noise, stds, temperature, gamma)
    # Directly: the samples, their costs with the control term, scipy's softmax.
    samples = np.stack([u[a] + stds[a] * noise[a] for a in range(2)])
    total = costs.copy()
    for a in range(2):
        for k in range(batch):
            total[k] += (
                gamma
                / stds[a] ** 2
                * sum((samples[a, k, t] - u[a, t]) * u[a, t] for t in range(steps))
            )
    weights = softmax(-total / temperature)
    expected = np.einsum("k,akt->at", weights, samples)
    assert np.allclose(got, expected, rtol=0.0, atol=1e-12)


def test_the_rollout_is_the_exact_unicycle_arc_within_the_accelerations() -> None:
    # Constant controls the accelerations can follow: each step is the exact arc.
    steps, dt = 10, 0.05
    u = np.stack([np.full(steps, 1.0), np.full(steps, 0.7)])
    accel = np.array([4.0, -4.0, 8.0])
    vx, x, y, yaw = rollout(
        np.array([1.0, 2.0, 0.3]), np.array([1.0, 0.7]), u, np.zeros((2, 1, steps)),
        np.zeros(2), dt, accel,
    )  # fmt: skip
    t = dt * np.arange(1, steps + 1)
    ex, ey, eyaw = unicycle_arc(1.0, 2.0, 0.3, 1.0, 0.7, t)
    assert np.allclose(x[0], ex, atol=1e-12) and np.allclose(y[0], ey, atol=1e-12)
    assert np.allclose(yaw[0], eyaw, atol=1e-12) and np.all(vx == 1.0)
    # From rest towards 2 m/s and 5 rad/s: the speed climbs by a dt = 0.2 m/s a step.
    u = np.stack([np.full(4, 2.0), np.full(4, 5.0)])
    vx, x, _, yaw = rollout(
        np.zeros(3), np.zeros(2), u, np.zeros((2, 1, 4)), np.zeros(2), dt, accel
    )
    assert np.allclose(vx[0], [0.2, 0.4, 0.6, 0.8])
    assert np.allclose(yaw[0], dt * np.cumsum([0.4, 0.8, 1.2, 1.6]))
    # A sample is the sequence plus std times its noise.
    noise = np.zeros((2, 1, 4))
    noise[0, 0, 0] = -0.5
    vx, *_ = rollout(
        np.zeros(3), np.array([1.0, 0.0]), np.ones((2, 4)), noise, np.array([0.2, 0.0]), dt, accel
    )
    assert vx[0, 0] == pytest.approx(0.9) and vx[0, 1] == pytest.approx(1.0)


def test_the_capped_clearance_is_exact_below_the_cap() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.0, 6.0, (4000, 2))
    centres = rng.uniform(0.0, 5.0, (60, 2))
    radii = rng.uniform(0.1, 0.5, 60)
    walls = np.array([[0.0, -0.5, 0.0, 1.0, 0.2]])  # y >= -0.5 free, grown by 0.2
    # A square and a non-convex "L", grown by 0.2 and 0.1 m.
    square = np.array([[5.0, 5.0], [6.0, 5.0], [6.0, 6.0], [5.0, 6.0]])
    ell = np.array([[1.0, 4.0], [3.0, 4.0], [3.0, 4.5], [1.5, 4.5], [1.5, 5.5], [1.0, 5.5]])
    polygons = (np.vstack([square, ell]), np.array([0, 4, 10]), np.array([0.2, 0.1]))
    cap = 0.5
    got = capped_clearance(points, centres, radii, walls, polygons, cap, 0.25)
    exact = np.minimum.reduce(
        [
            circle_clearance(points, centres, radii),
            Wall((0.0, -0.5), (0.0, 1.0), 0.2).clearance(points),
            Polygon(square, 0.2).clearance(points),
            Polygon(ell, 0.1).clearance(points),
        ]
    )
    below = exact < cap
    assert np.allclose(got[below], exact[below], rtol=0.0, atol=1e-12)
    assert np.all(np.isinf(got[~below])) and 0 < below.sum() < len(points)


def test_the_filter_is_nav2s_savitzky_golay_window() -> None:
    # nav2's nine coefficients are scipy's quadratic Savitzky-Golay fit.
    assert np.allclose(SAVITZKY_GOLAY[2], savgol_coeffs(9, 2), atol=1e-15)
    # A quadratic through the history and the sequence is kept, but for the last four elements
    # (whose window takes the last one repeated) and the last (never filtered).
    t = np.arange(-4, 30, dtype=float)
    q = 0.3 + 0.05 * t - 0.002 * t**2
    sequence = np.stack([q[4:], 2 * q[4:]])
    history = np.stack([q[:4], 2 * q[:4]], axis=1)
    out, history_after = savitzky_golay(sequence, history, 2)
    assert np.allclose(out[:, :-4], sequence[:, :-4], atol=1e-12)
    assert np.array_equal(out[:, -1], sequence[:, -1])
    assert np.allclose(history_after, np.vstack([history[1:], out[:, 0]]))
    # Shorter than 21 steps: unfiltered, history kept (nav2).
    short = sequence[:, :20]
    assert savitzky_golay(short, history, 2)[0] is short


def test_the_sequence_is_kept_within_the_limits_step_by_step() -> None:
    limits = Limits().motion  # 2 m/s, 3 rad/s, 4 m/s^2, 8 rad/s^2
    sequence = np.array([[2.5, 2.5, -3.0, 2.0], [5.0, -5.0, 0.0, 0.0]])
    out = constrained(sequence, (0.0, 0.0), limits, -1.4, 0.05)
    assert np.allclose(out[0], [0.2, 0.4, 0.2, 0.4])  # 0.2 m/s per step either way
    assert np.allclose(out[1], [0.4, 0.0, 0.0, 0.0])  # 0.4 rad/s per step


# -- the critics ----------------------------------------------------------------------------------


def test_the_constraint_and_prefer_forward_critics_by_hand() -> None:
    vx = np.array([[0.5, 2.5, -1.6, 1.0], [-1.0, 0.5, -0.2, 0.0]])
    # Outside [-1.4, 2]: 0.5 and 0.2 m/s for 0.05 s each, weight 4.
    assert critics.constraint_critic(vx, 0.05, -1.4, 2.0, S) == pytest.approx([0.14, 0.0])
    # Backwards: 1.6 m/s, then 1.0 + 0.2 m/s, for 0.05 s, weight 5.
    assert critics.prefer_forward_critic(vx, 0.05, S) == pytest.approx([0.4, 0.3])


def test_the_inflation_cost_is_nav2s_law_on_the_clearance() -> None:
    c = np.array([-0.1, 0.0, 0.1, 0.4, 0.5, 0.6])
    # 252 e^(-0.3) = 186.69, 252 e^(-1.2) = 75.90, 252 e^(-1.5) = 56.23: bytes, truncated.
    assert critics.inflation_cost(c, 0.5, 3.0).tolist() == [253, 253, 186, 75, 56, 0]


def test_the_cost_critic_by_hand() -> None:
    clearance = np.array([[0.1, 0.4, 0.6], [0.2, -0.01, 0.3]])
    costs, fail = critics.cost_critic(clearance, 0.5, 3.0, False, S)
    # (186 + 75 + 0) * 3.81 / 254 / 3 points; a collision: 1e6 * 3.81 / 254 / 3.
    assert costs == pytest.approx([261 * 3.81 / 254 / 3, 1e6 * 3.81 / 254 / 3])
    assert not fail
    near, _ = critics.cost_critic(clearance, 0.5, 3.0, True, S)
    assert near[0] == 0.0 and near[1] == costs[1]
    assert critics.cost_critic(clearance[1:], 0.5, 3.0, False, S)[1]  # every one collides


def test_the_goal_critics_by_hand() -> None:
    x = np.array([[0.0, 1.0, 2.0, 3.0]])
    y = np.zeros((1, 4))
    mean = (5.0 + math.sqrt(20.0) + math.sqrt(17.0) + 4.0) / 4
    assert critics.goal_critic(x, y, (3.0, 4.0), S)[0] == pytest.approx(5.0 * mean)
    yaw = np.array([[0.0, math.pi / 2, math.pi, -math.pi / 2]])
    # |yaw - pi/2|: pi/2, 0, pi/2, pi; mean pi/2, weight 3.
    assert critics.goal_angle_critic(yaw, math.pi / 2, S)[0] == pytest.approx(1.5 * math.pi)


def test_the_path_critics_by_hand() -> None:
    path = np.stack([np.arange(0.0, 1.01, 0.05), np.zeros(21)], axis=1)
    along = path[:, 0].copy()
    valid = np.ones(20, dtype=bool)
    # Follow: 5 points beyond the furthest reached (2): path point 7, (0.35, 0).
    end_x, end_y = np.array([0.35]), np.array([0.3])
    assert critics.path_follow_critic(end_x, end_y, path, valid, 2, S)[0] == pytest.approx(1.5)
    valid[7] = False  # blocked: the next valid one, point 8 at (0.4, 0)
    follow = critics.path_follow_critic(end_x, end_y, path, valid, 2, S)[0]
    assert follow == pytest.approx(5.0 * math.hypot(0.05, 0.3))
    # Angle: the point 4 beyond the furthest (2), (0.3, 0), lies dead ahead of a robot facing
    # +x: off; for a robot facing 1.5 rad, on, from the trajectory's end (0.3, 0.3) at 1.5 rad.
    ends = (np.array([0.3]), np.array([0.3]), np.array([1.5]))
    assert critics.path_angle_critic((0.0, 0.0, 0.0), *ends, path, 2, S) is None
    angle = critics.path_angle_critic((0.0, 0.0, 1.5), *ends, path, 2, S)
    assert angle is not None and angle[0] == pytest.approx(2.0 * (1.5 + math.pi / 2))
    # Align: a trajectory 0.1 m beside the path, every fourth point compared with the path point
    # at the same length along the path: 0.1 m each, weight 14.
    tx = np.arange(9) * 0.05
    mean = path_align(tx[None], np.full((1, 9), 0.1), path, along, np.ones(20, bool), 10, 4)
    assert mean[0] == pytest.approx(0.1)
    # Furthest reached: a trajectory 0.42 m long ending at (0.42, 0.05) reaches path point 8.
    x = np.array([[0.0, 0.42]])
    assert furthest_reached(x, np.array([[0.0, 0.05]]), path, along) == 8
    # Align scores only once 20 points are reached and no more than 5 % of them are blocked.
    assert not critics.path_align_applies(np.ones(20, bool), 19, S)
    assert critics.path_align_applies(np.ones(20, bool), 20, S)
    blocked = np.ones(20, bool)
    blocked[[3, 5]] = False
    assert critics.path_align_applies(blocked, 20, S)  # two blocked: not more than two
    blocked[9] = False
    assert not critics.path_align_applies(blocked, 20, S)  # 3 of 20 > 5 %


def test_the_critics_turn_on_and_off_with_the_local_path_length() -> None:
    # With 1.0 m of local path left: goal (<= 1.4) and path align and angle, prefer forward
    # (>= 0.5) score; goal angle (<= 0.5) and path follow (>= 1.4) do not.
    controller = Mppi()
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (1.0, 0.0))
    controller.reset(task_for(controller, case, Limits()))
    local = controller._local((0.0, 0.0, 0.0))
    assert local.length == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    steps = controller.settings.time_steps
    vx = rng.uniform(-0.5, 1.0, (3, steps))
    x = np.cumsum(vx * 0.05, axis=1)
    y = rng.normal(0.0, 0.05, (3, steps))
    yaw = rng.normal(0.0, 0.3, (3, steps))
    seen = Surroundings(np.zeros((0, 2)), np.zeros(0))
    costs, fail = controller.score((0.0, 0.0, 0.0), vx, x, y, yaw, local, seen)
    expected = (
        critics.constraint_critic(vx, 0.05, -1.4, 2.0, S)
        + critics.goal_critic(x, y, (1.0, 0.0), S)
        + critics.prefer_forward_critic(vx, 0.05, S)
    )
    furthest = furthest_reached(x, y, local.points, local.along)
    valid = np.ones(len(local.points) - 1, dtype=bool)
    if critics.path_align_applies(valid, furthest, S):
        expected += 14.0 * path_align(x, y, local.points, local.along, valid, furthest, 4)
    angle = critics.path_angle_critic(
        (0.0, 0.0, 0.0), x[:, -1], y[:, -1], yaw[:, -1], local.points, furthest, S
    )
    assert angle is None  # the path lies ahead
    assert not fail and np.allclose(costs, expected, rtol=1e-12)


# -- parameters -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("settings", "name"),
    [
        ({"temperature": 0.0}, "temperature"),
        ({"batch_size": 0}, "batch_size"),
        ({"vx_std_share": -0.1}, "vx_std_share"),
        ({"sgf_order": 3}, "sgf_order"),
        ({"reverse_share": 1.5}, "reverse_share"),
        ({"gamma": -1.0}, "gamma"),
    ],
)
def test_bad_settings_are_refused_by_name(settings, name) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        MppiSettings(**settings)


def test_bad_critic_settings_and_inflation_are_refused_by_name() -> None:
    with pytest.raises(ParameterError, match=r"^path_align_offset:"):
        CriticSettings(path_align_offset=-1)
    with pytest.raises(ParameterError, match=r"^cost_power:"):
        CriticSettings(cost_power=0)
    controller = Mppi(MppiSettings(inflation_radius=0.15))
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (1.0, 0.0))
    with pytest.raises(ParameterError, match=r"^inflation_radius:"):
        controller.reset(task_for(controller, case, Limits()))
    # Its deviations and clamps are shares of the limits: a robot without them is refused.
    unlimited = Task((0.0, 0.0, 0.0), (1.0, 0.0), None, MotionLimits(max_speed=2.0), 20.0)
    with pytest.raises(ParameterError, match=r"^max_turn_rate:"):
        Mppi().reset(unlimited)
