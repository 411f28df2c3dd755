"""The benchmark's controllers against their textbook behaviour, run by the shared loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import besselnav as bn
from besselnav import Circle
from besselnav._validation import ParameterError
from besselnav.bench.controllers import (
    CONTROLLERS,
    BarrierGains,
    BesselNav,
    DynamicWindow,
    Polar,
    PolarCBF,
    PolarGains,
    make_controller,
    polar_law,
)
from besselnav.bench.loop import run_case, task_for
from besselnav.bench.world import Case, Limits, World
from helpers import examples

EMPTY = World((), (-10.0, 10.0, -10.0, 10.0))


class Recording:
    """A controller wrapped so that its raw commands (before the loop's limits) are kept."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name, self.sensors, self.map_given = inner.name, inner.sensors, inner.map_given
        self.commands: list[tuple[float, float]] = []
        if hasattr(inner, "applied"):
            self.applied = inner.applied  # the contact rule's braking (besselnav.loop.Notified)

    @property
    def ending(self):
        return self.inner.ending

    def reset(self, task) -> None:
        self.inner.reset(task)

    def compute_command(self, readings):
        command = self.inner.compute_command(readings)
        self.commands.append(command)
        return command

    def counters(self):
        return self.inner.counters()


# -- polar ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("side", range(8))
@pytest.mark.parametrize("facing", ["towards", "away"])
def test_polar_converges_exponentially_to_a_pose_from_every_side(side, facing) -> None:
    bearing = side * math.pi / 4
    sx, sy = 3.0 * math.cos(bearing), 3.0 * math.sin(bearing)
    heading = math.atan2(-sy, -sx) + (math.pi if facing == "away" else 0.0)
    limits = Limits(goal_tolerance=1e-3, time_limit=30.0)
    record = run_case(Polar(), Case("e", 0, EMPTY, (sx, sy, heading), (0.0, 0.0), 0.0), limits)
    assert record.status == "success"
    rho = np.hypot(record.x, record.y)
    # Near the goal rho' = -k_rho rho cos(alpha): log rho falls on a line of slope -k_rho
    # (-ln(1 - k_rho T) / T = 3.25 /s under zero-order hold at 20 Hz).
    tail = rho <= 0.3
    assert np.count_nonzero(tail) >= 20
    slope, intercept = np.polyfit(record.t[tail], np.log(rho[tail]), 1)
    assert -1.15 * 3.0 <= slope <= -0.95 * 3.0
    assert np.max(np.abs(np.log(rho[tail]) - (slope * record.t[tail] + intercept))) < 0.15
    # The whole way: rho(t) <= rho(0) e^(-lambda (t - t_s)) with the speed limit's delay
    # t_s = rho(0) / max_speed and lambda = k_rho / 2.
    bound = 3.0 * np.exp(-1.5 * np.maximum(record.t - 3.0 / limits.max_speed, 0.0))
    assert np.all(rho <= bound + 1e-9)
    # Corke's rule: backwards when the goal is behind, forwards when ahead.
    if facing == "away":
        assert np.max(record.v) <= 0.0 and np.min(record.v) < -1.0
    else:
        assert np.min(record.v) >= 0.0 and np.max(record.v) > 1.0


def test_polar_gains_are_checked() -> None:
    with pytest.raises(ParameterError, match="k_alpha"):
        PolarGains(k_rho=3.0, k_alpha=2.0)
    with pytest.raises(ParameterError, match="k_beta"):
        PolarGains(k_beta=1.0)


# -- polar-cbf ------------------------------------------------------------------------------------

BLOCKED = World((Circle(4.0, 0.1, 0.8),), (-1.0, 9.0, -4.0, 4.0))
BLOCKED_CASE = Case("t", 0, BLOCKED, (0.0, 0.0, 0.0), (8.0, 0.0), goal_theta=0.0)


def test_polar_cbf_avoids_the_circle_that_polar_drives_into() -> None:
    assert run_case(Polar(), BLOCKED_CASE, Limits()).status == "collision"
    record = run_case(PolarCBF(), BLOCKED_CASE, Limits())
    assert record.status == "success"
    assert record.min_clearance > 0.0
    assert record.qp_solves == record.steps
    # With a faster barrier (gamma 2 /s, as before the two-suite tuning chose 1 /s) the box of
    # the limits meets the constraint at every sample; at the default's gamma the robot comes
    # nearer before it binds, and a few samples are infeasible (stops, counted).
    faster = PolarCBF(barrier=BarrierGains(gamma=2.0, turn_weight=0.1))
    record = run_case(faster, BLOCKED_CASE, Limits())
    assert record.status == "success" and record.qp_infeasible == 0


@pytest.mark.parametrize("world", ["open", "one circle"])
def test_polar_cbf_reaches_a_goal_behind_it_driving_backwards(world) -> None:
    # The goal straight behind the start: the polar law drives the whole way backwards (Corke's
    # rule), so the barrier's point must lead on that side. With it ahead of the axle (the
    # defect of issue #31) this circle's run ends stuck 0.03 m from it: turning to pass swings
    # the trailing point towards the circle, which the filter forbids.
    regions = () if world == "open" else (Circle(-3.0, 0.3, 0.8),)
    case = Case("t", 0, World(regions, (-10.0, 10.0, -10.0, 10.0)), (0.0, 0.0, 0.0), (-8.0, 0.0))
    recorder = Recording(PolarCBF())
    record = run_case(recorder, case, Limits())
    assert record.status == "success" and record.min_clearance > 0.0
    assert all(v <= 1e-12 for v, _ in recorder.commands)  # backwards the whole way


def test_polar_cbf_commands_are_applied_as_solved() -> None:
    # Its box is the speed limits within what the acceleration limits reach: the loop's limits
    # leave every solution as it is, so the barrier holds for what the robot does.
    # Gains at which every sample's QP is feasible here (an infeasible one commands a stop,
    # which the acceleration limits do not apply as sent): the box does not depend on them.
    controller = Recording(PolarCBF(barrier=BarrierGains(gamma=2.0, turn_weight=0.1)))
    record = run_case(controller, BLOCKED_CASE, Limits())
    commands = np.array(controller.commands)
    assert record.qp_infeasible == 0
    assert np.allclose(commands[:, 0], record.v, atol=1e-9, rtol=0.0)
    assert np.allclose(commands[:, 1], record.omega, atol=1e-9, rtol=0.0)
    # ... and the barrier did act: somewhere it departs from the polar law's command clipped to
    # the same box (which is what the QP gives without barrier rows).
    limits = Limits()
    v0, w0 = np.append(0.0, record.v[:-1]), np.append(0.0, record.omega[:-1])
    dv, dw = limits.max_acceleration * limits.period, limits.max_turn_acceleration * limits.period
    poses = zip(record.x[:-1], record.y[:-1], record.theta[:-1], strict=True)
    nominal = np.array([polar_law(pose, (8.0, 0.0, 0.0), PolarGains(), 1.0) for pose in poses])
    v_box = np.clip(nominal[:, 0], np.maximum(v0 - dv, -2.0), np.minimum(v0 + dv, 2.0))
    w_box = np.clip(nominal[:, 1], np.maximum(w0 - dw, -3.0), np.minimum(w0 + dw, 3.0))
    assert np.max(np.abs(w_box - commands[:, 1])) > 0.2
    assert np.max(np.abs(v_box - commands[:, 0])) > 0.05


@st.composite
def small_worlds(draw):
    count = draw(st.integers(1, 4))
    circles = tuple(
        Circle(
            draw(st.floats(1.0, 6.0)),
            draw(st.floats(-2.0, 2.0)),
            draw(st.floats(0.15, 1.0)),
        )
        for _ in range(count)
    )
    world = World(circles, (-1.0, 8.0, -4.0, 4.0))
    start = (0.0, draw(st.floats(-1.5, 1.5)), draw(st.floats(-math.pi, math.pi)))
    goal = (7.0, draw(st.floats(-1.5, 1.5)))
    return world, start, goal


@settings(max_examples=examples(12), deadline=None)
@given(small_worlds())
def test_polar_cbf_never_enters_a_region_while_its_qp_is_feasible(drawn) -> None:
    world, start, goal = drawn
    clear = world.clearance(np.array([start[:2], goal]))
    if np.any(clear <= 0.05):
        return
    controller = PolarCBF()
    record = run_case(controller, Case("p", 0, world, start, goal), Limits(time_limit=15.0))
    assert record.qp_solves == record.steps
    if record.qp_infeasible == 0:
        assert record.status != "collision"
        assert record.min_clearance >= 0.0


def test_polar_cbf_without_the_solver_says_how_to_install_it(monkeypatch) -> None:
    # Clarabel is a dependency of besselnav (no extra): the message names the package.
    import builtins

    real = builtins.__import__

    def refuse(name, *args, **kwargs):
        if name == "clarabel":
            raise ImportError("no clarabel")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", refuse)
    with pytest.raises(ImportError, match=r"polar-cbf .* Clarabel .* pip install clarabel"):
        PolarCBF()


# -- dwa ------------------------------------------------------------------------------------------


def test_dwa_reaches_the_goal_in_an_empty_world() -> None:
    case = Case("t", 0, EMPTY, (0.0, 0.0, 2.5), (6.0, 2.0))
    record = run_case(DynamicWindow(), case, Limits())
    assert record.status == "success"
    assert record.path_length < 1.3 * math.hypot(6.0, 2.0) + 1.0


def test_dwa_goes_round_a_circle_in_the_way() -> None:
    record = run_case(DynamicWindow(), BLOCKED_CASE, Limits())
    assert record.status == "success"
    assert record.min_clearance > 0.0
    # It did go round: past x = 4 it was more than the radius off the centre's line.
    assert np.max(np.abs(record.y - 0.1)) > 0.8
    assert run_case(Polar(), BLOCKED_CASE, Limits()).status == "collision"


# -- bessel ---------------------------------------------------------------------------------------


def test_bessel_in_the_loop_is_the_sampled_engine() -> None:
    # The paper's example at a = -0.1 (20 Hz), limits that never bind.  The engine's region is
    # the loop's grown by the contact margin: the law judges ``reading - margin``.
    margin, a = 0.1, -0.1
    free = Limits(
        max_speed=1e6,
        max_turn_rate=1e6,
        max_acceleration=1e9,
        max_turn_acceleration=1e9,
        goal_tolerance=1e-6,
        time_limit=1e4,
        stuck_time=1e4,
    )
    world = World((Circle(0.3, -1.2, 0.3),), (-3.0, 3.0, -6.0, 1.0))
    case = Case("t", 0, world, (1.5, -5.0, 2.0), (0.0, 0.0), goal_theta=0.0)
    controller = BesselNav(a=a, contact_margin=margin)
    record = run_case(controller, case, free)
    scenario = bn.Scenario(
        start=bn.Pose(1.5, -5.0, 2.0),
        controller=bn.BesselController(a=a),
        regions=(Circle(0.3, -1.2, 0.3 + margin),),
        settings=bn.SimulationSettings(engine="sampled", rate=20.0, samples=10**5),
    )
    engine = bn.simulate(scenario)
    assert engine.switches == record.switches == 1
    assert controller.switches[0].k * free.period == pytest.approx(engine.events[0].t, abs=1e-12)
    assert record.status == "stopped" and engine.status == "stopped"
    assert record.steps == engine.steps
    assert record.x[-1] == pytest.approx(engine.final_x, abs=1e-9)
    assert record.y[-1] == pytest.approx(engine.final_y, abs=1e-9)
    assert record.min_clearance == pytest.approx(engine.min_clearance + margin, abs=1e-6)


def test_bessel_time_scale_keeps_the_first_segment_within_the_limits() -> None:
    limits = Limits(time_limit=200.0, stuck_time=200.0)
    controller = Recording(BesselNav())
    case = Case("t", 0, EMPTY, (-4.0, 1.0, 0.3), (0.0, 0.0))
    record = run_case(controller, case, limits)
    u1 = np.array([c[0] for c in controller.commands])
    u2 = np.array([c[1] for c in controller.commands])
    assert record.status == "success" and record.switches == 0
    assert np.max(np.abs(u1)) <= limits.max_speed * (1 + 1e-3)
    assert np.max(np.abs(u1)) >= 0.95 * limits.max_speed  # the rule is tight, not timid
    assert np.max(np.abs(u2)) <= limits.max_turn_rate * (1 + 1e-9)
    # No goal heading: the start heading offset is the rule's.
    offset = controller.inner.offset
    assert abs(record.theta[0] - controller.inner.goal.theta) == pytest.approx(offset)


def test_bessel_uses_a_given_goal_heading_within_pi_of_the_start() -> None:
    controller = BesselNav()
    case = Case("t", 0, EMPTY, (-4.0, 1.0, 0.3), (0.0, 0.0), goal_theta=0.5 + 2 * math.pi)
    controller.reset(task_for(controller, case, Limits()))
    assert controller.goal.theta == pytest.approx(0.5)


# -- the table ------------------------------------------------------------------------------------


def test_every_controller_pickles_before_and_after_a_run() -> None:
    # The runner may send controllers to other processes (local workers, Dask).
    import pickle

    case = Case("t", 0, BLOCKED, (0.0, 0.0, 0.3), (8.0, 0.0))
    for name in CONTROLLERS:
        controller = make_controller(name)
        pickle.loads(pickle.dumps(controller))
        first = run_case(controller, case, Limits(time_limit=1.0))
        again = run_case(pickle.loads(pickle.dumps(controller)), case, Limits(time_limit=1.0))
        assert np.array_equal(first.x, again.x) and first.status == again.status


def test_every_controller_is_made_by_name_and_a_typo_is_named() -> None:
    for name in CONTROLLERS:
        assert make_controller(name).name == name
    with pytest.raises(ParameterError, match="did you mean 'polar-cbf'"):
        make_controller("polar_cbf")
