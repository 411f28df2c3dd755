"""The sampled engine against references computed without it (mutation testing's holes).

The reference is the engine's model written as the plainest loop, one sample at a time
(:func:`per_sample`): scipy's Bessel functions through ``controller.command``, the wheels'
limits as docs/hardware.md states them, the arc as ``(v / omega) (sin theta' - sin theta,
cos theta - cos theta')``, the lowest clearance by dense sampling of every arc.  Besides it: the
documented limits checked at every sample, the exact translation of the whole path by a drift
(the open-loop controller reads only the heading), the same run set up by hand in the goal's
frame, and the time limit and progress as documented.  Each test kills mutants of
``engines/sampled.py`` that the rest of the suite let through (docs/testing.md).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from besselnav import BesselController, Circle, Goal, Pose, Scenario, SimulationSettings, simulate
from besselnav.core.disturbances import Disturbances, Kick, Slip
from besselnav.core.drive import DifferentialDrive
from besselnav.core.sensors import HEADING_STREAM, HeadingSensor, SampleNoise, Sensors
from besselnav.engines import sampled, stretches

REGION = Circle(0.3, -1.2, 0.3)
RATE = 300.0


def paper_fast(**changes) -> Scenario:
    """The paper's example with a = -1 (the paper's path, 10^4 times faster; the sampled system
    depends on the rate only through a T), one output row per sample."""
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=BesselController(a=-1.0, beta=-5.0),
        regions=(REGION,),
        settings=SimulationSettings(engine="sampled", rate=RATE, samples=10**6),
    )
    return dataclasses.replace(scenario, **changes)


def ideal_time(scenario: Scenario) -> float:
    """Time of the ideal controller to ``theta_stop``: theta(t) = theta0 exp(a t)."""
    theta_stop = scenario.settings.theta_stop
    return math.log(theta_stop / abs(scenario.start.theta)) / scenario.controller.a


def time_limit_steps(scenario: Scenario) -> int:
    """docs/hardware.md: ``time_limit`` at sample ``10 n + 1``, ``n`` the ideal controller's
    time in whole samples (rounded up, at least one)."""
    n = max(1, math.ceil(ideal_time(scenario) * scenario.settings.rate))
    return 10 * n + 1


def per_sample(scenario: Scenario, dense: int = 0) -> dict:
    """The sampled robot, one sample at a time (goal at the origin, heading 0).

    Contacts (docs/hardware.md): the first, from outside, switches by eq. (6) at the measured
    heading; later contacts are ignored while the wheels still carry out the reversal, and then
    while the reading rises.  The scenarios here are chosen so that no other contact comes
    (asserted): no second switch, no ``zeno``.
    With ``dense``, the lowest clearance over ``dense`` points of every arc, ends included.
    With ``[sensors.heading] filter = "kalman"``, the controller commands and switches at the
    estimate of the Kalman filter of core/heading_filter.py's docstring, run here as its
    recursion: the estimate and its variance carried from sample to sample.
    """
    controller, settings = scenario.controller, scenario.settings
    heading, drive, period = scenario.sensors.heading, scenario.drive, 1.0 / settings.rate
    slip, drift = scenario.disturbances.slip, scenario.disturbances.drift
    assert scenario.goal == Goal() and scenario.sensors.distance.ideal
    heading_noise = SampleNoise(settings.seed, HEADING_STREAM)
    x, y, theta = scenario.start.x, scenario.start.y, scenario.start.theta
    c = controller.fit(x, y, theta)
    wheels, k, switches, limited, ending = (0.0, 0.0), 0, [], 0, "stop"
    armed, braking, v_held, peak = True, 0.0, 0.0, -math.inf
    rows: dict[str, list[float]] = {n: [] for n in ("t", "x", "y", "theta", "v", "omega", "d")}
    rows["left"], rows["right"] = [], []
    path_length, lowest = 0.0, math.inf
    step_limit = time_limit_steps(scenario)
    fractions = np.linspace(0.0, 1.0, max(dense, 2))
    rows["reading"], rows["estimate"] = [], []
    # The filter: R the sensor's variance, Q the random walk's per period; P_0 = R.
    variance_r, variance_q = heading.noise**2, heading.process_noise**2 * period
    estimate, variance, sent = math.nan, variance_r, 0.0

    def clearance(px, py):
        points = np.stack(np.broadcast_arrays(px, py), axis=-1)
        return np.min([region.clearance(points) for region in scenario.regions], axis=0)

    while abs(theta) > settings.theta_stop:
        if k >= step_limit:
            ending = "time_limit"
            break
        measured = reading = theta + heading.bias + heading.noise * heading_noise.draws(k, 1)[0]
        if heading.filtered:
            if k == 0 or variance_r == 0.0:  # the first reading is the estimate (K = 1)
                estimate, variance = reading, variance_r
            else:
                prior, prior_variance = estimate + period * sent, variance + variance_q
                gain = prior_variance / (prior_variance + variance_r)
                estimate, variance = prior + gain * (reading - prior), variance_r * gain
            measured = estimate
        rows["reading"].append(reading)
        rows["estimate"].append(estimate)
        d = float(clearance(x, y)) if scenario.regions else math.inf
        if d > 0.0:
            armed = True  # a reading above the hysteresis (0, ideal sensor) re-arms
        elif armed:  # the first contact from outside
            c = controller.switch(measured, c)  # eq. (6) at the measured heading
            switches.append(k)
            armed, braking, peak = False, math.copysign(1.0, v_held), d
        else:  # contacts are ignored while the wheels reverse, then while the reading rises
            assert braking or d > peak, "the reference takes only a first contact"
            peak = d
        v, omega = controller.command(measured, c)
        command = v
        left = right = 0.0
        sent = omega
        if drive is not None:
            r, b = drive.wheel_radius, drive.track_width
            left, right = (v - omega * b / 2) / r, (v + omega * b / 2) / r
            scale = min(1.0, drive.max_wheel_speed / max(abs(left), abs(right)))
            left, right = left * scale, right * scale
            step = drive.max_wheel_acceleration * period
            change = max(abs(left - wheels[0]), abs(right - wheels[1]))
            if change > step:  # both wheels' change scaled by one factor
                f = step / change
                left, right = (
                    wheels[0] + f * (left - wheels[0]),
                    wheels[1] + f * (right - wheels[1]),
                )
            limited += scale < 1.0 or change > step
            wheels = (left, right)
            sent = r * (right - left) / b  # the turn sent, which the filter predicts with
            ground_left, ground_right = left * (1 + slip.bias), right * (1 + slip.bias)
            v, omega = r * (ground_left + ground_right) / 2, r * (ground_right - ground_left) / b
        if braking and (v * braking <= 0.0 or command * braking > 0.0):
            braking = 0.0  # the reversal has taken effect
        v_held = v
        for name, value in zip(
            ("t", "x", "y", "theta", "v", "omega", "d", "left", "right"),
            (k * period, x, y, theta, v, omega, d, left, right),
            strict=True,
        ):
            rows[name].append(value)
        if dense and scenario.regions:
            turned = theta + omega * period * fractions
            along_x = x + v / omega * (np.sin(turned) - math.sin(theta))
            along_y = y + v / omega * (math.cos(theta) - np.cos(turned))
            lowest = min(lowest, float(clearance(along_x, along_y).min()))
        new_theta = theta + omega * period
        x += v / omega * (math.sin(new_theta) - math.sin(theta)) + drift[0] * period
        y += v / omega * (math.cos(theta) - math.cos(new_theta)) + drift[1] * period
        theta = new_theta
        path_length += abs(v) * period
        k += 1
    rows_array = {name: np.array(values) for name, values in rows.items()}
    return {
        **rows_array,
        "final": (x, y, theta),
        "steps": k,
        "switches": switches,
        "limited": limited,
        "ending": ending,
        "path_length": path_length,
        "lowest": lowest,
    }


def simulate_by(scenario: Scenario, python_steps: bool):
    """The sampled run, with ``python_steps`` every single step by ``step()`` (the reference)
    instead of the compiled loop."""
    run = sampled.SampledRun(scenario, None)
    run.compiled = not python_steps
    return run.run()


def per_sample_rows(run) -> dict[str, np.ndarray]:
    """The engine's rows, one per sample: at a switch the second row of its time (what was
    applied over the period after it), without the final row (the state after the last)."""
    last_of_time = np.append(run.t[1:] != run.t[:-1], True)
    last_of_time[-1] = False
    rows = {
        "t": run.t,
        "x": run.x,
        "y": run.y,
        "theta": run.theta,
        "v": run.u1,
        "omega": run.u2,
        "d": run.clearance,
    }
    if run.wheel_left is not None:
        rows["left"], rows["right"] = run.wheel_left, run.wheel_right
    if run.heading_reading is not None:
        rows["reading"], rows["estimate"] = run.heading_reading, run.heading_estimate
    return {name: values[last_of_time] for name, values in rows.items()}


def assert_same_run(run, reference: dict) -> None:
    rows = per_sample_rows(run)
    assert len(rows["t"]) == reference["steps"] == run.steps
    assert [round(e.t * run.scenario.settings.rate) for e in run.events] == reference["switches"]
    np.testing.assert_allclose(rows["t"], reference["t"], rtol=1e-12, atol=1e-12)
    for name in ("x", "y", "d"):
        np.testing.assert_allclose(rows[name], reference[name], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows["theta"], reference["theta"], rtol=0, atol=1e-12)
    speeds = ("v", "omega", "left", "right") if "left" in rows else ("v", "omega")
    for name in speeds:
        np.testing.assert_allclose(rows[name], reference[name], rtol=1e-9, atol=1e-9)
    x, y, theta = reference["final"]
    assert math.hypot(run.final_x - x, run.final_y - y) < 1e-9
    assert run.final_theta == pytest.approx(theta, abs=1e-12)
    assert run.path_length == pytest.approx(reference["path_length"], rel=1e-9)
    if "reading" in rows:
        for name in ("reading", "estimate"):
            np.testing.assert_allclose(rows[name], reference[name], rtol=0, atol=1e-12)


# -- wheel limits acting inside a stretch of free samples -----------------------------------------


def first_wheel_speeds(drive: DifferentialDrive) -> tuple[float, float]:
    """The wheel speeds the first command asks for (the robot starts at rest)."""
    scenario = paper_fast()
    start = scenario.start
    coefficients = scenario.controller.fit(start.x, start.y, start.theta)
    v, omega = scenario.controller.command(start.theta, coefficients)
    spin = omega * drive.track_width / 2
    return (v - spin) / drive.wheel_radius, (v + spin) / drive.wheel_radius


def limited_run(case: str) -> Scenario:
    """A robot whose wheel limits act on some samples and not on others."""
    drive, noise = limited_drive(case)
    scenario = paper_fast(drive=drive, sensors=Sensors(heading=HeadingSensor(noise=noise)))
    if case == "start":
        return scenario
    # The noisy runs up to theta = 0.02 (2.6 s, 800 samples, half of them limited, each a
    # single step); mirrored in the x axis, the robot turns the other way, and its left wheel
    # is the faster instead of the right.
    scenario = scenario.replace_settings(theta_stop=0.02)
    if case.endswith("mirrored"):
        start = scenario.start
        scenario = dataclasses.replace(
            scenario,
            start=Pose(start.x, -start.y, -start.theta),
            regions=(Circle(REGION.x, -REGION.y, REGION.radius),),
        )
    return scenario


def limited_drive(case: str) -> tuple[DifferentialDrive, float]:
    """A drive whose limits act on some samples and not on others, and the heading noise."""
    if case == "start":
        # From rest the wheels are asked for 766.1 and 765.6 rad/s: an acceleration limit
        # between the two (per sample) limits the first wheel, not the second; later the wheels
        # change by less than 3e4 rad/s^2 except at the switch.
        drive = DifferentialDrive(0.105, 0.015)
        left, right = first_wheel_speeds(drive)
        return dataclasses.replace(drive, max_wheel_acceleration=RATE * (left + right) / 2), 0.0
    # A wide robot (its wheels differ by about 1 rad/s) with a noisy heading sensor: both
    # limits act on about half the samples, at random.
    drive = DifferentialDrive(0.105, 0.5, max_wheel_speed=900.0, max_wheel_acceleration=400.0)
    if case.startswith("speed"):
        return dataclasses.replace(drive, max_wheel_acceleration=math.inf), 0.05
    return drive, 0.05


@pytest.mark.parametrize("case", ["start", "noisy", "noisy mirrored", "speed"])
def test_wheel_limits_hold_at_every_sample_and_the_run_is_the_per_sample_loop(case) -> None:
    scenario = limited_run(case)
    drive = scenario.drive
    assert drive is not None
    run = simulate(scenario)
    reference = per_sample(scenario, dense=40)
    assert reference["limited"] and reference["switches"]  # the limits act; one switch
    rows = per_sample_rows(run)
    left, right = rows["left"], rows["right"]
    # The documented limits, sample by sample (rounding of the scale factor aside).
    assert np.abs(np.concatenate([left, right])).max() <= drive.max_wheel_speed * (1 + 1e-12)
    step = drive.max_wheel_acceleration / RATE
    change = np.maximum(np.abs(np.diff(left, prepend=0.0)), np.abs(np.diff(right, prepend=0.0)))
    assert change.max() <= step * (1 + 1e-12)
    assert_same_run(run, reference)
    assert run.saturated_fraction == pytest.approx(reference["limited"] / reference["steps"])
    # The lowest clearance: within the depth tolerance below the densely sampled minimum, and
    # no lower than the minimum over the arcs (which lies within a sampling step of the dense).
    tolerance = scenario.settings.depth_tolerance
    spacing = float(np.abs(reference["v"]).max()) / RATE / 39
    assert reference["lowest"] - spacing <= run.min_clearance <= reference["lowest"] + tolerance


@pytest.mark.parametrize("python_steps", [False, True], ids=["compiled", "python"])
def test_a_slipping_robot_that_switches_is_the_per_sample_loop(python_steps) -> None:
    """With wheel slip every sample is a single step: those of the compiled loop, and Python's
    for the contact, its switch and the reversal of the wheels after it (or all Python's)."""
    scenario = paper_fast(
        drive=DifferentialDrive(0.105, 0.5), disturbances=Disturbances(slip=Slip(bias=0.01))
    ).replace_settings(theta_stop=0.02)
    reference = per_sample(scenario)
    assert reference["switches"]
    assert_same_run(simulate_by(scenario, python_steps), reference)


# -- the time limit -------------------------------------------------------------------------------


def held_off(rate: float, **changes) -> Scenario:
    """A heading sensor biased by -0.01 rad drives the measured heading to 0, so the true one to
    +0.01: it never reaches theta_stop, and the run ends at the time limit."""
    scenario = paper_fast(regions=(), sensors=Sensors(heading=HeadingSensor(bias=-0.01)))
    return dataclasses.replace(scenario, **changes).replace_settings(rate=rate)


def time_limit_cases() -> dict[str, Scenario]:
    wide = DifferentialDrive(0.105, 0.5)
    every_sample_limited = dataclasses.replace(wide, max_wheel_acceleration=1e-3)
    return {
        # Free samples only: the run goes by chunks (the ideal time, 9.903 s, is 990.3 samples).
        "chunks": held_off(100.0),
        # Every sample an event (an acceleration limit that always acts): single steps only.
        "steps": held_off(20.0, drive=every_sample_limited),
        # A kick 10 samples before the limit: the chunk after it starts short of the limit.
        "kick": held_off(100.0, disturbances=Disturbances(kicks=(Kick(99.0, dx=1e-3),))),
        # Wheel slip: every sample a step, without chunks (engines/stretches.py).
        "slip": held_off(20.0, drive=wide, disturbances=Disturbances(slip=Slip(bias=0.01))),
        # The ideal time is a fifth of a sample: the limit counts it as one.
        "short": held_off(20.0, start=Pose(1.5, -5.0, 1.01e-4)),
    }


@pytest.mark.parametrize("case", time_limit_cases())
def test_the_time_limit_falls_on_its_documented_sample(case) -> None:
    scenario = time_limit_cases()[case]
    run = simulate(scenario)
    assert run.status == "time_limit"
    assert run.steps == time_limit_steps(scenario)
    assert run.final_t == pytest.approx(run.steps / scenario.settings.rate, rel=1e-12)
    assert run.t[-1] == run.final_t


# -- a drift: the whole path moves by the drift's displacement ------------------------------------


@pytest.mark.parametrize("way", ["chunks", "steps", "python steps"])
def test_a_drift_moves_every_sample_by_its_velocity_times_the_time(way) -> None:
    """Without regions and feedback the controller reads only the heading, so a constant drift
    (world frame, goal at the origin) moves each sample by ``drift t`` and changes nothing else.
    With wheel slip every sample is a single step (the compiled loop's, or ``step()``'s),
    without it the run goes by chunks."""
    changes: dict = {"regions": ()}
    stepwise, python_steps = way != "chunks", way == "python steps"
    if stepwise:
        changes["drive"] = DifferentialDrive(0.105, 0.5)
        changes["disturbances"] = Disturbances(slip=Slip(bias=0.01))
    free = simulate_by(paper_fast(**changes).replace_settings(rate=50.0), python_steps)
    drift = (3e-3, -2e-3)
    disturbances = changes.get("disturbances", Disturbances())
    drifting_scenario = paper_fast(
        **{**changes, "disturbances": dataclasses.replace(disturbances, drift=drift)}
    )
    drifting = simulate_by(drifting_scenario.replace_settings(rate=50.0), python_steps)
    assert drifting.steps == free.steps and len(drifting.t) == len(free.t)
    np.testing.assert_allclose(drifting.x - free.x, drift[0] * free.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(drifting.y - free.y, drift[1] * free.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(drifting.theta, free.theta, rtol=0, atol=1e-14)


# -- the goal's frame -----------------------------------------------------------------------------

GOAL = Goal(2.0, 1.0, 0.7)


def by_hand_to_goal(x: float, y: float) -> tuple[float, float]:
    """World to goal frame: the goal's axes are (cos g, sin g) and (-sin g, cos g)."""
    c, s = math.cos(GOAL.theta), math.sin(GOAL.theta)
    return c * (x - GOAL.x) + s * (y - GOAL.y), -s * (x - GOAL.x) + c * (y - GOAL.y)


def test_a_goal_pose_is_the_run_set_up_by_hand_in_the_goal_frame() -> None:
    """Headings of the rows, of the switches and of the end, with a goal heading of 0.7 rad: the
    world heading is the goal-frame heading plus 0.7."""
    local = paper_fast().replace_settings(rate=100.0)
    start = local.start
    c, s = math.cos(GOAL.theta), math.sin(GOAL.theta)
    world_start = Pose(GOAL.x + c * start.x - s * start.y, GOAL.y + s * start.x + c * start.y,
                       start.theta + GOAL.theta)  # fmt: skip
    cx, cy = GOAL.x + c * REGION.x - s * REGION.y, GOAL.y + s * REGION.x + c * REGION.y
    world = dataclasses.replace(
        local, start=world_start, goal=GOAL, regions=(Circle(cx, cy, REGION.radius),)
    )
    assert by_hand_to_goal(cx, cy) == pytest.approx((REGION.x, REGION.y), abs=1e-12)
    in_goal_frame, in_world = simulate(local), simulate(world)
    assert in_world.switches == in_goal_frame.switches == 1
    np.testing.assert_allclose(in_world.theta, in_goal_frame.theta + GOAL.theta, atol=1e-12)
    assert in_world.events[0].theta == pytest.approx(in_goal_frame.events[0].theta + GOAL.theta)
    assert in_world.final_theta == pytest.approx(in_goal_frame.final_theta + GOAL.theta)


# -- progress -------------------------------------------------------------------------------------


def reported(scenario: Scenario) -> list[float]:
    fractions: list[float] = []
    sampled.simulate_sampled(scenario, fractions.append)
    return fractions


def test_progress_is_the_fraction_of_the_ideal_time_covered_in_whole_samples() -> None:
    """docs: progress is told the fraction of the ideal controller's time covered; before the
    end that is a whole number of samples, and the run reports several of them."""
    scenario = held_off(100.0)  # runs on past the ideal time: 9,911 samples, by chunks
    fractions = reported(scenario)
    ideal_samples = ideal_time(scenario) * scenario.settings.rate
    before_the_end = [f for f in fractions if f < 1.0]
    assert len(before_the_end) >= 3
    samples = np.array(before_the_end) * ideal_samples
    np.testing.assert_allclose(samples, np.rint(samples), rtol=0, atol=1e-6)
    assert fractions[-1] == 1.0


@pytest.mark.parametrize("python_steps", [False, True], ids=["compiled", "python"])
def test_progress_of_a_run_of_single_steps_is_reported_throughout(
    monkeypatch, python_steps
) -> None:
    """With wheel slip every sample is a step (the compiled loop's, or all step()'s); progress
    is still told every MAX_CHUNK samples (here 16, so that a short run shows it), not only at
    the start: the fraction of the ideal time covered in a whole number of such stretches."""
    monkeypatch.setattr(stretches, "MAX_CHUNK", 16)
    scenario = paper_fast(
        regions=(),
        drive=DifferentialDrive(0.105, 0.5),
        disturbances=Disturbances(slip=Slip(bias=0.01)),
    ).replace_settings(rate=20.0)  # 198 samples
    fractions: list[float] = []
    run = sampled.SampledRun(scenario, fractions.append)
    run.compiled = not python_steps
    run.run()
    assert any(0.5 < f < 1.0 for f in fractions)
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    covered = np.array([f for f in fractions if f < 1.0]) * ideal_time(scenario) * 20.0 / 16
    np.testing.assert_allclose(covered, np.rint(covered), rtol=0, atol=1e-9)


# -- the lowest clearance between the samples of single steps -------------------------------------


def between_samples(dip: float, radius: float, where: float) -> Scenario:
    """The paper's robot at a = -0.01 and 0.2 Hz (arcs of 2 m), with wheel slip (every sample a
    single step), and a circle placed by hand beside its first arc: at the fraction ``where`` of
    the arc its clearance is ``dip`` (negative: the arc crosses it between two samples)."""
    scenario = paper_fast(
        regions=(),
        controller=BesselController(a=-0.01, beta=-5.0),
        drive=DifferentialDrive(0.105, 0.5),
        disturbances=Disturbances(slip=Slip(bias=0.01)),
    ).replace_settings(rate=0.2)
    free = per_sample(scenario)
    x, y, theta, v, omega = (free[name][0] for name in ("x", "y", "theta", "v", "omega"))
    turned = theta + omega * 5.0 * where
    px = x + v / omega * (math.sin(turned) - math.sin(theta))
    py = y + v / omega * (math.cos(theta) - math.cos(turned))
    # To the right of the arc, whose heading there is `turned`.
    centre = (px + math.sin(turned) * (dip + radius), py - math.cos(turned) * (dip + radius))
    return dataclasses.replace(scenario, regions=(Circle(*centre, radius),))


@pytest.mark.parametrize(
    ("dip", "radius", "where"),
    [
        # Crossed 0.1 m deep a fifth along the arc: the ends 0.15 m and 1.33 m outside.
        (-0.1, 0.3, 0.2),
        # Passed at 3.5 m mid-arc, its ends 3.60 m away: a dip of 0.1 m between two samples
        # whose bound (d_a + d_b - |v| T) / 2 = 2.6 m is positive.
        (3.5, 0.5, 0.5),
        # Passed at 0.8 m mid-arc, its ends about 1.14 m away: the bound is small but positive
        # (0.14 m), far below the lowest sample.
        (0.8, 0.5, 0.5),
    ],
)
@pytest.mark.parametrize("python_steps", [False, True], ids=["compiled", "python"])
def test_the_lowest_clearance_between_the_samples_of_single_steps(
    dip, radius, where, python_steps
) -> None:
    scenario = between_samples(dip, radius, where)
    reference = per_sample(scenario, dense=2001)
    assert reference["lowest"] == pytest.approx(dip, abs=1e-6)  # the circle where it was put
    assert reference["d"].min() > dip + 0.05  # no sample sees the dip, none is in contact
    run = simulate_by(scenario, python_steps)
    assert run.switches == 0 and run.steps == reference["steps"]
    assert run.min_clearance == pytest.approx(dip, abs=1e-6)


# -- the end -------------------------------------------------------------------------------------


def test_the_run_ends_at_the_first_sample_within_theta_stop() -> None:
    """Without regions and noise the heading is theta0 (1 + a T)^k exactly (zero-order hold of
    u2 = a theta): the run ends at the first k with |theta_k| <= theta_stop."""
    for rate in (100.0, 300.0, 1000.0):
        scenario = paper_fast(regions=()).replace_settings(rate=rate)
        a, theta0 = scenario.controller.a, scenario.start.theta
        k = math.ceil(math.log(scenario.settings.theta_stop / theta0) / math.log1p(a / rate))
        assert abs(theta0 * (1 + a / rate) ** k) <= 1e-4 < abs(theta0 * (1 + a / rate) ** (k - 1))
        run = simulate(scenario)
        assert run.steps == k and run.final_t == pytest.approx(k / rate, rel=1e-12)


def test_a_kick_due_at_the_sample_the_run_ends_is_not_taken() -> None:
    """The run ends at the first k with |theta_k| <= theta_stop (k by hand, as above), before
    sample k's sensors and disturbances: a kick scheduled at that very sample never happens."""
    for rate in (100.0, 300.0):
        free = paper_fast(regions=()).replace_settings(rate=rate)
        a, theta0 = free.controller.a, free.start.theta
        k = math.ceil(math.log(free.settings.theta_stop / theta0) / math.log1p(a / rate))
        kicked = dataclasses.replace(
            free, disturbances=Disturbances(kicks=(Kick(k / rate, dx=0.5, dtheta=0.5),))
        )
        run = simulate(kicked)
        assert run.steps == k and run.status in ("converged", "stopped")
        assert run.final_theta == pytest.approx(theta0 * (1 + a / rate) ** k, abs=1e-12)


def test_a_state_out_of_range_ends_the_run_on_the_last_finite_state() -> None:
    """A kick of 1e200 m at t = 5 s (a disturbance taken by a single step between chunks)
    throws the state out of double precision's range: the run ends precision_lost on the state
    just before it, which is the unkicked run's sample at 5 s (docs/hardware.md)."""
    rate = 50.0
    free = simulate(paper_fast(regions=()).replace_settings(rate=rate))
    kicked = paper_fast(regions=(), disturbances=Disturbances(kicks=(Kick(5.0, dx=1e200),)))
    run = simulate(kicked.replace_settings(rate=rate))
    assert run.status == "precision_lost"
    assert run.steps == 250 and run.final_t == pytest.approx(5.0, rel=1e-12)
    at_five = int(np.flatnonzero(np.isclose(free.t, 5.0))[0])
    assert run.final_x == pytest.approx(free.x[at_five], abs=1e-12)
    assert run.final_y == pytest.approx(free.y[at_five], abs=1e-12)
    assert run.final_theta == pytest.approx(free.theta[at_five], abs=1e-15)
    assert np.all(np.isfinite(run.x)) and run.t[-1] == run.final_t


# -- the heading filter ---------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["chunks", "limited"])
def test_a_filtered_heading_is_the_kalman_recursion_run_sample_by_sample(case) -> None:
    """With ``filter = "kalman"`` the controller commands and switches at the filter's estimate:
    the engine (stretches as arrays, and single steps where the wheel limits act) against the
    per-sample loop running the filter's recursion, readings and estimates included."""
    heading = HeadingSensor(noise=0.05, bias=0.004, filter="kalman", process_noise=0.3)
    changes: dict = {"sensors": Sensors(heading=heading)}
    if case == "limited":
        changes["drive"] = limited_drive("noisy")[0]
    scenario = paper_fast(**changes).replace_settings(theta_stop=0.02)
    run = simulate(scenario)
    reference = per_sample(scenario)
    assert reference["switches"] and (case == "chunks" or reference["limited"])
    assert_same_run(run, reference)


def test_the_filtered_headings_are_reported_in_the_world_frame() -> None:
    """Without noise the filter's estimate is the reading, ``theta + bias``; with a goal heading
    of 0.7 rad both are world headings, as ``theta`` is (the final row has no reading)."""
    bias = 0.01
    heading = HeadingSensor(bias=bias, filter="kalman")
    scenario = paper_fast(regions=(), goal=GOAL, sensors=Sensors(heading=heading))
    run = simulate(scenario.replace_settings(rate=100.0))
    assert run.heading_reading is not None and run.heading_estimate is not None
    for reported_heading in (run.heading_reading, run.heading_estimate):
        np.testing.assert_allclose(reported_heading[:-1], run.theta[:-1] + bias, atol=1e-12)
        assert math.isnan(reported_heading[-1])


def test_a_chunk_that_leaves_the_range_ends_the_run_on_its_start() -> None:
    """A drift of 1e200 m/s moves the robot beyond double precision's range (1e100, the
    documented bound) within the first chunk of samples: the run ends precision_lost on the last
    state kept, the start (docs/hardware.md)."""
    drifting = paper_fast(regions=(), disturbances=Disturbances(drift=(1e200, 0.0)))
    run = simulate(drifting.replace_settings(rate=50.0))
    start = drifting.start
    assert run.status == "precision_lost" and run.steps == 0
    assert (run.final_x, run.final_y, run.final_theta) == (start.x, start.y, start.theta)
    assert run.t.tolist() == [0.0] and run.path_length == 0.0


def test_a_switch_has_rows_before_and_after_it_whatever_the_output_stride() -> None:
    """At a switch the rows hold what was applied up to it (old segment) and from it (new
    segment), both at its time, even when the samples kept for output (one in ``stride``) do
    not include that sample."""
    scenario = paper_fast().replace_settings(samples=40)  # one row in about 50 samples
    run = simulate(scenario)
    stride = math.ceil(ideal_time(scenario) * RATE) // 40
    assert run.switches >= 1 and stride > 1
    for index, event in enumerate(run.events):
        assert round(event.t * RATE) % stride  # not a sample kept for output anyway
        assert run.segment[run.t == event.t].tolist() == [index, index + 1]
