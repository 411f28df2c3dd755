"""Avoidance modes (issue #15): the table, the scenario key, and the guarded rule
(avoidance/guarded.py) held to eq. (6), to its speed cap and to the trap examples."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import besselnav as bn
from besselnav import cli
from besselnav._validation import ParameterError
from besselnav.avoidance.boundary import BoundaryRule
from besselnav.avoidance.guarded import (
    CASCADE_BREAKS,
    CASCADE_SWITCHES,
    EQ6_POSITION,
    EQ6_SPEED,
    MIN_BETA,
    GuardedRule,
    is_cascade,
)
from besselnav.core import rules
from besselnav.engines import AVOIDANCE
from besselnav.io.scenario_file import load_scenario
from helpers import examples, refused_by_check_and_run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _controller(terms: int) -> bn.BesselController:
    return bn.BesselController(a=-0.01, beta=-5.0, terms=terms)


def _dense_speed(
    controller: bn.BesselController, theta: float, c: np.ndarray, theta_stop: float
) -> np.ndarray:
    """|u1| on 20,000 headings from theta to theta_stop: far finer than the rule's grid."""
    s = np.linspace(math.log(abs(theta)), math.log(theta_stop), 4000)
    return np.abs(controller.forward_speed(math.copysign(1.0, theta) * np.exp(s), c))


def _energy(controller: bn.BesselController, theta: float, c: np.ndarray) -> float:
    """int w(s)^2 ds from theta to 1e-4 by the trapezoid rule on 20,000 points (w = u1 / a)."""
    s = np.linspace(math.log(abs(theta)), math.log(1e-4), 4000)
    w = controller.forward_speed(math.copysign(1.0, theta) * np.exp(s), c) / controller.a
    return float(np.sum(0.5 * (w[1:] ** 2 + w[:-1] ** 2) * np.abs(np.diff(s))))


# -- the guarded rule against eq. (6) ------------------------------------------------------------

states = st.tuples(
    st.integers(3, 6),  # N
    st.floats(0.02, 0.95),  # theta at the hit, as a share of the start's (theta decays to 0)
    st.sampled_from([-1.0, 1.0]),  # the start heading's sign
    st.floats(0.5, 6.0),  # start distance from the goal
    st.floats(-math.pi, math.pi),  # and bearing
    st.floats(0.2, 3.0),  # start heading
    st.floats(0.05, 20.0),  # speed limit
    st.booleans(),  # in a cascade
)


FAST = settings(max_examples=examples(25))


@FAST
@given(states)
def test_every_guarded_switch_meets_eq_6_within_its_beta_range(state) -> None:
    terms, share, sign, distance, bearing, theta0, limit, cascade = state
    controller = _controller(terms)
    theta0 *= sign
    c = controller.fit(distance * math.cos(bearing), distance * math.sin(bearing), theta0)
    theta = share * theta0
    size = abs(theta)
    rule = GuardedRule(controller, 200, 1e-9, limit, 1e-4)
    if cascade:  # three switches just before at this heading: the fourth is a cascade
        rule.history = [(math.log(size), 10.0 * k, 0.0) for k in range(CASCADE_SWITCHES - 1)]
    try:
        outcome = rule.at_hit(theta, c, 0)
    except bn.core.switching.SingularSwitchError:
        return
    if outcome.solution is None:
        assert outcome.status == "precision_lost"
        return
    new = outcome.solution.coefficients
    # Continuity of eq. (6), to the precision the switch tests hold the paper's law to (1e-12
    # m at a metre; relative beyond, where a start far off the heading makes the path large).
    here = controller.position(theta, c)
    np.testing.assert_allclose(
        controller.position(theta, new), here, rtol=0, atol=EQ6_POSITION * max(1.0, *abs(here))
    )
    u1_before = float(controller.forward_speed(theta, c))
    u1_after = float(controller.forward_speed(theta, new))
    beta = u1_after / u1_before
    # Direction: H C' = beta H C for a beta in the rule's range [beta_paper, -MIN_BETA].
    assert controller.beta * (1 + EQ6_SPEED) <= beta <= -MIN_BETA * (1 - EQ6_SPEED)
    assert rule.broken == int(cascade)


@FAST
@given(
    st.integers(3, 5),
    st.floats(0.05, 0.95),
    st.floats(0.5, 5.0),
    st.floats(-math.pi, math.pi),
    st.floats(0.3, 2.5),
)
# Found by a 2,000-example exploration: the paper's beta breaks the limit at the switch, and the
# betas that respect it (|beta| <= 1.5) all turn the segment back faster than the paper's.
@example(terms=3, share=0.8125, distance=1.0, bearing=0.0, theta0=1.0)
def test_the_segment_after_a_guarded_switch_stays_within_the_speed_limit(
    terms, share, distance, bearing, theta0
) -> None:
    controller = _controller(terms)
    c = controller.fit(distance * math.cos(bearing), distance * math.sin(bearing), theta0)
    theta = share * theta0
    u1 = abs(float(controller.forward_speed(theta, c)))
    limit = 1.5 * u1  # the paper's |beta| = 5 would exceed it more than three times
    outcome = GuardedRule(controller, 200, 1e-9, limit, 1e-4).at_hit(theta, c, 0)
    if outcome.solution is None:  # a start whose closed form double precision cannot resolve
        assert BoundaryRule(controller, 200, 1e-9).at_hit(theta, c, 0).status == outcome.status
        return
    new = outcome.solution.coefficients
    u1_after = abs(float(controller.forward_speed(theta, new)))
    assert u1_after <= limit * (1 + 1e-12)  # the rule: |beta| |u1| <= limit
    # Along the whole new segment, sampled far finer than the rule's grid: within the limit
    # whenever some beta of the range keeps it there (the least |beta| is checked here: the
    # peak is convex in beta, so if no end of the range qualifies, the rule may exceed it).
    peak = float(_dense_speed(controller, theta, new, 1e-4).max())
    paper = controller.switch(theta, c)
    if abs(float(controller.forward_speed(theta, paper))) <= limit:
        # The paper's beta is one the rule may take: the rule's segment is no faster than its.
        # (Where it is not, the limit at the switch comes first, and a beta that keeps it can
        # give a faster segment than the paper's: the @example above.)
        assert peak <= max(limit, float(_dense_speed(controller, theta, paper, 1e-4).max()))
    floor = bn.BesselController(a=-0.01, beta=-MIN_BETA, terms=terms)
    floor_peak = float(_dense_speed(controller, theta, floor.switch(theta, c), 1e-4).max())
    if floor_peak <= 0.99 * limit:
        assert peak <= limit, (peak, limit)


def test_without_a_cap_or_cascade_the_guarded_switch_is_the_papers() -> None:
    controller = _controller(4)
    c = controller.fit(1.5, -5.0, 2.0)
    outcome = GuardedRule(controller, 200, 1e-9, math.inf, 1e-4).at_hit(0.7, c, 0)
    assert outcome.solution is not None
    np.testing.assert_allclose(
        outcome.solution.coefficients, controller.switch(0.7, c), rtol=1e-13, atol=0
    )


@FAST
@given(st.integers(4, 6), st.floats(0.05, 0.95), st.floats(-4.0, 4.0), st.floats(0.3, 2.5))
def test_a_cascade_break_takes_the_solution_of_least_energy(terms, share, y0, theta0) -> None:
    controller = _controller(terms)
    c = controller.fit(3.0, y0, theta0)
    theta = share * theta0
    rule = GuardedRule(controller, 200, 1e-9, math.inf, 1e-4)
    rule.history = [(math.log(theta), 10.0 * k, 0.0) for k in range(CASCADE_SWITCHES - 1)]
    outcome = rule.at_hit(theta, c, 0)
    assert outcome.solution is not None
    paper = controller.switch(theta, c)  # no cap: the same beta
    # By an independent quadrature (the rule minimises a grid sum): no more energy than the
    # minimum-norm solution's, which is one member of the family.
    assert _energy(controller, theta, outcome.solution.coefficients) <= _energy(
        controller, theta, paper
    ) * (1 + 1e-3)


# -- cascades ------------------------------------------------------------------------------------


def test_cascades_are_switches_accumulating_in_log_theta_or_bouncing() -> None:
    close = [(-1.0 + 0.02 * k, 3.0 * k, 0.0) for k in range(CASCADE_SWITCHES)]
    assert is_cascade(close)
    spread = [(-1.0 + 0.2 * k, 3.0 * k, 0.0) for k in range(CASCADE_SWITCHES)]
    assert not is_cascade(spread)
    # Two places, visited alternately (the zeno trap's pattern), headings far apart.
    bounce = [(-0.5 * k, 0.0, 0.0) if k % 2 == 0 else (-0.5 * k, 2.0, 1.0) for k in range(4)]
    assert is_cascade(bounce)
    assert not is_cascade(bounce[:3])


def test_a_cascade_that_is_not_broken_ends_the_run_cascade() -> None:
    controller = _controller(3)
    c = controller.fit(1.5, -5.0, 2.0)
    rule = GuardedRule(controller, 200, 1e-9, 1.0, 1e-4)
    statuses = [rule.at_hit(0.7, c, k).status for k in range(CASCADE_SWITCHES + CASCADE_BREAKS)]
    # The same heading again and again: a cascade from the fourth switch on, given up after
    # CASCADE_BREAKS attempts to break it.
    assert statuses[:-1] == [None] * (len(statuses) - 1)
    assert statuses[-1] == "cascade"
    assert "cascade" in rules.STATUS_NAMES and "cascade" not in rules.BATCH_STATUS_NAMES


# -- the trap examples ---------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["analytic", "ode"])
@pytest.mark.parametrize("name", ["zeno-trap", "two-circles"])
def test_guarded_reaches_the_goal_of_the_trap_examples(name: str, engine: str) -> None:
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    guarded = dataclasses.replace(scenario, avoidance="guarded")
    result = bn.simulate(guarded, engine=engine)
    assert result.status == "converged"
    # The speed never exceeds the limit without a drive: the fitted first segment's peak,
    # computed here by dense sampling of the closed form.
    controller = scenario.controller
    c0 = controller.fit(1.5, -5.0, 2.0)
    first_peak = float(_dense_speed(controller, 2.0, c0, 1e-4).max())
    for event in result.events:
        assert abs(event.u1_after) <= first_peak * (1 + 1e-6)
    if name == "zeno-trap":  # the paper's law loses precision in the trap
        assert bn.simulate(scenario, engine=engine).status == "precision_lost"


def test_guarded_sampled_ends_nearer_the_goal_of_the_zeno_trap() -> None:
    scenario = load_scenario(EXAMPLES / "zeno-trap.toml").replace_settings(engine="sampled")
    paper = bn.simulate(scenario)
    guarded = bn.simulate(dataclasses.replace(scenario, avoidance="guarded"))
    assert guarded.switches < paper.switches
    assert guarded.final_distance < 0.01 < paper.final_distance


# -- the setting ---------------------------------------------------------------------------------


def test_the_default_is_the_paper_and_the_table_names_every_mode() -> None:
    assert bn.Scenario(bn.Pose(1.5, -5.0, 2.0)).avoidance == "paper"
    assert list(AVOIDANCE) == ["paper", "guarded", "planned", "sensed"]
    assert "avoidance" not in bn.Scenario(bn.Pose(1.5, -5.0, 2.0)).to_dict()["controller"]


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('avoidance = "guardd"', r"controller\.avoidance: unknown mode 'guardd' \(did you mean "),
        ('avoidance = "planned"', r": obstacles: avoidance 'planned' plans over the map of the"),
        ("avoidance = 3", r"controller\.avoidance: must be a string"),
        ('avoidance = "guarded"\nterms = 2', r"controller\.terms: must be >= 3 for avoidance"),
    ],
)
def test_bad_avoidance_is_one_line_exit_2(tmp_path, capsys, monkeypatch, line, message) -> None:
    path = tmp_path / "scenario.toml"
    path.write_text(f"version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n[controller]\n{line}\n")
    monkeypatch.chdir(tmp_path)
    refused_by_check_and_run(path, capsys, message)


def test_check_names_the_mode_and_a_summary_carries_it(tmp_path, capsys) -> None:
    text = (
        (EXAMPLES / "zeno-trap.toml")
        .read_text()
        .replace("terms = 4", 'terms = 4\navoidance = "guarded"')
    )
    path = tmp_path / "trap.toml"
    path.write_text(text)
    assert cli.main(["check", str(path)]) == 0
    assert "avoidance   guarded" in capsys.readouterr().out
    scenario = load_scenario(path)
    assert scenario.avoidance == "guarded"
    assert scenario.to_dict()["controller"]["avoidance"] == "guarded"
    assert bn.simulate(scenario).to_dict()["avoidance"] == "guarded"


def test_the_batch_engine_refuses_guarded() -> None:
    from besselnav.engines.batch import simulate_batch

    scenario = load_scenario(EXAMPLES / "zeno-trap.toml")
    guarded = dataclasses.replace(scenario, avoidance="guarded")
    with pytest.raises(ParameterError, match=r"avoidance: .*paper's switching rule only"):
        simulate_batch(guarded, np.array([1.5]), np.array([-5.0]), np.array([2.0]))


# -- the benchmark's bessel-guarded --------------------------------------------------------------


def test_bessel_guarded_commands_stay_within_the_speed_limit_where_bessels_do_not() -> None:
    from besselnav.bench.controllers import make_controller
    from besselnav.bench.loop import run_case
    from besselnav.bench.world import Case, Limits, World
    from besselnav.core.obstacles import Circle

    limits = Limits()
    world = World((Circle(4.0, 0.1, 0.8),), (-1.0, 9.0, -4.0, 4.0))
    case = Case("t", 0, world, (0.0, 0.0, 0.0), (8.0, 0.0), goal_theta=-1.5)
    speeds: dict[str, float] = {}
    for name in ("bessel", "bessel-guarded"):
        controller = make_controller(name)
        commands: list[float] = []
        command = controller.compute_command

        def recorded(readings, command=command, commands=commands):
            v, omega = command(readings)
            commands.append(abs(v))
            return v, omega

        controller.compute_command = recorded  # type: ignore[method-assign]
        record = run_case(controller, case, limits)
        if name == "bessel":
            assert record.switches >= 1  # the circle is met (bessel-guarded plans round it)
        speeds[name] = max(commands)
        # The controller's own count agrees with the commands recorded here.
        over = sum(1 for v in commands if v > limits.max_speed * (1 + 1e-9))
        assert record.counters["over_speed"] == over
    assert speeds["bessel"] > limits.max_speed  # the paper's beta = -5 sends it off faster
    assert speeds["bessel-guarded"] <= limits.max_speed
