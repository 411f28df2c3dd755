"""Each file of the compiled batch kernel against its numpy twin, on random inputs.

The kernel (``besselnav/engines/batch/``) re-implements the numpy core in scalar loops; its
functions are called here directly, one pair per test: ``J_n`` and the closed form (basis),
clearances per shape (obstacles), the speed bounds, which must *bound* the true speed (checked
against dense sampling, not only against the twin), the root polish and a segment's first hit
(hits), the path-length quadrature (analytic), the min-norm solve (switching) and the case
driver's statuses (hybrid).  ``tests/test_batch.py`` is the end-to-end check.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from besselnav import (
    BESSEL,
    BesselController,
    Circle,
    Goal,
    Polygon,
    Pose,
    Scenario,
    SimulationSettings,
    Wall,
    load_scenario,
)
from besselnav import simulate as simulate_case
from besselnav.core import rules
from besselnav.core.hits import _polish
from besselnav.core.switching import (
    SingularSwitchError,
    fit_start,
    minimum_norm_solution,
    switch_law,
)
from besselnav.engines.analytic import trace_analytic
from besselnav.engines.batch import _BatchEngine, _interval_bound_factors, pack_regions
from besselnav.engines.batch import analytic as k_analytic
from besselnav.engines.batch import basis as k_basis
from besselnav.engines.batch import hits as k_hits
from besselnav.engines.batch import hybrid as k_hybrid
from besselnav.engines.batch import obstacles as k_obstacles
from besselnav.engines.batch import switching as k_switching
from besselnav.engines.hybrid import LocalProblem
from helpers import examples

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
seeds = st.integers(0, 2**32 - 1)


def coefficients(rng: np.random.Generator, terms: int) -> np.ndarray:
    """Random C over many scales, as fits and many switches make them (terms that cancel)."""
    return rng.normal(size=terms) * 10.0 ** rng.uniform(-2, 4, size=terms)


def workspace(points: int, terms: int) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The scratch arrays trace_cases allocates per block (see ``engines/batch/layout.py``)."""
    work = (
        *(np.empty(points) for _ in range(6)),
        np.empty(terms + 2),
        np.empty((rules.MAX_LEVELS + 2, 6)),
        np.empty(4),
    )
    solver = (
        np.empty((3, terms)),
        np.empty((terms, 3)),
        np.empty((3, terms + 3)),
        np.empty((2, terms + 3)),
        np.empty((3, 3)),
    )
    return work, solver


def true_speed(s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``w = (H/a)(e^s) C`` by the numpy basis (scipy's J_n)."""
    return np.asarray(BESSEL.velocity_row(np.exp(s), len(c)) @ c)


# -- basis.py: J_n and the closed form ----------------------------------------------------------


@settings(max_examples=examples(200), deadline=None)
@given(x=st.floats(1e-8, 45.0), top=st.integers(3, 20))
def test_bessel_orders_equal_the_numpy_basis(x: float, top: int) -> None:
    out = np.empty(top + 1)
    k_basis.bessel_orders(x, top, out)
    expected = BESSEL.bessel(np.arange(top + 1), x)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-14)
    if x < 1e-3:  # and relatively where J_n is tiny (many orders make the series underflow)
        np.testing.assert_allclose(out[1], expected[1], rtol=1e-13)


@settings(max_examples=examples(200), deadline=None)
@given(
    theta=st.floats(1e-4, 20.0),
    terms=st.integers(3, 10),
    seed=seeds,
    mirror=st.sampled_from([1.0, -1.0]),
)
def test_closed_form_equals_the_numpy_basis(
    theta: float, terms: int, seed: int, mirror: float
) -> None:
    c = coefficients(np.random.default_rng(seed), terms)
    j = np.empty(terms + 2)
    system = np.empty((3, terms))
    k_basis.closed_form(theta, terms, j, system)
    g, h = BESSEL.position_and_velocity(theta, terms)
    scale = np.abs(np.vstack([g, h[None]])).max(axis=1, keepdims=True)
    np.testing.assert_allclose(system, np.vstack([g, h[None]]), rtol=0, atol=1e-13 * scale.max())
    # X = G C and w = (H/a) C at s = log(theta), x mirrored for negative headings (G(-t) =
    # diag(-1, 1) G(t)).
    x, y, w = k_basis.evaluate(math.log(theta), c, mirror, j)
    ex, ey, ew = BESSEL.closed_form_at(theta, c)
    size = float(np.abs(g).max() * np.abs(c).sum() + np.abs(h * c).sum())
    assert abs(x - mirror * ex) <= 1e-13 * size
    assert abs(y - ey) <= 1e-13 * size
    assert abs(w - ew) <= 1e-13 * size


# -- basis.py: the speed bounds, against the numpy bounds and the true speed -------------------


@settings(max_examples=examples(150), deadline=None)
@given(top=st.floats(1e-3, 12.0), terms=st.integers(3, 10), seed=seeds)
def test_speed_bounds_equal_the_numpy_bounds_and_bound_the_speed(
    top: float, terms: int, seed: int
) -> None:
    c = coefficients(np.random.default_rng(seed), terms)
    speed, slope = k_basis.speed_bounds(top, c)
    # The numpy twin: |dX/ds| <= top * slope_bound, |dw/ds| <= speed_slope_bound (Basis docs).
    assert speed == pytest.approx(top * float(BESSEL.slope_bound(c, top)), rel=1e-13)
    assert slope == pytest.approx(float(BESSEL.speed_slope_bound(c, top)), rel=1e-13)
    # The shared tables of the batch engine give the same bounds per grid interval.
    factors = _interval_bound_factors(np.array([top]), terms)
    assert float(factors[0][:, 0] @ np.abs(c)) == pytest.approx(speed, rel=1e-13)
    assert float(factors[1][:, 0] @ np.abs(c)) == pytest.approx(slope, rel=1e-13)
    # That they bound: the true speed and its slope, sampled densely over |theta| <= top.
    s = np.linspace(math.log(top) - 14.0, math.log(top), 20001)
    w = true_speed(s, c)
    assert np.max(np.abs(w)) <= speed * (1 + 1e-12)
    step = s[1] - s[0]
    dw = np.abs(np.diff(w)) / step  # a mean slope: at most the largest slope on its interval
    # (w is summed from terms each at most the speed bound: its rounding is below 1e-15 of it)
    assert np.max(dw) <= slope * (1 + 1e-9) + 1e-13 * speed / step


@settings(max_examples=examples(150), deadline=None)
@given(s_a=st.floats(-8.0, 2.5), width=st.floats(1e-6, 0.5), terms=st.integers(3, 8), seed=seeds)
def test_interval_speed_bound_of_the_search_bounds_the_speed(
    s_a: float, width: float, terms: int, seed: int
) -> None:
    # The search bounds |w| on [s_a, s_b] by min(term-by-term bound, (|w_a| + |w_b| + h w') / 2):
    # it must hold at every point inside, whatever the cancellation between terms.
    c = coefficients(np.random.default_rng(seed), terms)
    s_b = s_a + width
    cap, slope = k_basis.speed_bounds(math.exp(s_b), c)
    w_a, w_b = true_speed(np.array([s_a, s_b]), c)
    bound = min(cap, 0.5 * (abs(w_a) + abs(w_b) + width * slope))
    inside = true_speed(np.linspace(s_a, s_b, 2001), c)
    assert np.max(np.abs(inside)) <= bound * (1 + 1e-12) + 1e-300


# -- obstacles.py: the clearance per shape -------------------------------------------------------


def random_polygon(rng: np.random.Generator) -> Polygon:
    """A simple polygon, convex or not: a star around a centre with random radii."""
    count = int(rng.integers(3, 9))
    gaps = rng.uniform(0.3, 1.0, count)  # distinct angles: a star polygon never crosses itself
    angles = 2 * np.pi * np.cumsum(gaps) / gaps.sum()
    radii = rng.uniform(0.2, 2.0, count)
    centre = rng.uniform(-2, 2, 2)
    vertices = centre + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return Polygon(vertices, margin=float(rng.uniform(0, 0.3)))


def random_region(rng: np.random.Generator, shape: str) -> Circle | Wall | Polygon:
    if shape == "circle":
        x, y = rng.uniform(-3, 3, 2)
        return Circle(float(x), float(y), float(rng.uniform(0.05, 2.0)))
    if shape == "wall":
        px, py = rng.uniform(-3, 3, 2)
        nx, ny = rng.normal(size=2)
        return Wall((float(px), float(py)), (float(nx), float(ny)), float(rng.uniform(0, 0.5)))
    return random_polygon(rng)


@pytest.mark.parametrize("shape", ["circle", "wall", "polygon"])
@settings(max_examples=examples(100), deadline=None)
@given(seed=seeds)
def test_clearance_per_shape_equals_the_region(shape: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    region = random_region(rng, shape)
    geometry = pack_regions((region,))
    points = rng.uniform(-5, 5, (200, 2))
    expected = region.clearance(points)
    single = np.array([k_obstacles.clearance(float(x), float(y), geometry) for x, y in points])
    np.testing.assert_allclose(single, expected, rtol=0, atol=1e-12)
    many = np.empty(len(points))
    k_obstacles.clearances(points[:, 0].copy(), points[:, 1].copy(), 0, geometry, many)
    np.testing.assert_allclose(many, expected, rtol=0, atol=1e-12)


@settings(max_examples=examples(60), deadline=None)
@given(seed=seeds)
def test_clearance_of_several_regions_is_the_smallest(seed: int) -> None:
    rng = np.random.default_rng(seed)
    regions = tuple(random_region(rng, s) for s in rng.choice(["circle", "wall", "polygon"], 5))
    geometry = pack_regions(regions)
    points = rng.uniform(-5, 5, (100, 2))
    expected = np.min([r.clearance(points) for r in regions], axis=0)
    single = np.array([k_obstacles.clearance(float(x), float(y), geometry) for x, y in points])
    np.testing.assert_allclose(single, expected, rtol=0, atol=1e-12)


# -- hits.py: the root polish --------------------------------------------------------------------


@settings(max_examples=examples(100), deadline=None)
@given(s_a=st.floats(-6.0, 2.0), width=st.floats(1e-4, 0.3), terms=st.integers(3, 6), seed=seeds)
def test_root_polish_equals_the_numpy_polish(
    s_a: float, width: float, terms: int, seed: int
) -> None:
    # A circle centred on the path's point at s_b, its radius half the chord: the clearance
    # falls from +r at s_a to -r at s_b, so [s_a, s_b] brackets a crossing.
    c = coefficients(np.random.default_rng(seed), terms)
    s_b = s_a - width  # travel order: s decreases
    x_a, x_b = (BESSEL.position_matrix(math.exp(s), terms) @ c for s in (s_a, s_b))
    radius = 0.5 * float(np.hypot(*(x_a - x_b)))
    assume(radius > 1e-9)
    circle = Circle(float(x_b[0]), float(x_b[1]), radius)
    geometry = pack_regions((circle,))

    def clearance(s: np.ndarray) -> np.ndarray:
        return circle.clearance(BESSEL.position_matrix(np.exp(s), terms) @ c)

    d_a, d_b = (float(v) for v in clearance(np.array([s_a, s_b])))
    j = np.empty(terms + 2)
    root = k_hits.brent_root(s_a, s_b, d_a, d_b, c, 1.0, j, geometry, False)
    root = k_hits.inner_side(root, s_b, c, 1.0, j, geometry)
    expected, _ = _polish(clearance, s_a, s_b, rules.ROOT_XTOL)
    # Both are within Brent's tolerance of the root, and of each other up to where the two
    # clearances' rounding (a few ulps of the terms of X) moves the root: that over the speed.
    g = BESSEL.position_matrix(math.exp(expected), terms)
    noise = 64 * rules.EPS * float(np.abs(g * c).sum(axis=1).max())
    speed = abs(float(true_speed(np.array([expected]), c)[0]))
    brent = 4 * (rules.ROOT_XTOL + 2 * rules.ROOT_RTOL * abs(expected))
    assert abs(root - expected) <= brent + noise / speed
    assert k_obstacles.clear_at(root, c, 1.0, j, geometry)[0] <= 0.0  # on the inner side


@settings(max_examples=examples(100), deadline=None)
@given(
    s_root=st.floats(-6.0, 2.0),
    width=st.floats(1e-3, 1.0),
    share=st.floats(0.05, 0.95),
    terms=st.integers(3, 6),
    seed=seeds,
)
def test_cusp_root_equals_brentq(
    s_root: float, width: float, share: float, terms: int, seed: int
) -> None:
    # C with a zero of w at s_root (C_1 chosen to cancel the rest there): a cusp of the path.
    c = coefficients(np.random.default_rng(seed), terms)
    row = BESSEL.velocity_row(math.exp(s_root), terms)
    c[0] = -float(row[1:] @ c[1:]) / float(row[0])
    s_a, s_b = s_root + share * width, s_root - (1 - share) * width
    w_a, w_b = true_speed(np.array([s_a, s_b]), c)
    assume(w_a * w_b < 0)  # a simple zero (rarely two in the bracket)
    j = np.empty(terms + 2)
    geometry = pack_regions(())
    kernel = k_hits.brent_root(s_a, s_b, w_a, w_b, c, 1.0, j, geometry, True)

    def speed(s: float) -> float:
        return float(true_speed(np.array([s]), c)[0])

    expected = brentq(speed, s_b, s_a, xtol=rules.CUSP_XTOL, rtol=rules.ROOT_RTOL)
    theta = math.exp(expected)
    terms_of_w = np.abs(BESSEL.velocity_row(theta, terms) * c).sum()
    h = 1e-6
    slope = abs(speed(expected + h) - speed(expected - h)) / (2 * h)
    brent = 4 * (rules.CUSP_XTOL + 2 * rules.ROOT_RTOL * abs(expected))
    assert abs(kernel - expected) <= brent + 64 * rules.EPS * terms_of_w / slope


# -- hits.py and analytic.py: a segment's first hit, lowest clearance and path length -----------


def segment_pair(
    scenario: Scenario, theta: float, position: np.ndarray, c: np.ndarray
) -> tuple[tuple[int, float, float, float], object]:
    """One segment from ``(theta > 0, position)`` with ``C = c`` by the kernel and by
    :func:`besselnav.engines.analytic.trace_analytic` (goal frame: the goal is the origin)."""
    engine = _BatchEngine(scenario, theta)
    terms = len(c)
    work, _ = workspace(len(engine.shared[0]), terms)
    kernel = k_analytic.trace_segment(
        math.log(theta),
        c,
        1.0,
        float(position[0]),
        float(position[1]),
        engine.shared,
        engine.geometry,
        bool(engine.regions),
        work,
    )
    problem = LocalProblem.from_scenario(scenario)
    return kernel, trace_analytic(problem, 0.0, theta, position, c)


@settings(max_examples=examples(60), deadline=None)
@given(
    x=st.floats(-3.0, 3.0),
    y=st.floats(-6.0, -1.0),
    theta=st.floats(0.3, 3.0),
    cx=st.floats(-1.5, 1.5),
    cy=st.floats(-4.0, -0.5),
    radius=st.floats(0.05, 0.6),
)
def test_first_hit_and_segment_equal_the_analytic_engine(
    x: float, y: float, theta: float, cx: float, cy: float, radius: float
) -> None:
    assume(math.hypot(x - cx, y - cy) > radius + 1e-6)
    scenario = Scenario(start=Pose(x, y, theta), regions=(Circle(cx, cy, radius),))
    c = fit_start(BESSEL, 3, theta, np.array([x, y])).coefficients
    (outcome, s_end, length, lowest), segment = segment_pair(scenario, theta, np.array([x, y]), c)
    assert outcome != k_hits.FALLBACK
    assert (outcome == k_hits.HIT) == segment.hit
    assert s_end == pytest.approx(math.log(segment.end_theta), abs=1e-12)
    assert length == pytest.approx(segment.path_length, rel=1e-12, abs=1e-12)
    assert lowest == pytest.approx(segment.min_clearance, abs=1e-10)


@settings(max_examples=examples(60), deadline=None)
@given(theta=st.floats(0.01, 9.0), terms=st.integers(3, 8), seed=seeds)
def test_path_length_equals_the_analytic_engine_and_adaptive_quadrature(
    theta: float, terms: int, seed: int
) -> None:
    # No regions: the segment runs to theta_stop, through the tabulated panels, the panels split
    # at cusps and the partial panels at its ends.
    c = coefficients(np.random.default_rng(seed), terms)
    position = BESSEL.position_matrix(theta, terms) @ c
    scenario = Scenario(
        start=Pose(float(position[0]), float(position[1]), theta),
        controller=BesselController(terms=terms),
    )
    (outcome, _, length, _), segment = segment_pair(scenario, theta, position, c)
    assert outcome == k_hits.CLEAR
    assert length == pytest.approx(segment.path_length, rel=1e-12)
    # Independent: adaptive quadrature of |w| over s, split where w changes sign.
    s_stop, s0 = math.log(scenario.settings.theta_stop), math.log(theta)
    s = np.linspace(s_stop, s0, 4001)
    w = true_speed(s, c)
    flips = [
        brentq(lambda t: float(true_speed(np.array([t]), c)[0]), s[k], s[k + 1], xtol=1e-15)
        for k in np.flatnonzero(w[:-1] * w[1:] < 0)
    ]
    edges = [s_stop, *flips, s0]
    exact = sum(
        quad(lambda t: abs(float(true_speed(np.array([t]), c)[0])), a, b, epsabs=0, epsrel=1e-13)[0]
        for a, b in itertools.pairwise(edges)
    )
    assert length == pytest.approx(exact, rel=1e-9)


# -- switching.py: the min-norm solve, the start fit and the switch -------------------------------


@settings(max_examples=examples(200), deadline=None)
@given(
    theta=st.floats(1e-3, 6.5), terms=st.integers(3, 12), rows=st.sampled_from([2, 3]), seed=seeds
)
def test_minimum_norm_solve_equals_the_numpy_solve(
    theta: float, terms: int, rows: int, seed: int
) -> None:
    # The systems the engines solve: [G; H/a](theta), whose columns scale like theta^3, theta^5, ..
    rng = np.random.default_rng(seed)
    g, h = BESSEL.position_and_velocity(theta, terms)
    matrix = np.ascontiguousarray(np.vstack([g, h[None]])[:rows])
    rhs = np.ascontiguousarray(rng.normal(size=rows) * 10.0 ** rng.uniform(-3, 3))
    _, solver = workspace(1, terms)
    _, reflectors, _, norms, square = solver
    out = np.empty(terms)
    condition = k_switching.minimum_norm(matrix, rhs, rows, out, reflectors, norms, square)
    expected = minimum_norm_solution(matrix, rhs)
    assert condition == pytest.approx(expected.condition, rel=1e-6 + 1e-15 * expected.condition)
    # Two backward-stable solves agree to the condition number times rounding.
    size = np.abs(expected.coefficients).max()
    tolerance = (1e-12 + 1e-14 * expected.condition) * size
    np.testing.assert_allclose(out, expected.coefficients, rtol=0, atol=tolerance)
    # and it solves the system, to rounding of its terms
    residual = np.abs(matrix @ out - rhs)
    assert np.all(residual <= 1e-12 * (np.abs(matrix) @ np.abs(out) + np.abs(rhs)))


@settings(max_examples=examples(150), deadline=None)
@given(
    theta=st.floats(1e-3, 6.5), terms=st.integers(3, 10), beta=st.floats(-10.0, -0.1), seed=seeds
)
def test_fit_and_switch_equal_the_numpy_switching_law(
    theta: float, terms: int, beta: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    c = coefficients(rng, terms)
    _, solver = workspace(1, terms)
    j = np.empty(terms + 2)
    after = np.empty(terms)
    k_switching.switch_law(theta, beta, c, j, solver, after)
    switched = switch_law(BESSEL, terms, beta, theta, c)
    # The right-hand sides G C, beta H C carry rounding of their terms into the solutions.
    size = max(np.abs(switched.coefficients).max(), np.abs(c).max())
    tolerance = (1e-12 + 1e-14 * switched.condition) * size
    np.testing.assert_allclose(after, switched.coefficients, rtol=0, atol=tolerance)
    x, y = rng.uniform(-5, 5, 2)
    fitted = np.empty(terms)
    k_switching.fit_start(theta, x, y, j, solver, fitted)
    fit = fit_start(BESSEL, terms, theta, np.array([x, y]))
    tolerance = (1e-12 + 1e-14 * fit.condition) * np.abs(fit.coefficients).max()
    np.testing.assert_allclose(fitted, fit.coefficients, rtol=0, atol=tolerance)


def test_singular_switch_is_refused_by_both() -> None:
    # N = 3 loses rank at theta* = 6.69009 (docs/paper-verification.md): the numpy law raises
    # SingularSwitchError, and the kernel does not certify the system as regular (its cases go
    # to the case-by-case engine, or end 'singular').
    def smallest(theta: float) -> float:
        g, h = BESSEL.position_and_velocity(theta, 3)
        return float(np.linalg.det(np.vstack([g, h[None]])))

    root = brentq(smallest, 6.6, 6.8, xtol=1e-16)
    c = np.array([0.7, -1.3, 0.4])
    with pytest.raises(SingularSwitchError):
        switch_law(BESSEL, 3, -5.0, root, c)
    _, solver = workspace(1, 3)
    condition = k_switching.switch_law(root, -5.0, c, np.empty(5), solver, np.empty(3))
    assert not condition < rules.KERNEL_REGULAR
    # Close by, both solve, and agree.
    after = np.empty(3)
    condition = k_switching.switch_law(root + 0.05, -5.0, c, np.empty(5), solver, after)
    assert condition < rules.KERNEL_REGULAR
    np.testing.assert_allclose(
        after, switch_law(BESSEL, 3, -5.0, root + 0.05, c).coefficients, rtol=1e-9
    )


# -- hybrid.py: the case driver's statuses --------------------------------------------------------


def kernel_status(scenario: Scenario, start: Pose | None = None) -> tuple[str, int, bool]:
    """One case through the kernel's driver, called directly: (status, switches, fallback).

    ``start`` replaces the scenario's start (one it would refuse, for 'rejected').
    """
    goal, simulation = scenario.goal, scenario.settings
    start = scenario.start if start is None else start
    relative = start.theta - goal.theta
    engine = _BatchEngine(scenario, abs(relative))
    local = np.ascontiguousarray(goal.to_goal_frame(np.array([start.position])))
    limits = (
        simulation.theta_stop,
        scenario.controller.beta,
        goal.tolerance,
        simulation.max_switches,
    )
    status, switches, fallback, _ = k_hybrid.trace_cases(
        local,
        np.array([relative]),
        engine.shared,
        engine.geometry,
        bool(engine.regions),
        limits,
        scenario.controller.terms,
    )
    return rules.STATUS_NAMES[status[0]], int(switches[0]), bool(fallback[0])


PAPER = {"start": Pose(1.5, -5.0, 2.0), "regions": (Circle(0.3, -1.2, 0.3),)}


@pytest.mark.parametrize(
    ("scenario", "expected"),
    [
        (Scenario(**PAPER), "converged"),
        (Scenario(**PAPER, goal=Goal(tolerance=1e-14)), "stopped"),
        (Scenario(**PAPER, settings=SimulationSettings(max_switches=0)), "max_switches"),
        (Scenario(start=Pose(1.0, 1.0, -1.0)), "converged"),  # a negative heading, no regions
        (load_scenario(EXAMPLES / "goal-inside-region.toml"), "max_switches"),
    ],
    ids=["converged", "stopped", "max_switches", "no_regions", "many_switches"],
)
def test_case_driver_statuses_equal_the_hybrid_loop(scenario: Scenario, expected: str) -> None:
    status, switches, fallback = kernel_status(scenario)
    result = simulate_case(scenario)
    assert not fallback
    assert (status, switches) == (result.status, result.switches) == (expected, result.switches)


def test_case_driver_precision_lost_equals_the_hybrid_loop() -> None:
    # Two regions bounce the robot until double precision runs out. The trap's own start is one
    # the kernel hands on (fallback); starts around it that the kernel runs itself end the same.
    scenario = load_scenario(EXAMPLES / "zeno-trap.toml")
    rng = np.random.default_rng(14)
    starts = [
        Pose(x, y, th)
        for x, y, th in zip(
            *rng.uniform([1.4, -5.1, 1.9], [1.6, -4.9, 2.1], (40, 3)).T, strict=True
        )
    ]
    own = [s for s in starts if kernel_status(scenario, s)[0::2] == ("precision_lost", False)]
    assert len(own) >= 3
    for start in own[:3]:
        result = simulate_case(dataclasses.replace(scenario, start=start))
        assert kernel_status(scenario, start)[:2] == (result.status, result.switches)


@pytest.mark.parametrize(
    "start", [Pose(0.3, -1.2, 2.0), Pose(1.5, -5.0, 5e-5)], ids=["inside", "at_goal_heading"]
)
def test_case_driver_rejects_what_the_scenario_refuses(start: Pose) -> None:
    # A start inside the region, and one whose heading is already within theta_stop.
    valid = Scenario(**PAPER)
    with pytest.raises(ValueError):
        Scenario(start=start, regions=valid.regions)
    assert kernel_status(valid, start) == ("rejected", 0, False)


def test_precision_lost_and_the_rules_compiled_equal_the_rules() -> None:
    # The kernel compiles rules.py's functions; on the same numbers they decide the same.
    rng = np.random.default_rng(3)
    for _ in range(200):
        d_a, d_b, reach = rng.normal(size=3) * 10.0 ** rng.uniform(-12, 0, 3)
        depth = 10.0 ** rng.uniform(-12, -6)
        assert k_hits.entering(d_a, d_b, depth) == rules.entering(float(d_a), float(d_b), depth)
        assert k_hits.certified(d_a, d_b, reach, depth) == rules.certified(
            float(d_a), float(d_b), float(reach), depth
        )
        speed, beta, s = rng.normal() * 1e6, -rng.uniform(0.1, 10), rng.uniform(-20, 3)
        assert k_hybrid.hit_rounding(speed, beta, s) == rules.hit_rounding(speed, beta, s)
        assert k_hybrid.position_rounding(abs(speed)) == rules.position_rounding(abs(speed))
        rounding = 10.0 ** rng.uniform(-12, -6)
        assert k_hybrid.end_status(rounding, depth) == rules.end_status(rounding, depth)
        # What happens at a hit (engines/boundary.py's BoundaryRule): the same two tests.
        switches, most = int(rng.integers(0, 5)), int(rng.integers(0, 5))
        assert k_hybrid.before_switch(switches, most, rounding, depth) == rules.before_switch(
            switches, most, rounding, depth
        )
        assert k_hybrid.after_switch(rounding, depth) == rules.after_switch(rounding, depth)
