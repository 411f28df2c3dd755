"""The sampled engine's compiled per-sample loop (engines/stepwise.py) against its reference.

With wheel slip every sample is a step; the compiled loop takes the samples in which nothing needs
Python and hands the others to the loop's step (``LoopRun.step``). The reference is the same run
with every sample taken by ``step`` (the Python path, ``run.compiled = False``): the two must agree
to rounding in every field, on short runs that exercise what the loop takes itself (slip, the wheel
limits, drift, heading, distance and position noise, the odometry walk, the contact rule while it
decides nothing, the lowest clearance and its arcs in doubt, the Bessel closed form beyond the
series' range, a polynomial basis) and what it hands back (kicks, re-fits, switches, reversals).
Each test also counts the Python steps of the compiled run, so that a loop that handed every sample
back would fail.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from besselnav import load_scenario
from besselnav.core.controller import BesselController
from besselnav.core.disturbances import Disturbances, Kick, RandomKicks, Slip
from besselnav.core.drive import DifferentialDrive
from besselnav.core.feedback import Feedback
from besselnav.core.frames import Pose
from besselnav.core.obstacles import Polygon, Wall
from besselnav.core.sensors import DistanceSensor, HeadingSensor, PositionSensor, Sensors
from besselnav.engines import sampled, stepwise
from besselnav.engines.stepwise_kernel import CLOSED_FORM_LIMIT, EVENT, FREE
from besselnav.engines.stretches import ClosedFormStretches
from besselnav.loop import LoopRun
from besselnav.scenario import Scenario

EXAMPLE = Path(__file__).parent.parent / "examples" / "paper-diffdrive.toml"


def robot(a: float = -0.1, rate: float = 20.0, **changes) -> Scenario:
    """The paper's robot and obstacle (examples/paper-diffdrive.toml) at a large gain: some 2,300
    samples, one switch, the wheel-speed limit active after it (about a fifth of the samples)."""
    changes.setdefault("controller", BesselController(a=a, beta=-5.0, terms=3))
    scenario = dataclasses.replace(load_scenario(EXAMPLE), **changes)
    return scenario.replace_settings(rate=rate, samples=100_000)


def slipping(noise: float = 0.002, bias: float = 0.0, **disturbances) -> Disturbances:
    return Disturbances(slip=Slip(noise, bias), **disturbances)


def handed_back_at_most(result, python_steps: int) -> None:
    """The compiled run's Python steps: a few per event (a kick, a re-fit and the sample after
    it, a switch with the samples of its reversal), far fewer than its samples."""
    summary = result.closed_loop
    events = summary["refits"] + summary["kick_count"] + result.switches
    assert python_steps <= 2 * events + 40 * result.switches + 2
    assert python_steps < 0.2 * result.steps


def both(scenario: Scenario, monkeypatch) -> tuple:
    """The run by the compiled loop, and by ``step`` alone; and the compiled run's Python steps."""
    calls = []
    step = LoopRun.step

    def counted(self):
        # Steps the loop could have taken: not those at a heading beyond its closed form's range
        # (stepwise_kernel.CLOSED_FORM_LIMIT, 1e3 rad: only a run leaving double precision's
        # range gets there), which are Python's by design.
        if abs(self.plant.theta) <= CLOSED_FORM_LIMIT:
            calls.append(self.k)
        return step(self)

    monkeypatch.setattr(LoopRun, "step", counted)
    fast = sampled.SampledRun(scenario, None)
    assert stepwise.unsupported(fast.stretches) is None
    compiled = fast.run()
    python_steps = len(calls)
    reference = sampled.SampledRun(scenario, None)
    reference.compiled = False
    return compiled, reference.run(), python_steps


def assert_same(a, b) -> None:
    """Every number of two results equal to rounding (1e-12 relative, 1e-12 absolute in m, m/s
    and rad/s).  Wheel speeds are compared as rim speeds (times the wheel's radius, m/s), the
    units of ``u1`` they are computed from: in rad/s a rounding of ``u1`` is 1 / radius (19 on the
    paper's wheel) times larger, and near the goal, where re-fits follow each other and each one's
    solve amplifies the rounding of the position by ``G(theta)``'s condition, the two loops' ``u1``
    differ by some 2e-13 m/s on some machines (compiled code rounds in its own order)."""
    assert a.status == b.status and a.steps == b.steps and a.switches == b.switches
    for name in ("t", "x", "y", "theta", "u1", "u2", "clearance"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12)
    radius = a.scenario.drive.wheel_radius if a.scenario.drive is not None else 1.0
    for name in ("wheel_left", "wheel_right"):
        if getattr(b, name) is None:
            assert getattr(a, name) is None
            continue
        np.testing.assert_allclose(
            radius * getattr(a, name), radius * getattr(b, name), rtol=1e-12, atol=1e-12
        )
    np.testing.assert_array_equal(a.segment, b.segment)
    for name in ("final_x", "final_y", "final_theta", "min_clearance", "path_length"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-12), name
    assert a.saturated_fraction == b.saturated_fraction
    for e, f in zip(a.events, b.events, strict=True):
        assert (e.t, e.x, e.y, e.theta) == pytest.approx((f.t, f.x, f.y, f.theta), rel=1e-12)
    for c, d in zip(a.coefficients, b.coefficients, strict=True):
        np.testing.assert_allclose(c, d, rtol=1e-12, atol=1e-15)
    sa, sb = a.closed_loop, b.closed_loop
    assert sa["refits"] == sb["refits"] and sa["kick_count"] == sb["kick_count"]
    assert sa["refit_times"] == pytest.approx(sb["refit_times"], abs=1e-12)
    assert sa["slip"]["samples"] == sb["slip"]["samples"]
    if "mean" in sb["slip"]:
        assert (sa["slip"]["mean"], sa["slip"]["std"]) == pytest.approx(
            (sb["slip"]["mean"], sb["slip"]["std"]), rel=1e-12, abs=1e-15
        )


def test_slip_wheel_limits_a_switch_and_its_reversal(monkeypatch) -> None:
    compiled, reference, python_steps = both(robot(disturbances=slipping()), monkeypatch)
    assert reference.switches >= 1 and 0.05 < reference.saturated_fraction < 0.5
    assert reference.min_clearance < 0  # the contact and its arcs in doubt
    assert_same(compiled, reference)
    # The switch and the samples of its reversal (the wheels need some to turn the speed round).
    assert 1 <= python_steps < 0.02 * reference.steps


def test_slip_kicks_and_a_drift(monkeypatch) -> None:
    disturbances = slipping(
        kicks=[Kick(10.0, 0.02, -0.01, 0.01), Kick(30.0, dtheta=-0.02)],
        random_kicks=RandomKicks(rate=0.05, position=0.005, heading=0.002),
        drift=(1e-3, -5e-4),
    )
    compiled, reference, python_steps = both(robot(disturbances=disturbances), monkeypatch)
    assert reference.closed_loop["kick_count"] >= 4
    assert_same(compiled, reference)
    handed_back_at_most(reference, python_steps)


@pytest.mark.parametrize("reading_rate", [None, 2.0])
def test_slip_and_the_refit_on_a_noisy_drifting_position_sensor(reading_rate, monkeypatch) -> None:
    scenario = robot(
        regions=(),
        disturbances=slipping(noise=0.004, kicks=[Kick(20.0, 0.05)]),
        sensors=Sensors(
            DistanceSensor(), HeadingSensor(), PositionSensor(0.002, reading_rate, drift=0.001)
        ),
        feedback=Feedback("refit", 0.02),
    )
    compiled, reference, python_steps = both(scenario, monkeypatch)
    assert_same(compiled, reference)
    assert 2 <= reference.refits < 0.1 * reference.steps
    handed_back_at_most(reference, python_steps)


def test_slip_with_noisy_heading_and_distance_sensors(monkeypatch) -> None:
    sensors = Sensors(
        DistanceSensor(noise=0.002, bias=0.001, max_range=1.0, dropout=0.1), HeadingSensor(2e-3)
    )
    compiled, reference, python_steps = both(
        robot(disturbances=slipping(), sensors=sensors), monkeypatch
    )
    assert reference.switches >= 1
    assert_same(compiled, reference)
    handed_back_at_most(reference, python_steps)


def test_slip_with_a_polygon_a_wall_and_an_acceleration_limit(monkeypatch) -> None:
    """The kernel's other shapes (a square where the paper's circle is, a wall behind the start)
    and both wheel limits, seed 5."""
    drive = DifferentialDrive(0.105, 0.015, max_wheel_speed=20.0, max_wheel_acceleration=30.0)
    square = Polygon([(0.05, -1.45), (0.55, -1.45), (0.55, -0.95), (0.05, -0.95)], margin=0.02)
    wall = Wall(point=(0.0, -6.0), normal=(0.0, 1.0))
    scenario = robot(disturbances=slipping(bias=0.01), drive=drive, regions=(square, wall))
    compiled, reference, python_steps = both(scenario.replace_settings(seed=5), monkeypatch)
    assert_same(compiled, reference)
    assert reference.switches >= 1 and reference.saturated_fraction > 0
    handed_back_at_most(reference, python_steps)


def test_beyond_the_series_range_and_with_the_polynomial_basis(monkeypatch) -> None:
    """A start 5 rad from the goal's heading: the forward speed and the prediction beyond
    SERIES_LIMIT (4 rad) come from the closed form with the batch kernel's J_n; and the
    polynomial basis, whose forward speed is a polynomial (no re-fit: its prediction has no
    series)."""
    far = robot(
        a=-0.2,
        start=Pose(1.5, -5.0, 5.0),
        regions=(),
        disturbances=slipping(),
        sensors=Sensors(DistanceSensor(), HeadingSensor(), PositionSensor(0.001)),
        feedback=Feedback("refit", 0.01),
    )
    compiled, reference, python_steps = both(far, monkeypatch)
    assert_same(compiled, reference)
    assert reference.refits >= 1
    handed_back_at_most(reference, python_steps)
    polynomial = robot(
        disturbances=slipping(), controller=BesselController(-0.1, -5.0, 3, "polynomial")
    )
    compiled, reference, python_steps = both(polynomial, monkeypatch)
    assert_same(compiled, reference)
    handed_back_at_most(reference, python_steps)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_a_run_that_leaves_double_precisions_range_ends_on_the_same_finite_state(
    monkeypatch,
) -> None:
    """A start 1e98 m away, with no wheel limit: coefficients of that size, a speed of about
    1e97 m/s, and slip turning the heading by some 1e95 rad in the first sample.  The loop
    takes the first sample and hands back the second (its heading is beyond the closed form's
    range, stepwise_kernel.CLOSED_FORM_LIMIT); both paths end precision_lost on the state after
    the first."""
    scenario = robot(
        regions=(),
        drive=DifferentialDrive(0.105, 0.015),
        start=Pose(1e98, -3e97, 2.0),
        disturbances=slipping(),
    )
    compiled, reference, python_steps = both(scenario, monkeypatch)
    assert reference.status == "precision_lost" and reference.steps == 1
    assert_same(compiled, reference)
    assert python_steps == 0  # none the loop could have taken
    assert math.isfinite(compiled.final_distance) and math.isfinite(compiled.path_length)


def test_what_the_loop_does_not_know_goes_to_the_python_steps() -> None:
    run = sampled.SampledRun(robot(disturbances=slipping()), None)
    assert stepwise.unsupported(run.stretches) is None
    kalman = sampled.SampledRun(robot(disturbances=slipping(), sensors=filtered()), None)
    assert stepwise.unsupported(kalman.stretches) is None  # a heading filter: the loop runs it
    run = sampled.SampledRun(robot(disturbances=slipping()), None)
    assert run.stretches._compiled_steps() is not None
    run.compiled = False
    assert run.stretches._compiled_steps() is None


def filtered(noise: float = 2e-3, process_noise: float = 0.0, **sensors) -> Sensors:
    """The heading sensor with ``[sensors.heading] filter = "kalman"``."""
    heading = HeadingSensor(noise, filter="kalman", process_noise=process_noise)
    return Sensors(sensors.pop("distance", DistanceSensor()), heading, **sensors)


def assert_same_filtered(a, b) -> None:
    """:func:`assert_same`, and the heading's reading and estimate in every row."""
    assert_same(a, b)
    for name in ("heading_reading", "heading_estimate"):
        assert getattr(a, name) is not None and getattr(b, name) is not None
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("noise", "process_noise"), [(2e-3, 0.0), (2e-3, 1e-3), (0.0, 0.0)])
def test_slip_with_a_filtered_heading_a_switch_and_its_reversal(
    noise, process_noise, monkeypatch
) -> None:
    """The heading filter's predict and update in the loop: the gains K_k = 1 / (k + 1) (Q = 0),
    their closed form with a process noise, and the exact sensor (K = 1: the estimate is the
    reading); the switch at the estimate, the wheel limit after it.  (With Q = 0 the filter never
    forgets the slip's turns, which it does not know of: that run ends at time_limit, docs/
    hardware.md.)"""
    scenario = robot(disturbances=slipping(), sensors=filtered(noise, process_noise))
    compiled, reference, python_steps = both(scenario, monkeypatch)
    assert reference.switches >= 1 and reference.saturated_fraction > 0
    assert_same_filtered(compiled, reference)
    handed_back_at_most(reference, python_steps)
    reading, estimate = reference.heading_reading[:-1], reference.heading_estimate[:-1]
    if noise:  # the controller ran at an estimate, not at the reading
        assert np.all(np.isfinite(estimate)) and np.median(np.abs(estimate - reading)) > 1e-4
    else:
        np.testing.assert_array_equal(reading, estimate)


def test_slip_with_a_filtered_heading_and_the_refit(monkeypatch) -> None:
    """The re-fit's test and its prediction at the estimate; kicks that the filter does not know
    of (its estimate stays on the model's heading until the readings pull it over)."""
    scenario = robot(
        regions=(),
        disturbances=slipping(noise=0.004, kicks=[Kick(20.0, 0.05, dtheta=0.02)]),
        sensors=filtered(2e-3, 1e-3, position=PositionSensor(0.002, 2.0, drift=0.001)),
        feedback=Feedback("refit", 0.02),
    )
    compiled, reference, python_steps = both(scenario, monkeypatch)
    assert_same_filtered(compiled, reference)
    assert 2 <= reference.refits < 0.1 * reference.steps
    handed_back_at_most(reference, python_steps)


#: tests/test_closed_loop.py's run whose re-fits overflow (CLOSED_LOOP_FILE) at sample 20,052,
#: two samples after a re-fit near theta = 0 gave coefficients of 1e11: the state on which the
#: compiled loop never returned.  Slip turned the heading to -1.25e4 rad four samples on and to
#: -2e18 rad at the fifth, where the closed form's J_n (Miller's recurrence, which starts above
#: its argument) would have taken some 2e18 steps.  Read off the compiled run's call of the loop,
#: laid out as :func:`state_of` lays it out.
HUNG_STATE = (
    (
        20052,
        0.16145868842785085,
        -0.0030327322880504865,
        -0.018871030189893705,
        -0.6991573290075251,
        -0.0559735188911148,
        -13.178314597084936,
        -13.178263878342618,
        6.17894071985415,
    ),
    (0.0014034065926391672, -0.0019733378526839416, 37.08903206594401, 4.043098527901475, 40104),
)
HUNG_COEFFICIENTS = (6055938.968409253, -108923703478.43776, -6168570.489259529)
#: The sample the loop was to stop at in that call (64 samples on: after a re-fit).
HUNG_END = 20116

#: Run in a fresh process, so that a loop that does not return fails the test on a deadline
#: instead of hanging it (numba's loop holds the interpreter: a thread could not be abandoned).
#: The loop sample by sample from the hung state, then the very call that hung, then the rest of
#: the run as the engine takes it.
HUNG_SCRIPT = """\
import pickle, sys
sys.path.insert(0, sys.argv[1])
from test_stepwise import HUNG_END, HUNG_STATE, hung_run, state_of
from besselnav.engines.stepwise import EVENT, CompiledSteps
run = hung_run(sys.argv[2], HUNG_STATE)
loop = CompiledSteps(run)
single = [(None, state_of(run))]
while single[-1][0] != EVENT and len(single) < 100:
    single.append((loop.advance(run, run.k + 1), state_of(run)))
run = hung_run(sys.argv[2], HUNG_STATE)
reason = CompiledSteps(run).advance(run, HUNG_END)
handed_back = state_of(run)
ending = run._stepwise(run.run)
pickle.dump((single, reason, handed_back, ending, state_of(run)), sys.stdout.buffer)
"""


def hung_run(path: str, state: tuple) -> ClosedFormStretches:
    """The run of the scenario file at ``path`` put in ``state`` (:func:`state_of`), with the
    coefficients of :data:`HUNG_COEFFICIENTS`: the run's state as the compiled loop sees it (the
    sampled run's schedule, :class:`besselnav.engines.stretches.ClosedFormStretches`)."""
    run = sampled.SampledRun(load_scenario(path), None).stretches
    (k, run.x, run.y, run.theta, v, turn, left, right, run.path_length), loop = state
    run.k, run.held, run.wheels = int(k), (v, turn), (left, right)
    odometry_x, odometry_y, run.loop.slip_sum, run.loop.slip_squares, slip_count = loop
    run.loop.odometry, run.loop.slip_count = (odometry_x, odometry_y), int(slip_count)
    run.coefficients = np.array(HUNG_COEFFICIENTS)
    run.speed_stale = True  # re-fitted two samples before: its series not yet built
    return run


def state_of(run: ClosedFormStretches) -> tuple:
    """What a sample changes: the run's state and the closed loop's (odometry, slip sums)."""
    loop = run.loop
    return (
        (run.k, run.x, run.y, run.theta, *run.held, *run.wheels, run.path_length),
        (*loop.odometry, loop.slip_sum, loop.slip_squares, loop.slip_count),
    )


def assert_same_state(a: tuple, b: tuple) -> None:
    np.testing.assert_allclose(a[0], b[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-12, atol=1e-15)


def test_the_state_on_which_the_loop_never_returned(tmp_path) -> None:
    """From the state that hung, each sample the loop takes agrees with step() taken from the
    same state; it takes the four whose headings its closed form covers and hands back the one
    at -1.25e4 rad (beyond stepwise_kernel.CLOSED_FORM_LIMIT), as does the call that hung; and
    the run then ends as the Python steps end it, precision_lost at the same sample.

    Sample by sample, because over several samples the two round apart without bound here: the
    coefficients of 1e11 amplify a difference of 1e-14 in the heading to 4e-8 in four samples.
    Nor is the final state comparable: at -2e18 rad one unit in the last place is 256 rad, and the
    last arcs' cosines depend on the rounding alone."""
    import pickle
    import subprocess
    import sys

    from test_closed_loop import CLOSED_LOOP_FILE

    path = tmp_path / "closed.toml"
    path.write_text(CLOSED_LOOP_FILE)
    script = [sys.executable, "-c", HUNG_SCRIPT, str(Path(__file__).parent), str(path)]
    child = subprocess.run(script, capture_output=True, timeout=300, check=False)
    assert child.returncode == 0, child.stderr.decode()
    single, reason, handed_back, ending, final = pickle.loads(child.stdout)

    assert [r for r, _ in single] == [None, FREE, FREE, FREE, FREE, EVENT]
    for (_, before), (_, after) in itertools.pairwise(single[:-1]):  # the samples taken
        reference = hung_run(str(path), before)
        reference.run.keep()
        assert reference.run.step() is None and not reference.run.eventful
        assert not reference.run.lost()
        assert_same_state(after, state_of(reference))
    assert single[-1][1] == single[-2][1]  # handed back: the state left as it was
    assert abs(single[-1][1][0][3]) > CLOSED_FORM_LIMIT  # the heading sensor here is exact
    assert reason == EVENT
    assert_same_state(handed_back, single[-1][1])

    reference = hung_run(str(path), HUNG_STATE)
    reference.compiled = False
    assert (ending, final[0][0]) == (reference._stepwise(reference.run), reference.k)
    assert (ending, reference.k) == ("precision_lost", HUNG_STATE[0][0] + 6)
    assert all(math.isfinite(value) for value in final[0])
