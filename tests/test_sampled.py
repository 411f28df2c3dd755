"""The sampled engine: against the analytic engine, against a plain per-step loop, its bounds."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from besselnav import (
    BesselController,
    Circle,
    Pose,
    Scenario,
    SimulationSettings,
    load_scenario,
    simulate,
)
from besselnav._validation import ParameterError
from besselnav.core.drive import DifferentialDrive
from besselnav.core.sensors import (
    DISTANCE_STREAM,
    DROPOUT_STREAM,
    HEADING_STREAM,
    DistanceSensor,
    HeadingSensor,
    SampleNoise,
    Sensors,
)
from besselnav.engines import check, sampled, stretches
from besselnav.engines.forward_speed import ForwardSpeed
from helpers import examples

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))
PAPER_REGION = Circle(0.3, -1.2, 0.3)


def fast_paper(**controller: float) -> Scenario:
    """The paper's example with a = -1: the same path, travelled 10^4 times faster.

    The sampled system depends on the rate only through ``a T`` (and the speeds scale with ``a``),
    so rates here stand for rates 10^4 times lower with the paper's ``a = -0.0001``.
    """
    gains = {"a": -1.0, "beta": -5.0, **controller}
    return Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=BesselController(**gains),
        regions=(PAPER_REGION,),
    )


def sampled_run(scenario: Scenario, rate: float, every_sample: bool = False, **changes):
    """The scenario with the sampled engine; ``every_sample`` keeps one output row per sample."""
    if every_sample:
        nominal = math.log(scenario.settings.theta_stop / abs(scenario.start.theta)) / (
            scenario.controller.a
        )
        changes["samples"] = math.ceil(nominal * rate) + 10
    return simulate(scenario.replace_settings(engine="sampled", rate=rate, **changes))


# -- the forward speed as a power series ----------------------------------------------------------


@pytest.mark.parametrize("basis", ["bessel", "small-angle", "polynomial"])
def test_forward_speed_series_matches_the_basis(basis) -> None:
    rng = np.random.default_rng(7)
    for terms in (3, 4, 6):
        controller = BesselController(a=-0.3, terms=terms, basis=basis)
        for scale in (1.0, 1e6):  # switches make the coefficients large
            coefficients = scale * rng.normal(size=terms)
            speed = ForwardSpeed(controller, coefficients)
            theta = np.concatenate(
                [rng.uniform(-3.9, 3.9, 400), np.geomspace(1e-12, 1.0, 50), [0.0, 4.5, -6.0]]
            )
            expected = controller.forward_speed(theta, coefficients)
            # Rounding scale: the terms' magnitudes, sum_i |a C_i H_i(theta) / a|.
            row = controller.basis.velocity_row(theta, terms)
            scale_of_terms = np.abs(controller.a) * (np.abs(row) @ np.abs(coefficients))
            np.testing.assert_array_less(
                np.abs(speed(theta) - expected), 1e-14 * scale_of_terms + 1e-300
            )
            scalars = np.array([speed.scalar(float(t)) for t in theta[:60]])
            np.testing.assert_array_less(
                np.abs(scalars - expected[:60]), 1e-14 * scale_of_terms[:60] + 1e-300
            )


# -- convergence to the analytic engine -----------------------------------------------------------


def _order(periods: list[float], errors: list[float]) -> float:
    return float(np.polyfit(np.log(periods), np.log(errors), 1)[0])


def test_noise_free_sampled_engine_converges_to_the_analytic_one_at_first_order() -> None:
    """Switch position, switch heading and final position, with the sample period halved 5 times.

    The sampled switch happens at the first sample inside the region, whose lag behind the true hit
    varies between 0 and one period with the rate: a sawtooth that hides the trend.  Rates are
    therefore chosen so that the ideal hit time falls half-way between two samples at every rate,
    ``rate = (n + 1/2) / t_hit``; the errors are then smooth in the period and the fitted order is
    the true one.
    """
    scenario = fast_paper()
    ideal = simulate(scenario)
    assert ideal.engine == "analytic" and ideal.switches == 1
    hit = ideal.events[0]
    periods, position_errors, heading_errors, final_errors = [], [], [], []
    for n in (64, 128, 256, 512, 1024, 2048):
        rate = (n + 0.5) / hit.t
        run = sampled_run(scenario, rate)
        assert run.switches == 1 and run.status in ("converged", "stopped")
        event = run.events[0]
        periods.append(1.0 / rate)
        position_errors.append(math.hypot(event.x - hit.x, event.y - hit.y))
        heading_errors.append(abs(event.theta - hit.theta))
        # The ideal path at the heading the sampled run ended with (eq. 1 with the ideal C).
        end = scenario.controller.position(run.final_theta, ideal.coefficients[-1])
        final_errors.append(math.hypot(run.final_x - end[0], run.final_y - end[1]))
    for errors in (position_errors, heading_errors, final_errors):
        assert all(b < a for a, b in itertools.pairwise(errors))
        assert _order(periods, errors) == pytest.approx(1.0, abs=0.05)
    # First order with a constant that does not drift: the last halving halves the error.
    assert final_errors[-2] / final_errors[-1] == pytest.approx(2.0, rel=0.02)


def test_without_regions_the_final_position_converges_at_first_order() -> None:
    scenario = dataclasses.replace(fast_paper(), regions=())
    ideal = simulate(scenario)
    periods, errors = [], []
    for rate in (100.0, 300.0, 1000.0, 3000.0, 10000.0):
        run = sampled_run(scenario, rate)
        end = scenario.controller.position(run.final_theta, ideal.coefficients[0])
        periods.append(1.0 / rate)
        errors.append(math.hypot(run.final_x - end[0], run.final_y - end[1]))
    assert _order(periods, errors) == pytest.approx(1.0, abs=0.03)


def test_sampled_headings_form_the_geometric_sequence() -> None:
    """Zero-order hold of u2 = a theta: theta_(k+1) = theta_k (1 + a T) exactly between switches."""
    run = sampled_run(fast_paper(), 200.0, every_sample=True)
    steps = np.rint(run.t * 200.0).astype(int)
    expected = 2.0 * (1.0 - 1.0 / 200.0) ** steps
    np.testing.assert_allclose(run.theta, expected, rtol=1e-12)
    assert abs(run.final_theta) <= 1e-4 < abs(run.final_theta) / (1.0 - 1.0 / 200.0)


# -- against a plain per-step loop ----------------------------------------------------------------


def per_step_reference(scenario: Scenario) -> dict:
    """The sampled engine's model written as the plainest loop: one sample at a time, scipy's
    Bessel functions, the arc as ``(v / omega) (sin theta' - sin theta, cos theta - cos theta')``.
    Goal at the origin with heading 0."""
    controller, settings = scenario.controller, scenario.settings
    distance, heading = scenario.sensors.distance, scenario.sensors.heading
    drive, period = scenario.drive, 1.0 / settings.rate
    noise = {
        "heading": SampleNoise(settings.seed, HEADING_STREAM),
        "distance": SampleNoise(settings.seed, DISTANCE_STREAM),
        "dropout": SampleNoise(settings.seed, DROPOUT_STREAM, uniform=True),
    }
    x, y, theta = scenario.start.x, scenario.start.y, scenario.start.theta
    c = controller.fit(x, y, theta)
    wheels, switches, limited, k, ending = (0.0, 0.0), [], 0, 0, "stop"
    # The contact rule (docs/hardware.md), as its description reads.
    h = distance.hysteresis
    armed, braking, peak, floor, reversed_at, v_held = True, 0.0, -math.inf, math.inf, -2, 0.0
    while abs(theta) > settings.theta_stop:
        measured = theta + heading.bias + heading.noise * noise["heading"].draws(k, 1)[0]
        true = min(float(r.clearance([x, y])) for r in scenario.regions)
        reading = true + distance.bias + distance.noise * noise["distance"].draws(k, 1)[0]
        if reading > distance.max_range:
            reading = math.inf
        if noise["dropout"].draws(k, 1)[0] < distance.dropout:
            reading = math.nan
        switch = False
        if braking:  # contacts are ignored until the reversal takes effect
            if not math.isnan(reading):
                floor, peak = min(floor, reading), reading
        elif armed and reading <= 0.0:  # first contact, from outside
            switch, floor = True, reading
        elif not armed and reading > h:
            armed = True
        elif not armed and reading <= 0.0 and reading <= peak - h:  # still approaching
            if k == reversed_at + 1 or reading < floor - h:
                ending = "zeno"
                break
            switch = True
        elif not armed and not math.isnan(reading):
            peak = max(peak, reading)
        if switch:
            c = controller.switch(measured, c)  # eq. (6) at the measured heading
            switches.append(k)
            armed, braking = False, (1.0 if v_held >= 0.0 else -1.0)
            floor, peak = min(floor, reading), reading
        v, omega = controller.command(measured, c)
        command = v
        if drive is not None:
            r, b = drive.wheel_diameter / 2, drive.track_width
            left, right = (v - omega * b / 2) / r, (v + omega * b / 2) / r
            fastest = max(abs(left), abs(right))
            scale = min(1.0, drive.max_wheel_speed / fastest)
            left, right = left * scale, right * scale
            step = drive.max_wheel_acceleration * period
            change = max(abs(left - wheels[0]), abs(right - wheels[1]))
            if change > step:
                f = step / change
                left, right = (
                    wheels[0] + f * (left - wheels[0]),
                    wheels[1] + f * (right - wheels[1]),
                )
            limited += scale < 1.0 or change > step
            wheels = (left, right)
            v, omega = r * (left + right) / 2, r * (right - left) / b
        if braking and (v * braking <= 0.0 or command * braking > 0.0):
            braking, reversed_at = 0.0, k
        v_held = v
        new_theta = theta + omega * period
        x += v / omega * (math.sin(new_theta) - math.sin(theta))
        y += v / omega * (math.cos(theta) - math.cos(new_theta))
        theta = new_theta
        k += 1
    return {
        "x": x,
        "y": y,
        "theta": theta,
        "switches": switches,
        "steps": k,
        "limited": limited,
        "ending": ending,
    }


def noisy_hardware(seed: int = 3) -> Scenario:
    base = fast_paper(beta=-3.0)
    return dataclasses.replace(
        base,
        drive=DifferentialDrive(0.105, 0.015, max_wheel_speed=400.0, max_wheel_acceleration=4e4),
        sensors=Sensors(
            DistanceSensor(noise=0.002, bias=0.001, max_range=3.0, dropout=0.3),
            HeadingSensor(noise=0.002, bias=0.0005),
        ),
        settings=SimulationSettings(engine="sampled", rate=300.0, seed=seed),
    )


def test_the_engine_is_the_plain_per_step_loop_with_noise_and_wheel_limits() -> None:
    scenario = noisy_hardware()
    reference = per_step_reference(scenario)
    run = simulate(scenario)
    assert reference["limited"] > 5 and len(reference["switches"]) >= 1  # the test tests something
    assert [round(e.t * 300.0) for e in run.events] == reference["switches"]
    assert run.steps == reference["steps"]
    assert run.saturated_fraction == pytest.approx(reference["limited"] / reference["steps"])
    assert math.hypot(run.final_x - reference["x"], run.final_y - reference["y"]) < 1e-9
    assert run.final_theta == pytest.approx(reference["theta"], abs=1e-12)


def test_chunk_sizes_do_not_change_the_result(monkeypatch) -> None:
    scenario = noisy_hardware(seed=11)
    default = simulate(scenario)
    monkeypatch.setattr(stretches, "MIN_CHUNK", 1)
    monkeypatch.setattr(stretches, "MAX_CHUNK", 7)
    small = simulate(scenario)
    assert [e.t for e in small.events] == [e.t for e in default.events]
    assert small.steps == default.steps
    assert math.hypot(small.final_x - default.final_x, small.final_y - default.final_y) < 1e-11
    assert small.min_clearance == pytest.approx(default.min_clearance, abs=1e-12)


# -- penetration ----------------------------------------------------------------------------------


def one_period_bound(run) -> float:
    """Largest distance travelled in one sample period on an arc that can reach into a region.

    From the output rows, one per sample when every sample is kept: at a switch the first of the
    two rows at the same time is the speed before it, so the last row of each time is the speed
    held over the arc that follows.  An arc of length ``l`` from clearance ``d_a`` to ``d_b``
    can reach into a region only if ``min(d_a, d_b) < l`` (the clearance is 1-Lipschitz).
    """
    period = 1.0 / run.scenario.settings.rate
    last_of_time = np.append(run.t[1:] != run.t[:-1], True)
    t, u1, d = run.t[last_of_time], run.u1[last_of_time], run.clearance[last_of_time]
    assert np.allclose(np.diff(t), period), "one row per sample expected"
    length = np.abs(u1[:-1]) * period
    near = np.minimum(d[:-1], d[1:]) < length
    return float(length[near].max()) if near.any() else 0.0


@pytest.mark.parametrize("example", EXAMPLES, ids=[p.stem for p in EXAMPLES])
@pytest.mark.parametrize("a_period", [0.01, 0.002])
def test_penetration_is_bounded_by_one_period_of_travel_in_every_example(example, a_period) -> None:
    scenario = load_scenario(example)
    if scenario.avoidance == "planned":
        # The bound is the paper's switching at a contact: the paper's mode of the same file.
        scenario = dataclasses.replace(scenario, avoidance="paper")
    run = sampled_run(scenario, -scenario.controller.a / a_period, every_sample=True)
    assert run.saturated_fraction in (None, 0.0)  # an acceleration limit would add its braking
    assert scenario.sensors.distance.bias == 0.0 and scenario.sensors.distance.noise == 0.0
    assert run.penetration <= one_period_bound(run) * (1 + 1e-9) + 1e-12


def circle_across_the_path(
    where: float, side: float, radius: float, depth: float, beta: float, bias: float = 0.0
) -> Scenario:
    """The paper's start with a = -1 and a circle across its ideal path at heading ``where``,
    reaching ``depth`` over the path, on the ``side`` (+1 left, -1 right) of it."""
    controller = BesselController(a=-1.0, beta=beta)
    c0 = controller.fit(1.5, -5.0, 2.0)
    point = controller.position(where, c0)
    tangent = controller.position(where + 1e-7, c0) - controller.position(where - 1e-7, c0)
    normal = side * np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    centre = point + normal * (radius - depth)
    return Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=controller,
        regions=(Circle(float(centre[0]), float(centre[1]), radius),),
        settings=SimulationSettings(max_switches=20),
        sensors=Sensors(DistanceSensor(bias=bias)),
    )


@pytest.mark.parametrize("beta", [-8.0, -5.0, -2.0, -1.0, -0.9, -0.5, -0.3, -0.1])
def test_a_robot_turned_back_into_a_region_switches_again_or_stops(beta) -> None:
    """The example hypothesis found, for every beta: the path after the second switch has a cusp
    that turns the robot back into the region.  It must switch again (and so stay within one
    period's travel of the boundary) or stop with ``zeno``; before the fix it drove 0.34 m in and
    ended ``stopped``, unaware.  The plain per-step loop agrees switch for switch."""
    scenario = circle_across_the_path(1.0, -1.0, 0.5, 0.25, beta)
    run = sampled_run(scenario, 64.0, every_sample=True)
    assert run.penetration <= one_period_bound(run) * (1 + 1e-9) + 1e-12
    reference = per_step_reference(
        scenario.replace_settings(engine="sampled", rate=64.0, max_switches=10**6)
    )
    switches = [round(e.t * 64.0) for e in run.events]
    assert switches == reference["switches"][: len(switches)]
    if run.status == "zeno":
        assert reference["ending"] == "zeno" and switches == reference["switches"]
        assert run.steps == reference["steps"]
    elif run.status == "max_switches":
        assert len(reference["switches"]) > 20
    else:  # theta_stop reached: the same end
        assert run.status in ("converged", "stopped") and reference["ending"] == "stop"
        assert math.hypot(run.final_x - reference["x"], run.final_y - reference["y"]) < 1e-9
    # What each beta does (the analytic engine's view: |beta| < 1 accumulates switches at a Zeno
    # point, which the sampled robot can follow only so far).
    if beta > -0.5:
        assert run.status == "zeno"


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    where=st.floats(0.2, 1.9),
    side=st.sampled_from([-1.0, 1.0]),
    radius=st.floats(0.02, 0.6),
    depth=st.floats(1e-4, 0.3),
    beta=st.floats(-8.0, -0.1),
    a_period=st.floats(1e-3, 0.05),
    bias=st.floats(-0.02, 0.02),
)
# Found by hypothesis: with |beta| < 1 the robot turned back into the region after a cusp and,
# not re-armed, drove 0.34 m in.
@example(where=1.0, side=-1.0, radius=0.5, depth=0.25, beta=-0.5, a_period=0.015625, bias=0.0)
def test_penetration_bound_holds_for_random_regions(
    where, side, radius, depth, beta, a_period, bias
) -> None:
    """A circle across the ideal path at heading ``where``, reaching ``depth`` over it."""
    scenario = circle_across_the_path(where, side, radius, depth, beta, bias)
    assume(float(scenario.regions[0].clearance([1.5, -5.0])) > 0.0)
    run = sampled_run(scenario, 1.0 / a_period, every_sample=True)
    # A reading that is long by `bias` sees the contact only once the robot is `bias` deep.
    assert run.penetration <= one_period_bound(run) * (1 + 1e-9) + max(bias, 0.0) + 1e-12


def test_penetration_with_a_noisy_sensor_is_bounded_by_travel_plus_the_sensor_error() -> None:
    scenario = dataclasses.replace(
        fast_paper(), sensors=Sensors(DistanceSensor(noise=0.004, bias=0.002))
    )
    for seed in range(6):
        run = sampled_run(scenario, 500.0, every_sample=True, seed=seed)
        errors = 0.002 + 0.004 * SampleNoise(seed, DISTANCE_STREAM).draws(0, run.steps)
        assert run.penetration <= one_period_bound(run) + max(errors.max(), 0.0) + 1e-12


def test_penetration_shrinks_with_the_rate_like_one_period() -> None:
    scenario = fast_paper()
    hit = simulate(scenario).events[0]
    depths, periods = [], []
    for n in (64, 256, 1024):
        rate = (n + 0.5) / hit.t  # same phase at every rate, as in the convergence test
        depths.append(sampled_run(scenario, rate).penetration)
        periods.append(1.0 / rate)
    assert _order(periods, depths) == pytest.approx(1.0, abs=0.05)


def test_a_region_crossed_between_two_samples_is_not_seen_but_its_depth_is_measured() -> None:
    """A small region across the path, inside one sample period: the robot's sensor never sees it
    (as on real hardware), and the penetration reported is the deepest point of the arc."""
    controller = BesselController(a=-1.0)
    c0 = controller.fit(1.5, -5.0, 2.0)
    point = controller.position(1.9, c0)
    tangent = controller.position(1.9 + 1e-7, c0) - controller.position(1.9 - 1e-7, c0)
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    centre = point + normal * (0.05 - 0.01)  # radius 5 cm, 1 cm across the ideal path
    region = Circle(float(centre[0]), float(centre[1]), 0.05)
    scenario = Scenario(start=Pose(1.5, -5.0, 2.0), controller=controller, regions=(region,))
    run = sampled_run(scenario, 20.0, every_sample=True)
    assert run.switches == 0 and run.clearance.min() > 0.0  # unseen
    assert run.penetration > 1e-3
    # Brute force: every arc, finely subdivided, by the arc's (v / omega) form.
    deepest = 0.0
    for j in range(len(run.t) - 1):
        tau = np.linspace(0.0, run.t[j + 1] - run.t[j], 20_001)
        x, y, theta, v, omega = (getattr(run, n)[j] for n in ("x", "y", "theta", "u1", "u2"))
        px = x + v / omega * (np.sin(theta + omega * tau) - np.sin(theta))
        py = y + v / omega * (np.cos(theta) - np.cos(theta + omega * tau))
        deepest = max(deepest, float(-region.clearance(np.stack([px, py], -1)).min()))
    step = float(np.max(np.abs(run.u1))) / 20.0 / 20_000  # brute force resolution, m
    assert run.penetration == pytest.approx(deepest, abs=step)
    assert run.penetration >= deepest - 1e-9  # never below a point actually reached


# -- sensors in the loop --------------------------------------------------------------------------


def noisy(seed: int) -> Scenario:
    return dataclasses.replace(
        fast_paper(),
        sensors=Sensors(
            DistanceSensor(noise=0.003, dropout=0.2), HeadingSensor(noise=0.001, bias=1e-5)
        ),
        settings=SimulationSettings(engine="sampled", rate=400.0, seed=seed),
    )


def test_same_seed_same_result_different_seeds_differ() -> None:
    first, again, other = simulate(noisy(5)), simulate(noisy(5)), simulate(noisy(6))
    for name in ("t", "x", "y", "theta", "u1", "u2", "clearance", "segment"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
    assert first.to_dict() == again.to_dict()
    assert (first.final_x, first.final_y) != (other.final_x, other.final_y)
    assert not np.array_equal(first.theta[: len(other.theta)], other.theta[: len(first.theta)])


def test_a_sensor_that_never_reads_never_switches() -> None:
    scenario = dataclasses.replace(fast_paper(), sensors=Sensors(DistanceSensor(dropout=1.0)))
    run = sampled_run(scenario, 1000.0)
    assert run.switches == 0
    ideal_free = simulate(dataclasses.replace(fast_paper(), regions=()))
    assert run.penetration > 0.2  # it drives through the region
    assert math.hypot(run.final_x - ideal_free.final_x, run.final_y - ideal_free.final_y) < 0.1


def test_out_of_range_readings_rearm_and_in_range_contacts_switch() -> None:
    short_range = dataclasses.replace(fast_paper(), sensors=Sensors(DistanceSensor(max_range=0.05)))
    ideal = sampled_run(fast_paper(), 1000.0)
    limited = sampled_run(short_range, 1000.0)
    assert limited.switches == ideal.switches == 1
    assert limited.events[0].t == ideal.events[0].t


def readings(run, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample numbers and the distance readings the sensor gave there (rebuilt from the noise)."""
    sensor, rate = run.scenario.sensors.distance, run.scenario.settings.rate
    last_of_time = np.append(run.t[1:] != run.t[:-1], True)
    samples = np.rint(run.t[last_of_time] * rate).astype(int)
    noise = SampleNoise(seed, DISTANCE_STREAM).draws(0, samples[-1] + 1)[samples]
    return samples, run.clearance[last_of_time] + sensor.bias + sensor.noise * noise


def test_hysteresis_stops_a_noisy_reading_from_switching_back_and_forth() -> None:
    """After a switch a robot with an acceleration limit brakes, reverses and leaves slowly, while
    the readings scatter around the boundary.  With a hysteresis of 0, a reading that the noise
    puts below the last one's peak looks like a new approach, and the robot switches again on the
    same contact (which multiplies the command by beta once more); with the default hysteresis (5
    standard deviations) it switches once."""
    runs = {}
    for hysteresis in (0.0, None):
        scenario = dataclasses.replace(
            fast_paper(),
            drive=DifferentialDrive(0.105, 0.015, max_wheel_acceleration=3e4),
            sensors=Sensors(DistanceSensor(noise=0.02, hysteresis=hysteresis)),
            settings=SimulationSettings(engine="sampled", rate=1000.0, seed=0, samples=20_000),
        )
        run = runs[hysteresis] = simulate(scenario)
        samples, reading = readings(run, seed=0)
        for event in run.events:
            assert reading[samples == round(event.t * 1000.0)][0] <= 0.0
    chattering, steady = runs[0.0], runs[None]
    assert steady.switches == 1
    assert chattering.switches >= 2
    # The second switch is on the same contact: the robot is within 3 sigma of the boundary.
    second = np.flatnonzero(np.isclose(chattering.t, chattering.events[1].t))[0]
    assert abs(chattering.clearance[second]) < 3 * 0.02


def test_a_heading_error_at_the_switch_moves_the_end_by_one_minus_beta_path_slopes() -> None:
    """eq. (6) solved at theta_m = theta + n places the new path through the old model's point at
    theta_m, X + S n (S = dX/dtheta = u1 / (a theta), eq. 2), with slope beta S there; the robot,
    at X with heading theta, follows that path shifted by (1 - beta) S n, and ends that far from
    the goal.  (The noise at all the other samples averages out.)"""
    hit = simulate(fast_paper()).events[0]
    slope = abs(hit.u1_before / (-1.0 * hit.theta))
    noiseless = sampled_run(fast_paper(), 20000.0)
    for seed in range(4):
        scenario = dataclasses.replace(
            fast_paper(), sensors=Sensors(heading=HeadingSensor(noise=1e-3))
        )
        run = sampled_run(scenario, 20000.0, seed=seed)
        at_switch = 1e-3 * SampleNoise(seed, HEADING_STREAM).draws(round(run.events[0].t * 2e4), 1)
        shift = math.hypot(run.final_x - noiseless.final_x, run.final_y - noiseless.final_y)
        assert shift == pytest.approx((1 - -5.0) * slope * abs(float(at_switch[0])), rel=0.1)


def test_a_biased_heading_sensor_ends_at_the_time_limit() -> None:
    """theta_m = theta + b drives theta_m -> 0, i.e. theta -> -b: the true heading never decays to
    theta_stop when ``-b`` has the sign of the start heading, while the position settles (the
    controller believes it has arrived).  With the other sign the heading passes through zero and
    the run ends there."""
    runs = {}
    for bias in (-0.01, 0.01):
        scenario = dataclasses.replace(
            fast_paper(), regions=(), sensors=Sensors(heading=HeadingSensor(bias=bias))
        )
        runs[bias] = sampled_run(scenario, 100.0)
    nominal = math.log(1e-4 / 2.0) / -1.0
    held = runs[-0.01]
    assert held.status == "time_limit"
    assert held.final_t == pytest.approx(sampled.TIME_LIMIT_FACTOR * nominal, rel=1e-3)
    assert held.final_theta == pytest.approx(0.01, abs=1e-12)
    assert runs[0.01].status in ("converged", "stopped") and runs[0.01].final_t < 2 * nominal


# -- bad input and the summary --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"rate": 0.0}, "rate: must be > 0"),
        ({"rate": -50.0}, "rate: must be > 0"),
        ({"rate": math.nan}, "rate: must be a finite number"),
        ({"rate": 0.5}, r"rate: must be > \|a\| = 1 Hz"),
        ({"seed": -1}, "seed: must be an integer >= 0"),
        ({"seed": 1.5}, "seed: must be an integer >= 0"),
    ],
)
def test_bad_settings_name_the_parameter(changes, message) -> None:
    # A field's own range at construction; the sampled engine's need (rate > |a|) when it runs.
    with pytest.raises(ParameterError, match=message):
        check(fast_paper().replace_settings(engine="sampled", **changes))


def test_sampled_summary_is_json_with_the_hardware_keys() -> None:
    scenario = dataclasses.replace(
        noisy_hardware(), settings=SimulationSettings(engine="sampled", rate=300.0)
    )
    run = simulate(scenario)
    summary = json.loads(json.dumps(run.to_dict(), allow_nan=False))
    assert summary["engine"] == "sampled" and summary["rate"] == 300.0
    assert summary["penetration"] == run.penetration > 0.0
    assert 0.0 < summary["saturated_fraction"] < 1.0
    assert summary["steps"] == run.steps and summary["seed"] == 0
    assert summary["sensors"]["distance"] == {
        "noise": 0.002,
        "bias": 0.001,
        "max_range": 3.0,
        "dropout": 0.3,
        "hysteresis": pytest.approx(0.01),
    }
    assert summary["drive"]["max_wheel_speed"] == 400.0
    # The other engines keep their schema.
    assert "penetration" not in simulate(fast_paper()).to_dict()


def test_progress_is_reported_in_order_up_to_one() -> None:
    fractions: list[float] = []
    simulate(fast_paper().replace_settings(engine="sampled", rate=500.0), progress=fractions.append)
    assert len(fractions) >= 2 and fractions == sorted(fractions) and fractions[-1] == 1.0


def test_the_other_bases_run_sampled() -> None:
    for basis in ("small-angle", "polynomial"):
        scenario = Scenario(
            start=Pose(1.5, -5.0, 2.0),
            controller=BesselController(a=-1.0, basis=basis),
            regions=(PAPER_REGION,),
            settings=SimulationSettings(engine="ode"),
        )
        ideal = simulate(scenario)
        run = sampled_run(scenario, 20000.0)
        assert run.switches == ideal.switches
        assert math.hypot(run.final_x - ideal.final_x, run.final_y - ideal.final_y) < 5e-3


def test_forward_speed_series_with_a_vanishing_first_coefficient() -> None:
    controller = BesselController(a=-0.5, terms=4)
    coefficients = np.array([0.0, 2.0, -1.0, 0.5])
    speed = ForwardSpeed(controller, coefficients)
    theta = np.concatenate([np.geomspace(1e-200, 3.9, 300), -np.geomspace(1e-9, 2.0, 30)])
    expected = controller.forward_speed(theta, coefficients)
    np.testing.assert_allclose(speed(theta), expected, rtol=1e-13, atol=0.0)
    for t in (1e-150, 1e-8, 0.3, -1.7, 3.5):
        assert speed.scalar(t) == pytest.approx(
            float(controller.forward_speed(t, coefficients)), rel=1e-13
        )
