"""The heading observer (issue #14, item 5): a Kalman filter of the measured heading.

References independent of the engine's code: the Riccati recursion written out (for the closed-form
gains), a plain loop of the error recurrence (for the stretch computation), a per-step loop of the
filter and the unicycle (for the engine), the unfiltered run (without noise), the heading sensor's
own draws (for the raw reading), and the chi-square distribution (for the predicted variance).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from besselnav import load_scenario, simulate
from besselnav._validation import ParameterError
from besselnav.core.controller import BesselController
from besselnav.core.disturbances import Disturbances, RandomKicks
from besselnav.core.frames import Pose
from besselnav.core.heading_filter import HeadingKalman, kalman_gain
from besselnav.core.obstacles import Circle
from besselnav.core.sensors import HEADING_STREAM, HeadingSensor, SampleNoise, Sensors
from besselnav.engines import stretches
from besselnav.io.output import trajectory_columns, trajectory_rows
from besselnav.scenario import Scenario, SimulationSettings

#: The chi-square tests' false-alarm rate (two-sided): a correct filter fails one in a thousand
#: seeds sets; the seeds are fixed, so a run either passes or fails for good.
FALSE_ALARM = 1e-3


def robot(
    heading: HeadingSensor,
    regions: bool = True,
    theta_stop: float = 1e-4,
    seed: int = 0,
    disturbances: Disturbances | None = None,
) -> Scenario:
    """The paper's path with ``a = -0.01`` at 50 Hz (``a T = -2e-4``: 50,000 samples to the end),
    the paper's region, no drive."""
    return Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=BesselController(a=-0.01, beta=-5.0, terms=3),
        regions=(Circle(0.3, -1.2, 0.3),) if regions else (),
        settings=SimulationSettings(
            engine="sampled", rate=50.0, seed=seed, theta_stop=theta_stop, samples=100_000
        ),
        sensors=Sensors(heading=heading),
        disturbances=disturbances or Disturbances(),
    )


# -- the filter on its own ------------------------------------------------------------------------


def riccati(r: float, q: float, count: int) -> tuple[list[float], list[float]]:
    """The gains and the posterior variances of samples ``0 .. count - 1``, the recursion written
    out: ``P_0 = R`` (the first reading is the estimate), ``P^- = P + Q``, ``K = P^- / (P^- + R)``,
    ``P = (1 - K) P^- = K R`` (the latter without the cancellation of ``1 - K`` when ``Q >> R``)."""
    gains, variances, posterior = [1.0], [r], r
    for _ in range(1, count):
        prior = posterior + q
        gain = prior / (prior + r)
        posterior = gain * r
        gains.append(gain)
        variances.append(posterior)
    return gains, variances


@pytest.mark.parametrize("ratio", [0.0, 1e-12, 1e-4, 1.0, 1e6])
def test_closed_form_gains_are_the_riccati_recursion(ratio) -> None:
    r = 4e-6
    gains, variances = riccati(r, ratio * r, 5000)
    np.testing.assert_allclose(kalman_gain(np.arange(5000.0), r, ratio * r), gains, rtol=1e-12)
    kalman = HeadingKalman(2e-3, math.sqrt(ratio * r / 0.02), 0.02)
    np.testing.assert_allclose(kalman.variance(np.arange(5000.0)), variances, rtol=1e-12)


@pytest.mark.parametrize("process_noise", [0.0, 1e-5, 1e-3, 0.1, 100.0])
def test_stretch_errors_are_the_plain_recurrence_however_split(process_noise) -> None:
    kalman = HeadingKalman(2e-3, process_noise, 0.02)
    rng = np.random.default_rng(5)
    offset = 1e-3 + 2e-3 * rng.standard_normal(20_000)
    gains = kalman.gains(0, len(offset))
    expected, error = [], 0.0
    for k, (gain, w) in enumerate(zip(gains, offset, strict=True)):
        error = -w if k == 0 else (1.0 - gain) * error - gain * w
        expected.append(error)
    whole = kalman.errors(0, 0.0, offset)
    pieces, start, previous = [], 0, 0.0
    for stop in (1, 2, 70, 3000, 3001, 20_000):
        piece = kalman.errors(start, previous, offset[start:stop])
        pieces.append(piece)
        start, previous = stop, float(piece[-1])
    np.testing.assert_allclose(
        whole, expected, rtol=0.0, atol=1e-15
    )  # rounding: 1e-12 of the noise
    np.testing.assert_allclose(
        np.concatenate(pieces), expected, rtol=0.0, atol=1e-15
    )  # rounding: 1e-12 of the noise


# -- no noise: the filter changes nothing ---------------------------------------------------------


@pytest.mark.parametrize("bias", [0.0, 1e-3])
def test_without_noise_the_filtered_run_is_the_unfiltered_run(bias) -> None:
    plain = simulate(robot(HeadingSensor(0.0, bias)))
    filtered = simulate(robot(HeadingSensor(0.0, bias, "kalman", process_noise=1e-3)))
    assert plain.switches == filtered.switches == 1
    assert [e.t for e in filtered.events] == [e.t for e in plain.events]
    assert filtered.steps == plain.steps
    assert abs(filtered.final_x - plain.final_x) < 1e-12
    assert abs(filtered.final_y - plain.final_y) < 1e-12
    assert np.max(np.hypot(filtered.x - plain.x, filtered.y - plain.y)) < 1e-12
    # Without noise the gain is 1: the estimate is the reading, bias included (not filtered).
    assert filtered.heading_estimate is not None and filtered.heading_reading is not None
    reading, estimate = filtered.heading_reading[:-1], filtered.heading_estimate[:-1]
    np.testing.assert_allclose(estimate, filtered.theta[:-1] + bias, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(estimate, reading, rtol=0.0, atol=1e-12)
    assert plain.heading_estimate is None


# -- the estimate's error against the filter's own variance ---------------------------------------


def chi_square_bounds(count: int) -> tuple[float, float]:
    return (
        float(stats.chi2.ppf(FALSE_ALARM / 2, count)),
        float(stats.chi2.ppf(1 - FALSE_ALARM / 2, count)),
    )


def normalized_errors(scenarios: list[Scenario], sample: int) -> float:
    """Sum over the runs of ``e^2 / P`` at ``sample``: the true heading (the engine's state) less
    the estimate, over the variance the filter predicts there."""
    total = 0.0
    for scenario in scenarios:
        run = simulate(scenario)
        assert run.heading_estimate is not None
        row = int(np.flatnonzero(np.isclose(run.t, sample / 50.0))[0])
        error = run.theta[row] - run.heading_estimate[row]
        heading = scenario.sensors.heading
        _, variances = riccati(heading.noise**2, heading.process_noise**2 / 50.0, sample + 1)
        total += error**2 / variances[sample]
    return total


def test_the_error_variance_is_the_predicted_variance_exact_model() -> None:
    """Without disturbances the model is exact (``Q = 0``): the error at sample ``k`` is the mean
    of ``k + 1`` readings' noise, variance ``R / (k + 1)``; over 60 seeds the normalized squared
    errors sum to a chi-square with 60 degrees of freedom."""
    seeds = 60
    heading = HeadingSensor(0.002, 0.0, "kalman")
    runs = [robot(heading, regions=False, theta_stop=1.9, seed=s) for s in range(seeds)]
    low, high = chi_square_bounds(seeds)
    assert low < normalized_errors(runs, 200) < high


def test_the_error_variance_is_the_predicted_variance_with_process_noise() -> None:
    """A heading kick of ``N(0, h^2)`` at every sample (a Poisson rate far above the sample rate)
    is the random walk the filter allows for with ``process_noise = h / sqrt(T)``; at sample 30
    the gain is still falling (``Q / R = 0.001``: a third above its steady value, reached after
    about 600 samples).  Every sample is kicked, so every sample is a single step: 40 seeds."""
    seeds, noise, period = 40, 0.002, 0.02
    h = math.sqrt(0.001) * noise
    heading = HeadingSensor(noise, 0.0, "kalman", process_noise=h / math.sqrt(period))
    every_sample = Disturbances(random_kicks=RandomKicks(rate=1e9, heading=h))
    runs = [
        robot(heading, regions=False, theta_stop=1.97, seed=s, disturbances=every_sample)
        for s in range(seeds)
    ]
    low, high = chi_square_bounds(seeds)
    assert low < normalized_errors(runs, 30) < high


def normalized_innovations(run) -> tuple[float, int]:
    """Sum over the samples of one run (a row per sample) of ``nu^2 / S``: the innovation ``nu_k =
    z_k - theta^-_k`` (the reading less the prediction from the last estimate and the turn held)
    over its predicted variance ``S_k = P_(k-1) + Q + R``.  For a consistent filter the
    innovations are independent: the sum is a chi-square with as many degrees of freedom."""
    heading, period = run.scenario.sensors.heading, 1.0 / run.scenario.settings.rate
    k = np.rint(run.t[:-1] / period)
    assert np.array_equal(k, np.arange(len(k))), "one row per sample expected"
    prior = run.heading_estimate[:-2] + period * run.u2[:-2]
    innovation = run.heading_reading[1:-1] - prior
    r, q = heading.noise**2, heading.process_noise**2 * period
    _, variances = riccati(r, q, len(k) - 1)
    predicted = np.array(variances) + q + r
    return float(np.sum(innovation**2 / predicted)), len(innovation)


@pytest.mark.parametrize("kicked", [False, True])
def test_the_innovations_have_the_predicted_variance(kicked) -> None:
    noise, period = 0.002, 0.02
    if kicked:  # Q / R = 0.01 (steady after about 200 samples); every sample a single step
        h = 0.1 * noise
        heading = HeadingSensor(noise, 1e-3, "kalman", process_noise=h / math.sqrt(period))
        disturbances = Disturbances(random_kicks=RandomKicks(rate=1e9, heading=h))
        scenario = robot(heading, False, theta_stop=1.7, seed=9, disturbances=disturbances)
    else:
        scenario = robot(HeadingSensor(noise, 1e-3, "kalman"), False, theta_stop=1.0, seed=9)
    total, count = normalized_innovations(simulate(scenario))
    assert count > 700
    low, high = chi_square_bounds(count)
    assert low < total < high


# -- the engine against a per-step loop, and chunked against single steps -------------------------


def per_step_reference(scenario: Scenario) -> tuple[float, float, float, int]:
    """The filter and the unicycle, one sample at a time, from the model alone (no regions)."""
    controller, settings = scenario.controller, scenario.settings
    heading = scenario.sensors.heading
    period = 1.0 / settings.rate
    noise = SampleNoise(settings.seed, HEADING_STREAM)
    r, q = heading.noise**2, heading.process_noise**2 * period
    x, y, theta = scenario.start.x, scenario.start.y, scenario.start.theta
    c = controller.fit(x, y, theta)
    estimate = posterior = turn = 0.0
    k = 0
    while abs(theta) > settings.theta_stop:
        reading = theta + heading.bias + heading.noise * float(noise.draws(k, 1)[0])
        if k == 0:
            estimate, posterior = reading, r
        else:
            prior, prior_variance = estimate + period * turn, posterior + q
            gain = prior_variance / (prior_variance + r)
            estimate, posterior = prior + gain * (reading - prior), gain * r
        v, turn = controller.command(estimate, c)  # eq. (3) at the estimate
        new_theta = theta + turn * period
        x += v / turn * (math.sin(new_theta) - math.sin(theta))
        y += v / turn * (math.cos(theta) - math.cos(new_theta))
        theta = new_theta
        k += 1
    return x, y, theta, k


@pytest.mark.parametrize("process_noise", [0.0, 0.01])
def test_the_engine_is_the_per_step_filter_loop(process_noise) -> None:
    heading = HeadingSensor(0.002, 5e-4, "kalman", process_noise)
    scenario = robot(heading, regions=False, theta_stop=1.0, seed=4)
    x, y, theta, steps = per_step_reference(scenario)
    run = simulate(scenario)
    assert run.steps == steps
    assert math.hypot(run.final_x - x, run.final_y - y) < 1e-9
    assert run.final_theta == pytest.approx(theta, abs=1e-12)


def test_chunk_sizes_do_not_change_the_filtered_run(monkeypatch) -> None:
    # Q / R = 0.005: the gains settle after about 270 samples, before the switch (at sample 707).
    heading = HeadingSensor(0.002, 5e-4, "kalman", process_noise=0.001)
    scenario = robot(heading, theta_stop=1.5, seed=7)
    default = simulate(scenario)
    monkeypatch.setattr(stretches, "MIN_CHUNK", 1)
    monkeypatch.setattr(stretches, "MAX_CHUNK", 7)
    small = simulate(scenario)
    assert default.switches == 1
    assert [e.t for e in small.events] == [e.t for e in default.events]
    assert small.steps == default.steps
    assert math.hypot(small.final_x - default.final_x, small.final_y - default.final_y) < 1e-11
    assert small.heading_estimate is not None and default.heading_estimate is not None
    np.testing.assert_allclose(
        small.heading_estimate[:-1], default.heading_estimate[:-1], rtol=0.0, atol=1e-13
    )


# -- the output -----------------------------------------------------------------------------------


def test_the_raw_reading_is_in_the_trajectory_output() -> None:
    heading = HeadingSensor(0.002, 5e-4, "kalman")
    scenario = robot(heading, regions=False, theta_stop=1.9, seed=2)
    run = simulate(scenario)
    assert run.heading_reading is not None and run.heading_estimate is not None
    k = np.rint(run.t[:-1] * 50.0).astype(int)
    noise = SampleNoise(2, HEADING_STREAM).draws(0, int(k[-1]) + 1)[k]
    np.testing.assert_allclose(
        run.heading_reading[:-1], run.theta[:-1] + 5e-4 + 0.002 * noise, rtol=0, atol=1e-15
    )
    assert math.isnan(run.heading_reading[-1])  # the final state has no reading
    columns = trajectory_columns(run)
    assert columns[-2:] == ("heading_reading", "heading_estimate")
    rows = list(trajectory_rows(run))
    assert len(rows) == len(run.t) and all(len(row) == len(columns) for row in rows)
    assert float(rows[3][-2]) == run.heading_reading[3]
    assert float(rows[3][-1]) == run.heading_estimate[3]
    assert run.to_dict()["sensors"]["heading"] == {
        "noise": 0.002,
        "bias": 5e-4,
        "filter": "kalman",
        "process_noise": 0.0,
    }
    plain = simulate(dataclasses.replace(scenario, sensors=Sensors(heading=HeadingSensor(0.002))))
    assert "heading_reading" not in trajectory_columns(plain)
    assert plain.to_dict()["sensors"]["heading"] == {"noise": 0.002, "bias": 0.0}


# -- input ----------------------------------------------------------------------------------------

FILE = """version = 1

[robot]
x = 1.5
y = -5.0
theta = 2.0

[controller]
a = -0.01

[sensors.heading]
noise = 0.0
filter = "kalman"
process_noise = 0.001

[simulation]
engine = "sampled"
rate = 50.0
theta_stop = 1.5
"""


def test_a_filter_on_a_noise_free_sensor_is_fine(tmp_path, monkeypatch, capsys) -> None:
    from besselnav import cli

    path = tmp_path / "scenario.toml"
    path.write_text(FILE)
    scenario = load_scenario(path)
    assert scenario.sensors.heading == HeadingSensor(0.0, 0.0, "kalman", 0.001)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "filter kalman (process noise 0.001 rad/s^0.5)" in out
    assert simulate(scenario).status in ("converged", "stopped")


def test_a_filtered_scenario_reads_back_from_its_summary(tmp_path) -> None:
    from helpers import to_toml

    path = tmp_path / "scenario.toml"
    path.write_text(FILE)
    scenario = load_scenario(path)
    again = tmp_path / "again.toml"
    again.write_text(to_toml(scenario.to_dict()))
    assert load_scenario(again).sensors.heading == scenario.sensors.heading


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            'filter = "kalman"',
            'filter = "kalmann"',
            "sensors.heading.filter: must be one of 'none', 'kalman', got 'kalmann' "
            "(did you mean 'kalman'?)",
        ),
        ('filter = "kalman"', "filter = 1", "sensors.heading.filter: must be a string"),
        (
            "process_noise = 0.001",
            "process_noise = -1",
            "sensors.heading.process_noise: must be >= 0",
        ),
        ("process_noise = 0.001", "proces_noise = 0", "did you mean 'process_noise'?"),
    ],
)
def test_bad_filter_input_is_one_line_exit_2(tmp_path, monkeypatch, capsys, old, new, message):
    from besselnav import cli

    path = tmp_path / "scenario.toml"
    path.write_text(FILE.replace(old, new))
    monkeypatch.chdir(tmp_path)
    for command in ("check", "run"):
        assert cli.main([command, str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert message in err, err
        assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.toml"]


def test_the_api_names_the_parameter() -> None:
    with pytest.raises(ParameterError, match=re.escape("heading_sensor.filter: must be one of")):
        HeadingSensor(0.002, filter="kalman filter")


def test_export_c_refuses_a_filtered_heading(tmp_path, capsys) -> None:
    from besselnav import cli

    example = Path(__file__).parent.parent / "examples" / "paper-diffdrive.toml"
    path = tmp_path / "filtered.toml"
    text = example.read_text()
    assert text.count("[sensors.heading]") == 1
    path.write_text(text.replace("[sensors.heading]", '[sensors.heading]\nfilter = "kalman"'))
    assert cli.main(["export-c", str(path), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sensors.heading.filter" in err, err
    assert not (tmp_path / "c").exists()
