"""The body limits a plant applies (``besselnav.loop.limits``, ``[robot.limits]`` of a scenario
file): a limit that does not bind changes nothing, and one that binds holds at every sample of
the sampled engine in the paper's and the guarded mode.

Checked against the command itself (a command within the limits comes back as it is, to the
bit), the run without limits (the same samples, statuses and share of limited samples), and each
limit applied to the recorded speeds."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import besselnav as bn
from besselnav.loop.limits import BodyLimits, MotionLimits

PROBES = Path(__file__).resolve().parent / "fixtures" / "loop-probes"
LIMITS = MotionLimits(
    max_speed=2.0, max_turn_rate=3.0, max_acceleration=4.0, max_turn_acceleration=8.0
)
PERIOD = 0.05

speeds = st.floats(-1.0, 1.0)


@given(v=speeds, omega=speeds, dv=speeds, domega=speeds)
def test_a_command_within_every_limit_comes_back_as_it_is(v, omega, dv, domega) -> None:
    # The previous command within the speed limits and the change within max_acceleration T.
    previous = (2.0 * v, 3.0 * omega)
    command = (
        min(2.0, max(-2.0, previous[0] + 4.0 * PERIOD * dv)),
        min(3.0, max(-3.0, previous[1] + 8.0 * PERIOD * domega)),
    )
    delivered = LIMITS.deliver(command, previous, (0.0, 0.0), PERIOD)
    assert (delivered.v, delivered.omega) == command
    assert not delivered.limited


@pytest.mark.parametrize("command", [(1e-17, 0.0), (0.0, -1e-300), (0.1 + 2e-17, 1e-20)])
def test_a_small_command_after_a_larger_one_is_not_rounded_away(command) -> None:
    # previous + (command - previous) rounds to 0 or to previous here: no limit binds, so the
    # command itself goes to the robot.
    delivered = LIMITS.deliver(command, (0.1, 0.05), (0.0, 0.0), PERIOD)
    assert (delivered.v, delivered.omega) == command
    assert not delivered.limited


def test_a_limit_that_binds_is_said_to() -> None:
    delivered = LIMITS.deliver((3.0, 0.0), (2.0, 0.0), (0.0, 0.0), PERIOD)
    assert delivered.v == 2.0 and delivered.limited
    delivered = LIMITS.deliver((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), PERIOD)
    assert delivered.v == pytest.approx(4.0 * PERIOD, rel=1e-15) and delivered.limited


def _with_limits(scenario: bn.Scenario, limits: BodyLimits) -> bn.Scenario:
    return dataclasses.replace(scenario, limits=limits)


@pytest.mark.parametrize(
    "probe", ["kalman-filter-and-drive", "kicks-and-noisy-distance", "guarded-mode"]
)
def test_limits_that_never_bind_leave_the_run_as_it_was(probe: str) -> None:
    scenario = bn.load_scenario(PROBES / f"{probe}.toml")
    free = bn.simulate(scenario)
    far = bn.simulate(_with_limits(scenario, BodyLimits(max_speed=1e6, max_acceleration=1e6)))
    # With body limits the loop steps sample by sample (the closed-form stretches apply only
    # without them), so the positions are the plant's arcs, not G(theta) C: equal to 1e-9 m.
    assert far.steps == free.steps and len(far.t) == len(free.t)
    for name in ("x", "y", "theta", "u1", "u2", "clearance"):
        np.testing.assert_allclose(getattr(far, name), getattr(free, name), rtol=0, atol=1e-9)
    assert far.saturated_fraction == free.saturated_fraction
    assert far.status == free.status


@pytest.mark.parametrize("avoidance", ["paper", "guarded"])
def test_binding_limits_hold_at_every_sample(avoidance: str) -> None:
    scenario = bn.load_scenario(PROBES / "circle-at-10hz.toml")
    if avoidance == "guarded":
        scenario = bn.load_scenario(PROBES / "guarded-mode.toml")
    limits = BodyLimits(
        max_speed=0.05, max_turn_rate=0.02, max_acceleration=0.02, max_turn_acceleration=0.01
    )
    result = bn.simulate(_with_limits(scenario, limits).replace_settings(samples=10**6))
    free = bn.simulate(scenario.replace_settings(samples=10**6))
    period = 1.0 / scenario.settings.rate
    # Each row's speeds were held to the next row; a switch's row pair shares a time.
    held = np.diff(result.t) > 0.0
    u1, u2 = result.u1[:-1][held], result.u2[:-1][held]
    assert np.max(np.abs(u1)) <= 0.05 * (1 + 1e-12)
    assert np.max(np.abs(u2)) <= 0.02 * (1 + 1e-12)
    assert np.max(np.abs(np.diff(u1))) <= 0.02 * period * (1 + 1e-9)
    assert np.max(np.abs(np.diff(u2))) <= 0.01 * period * (1 + 1e-9)
    # The limits bound: the free run is faster than they allow.
    assert np.max(np.abs(free.u1)) > 0.05
    assert result.status in bn.core.statuses.MEANINGS
    assert math.isfinite(result.final_distance)
