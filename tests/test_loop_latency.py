"""Compute time as a deadline (``LoopSettings.latency``): misses counted, commands acting late.

The controller's calls are timed by a fake clock it advances itself, so that nothing here depends
on the machine's timing; the expected speeds are worked out by hand from the delay rule
(``ceil(compute / T)`` samples, the previous command held), not taken from the loop.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from besselnav.core.obstacles import Circle, RegionSet
from besselnav.loop import KinematicPlant, LoopSettings, MotionLimits, Task, TimeLimit, run

RATE = 20.0
PERIOD = 1.0 / RATE
PERIOD_NS = 50_000_000
STEPS = 12


class Clocked:
    """A controller whose every call takes ``compute_ns`` on the fake clock it owns, and whose
    ``n``-th call (from 0) commands ``v = 0.1 (n + 1)`` m/s straight ahead (or ``law(x)``)."""

    name = "clocked"
    sensors = ("pose",)
    ending = None

    def __init__(self, compute_ns: int, law=None) -> None:
        self.compute_ns = compute_ns
        self.now = 0
        self.law = law
        self.called_at: list[int] = []

    def clock(self) -> int:
        return self.now

    def reset(self, task) -> None:
        self.called_at = []

    def compute_command(self, readings):
        self.now += self.compute_ns
        self.called_at.append(readings.k)
        if self.law is not None:
            return self.law(readings.pose[0])
        return (0.1 * len(self.called_at), 0.0)

    def counters(self) -> dict[str, int]:
        return {}


def straight(controller: Clocked, latency, world: RegionSet | None = None, steps: int = STEPS):
    """Run ``controller`` on the unlimited kinematic plant from the origin, heading along x."""
    settings = LoopSettings(
        rate=RATE,
        endings=(TimeLimit(steps, "timeout"),),
        stop_on_collision=True,
        latency=latency,
        clock=controller.clock,
    )
    world = world or RegionSet(())
    task = Task((0.0, 0.0, 0.0), (100.0, 0.0), None, MotionLimits(), RATE)
    from besselnav.loop import PoseReader

    return run(KinematicPlant(MotionLimits()), [PoseReader()], controller, world, settings, task)


@pytest.mark.parametrize(
    ("latency", "compute", "delay", "misses"),
    [
        ("measured", 1.3, 2, 6),  # 1.3 periods: the next boundary is two samples on
        ("measured", 0.3, 1, 0),  # within the period: acts at the next sample, no miss
        (0.13, 0.0, 3, 0),  # a fixed 2.6 periods, whatever the call took
        (0.1, 2.5, 2, 6),  # exactly two periods; the misses are the measured calls'
        (3 * PERIOD, 0.0, 3, 0),  # 0.15000000000000002 s: three periods, despite the rounding
    ],
)
def test_commands_act_late_by_the_samples_their_compute_spans(latency, compute, delay, misses):
    controller = Clocked(round(compute * PERIOD_NS))
    record = straight(controller, latency)
    # By hand: the controller, busy, is called every `delay` samples, at 0, d, 2d, ...; its n-th
    # command (v = 0.1 (n + 1)) acts over samples (n + 1) d .. (n + 2) d - 1; at rest before.
    calls = list(range(0, STEPS, delay))
    expected = [0.0 if k < delay else 0.1 * (k // delay) for k in range(STEPS)]
    assert controller.called_at == calls
    assert record.status == "timeout" and record.steps == STEPS
    np.testing.assert_allclose(record.samples["u1"][:-1], expected, rtol=0, atol=1e-15)
    # The straight line: x is the sum of the speeds held over each period.
    assert record.samples["x"][-1] == pytest.approx(PERIOD * sum(expected), rel=1e-12)
    assert record.deadline_misses == misses == (len(calls) if compute > 1.0 else 0)
    assert record.compute_us_max == pytest.approx(compute * PERIOD * 1e6)


def test_no_latency_and_a_zero_latency_act_at_once():
    """Commands act from their own sample (the runs before latency existed); a latency of 0 is
    the same run, and a slow call still counts as a miss."""
    for latency in (None, 0.0):
        controller = Clocked(2 * PERIOD_NS)
        record = straight(controller, latency)
        assert controller.called_at == list(range(STEPS))
        expected = [0.1 * (k + 1) for k in range(STEPS)]
        np.testing.assert_allclose(record.samples["u1"][:-1], expected, rtol=0, atol=1e-15)
        assert record.deadline_misses == STEPS


def test_a_late_stop_is_carried_into_the_obstacle_and_detected():
    """1 m/s (at once: no acceleration limit) towards a disc whose edge is at x = 0.52; the
    controller commands rest once it reads x >= 0.3.  At once it stops at x = 0.3; 0.2 s late
    (four periods, and called only every fourth sample) the held 1 m/s carries it on through the
    held samples into the disc, and the check between samples finds the entry."""
    world = RegionSet((Circle(0.72, 0.0, 0.2),))

    def law(x: float) -> tuple[float, float]:
        return (0.0, 0.0) if x >= 0.3 - 1e-12 else (1.0, 0.0)

    on_time = straight(Clocked(0, law), None, world, steps=40)
    assert on_time.status == "timeout"
    assert on_time.samples["x"][-1] == pytest.approx(0.3)
    assert on_time.min_clearance == pytest.approx(0.22)
    late = straight(Clocked(0, law), 0.2, world, steps=40)
    # By hand: at rest over samples 0-3; calls at samples 0, 4, 8 (reading x = 0, 0, 0.2) each
    # command 1 m/s, acting from sample 4 on, so x_k = 0.05 (k - 4); the call at sample 12
    # reads x = 0.4 and commands rest, which would act from sample 16, but sample 14's arc
    # (x from 0.5 to 0.55) enters the disc: the run ends there, after 15 samples.
    assert late.status == "collision"
    assert late.steps == 15
    assert late.samples["x"][-1] == pytest.approx(0.55, rel=1e-12)
    assert late.min_clearance == pytest.approx(-0.03, abs=1e-4)


def test_the_benchmark_settings_without_latency_are_those_before_it():
    """No latency leaves the settings, and so the fingerprint old chunks resume by, as they were;
    a latency is part of them."""
    from besselnav.bench.runner import BenchSettings

    plain = BenchSettings(("random-circles",), ("dwa",))
    assert "latency" not in plain.to_dict()
    measured = BenchSettings(("random-circles",), ("dwa",), latency="measured")
    assert measured.to_dict()["latency"] == "measured"
    assert measured.fingerprint() != plain.fingerprint()
    with pytest.raises(ValueError, match="latency"):
        BenchSettings(("random-circles",), ("dwa",), latency=math.inf)
