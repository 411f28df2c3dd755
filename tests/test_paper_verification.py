"""The paper's equations and stated results, each checked against an independent computation.

One test (or a few) per verdict of ``docs/paper-verification.md``.  Identities and expansions are
checked symbolically (sympy), Bessel-function facts with scipy or mpmath, and claimed behaviours
by integrating eq. (2) with scipy's ``solve_ivp`` or by the ode engine, which integrates eq. (2).
No expected value is taken from the package's own output.
"""

from __future__ import annotations

import itertools
import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.special import jv

import besselnav as bn
from besselnav.studies.comparison import PAPER_BEARING, region_on_path

THETA = sp.symbols("theta", positive=True)
A, BETA = sp.symbols("a beta")
X = sp.symbols("x", positive=True)


# --- helpers written from the paper's notation, independently of the package -------------------


def sym_rotation_transposed() -> sp.Matrix:
    """R(theta)' = [[cos, -sin], [sin, cos]], the transpose of the R printed under eq. (1)."""
    return sp.Matrix([[sp.cos(THETA), -sp.sin(THETA)], [sp.sin(THETA), sp.cos(THETA)]])


def sym_local_column(i: int) -> sp.Matrix:
    """Column i of L(theta): [theta^(i+1) J_i, -theta^(i+1) J_(i+1)] (eq. 1)."""
    return sp.Matrix(
        [THETA ** (i + 1) * sp.besselj(i, THETA), -(THETA ** (i + 1)) * sp.besselj(i + 1, THETA)]
    )


def sym_h(i: int) -> sp.Expr:
    """H_i(theta) = (2i+1) a J_i(theta) theta^(i+1) (eq. 3)."""
    return (2 * i + 1) * A * sp.besselj(i, THETA) * THETA ** (i + 1)


def leading_term(expr: sp.Expr, order: int = 14) -> sp.Expr:
    """The lowest-order term of the Maclaurin series of ``expr`` in theta."""
    series = sp.expand(sp.series(expr, THETA, 0, order).removeO())
    poly = sp.Poly(series, THETA)
    (degree,), coefficient = poly.terms()[-1]  # terms() runs from the highest degree down
    return coefficient * THETA**degree


def rotation_t(theta: float) -> np.ndarray:
    return np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])


def bessel_L(theta: float, terms: int) -> np.ndarray:
    """L(theta) of eq. (1), 2 x N, from scipy's J_n."""
    i = np.arange(1, terms + 1)
    return np.array([theta ** (i + 1) * jv(i, theta), -(theta ** (i + 1)) * jv(i + 1, theta)])


def bessel_G(theta: float, terms: int) -> np.ndarray:
    return rotation_t(theta) @ bessel_L(theta, terms)


def bessel_H_over_a(theta: float, terms: int) -> np.ndarray:
    i = np.arange(1, terms + 1)
    return (2 * i + 1) * jv(i, theta) * theta ** (i + 1)


def integrate_eq_2(
    speed_over_a, coefficients, x0, theta0: float, theta_end: float, a: float = -1.0
):
    """Eq. (2) with u1 = a * speed_over_a(theta) @ C and u2 = a theta, from theta0 to theta_end."""

    def rhs(_t, state):
        th = state[2]
        u1 = a * float(speed_over_a(th) @ coefficients)
        return [u1 * math.cos(th), u1 * math.sin(th), a * th]

    t_end = math.log(theta_end / theta0) / a
    return solve_ivp(
        rhs,
        (0.0, t_end),
        [x0[0], x0[1], theta0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-15,
        dense_output=True,
    )


# --- eq. (1) to (3): the closed form and the controller -------------------------------------------


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5])
def test_eq1_3_position_derivative_is_the_commanded_velocity(i: int) -> None:
    """dG_i/dtheta = (H_i / (a theta)) [cos, sin]: G C is the path that u1 = H C drives."""
    column = sym_rotation_transposed() * sym_local_column(i)
    heading = sp.Matrix([sp.cos(THETA), sp.sin(THETA)])
    residual = sp.diff(column, THETA) - sym_h(i) / (A * THETA) * heading
    assert [sp.simplify(sp.expand_func(sp.expand(r))) for r in residual] == [0, 0]


def test_eq1_needs_the_transposed_rotation() -> None:
    """With R(theta) itself in place of R(theta)' the identity above fails."""
    rotation = sym_rotation_transposed().T
    heading = sp.Matrix([sp.cos(THETA), sp.sin(THETA)])
    residual = sp.diff(rotation * sym_local_column(1), THETA) - sym_h(1) / (A * THETA) * heading
    value = [float(r.subs({THETA: 1.3, A: -1.0}).evalf()) for r in residual]
    assert max(abs(v) for v in value) > 0.1


def test_eq1_coefficients_are_L_inverse_R_X0() -> None:
    """C = L^-1(theta0) R(theta0) X0 (N = 2) puts the path at X0 and eq. (2) takes it to 0.

    For N > 2, L^-1 must be read as the pseudo-inverse L^+ (then C is G's minimum-norm solution).
    """
    x0, theta0 = np.array([1.5, -5.0]), 2.0
    rotation = rotation_t(theta0).T  # R(theta0) as printed
    c2 = np.linalg.solve(bessel_L(theta0, 2), rotation @ x0)
    np.testing.assert_allclose(bessel_G(theta0, 2) @ c2, x0, rtol=1e-13)
    motion = integrate_eq_2(lambda th: bessel_H_over_a(th, 2), c2, x0, theta0, 1e-4)
    assert np.hypot(*motion.y[:2, -1]) < 1e-9
    np.testing.assert_allclose(bn.BesselController(terms=2).fit(*x0, theta0), c2, rtol=1e-12)
    c3 = np.linalg.pinv(bessel_L(theta0, 3)) @ rotation @ x0
    np.testing.assert_allclose(bn.BesselController(terms=3).fit(*x0, theta0), c3, rtol=1e-10)


def test_eq1_fit_exists_for_every_nonzero_heading() -> None:
    """det L(theta) for N = 2 is theta^5 (J_2^2 - J_1 J_3), which never vanishes for theta != 0.

    The normalised quantity stays at or above its limit 1/5 (at theta -> 0) over (0, 40], so
    G(theta0) has rank 2 for every theta0 != 0 and every N >= 2 (eq. 1's C always exists).
    """
    theta = np.linspace(1e-3, 40.0, 400_001)
    turan = jv(2, theta) ** 2 - jv(1, theta) * jv(3, theta)
    normalised = turan / (jv(2, theta) ** 2 + np.abs(jv(1, theta) * jv(3, theta)))
    assert normalised.min() > 0.2 * (1 - 1e-6)


def test_eq3_one_term_cannot_reach_an_arbitrary_start() -> None:
    """'for all N': with N = 1, G(theta0) is one column and most start positions are unreachable."""
    g = bessel_G(2.0, 1)
    _, residual, *_ = np.linalg.lstsq(g, [1.5, -5.0], rcond=None)
    assert math.sqrt(residual[0]) > 1.0


def test_eq3_position_vanishes_at_the_goal_like_theta_cubed() -> None:
    """G_i(theta) = O(theta^(2i+1)), so X = G C -> 0 as theta = theta0 e^(a t) -> 0 (a < 0).

    Leading terms by sympy; then eq. (2) integrated from the paper's start ends on the closed
    form at theta = 1e-4, 7e-13 m from the goal, and the closed form shrinks like theta^3.
    """
    for i in (1, 2, 3):
        column = sym_rotation_transposed() * sym_local_column(i)
        assert leading_term(column[0]) == THETA ** (2 * i + 1) / (2**i * sp.factorial(i))
    x0, theta0 = np.array([1.5, -5.0]), 2.0
    c = np.linalg.pinv(bessel_G(theta0, 3)) @ x0
    motion = integrate_eq_2(lambda th: bessel_H_over_a(th, 3), c, x0, theta0, 1e-4)
    end = motion.y[:2, -1]
    assert np.hypot(*end) < 1e-11
    np.testing.assert_allclose(end, bessel_G(1e-4, 3) @ c, atol=1e-13)
    ratio = np.hypot(*(bessel_G(1e-4, 3) @ c)) / np.hypot(*(bessel_G(1e-3, 3) @ c))
    assert ratio == pytest.approx(1e-3, rel=1e-5)


def test_eq3_goal_is_attractive_but_not_stable() -> None:
    """Every start converges, but starts arbitrarily close to the goal pose run far away: from
    (0, d) with theta0 = d^2 the path reaches about 2.23 d / theta0 = 2.23 / d from the goal, so
    the origin is not Lyapunov stable and "asymptotic stability" holds only as convergence."""
    excursions = []
    for d in (1e-1, 1e-2, 1e-3):
        theta0 = d**2
        with mpmath.workdps(60):  # the minimum-norm C of the start fit, independently
            t = mpmath.mpf(theta0)
            c, s = mpmath.cos(t), mpmath.sin(t)
            rows = [[], []]
            for i in (1, 2, 3):
                lx = t ** (i + 1) * mpmath.besselj(i, t)
                ly = -(t ** (i + 1)) * mpmath.besselj(i + 1, t)
                rows[0].append(c * lx - s * ly)
                rows[1].append(s * lx + c * ly)
            g = mpmath.matrix(rows)
            coefficients = g.T * mpmath.inverse(g * g.T) * mpmath.matrix([0, d])
            c_double = np.array([float(v) for v in coefficients])
        path = np.array(
            [bessel_G(theta, 3) @ c_double for theta in theta0 * np.geomspace(1, 1e-4, 4001)]
        )
        distance = np.hypot(path[:, 0], path[:, 1])
        assert distance[0] == pytest.approx(d, rel=1e-6) and distance[-1] < 1e-9 * d / theta0
        excursions.append(distance.max() * theta0 / d)
    np.testing.assert_allclose(excursions, 2.2308, rtol=1e-3)


def test_eq3_path_does_not_depend_on_the_gain() -> None:
    x0, theta0 = np.array([1.5, -5.0]), 2.0
    c = np.linalg.pinv(bessel_G(theta0, 3)) @ x0
    headings = np.geomspace(theta0, 1e-2, 50)
    paths = []
    for a in (-1.0, -1e-3):
        motion = integrate_eq_2(lambda th: bessel_H_over_a(th, 3), c, x0, theta0, 1e-2, a=a)
        times = np.log(headings / theta0) / a
        paths.append(motion.sol(times)[:2])
    np.testing.assert_allclose(paths[0], paths[1], atol=1e-9)


# --- eq. (4): the avoidance constraint ----------------------------------------------------------


def test_eq4_constraint_is_radius_minus_distance() -> None:
    rng = np.random.default_rng(4)
    circle = bn.Circle(0.3, -1.2, 0.3)
    points = rng.uniform(-2.0, 2.0, size=(500, 2))
    expected = 0.3 - np.hypot(points[:, 0] - 0.3, points[:, 1] + 1.2)
    np.testing.assert_allclose(circle.phi(points), expected, rtol=1e-14, atol=1e-15)
    outside = np.hypot(points[:, 0] - 0.3, points[:, 1] + 1.2) > 0.3
    assert np.all(circle.phi(points[outside]) <= 0) and np.all(circle.phi(points[~outside]) >= 0)


# --- eqs. (5), (6) and Theorem 1: the switching law ---------------------------------------------


@pytest.fixture(scope="module")
def paper_exact() -> bn.SimulationResult:
    return bn.simulate(bn.paper_scenario("bessel", "analytic"))


def test_eq5_6_switch_keeps_the_position_and_reverses_the_motion(paper_exact) -> None:
    """At the paper's hit: u1 after = beta u1 before (from scipy's J_n), the new closed form starts
    at the hit point and is the motion of eq. (2) from there, and the robot leaves the region."""
    event = paper_exact.events[0]
    theta_t = event.theta
    before, after = paper_exact.coefficients
    speed = bessel_H_over_a(theta_t, 3)
    assert (speed @ after) / (speed @ before) == pytest.approx(-5.0, rel=1e-10)  # direction
    hit = np.array([event.x, event.y])
    np.testing.assert_allclose(bessel_G(theta_t, 3) @ before, hit, atol=1e-12)
    np.testing.assert_allclose(bessel_G(theta_t, 3) @ after, hit, atol=1e-12)  # continuity
    motion = integrate_eq_2(lambda th: bessel_H_over_a(th, 3), after, hit, theta_t, 0.5 * theta_t)
    for theta in np.linspace(theta_t, 0.5 * theta_t, 20):
        state = motion.sol(math.log(theta / theta_t) / -1.0)
        np.testing.assert_allclose(state[:2], bessel_G(theta, 3) @ after, atol=1e-10)
    region = paper_exact.scenario.regions[0]
    step = 1e-6 * theta_t

    def clearance(c: np.ndarray, theta: float) -> float:
        return float(region.clearance(bessel_G(theta, 3) @ c))

    # Time runs towards smaller theta: the old path goes in, the new one comes out.
    assert clearance(before, theta_t - step) < 0 < clearance(after, theta_t - step)


@pytest.mark.parametrize("heading", [1.25, 2.0, 2.5])
def test_theorem1_finite_switching_reaches_the_goal(heading: float) -> None:
    """Goal outside the region, finitely many switches: eq. (2) integrated (ode engine) ends at the
    goal, and after the last switch the closed form (analytic engine) ends at a distance falling
    like theta_stop^3 (X = G(theta) C with the last C fixed)."""
    start = bn.Pose(3.5 * math.cos(PAPER_BEARING), 3.5 * math.sin(PAPER_BEARING), heading)
    region = region_on_path(start, bn.BesselController(), 1.24, 0.3)

    def run(engine: str, stop: float) -> bn.SimulationResult:
        settings = bn.SimulationSettings(engine=engine, theta_stop=stop)
        return bn.simulate(bn.Scenario(start=start, regions=(region,), settings=settings))

    physics = run("ode", 1e-5)
    closed = [run("analytic", stop) for stop in (1e-4, 1e-5)]
    assert physics.status == "converged" and physics.final_distance < 1e-9
    assert physics.switches >= 1 and physics.min_clearance > -1e-9
    assert all(r.switches == physics.switches for r in closed)
    assert closed[1].final_distance / closed[0].final_distance == pytest.approx(1e-3, rel=0.01)


def test_theorem1_finite_switching_can_take_enormous_excursions() -> None:
    """Still finite switching, but nothing bounds the detour: from 2 m at theta0 = 0.1 rad, with
    the region across the approach along the goal's axis, the robot switches 14 times and runs
    hundreds of metres out before it slips past and converges."""
    start = bn.Pose(2.0 * math.cos(PAPER_BEARING), 2.0 * math.sin(PAPER_BEARING), 0.1)
    region = region_on_path(start, bn.BesselController(), 1.24, 0.3)
    result = bn.simulate(
        bn.Scenario(start=start, regions=(region,), settings=bn.SimulationSettings(theta_stop=1e-8))
    )
    assert result.status == "converged"
    assert result.final_distance < 1e-9
    assert 10 <= result.switches <= 20
    assert np.hypot(result.x, result.y).max() > 100.0


@pytest.fixture(scope="module")
def leading_matrix() -> sp.Matrix:
    """Leading terms of [G; H] (N = 3) as theta -> 0, from sympy's series of J_n."""
    rows = [[None] * 3 for _ in range(3)]
    for i in (1, 2, 3):
        column = sym_rotation_transposed() * sym_local_column(i)
        rows[0][i - 1] = leading_term(column[0])
        rows[1][i - 1] = leading_term(column[1])
        rows[2][i - 1] = leading_term(sym_h(i))
    return sp.Matrix(rows)


PRINTED_MATRIX = sp.Matrix(
    [
        [THETA**3 / 2, THETA**5 / 8, THETA**7 / 48],
        [-(THETA**4) / 8, -(THETA**6) / 48, -(THETA**8) / 384],
        [3 * A * THETA**3 / 2, 5 * A * THETA**5 / 8, 7 * A * THETA**7 / 48],
    ]
)
PRINTED_INVERSE = sp.Matrix(
    [
        [-13 / THETA**3, -48 / THETA**4, 1 / (A * THETA**3)],
        [132 / THETA**5, 384 / THETA**6, -12 / (A * THETA**5)],
        [432 / THETA**7, 1152 / THETA**8, 48 / (A * THETA**7)],
    ]
)


def test_proof_small_argument_matrix(leading_matrix) -> None:
    """Rows 1 and 3 are as printed; row 2 is not: R(theta)' adds theta * (row 1) to it."""
    assert sp.simplify(leading_matrix.row(0) - PRINTED_MATRIX.row(0)) == sp.zeros(1, 3)
    assert sp.simplify(leading_matrix.row(2) - PRINTED_MATRIX.row(2)) == sp.zeros(1, 3)
    true_row_2 = sp.Matrix([[3 * THETA**4 / 8, 5 * THETA**6 / 48, 7 * THETA**8 / 384]])
    assert sp.simplify(leading_matrix.row(1) - true_row_2) == sp.zeros(1, 3)
    # The printed row 2 is the leading term of the unrotated L(theta)'s second row.
    unrotated = [leading_term(sym_local_column(i)[1]) for i in (1, 2, 3)]
    assert sp.simplify(sp.Matrix([unrotated]) - PRINTED_MATRIX.row(1)) == sp.zeros(1, 3)
    assert sp.simplify(
        leading_matrix.row(1) - PRINTED_MATRIX.row(1) - THETA * leading_matrix.row(0)
    ) == sp.zeros(1, 3)


def test_proof_inverse_matrix(leading_matrix) -> None:
    """The printed inverse is wrong in 4 of its 9 entries, and is not even the printed matrix's
    inverse (that one differs from it in the signs of entries (3,1) and (3,2))."""
    true_inverse = sp.simplify(leading_matrix.inv())
    expected = sp.Matrix(
        [
            [35 / THETA**3, -48 / THETA**4, 1 / (A * THETA**3)],
            [-252 / THETA**5, 384 / THETA**6, -12 / (A * THETA**5)],
            [720 / THETA**7, -1152 / THETA**8, 48 / (A * THETA**7)],
        ]
    )
    assert sp.simplify(true_inverse - expected) == sp.zeros(3, 3)
    wrong = {
        (r, c)
        for r in range(3)
        for c in range(3)
        if sp.simplify(PRINTED_INVERSE[r, c] - true_inverse[r, c]) != 0
    }
    assert wrong == {(0, 0), (1, 0), (2, 0), (2, 1)}
    assert sp.simplify(PRINTED_INVERSE * PRINTED_MATRIX) != sp.eye(3)
    inverse_of_printed = sp.simplify(PRINTED_MATRIX.inv())
    assert sp.simplify(inverse_of_printed - PRINTED_INVERSE) == sp.Matrix(
        [[0, 0, 0], [0, 0, 0], [-864 / THETA**7, -2304 / THETA**8, 0]]
    )
    # The true leading inverse is the limit of the exact one (50 digits, theta = 1e-4, a = -1).
    with mpmath.workdps(50):
        theta = mpmath.mpf("1e-4")
        j = [mpmath.besselj(n, theta) for n in range(5)]
        c, s = mpmath.cos(theta), mpmath.sin(theta)
        columns = []
        for i in (1, 2, 3):
            lx, ly = theta ** (i + 1) * j[i], -(theta ** (i + 1)) * j[i + 1]
            columns.append(
                [c * lx - s * ly, s * lx + c * ly, -(2 * i + 1) * j[i] * theta ** (i + 1)]
            )
        exact = mpmath.inverse(mpmath.matrix([[columns[k][r] for k in range(3)] for r in range(3)]))
        for r, k in itertools.product(range(3), range(3)):
            leading = expected[r, k].subs({THETA: sp.Rational(1, 10**4), A: -1})
            leading = sp.Rational(leading)
            ratio = exact[r, k] / (mpmath.mpf(leading.p) / leading.q)
            assert float(ratio) == pytest.approx(1.0, abs=1e-6)


def test_proof_equilibrium_expansion(leading_matrix) -> None:
    """[x; y] = M^-1 diag(1, 1, beta) M ~ [x b; y] equates a 2-vector with a 3 x 3 matrix.  Its
    well-formed reading, C(k+1) = S C(k) with S = M^-1 D M, has S ~ Theta^-1 Q Theta for a constant
    Q (eigenvalues 1, 1, beta) whose lower entries make C grow like theta^-2 and theta^-4 at a
    switch, while G S = G exactly: the position at a switch is unchanged (no factor b)."""
    d = sp.diag(1, 1, BETA)
    switch_map = sp.simplify(leading_matrix.inv() * d * leading_matrix)
    scale = sp.diag(THETA**3, THETA**5, THETA**7)
    q = sp.simplify(scale * switch_map * scale.inv())
    assert all(sp.diff(entry, THETA) == 0 for entry in q)  # a constant matrix
    assert (
        sp.simplify(q[1, 0] - 18 * (1 - BETA)) == 0 and sp.simplify(q[2, 0] - 72 * (BETA - 1)) == 0
    )
    assert (
        sp.simplify(
            q.charpoly().as_expr()
            - sp.expand((sp.Symbol("lambda") - 1) ** 2 * (sp.Symbol("lambda") - BETA))
        )
        == 0
    )
    g_rows = leading_matrix[:2, :]
    assert sp.simplify(g_rows * switch_map - g_rows) == sp.zeros(2, 3)


@pytest.mark.parametrize("beta", [-2, -5, -10])
def test_theorem1_infinite_switching_grows_at_the_leading_order_rate(leading_matrix, beta) -> None:
    """With the goal inside a region, X(t) does not tend to a constant.

    Near the goal the motion is along the goal's axis and self-similar: in the variables
    w = diag(theta_T^3, theta_T^5, theta_T^7) C, the switch is w -> Q w and the path until the next
    hit at lambda theta_T is x = p1 diag(lambda^3, lambda^5, lambda^7) Q w (p1 = row 1 of the
    leading matrix).  A hit sequence of growing size needs an eigenvector v of
    diag(lambda^3, lambda^5, lambda^7) Q with p1 v = 0; sympy's solution is
    lambda^2 = (2 - beta) / (1 - 2 beta), eigenvalue mu = |beta| lambda^5: each switch multiplies
    |u1| (and the excursion) by mu > 1 for beta < -1.  Both are checked exactly here and then
    against the analytic engine's switch sequence (which the ode engine reproduces switch by
    switch, see tests/test_engines.py).
    """
    b = sp.Integer(beta)
    scale = sp.diag(THETA**3, THETA**5, THETA**7)
    q = sp.simplify(scale * leading_matrix.inv() * sp.diag(1, 1, b) * leading_matrix * scale.inv())
    p1 = (leading_matrix.row(0) * scale.inv()).applyfunc(sp.simplify)
    lam = sp.sqrt((2 - b) / (1 - 2 * b))
    mu = -b * lam**5
    step = sp.diag(lam**3, lam**5, lam**7) * q
    assert (step - mu * sp.eye(3)).col_join(p1).rank(simplify=True) == 2
    lam_value, mu_value = float(lam), float(mu)
    assert mu_value > 1.0

    result = bn.simulate(
        bn.Scenario(
            start=bn.Pose(1.5, -5.0, 2.0),
            controller=bn.BesselController(beta=float(beta)),
            regions=(bn.Circle(0.0, 0.05, 0.2),),
            settings=bn.SimulationSettings(theta_stop=1e-6, max_switches=60),
        )
    )
    thetas = np.array([e.theta for e in result.events])
    speeds = np.array([abs(e.u1_before) for e in result.events])
    ratios, growth = thetas[1:] / thetas[:-1], speeds[1:] / speeds[:-1]
    # Bursts of switches near one boundary point are separated by one long excursion (a ratio
    # far below lambda); the longest burst is where the asymptotic regime is best established.
    breaks = np.flatnonzero(ratios < 0.5)
    edges = [-1, *breaks.tolist(), len(ratios)]
    lo, hi = max(itertools.pairwise(edges), key=lambda e: e[1] - e[0])
    assert hi - lo > 8
    np.testing.assert_allclose(ratios[hi - 3 : hi], lam_value, atol=2e-3)
    np.testing.assert_allclose(growth[hi - 3 : hi], mu_value, rtol=5e-3)


# --- Corollary 1: the rank of [G; H] --------------------------------------------------------------


def test_corollary1_eq6_has_no_solution_where_the_rank_drops() -> None:
    """For N = 3 at theta* = 6.69009... (tests/test_basis.py locates it) the switch system
    [G; H] C(k+1) = [G; beta H] C(k) has no exact solution for a generic C(k); close by it has."""

    def system(theta):
        j = [mpmath.besselj(n, theta) for n in range(5)]
        c, s = mpmath.cos(theta), mpmath.sin(theta)
        cols = []
        for i in (1, 2, 3):
            lx, ly = theta ** (i + 1) * j[i], -(theta ** (i + 1)) * j[i + 1]
            cols.append([c * lx - s * ly, s * lx + c * ly, (2 * i + 1) * j[i] * theta ** (i + 1)])
        return mpmath.matrix([[cols[k][r] for k in range(3)] for r in range(3)])

    with mpmath.workdps(50):
        root = mpmath.findroot(lambda t: mpmath.det(system(t)), mpmath.mpf("6.69"))
        assert float(root) == pytest.approx(6.69009, abs=1e-5)
        before = mpmath.matrix([0.7, -1.3, 0.4])
        for theta, solvable in ((root, False), (root + mpmath.mpf("0.05"), True)):
            m = system(theta)
            rhs = mpmath.diag([1, 1, -5]) * m * before
            # Residual of the least-squares solution: rhs minus its projection on range(m).
            u, sigma, _ = mpmath.svd_r(m)
            rank = sum(1 for k in range(3) if sigma[k] > mpmath.mpf("1e-30") * sigma[0])
            projection = u[:, :rank] * (u[:, :rank].T * rhs)
            relative = mpmath.norm(rhs - projection) / mpmath.norm(rhs)
            if solvable:
                assert rank == 3 and relative < 1e-30
            else:
                assert rank == 2 and relative > 1e-3


# --- Corollary 2: the small-angle approximation ------------------------------------------------


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5])
def test_corollary2_printed_formula_omits_the_factorial(i: int) -> None:
    """The proof's J_i(x) ~ (x/2)^i / i! is right; the printed controller's (theta/2)^i is i! too
    large for i >= 2."""
    leading = sp.series(sp.besselj(i, X), X, 0, i + 1).removeO()
    assert sp.simplify(leading - (X / 2) ** i / sp.factorial(i)) == 0
    printed = (2 * i + 1) * A * (X / 2) ** i * X ** (i + 1)
    true_small_angle = (
        (2 * i + 1) * A * sp.series(sp.besselj(i, X), X, 0, i + 1).removeO() * X ** (i + 1)
    )
    assert sp.simplify(printed / true_small_angle) == sp.factorial(i)


@pytest.mark.parametrize("i", [1, 2, 3, 4, 5, 6])
def test_corollary2_range_of_the_approximation(i: int) -> None:
    """J_i(x) / ((x/2)^i / i!) = 1 - x^2 / (4 (i+1)) + O(x^4): the approximation needs
    x << 2 sqrt(i+1); the proof's x << sqrt(i+1) (theta << sqrt 2 for i = 1) is safe by a
    factor 2."""
    ratio = sp.series(sp.besselj(i, X) / ((X / 2) ** i / sp.factorial(i)), X, 0, 4).removeO()
    assert sp.simplify(ratio - (1 - X**2 / (4 * (i + 1)))) == 0
    # where the relative error of the approximation reaches 10 %, from scipy's J_1:
    if i == 1:
        from scipy.optimize import brentq

        x10 = brentq(lambda x: jv(1, x) / (x / 2) - 0.9, 0.1, 2.0)
        assert x10 == pytest.approx(math.sqrt(0.8), rel=0.02)  # 1 - x^2/8 = 0.9
        assert x10 < math.sqrt(2.0)


def test_corollary2_controller_final_error_is_first_order_in_the_heading() -> None:
    """The small-angle controller fits C with its own G, but drives the path whose position is
    int phi [cos, sin]; it ends at e = X0 - int_0^theta0 sum C_i phi_i(s) [cos s, sin s] ds.

    To leading order e = E X0 with E = [[2/7 theta0^2, -11/35 theta0], [11/48 theta0^3,
    -1/4 theta0^2]] (sympy, N = 3, minimum-norm fit), so a start off the goal's axis misses by
    about (11/35) theta0 |y0|: first order in theta0, not second.  Checked against the ode engine.
    """
    s = sp.symbols("s", positive=True)
    order = 12
    cos_series = sp.series(sp.cos(THETA), THETA, 0, order).removeO()
    sin_series = sp.series(sp.sin(THETA), THETA, 0, order).removeO()
    g_sa, k = sp.zeros(2, 3), sp.zeros(2, 3)
    for i in (1, 2, 3):
        lx = THETA ** (i + 1) * (THETA / 2) ** i / sp.factorial(i)
        ly = -(THETA ** (i + 1)) * (THETA / 2) ** (i + 1) / sp.factorial(i + 1)
        g_sa[0, i - 1] = sp.expand(cos_series * lx - sin_series * ly)
        g_sa[1, i - 1] = sp.expand(sin_series * lx + cos_series * ly)
        phi = (2 * i + 1) * s ** (2 * i) / (2**i * sp.factorial(i))
        k[0, i - 1] = sp.integrate(sp.expand(phi * cos_series.subs(THETA, s)), (s, 0, THETA))
        k[1, i - 1] = sp.integrate(sp.expand(phi * sin_series.subs(THETA, s)), (s, 0, THETA))
    gram = (g_sa * g_sa.T).applyfunc(sp.expand)
    numerator = ((g_sa - k) * g_sa.T).applyfunc(sp.expand) * gram.adjugate()
    denominator = sp.Poly(sp.expand(gram.det()), THETA).terms()[-1]
    error_matrix = sp.zeros(2, 2)
    for r, c in itertools.product(range(2), range(2)):
        (degree,), coefficient = sp.Poly(sp.expand(numerator[r, c]), THETA).terms()[-1]
        error_matrix[r, c] = coefficient / denominator[1] * THETA ** (degree - denominator[0][0])
    expected = sp.Matrix(
        [
            [sp.Rational(2, 7) * THETA**2, -sp.Rational(11, 35) * THETA],
            [sp.Rational(11, 48) * THETA**3, -(THETA**2) / 4],
        ]
    )
    assert sp.simplify(error_matrix - expected) == sp.zeros(2, 2)

    controller = bn.BesselController(basis="small-angle")
    for x0 in ((1.5, -5.0), (5.22, 0.0)):
        for theta0 in (0.02, 0.05):
            c = controller.fit(*x0, theta0)
            # The fit, against Corollary 2's G written out.
            np.testing.assert_allclose(bessel_G_small_angle(theta0) @ c, x0, rtol=1e-10, atol=1e-12)
            predicted = np.array(x0, dtype=float) - travelled_small_angle(c, theta0)
            result = bn.simulate(
                bn.Scenario(
                    start=bn.Pose(*x0, theta0),
                    controller=controller,
                    settings=bn.SimulationSettings(engine="ode", theta_stop=1e-6),
                )
            )
            final = np.array([result.final_x, result.final_y])
            np.testing.assert_allclose(final, predicted, rtol=1e-7, atol=1e-12)
            leading = np.array(expected.subs(THETA, theta0), dtype=float) @ np.array(x0)
            np.testing.assert_allclose(final, leading, rtol=0.05)
            if x0[1] != 0.0:
                assert np.hypot(*final) == pytest.approx(11 / 35 * theta0 * abs(x0[1]), rel=0.05)


def travelled_small_angle(c: np.ndarray, theta0: float) -> np.ndarray:
    """int_0^theta0 sum_i C_i phi_i(s) [cos s, sin s] ds in 40-digit quadrature (C is huge at
    small theta0 and its terms cancel, so double precision would not do)."""
    with mpmath.workdps(40):
        coefficients = [mpmath.mpf(float(v)) for v in c]

        def speed(u):
            return sum(
                coefficients[i - 1] * (2 * i + 1) * u ** (2 * i) / (2**i * mpmath.factorial(i))
                for i in (1, 2, 3)
            )

        return np.array(
            [
                float(mpmath.quad(lambda u: speed(u) * mpmath.cos(u), [0, theta0])),
                float(mpmath.quad(lambda u: speed(u) * mpmath.sin(u), [0, theta0])),
            ]
        )


def bessel_G_small_angle(theta: float) -> np.ndarray:
    """Corollary 2's G: eq. (1) with J_n(theta) replaced by (theta/2)^n / n!, N = 3."""
    j = [(theta / 2) ** n / math.factorial(n) for n in range(5)]
    local = np.array(
        [
            [theta ** (i + 1) * j[i] for i in (1, 2, 3)],
            [-(theta ** (i + 1)) * j[i + 1] for i in (1, 2, 3)],
        ]
    )
    return rotation_t(theta) @ local
