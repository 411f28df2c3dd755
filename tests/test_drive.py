"""The unicycle under held inputs and the differential drive: against an ODE solver and geometry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from besselnav import BesselController, Pose, Scenario, SimulationSettings, simulate
from besselnav._validation import ParameterError
from besselnav.core.drive import DifferentialDrive, unicycle_arc
from helpers import examples

finite = st.floats(-10.0, 10.0, allow_nan=False)
speeds = st.floats(-3.0, 3.0, allow_nan=False)
turns = st.one_of(
    st.floats(-5.0, 5.0, allow_nan=False),
    st.sampled_from([0.0, 1e-300, -1e-12, 1e-9, 3e-6]),
)


def integrate_eq2(state, v, omega, duration):
    """Eq. (2) with constant (u1, u2) = (v, omega), by DOP853 at tight tolerances."""

    def rhs(_t, s):
        return [v * math.cos(s[2]), v * math.sin(s[2]), omega]

    solution = solve_ivp(rhs, (0.0, duration), state, method="DOP853", rtol=1e-13, atol=1e-13)
    assert solution.success
    return solution.y[:, -1]


@settings(max_examples=examples(200), deadline=None)
@given(x=finite, y=finite, theta=finite, v=speeds, omega=turns, duration=st.floats(1e-4, 2.0))
def test_the_arc_is_the_solution_of_eq_2_under_constant_inputs(
    x, y, theta, v, omega, duration
) -> None:
    exact = unicycle_arc(x, y, theta, v, omega, duration)
    numerical = integrate_eq2([x, y, theta], v, omega, duration)
    # Tolerance-scaled error as in scipy's own tests: e = (y - y_true) / (atol + rtol |y_true|).
    error = (np.array(exact, dtype=float) - numerical) / (1e-11 + 1e-11 * np.abs(numerical))
    assert np.all(np.abs(error) < 1.0)


def test_the_arc_is_a_line_in_the_limit_of_no_turn() -> None:
    """No cancellation as omega -> 0: the arc tends to the line smoothly, to rounding."""
    line = np.array([1.0 + 2.0 * 0.5 * math.cos(0.7), 2.0 + 2.0 * 0.5 * math.sin(0.7)])
    for omega in (0.0, 1e-300, 1e-200, 1e-15, 1e-12):
        x, y, theta = unicycle_arc(1.0, 2.0, 0.7, 2.0, omega, 0.5)
        assert np.hypot(x - line[0], y - line[1]) <= 2.0 * abs(omega) * 0.5 + 1e-15
        assert theta == pytest.approx(0.7 + omega * 0.5, abs=1e-16)
    # Against the textbook form (v / omega) [sin theta' - sin theta, cos theta - cos theta'] where
    # that form is well conditioned.
    x, y, theta = unicycle_arc(1.0, 2.0, 0.7, 2.0, 1.3, 0.5)
    assert x == pytest.approx(1.0 + 2.0 / 1.3 * (math.sin(0.7 + 0.65) - math.sin(0.7)), abs=1e-15)
    assert y == pytest.approx(2.0 + 2.0 / 1.3 * (math.cos(0.7) - math.cos(0.7 + 0.65)), abs=1e-15)


def test_the_arc_vectorises() -> None:
    v = np.linspace(-1.0, 1.0, 7)
    omega = np.linspace(-2.0, 2.0, 7)
    x, y, theta = unicycle_arc(0.0, 0.0, 0.3, v, omega, 0.2)
    for k in range(7):
        single = unicycle_arc(0.0, 0.0, 0.3, float(v[k]), float(omega[k]), 0.2)
        assert (x[k], y[k], theta[k]) == pytest.approx(tuple(float(s) for s in single), abs=0)


# -- wheels ----------------------------------------------------------------------------------------

PAPER_DRIVE = DifferentialDrive(wheel_diameter=0.105, track_width=0.015, max_wheel_speed=10.0)


@settings(max_examples=examples(300), deadline=None)
@given(
    v=speeds,
    omega=st.floats(-20.0, 20.0),
    diameter=st.floats(0.01, 1.0),
    track=st.floats(0.005, 2.0),
)
def test_wheel_speeds_round_trip_and_match_the_rigid_body(v, omega, diameter, track) -> None:
    drive = DifferentialDrive(diameter, track)
    left, right = drive.wheel_speeds(v, omega)
    # Each wheel's contact point moves at v -+ omega b / 2 (rigid body, no slip): rim speed r w.
    r = diameter / 2
    assert r * left == pytest.approx(v - omega * track / 2, abs=1e-12)
    assert r * right == pytest.approx(v + omega * track / 2, abs=1e-12)
    v_back, omega_back = drive.body_speeds(left, right)
    assert v_back == pytest.approx(v, abs=1e-12)
    assert omega_back == pytest.approx(omega, abs=1e-12 * (1 + 1 / track))


@settings(max_examples=examples(300), deadline=None)
@given(v=st.floats(-5.0, 5.0), omega=st.floats(-50.0, 50.0), limit=st.floats(0.1, 100.0))
def test_saturation_keeps_the_curvature_and_the_limit(v, omega, limit) -> None:
    drive = dataclasses.replace(PAPER_DRIVE, max_wheel_speed=limit)
    (left, right), (v_sat, omega_sat), limited = drive.deliver(v, omega, (0.0, 0.0), 0.01)
    assert (left, right) == pytest.approx(
        drive.wheel_speeds(v_sat, omega_sat), rel=1e-12, abs=1e-12
    )
    assert max(abs(left), abs(right)) <= limit * (1 + 1e-12)
    # Same curvature: (v, omega) and (v_sat, omega_sat) are parallel, and in the same direction.
    assert abs(v * omega_sat - omega * v_sat) <= 1e-12 * (abs(v) + abs(omega)) ** 2
    assert v * v_sat + omega * omega_sat >= 0.0
    request_left, request_right = drive.wheel_speeds(v, omega)
    if max(abs(request_left), abs(request_right)) <= limit:
        assert not limited
        assert (v_sat, omega_sat) == pytest.approx((v, omega), rel=1e-12, abs=1e-12)
    else:
        assert limited
        assert max(abs(left), abs(right)) == pytest.approx(limit, rel=1e-12)


@settings(max_examples=examples(300), deadline=None)
@given(
    previous=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    target=st.tuples(st.floats(-10, 10), st.floats(-10, 10)),
    acceleration=st.floats(0.1, 1000.0),
    period=st.floats(1e-4, 0.1),
)
def test_the_acceleration_limit_is_never_exceeded(previous, target, acceleration, period) -> None:
    drive = DifferentialDrive(0.1, 0.2, max_wheel_speed=10.0, max_wheel_acceleration=acceleration)
    (left, right), limited = drive.limit_change(previous, target, period)
    step = acceleration * period
    # previous + f (target - previous) rounds to the spacing of floats near the wheel speeds.
    rounding = 4 * np.finfo(float).eps * max(1.0, *map(abs, previous), *map(abs, target))
    assert abs(left - previous[0]) <= step * (1 + 1e-12) + rounding
    assert abs(right - previous[1]) <= step * (1 + 1e-12) + rounding
    assert max(abs(left), abs(right)) <= 10.0 + 1e-12  # both ends inside the box: so is the result
    if not limited:
        assert (left, right) == target
    else:  # on the segment from previous to target
        dl, dr = target[0] - previous[0], target[1] - previous[1]
        assert abs((left - previous[0]) * dr - (right - previous[1]) * dl) < 1e-9


def test_limits_are_never_exceeded_in_a_run() -> None:
    """A drive too weak for the commands: every applied wheel speed within both limits."""
    drive = DifferentialDrive(0.105, 0.015, max_wheel_speed=300.0, max_wheel_acceleration=2e4)
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=BesselController(a=-1.0),
        drive=drive,
        settings=SimulationSettings(engine="sampled", rate=400.0, samples=10_000),
    )
    run = simulate(scenario)
    assert run.saturated_fraction is not None and run.saturated_fraction > 0.01
    left, right = run.wheel_left, run.wheel_right
    assert np.max(np.abs(left)) <= 300.0 * (1 + 1e-12)
    assert np.max(np.abs(right)) <= 300.0 * (1 + 1e-12)
    # One row per sample here (every sample kept), the robot starting at rest.
    step = 2e4 / 400.0
    assert np.max(np.abs(np.diff(np.concatenate([[0.0], left])))) <= step * (1 + 1e-12)
    assert np.max(np.abs(np.diff(np.concatenate([[0.0], right])))) <= step * (1 + 1e-12)
    # The applied (v, omega) are the wheels' (the drive's kinematics).
    v, omega = drive.body_speeds(left, right)
    np.testing.assert_allclose(run.u1, v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.u2, omega, rtol=1e-12, atol=1e-12)


def test_a_saturated_robot_follows_the_same_path_only_slower() -> None:
    """Scaling both wheels keeps dX/dtheta = u1 / u2 (eq. 2): the path as a function of the
    heading is the ideal one; only the time to travel it grows."""
    ideal = simulate(Scenario(start=Pose(1.5, -5.0, 2.0), controller=BesselController(a=-1.0)))
    scenario = Scenario(
        start=Pose(1.5, -5.0, 2.0),
        controller=BesselController(a=-1.0),
        drive=DifferentialDrive(0.105, 0.015, max_wheel_speed=100.0),
        settings=SimulationSettings(engine="sampled", rate=20000.0),
    )
    run = simulate(scenario)
    assert run.saturated_fraction > 0.05
    assert run.final_t > 1.05 * ideal.final_t
    controller = scenario.controller
    along = controller.position(run.theta, ideal.coefficients[0])
    gap = np.hypot(run.x - along[:, 0], run.y - along[:, 1])
    unsaturated = simulate(dataclasses.replace(scenario, drive=None))
    along_free = controller.position(unsaturated.theta, ideal.coefficients[0])
    gap_free = np.hypot(unsaturated.x - along_free[:, 0], unsaturated.y - along_free[:, 1])
    # The same first-order hold error as without a limit, not a different path.
    assert gap.max() < 2.0 * gap_free.max() and gap.max() < 1e-3


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"wheel_diameter": 0.0, "track_width": 0.1}, "wheel_diameter: must be > 0"),
        ({"wheel_diameter": -0.1, "track_width": 0.1}, "wheel_diameter: must be > 0"),
        ({"wheel_diameter": math.inf, "track_width": 0.1}, "wheel_diameter: must be a finite"),
        ({"wheel_diameter": 0.1, "track_width": 0.0}, "track_width: must be > 0"),
        ({"wheel_diameter": 0.1, "track_width": -1.0}, "track_width: must be > 0"),
        (
            {"wheel_diameter": 0.1, "track_width": 0.1, "max_wheel_speed": 0.0},
            "max_wheel_speed: must be > 0",
        ),
        (
            {"wheel_diameter": 0.1, "track_width": 0.1, "max_wheel_speed": math.nan},
            "max_wheel_speed: must be > 0",
        ),
        (
            {"wheel_diameter": 0.1, "track_width": 0.1, "max_wheel_acceleration": -5.0},
            "max_wheel_acceleration: must be > 0",
        ),
    ],
)
def test_bad_drives_name_the_parameter(arguments, message) -> None:
    with pytest.raises(ParameterError, match=message):
        DifferentialDrive(**arguments)
