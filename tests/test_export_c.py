"""The C export (``besselnav export-c``, issue 16) against the Python package it is generated from.

The generated ``besselnav_ctrl.c`` is compiled with the system's gcc (``-std=c99 -Wall -Wextra
-Werror -pedantic -O2``, and ``-Wconversion`` for float) together with ``export_c_harness.c``,
which includes it and loops over arrays, and is loaded with ctypes.  References:

* ``bn_command`` and ``bn_position``: the package's ``velocity_row`` and ``position_matrix`` (the
  functions behind ``BesselController.command`` and ``position``), over 10^4 headings at once;
* ``bn_fit`` and ``bn_switch``: :func:`besselnav.core.switching.minimum_norm_solution` written out
for
  a stack of systems (it accepts one at a time, and 10^4 of those per build would cost minutes);
  that stacked copy is itself held to the package's function, case by case, on a sample;
* the C Bessel functions: ``scipy.special.jv``;
* the closed loop: the sampled engine's run of ``examples/paper-diffdrive.toml``.

Errors are measured where they mean something: ``u1`` and ``X`` relative to the sum of the
magnitudes of their terms (``|a| sum |H_i C_i|``, ``sum |G_ri C_i|``), the only scale that a sum
with cancellation can be held to; coefficient vectors in the norm that weights ``C_i`` by the
size of column ``i`` of the system (``|C_i| ||[G; H]_i||``: the size of term ``i``), since the
components of ``C`` span many orders of magnitude (``C_i ~ theta^-(2i+1)`` near the goal).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import math
import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import brentq
from scipy.special import jv

from besselnav import cli
from besselnav.core.basis import get_basis
from besselnav.core.controller import BesselController
from besselnav.core.drive import DifferentialDrive, unicycle_arc
from besselnav.core.sensors import (
    DISTANCE_STREAM,
    DROPOUT_STREAM,
    HEADING_STREAM,
    DistanceSensor,
    SampleNoise,
)
from besselnav.core.switching import SingularSwitchError, minimum_norm_solution
from besselnav.core.timing import table_rate
from besselnav.embedded.export_c import ExportSpec, export_spec, render
from besselnav.engines import simulate
from besselnav.engines.hybrid import LocalProblem
from besselnav.io.scenario_file import load_scenario
from besselnav.loop.limits import BodyLimits
from helpers import run_in_process

EXAMPLE = Path(__file__).parent.parent / "examples" / "paper-diffdrive.toml"
HARNESS = Path(__file__).parent / "export_c_harness.c"
GCC = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
BASES = ("bessel", "polynomial", "small-angle")
TERMS = range(3, 9)
#: Float builds are checked for the fewest and most N: each build costs about a second of gcc -O2.
FLOAT_TERMS = (3, 8)
SAMPLES = 10_000
ARM_WARNINGS = ["-Wconversion", "-Wdouble-promotion"]  # no double arithmetic on a float-only FPU
CORTEX_M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os"]
FLOAT_EPS = float(np.finfo(np.float32).eps)
FLT_MIN = float(np.finfo(np.float32).tiny)
# Return codes of the generated header.
OK, SWITCHED, ARRIVED = 0, 1, 2
ERR_HEADING, ERR_SINGULAR, ERR_RANGE = -1, -2, -4

FloatArray = NDArray[np.float64]


def float_heading_floor(terms: int) -> float:
    """Smallest |theta| at which a float build represents G and C (docs/embedded.md): the last
    column of G is theta^(2N+1) / (2^N N!) and must stay a normal float (C_N, its inverse's
    size, must not overflow); a factor 2 of margin."""
    return 2.0 * (2.0**terms * math.factorial(terms) * FLT_MIN) ** (1.0 / (2 * terms + 1))


# -- building -------------------------------------------------------------------------------------


def _write(spec: ExportSpec, directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in render(spec).items():
        (directory / name).write_text(text, encoding="utf-8")
    return directory


def _compile_command(directory: Path, precision: str) -> list[str]:
    extra = ["-Wconversion"] if precision == "float" else []
    library = directory / "harness.so"
    sources = ["-I", str(directory), str(HARNESS), "-o", str(library), "-lm"]
    return [*GCC, *extra, "-fPIC", "-shared", *sources]


def _build_all(specs: dict[Any, ExportSpec], root: Path) -> dict[Any, ctypes.CDLL]:
    """Compile every spec at once (one gcc per spec, all running together)."""
    jobs = {}
    for key, spec in specs.items():
        directory = _write(spec, root / "-".join(str(k) for k in key))
        jobs[key] = (
            directory,
            subprocess.Popen(
                _compile_command(directory, spec.precision),
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            ),
        )
    libraries = {}
    for key, (directory, job) in jobs.items():
        output, _ = job.communicate()
        assert job.returncode == 0, f"{key}: gcc failed:\n{output}"
        assert output == "", f"{key}: gcc warned:\n{output}"
        libraries[key] = _declare(ctypes.CDLL(str(directory / "harness.so")))
    return libraries


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    pointer, n = ctypes.c_void_p, ctypes.c_long
    lib.h_fit.argtypes = [n, pointer, pointer, pointer, pointer, pointer]
    lib.h_command.argtypes = [n, pointer, pointer, pointer, pointer]
    lib.h_switch.argtypes = [n, pointer, pointer, pointer, pointer]
    lib.h_position.argtypes = [n, pointer, pointer, pointer, pointer]
    return lib


@functools.cache
def _scenario() -> Any:
    return load_scenario(EXAMPLE)


class Builds:
    """The harness compiled for (basis, N, precision) of the example's scenario, each on first
    use.  Under xdist the workers share the compiled libraries (a directory per build in the
    run's common temporary directory, claimed by the first worker to create it), so that no
    build is compiled twice in one run."""

    def __init__(self, root: Path) -> None:
        self.root, self.libraries = root, dict[Any, ctypes.CDLL]()

    def __getitem__(self, key: tuple[str, int, str]) -> ctypes.CDLL:
        if key not in self.libraries:
            basis, terms, precision = key
            spec = export_spec(_scenario(), basis=basis, terms=terms, precision=precision)
            self.libraries[key] = self._shared(key, spec)
        return self.libraries[key]

    def _shared(self, key: tuple[str, int, str], spec: ExportSpec) -> ctypes.CDLL:
        directory = self.root / "-".join(str(k) for k in key)
        done = directory / "harness.done"
        try:
            directory.mkdir()
        except FileExistsError:  # another worker compiles it: wait for its library
            for _ in range(2400):
                if done.exists():
                    return _declare(ctypes.CDLL(str(directory / "harness.so")))
                if (directory / "harness.failed").exists():
                    pytest.fail(f"{key}: the build failed in another worker (see its test)")
                time.sleep(0.05)
            raise TimeoutError(f"{key}: another worker's build did not finish") from None
        try:
            library = _build_all({key: spec}, directory.parent / (directory.name + "-build"))[key]
        except BaseException:
            (directory / "harness.failed").touch()
            raise
        # The library stays where it was built; the claimed directory records where.
        (directory / "harness.so").symlink_to(Path(library._name))
        done.touch()
        return library


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> Builds:
    # Workers of one xdist run share basetemp's parent (pytest-N); a plain run has its own.
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    root = shared / "export-c-builds"
    root.mkdir(exist_ok=True)
    return Builds(root)


def _p(array: NDArray[Any]) -> ctypes.c_void_p:
    return ctypes.c_void_p(array.ctypes.data)


# -- the references -------------------------------------------------------------------------------


def stacked_minimum_norm(
    matrix: FloatArray, rhs: FloatArray, condition: bool = True
) -> tuple[FloatArray, FloatArray]:
    """:func:`besselnav.core.switching.minimum_norm_solution` for ``matrix (n, rows, N)``: rows
    scaled to unit norm, the condition of the rows and columns equilibrated, ``C = Q R^-T
    (rhs/rows)`` from the Householder QR of ``(matrix/rows)'``.  Returns ``C (n, N)`` and the
    conditions (nan unless ``condition``: inputs that only need to be realistic skip the SVD)."""
    rows = np.linalg.norm(matrix, axis=2)
    conditions = np.full(len(matrix), np.nan)
    if condition:
        columns = np.linalg.norm(matrix, axis=1)
        equilibrated = matrix / rows[:, :, None] / columns[:, None, :]
        singular = np.linalg.svd(equilibrated, compute_uv=False)
        conditions = singular[:, 0] / singular[:, -1]
    q, r = np.linalg.qr(np.swapaxes(matrix / rows[:, :, None], 1, 2))
    weights = np.linalg.solve(np.swapaxes(r, 1, 2), (rhs / rows)[..., None])[..., 0]
    return np.einsum("nij,nj->ni", q, weights), conditions


@dataclasses.dataclass
class Cases:
    """Random inputs on the example's range and their references, for one basis and N."""

    theta: FloatArray  # headings of the calls, rad
    x: FloatArray
    y: FloatArray
    fit: FloatArray  # reference C(0) at (x, y, theta)
    fit_condition: FloatArray
    coefficients: FloatArray  # C held when the robot is at theta (fitted further out, switched)
    switched: FloatArray  # reference C(k+1) for a switch at theta from coefficients
    switch_condition: FloatArray


def _system(basis: str, terms: int, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    b = get_basis(basis)
    return b.position_matrix(theta, terms), b.velocity_row(theta, terms)


def make_cases(basis: str, terms: int, precision: str, seed: int = 16) -> Cases:
    """Headings log-uniform over the example's ``theta_stop .. |theta0|`` (either sign; a float
    build from :func:`float_heading_floor` up), positions over its +-6 m, and coefficients as a
    run holds them: fitted at a start further out, half of them switched once on the way in.
    Inputs are rounded to the build's precision first, so the references see what C sees."""
    scenario = _scenario()
    rng = np.random.default_rng(seed + 100 * terms + BASES.index(basis))
    dtype = np.float32 if precision == "float" else np.float64
    low = scenario.settings.theta_stop
    if precision == "float":
        low = max(low, float_heading_floor(terms))
    high = abs(scenario.start.theta - scenario.goal.theta)
    n = SAMPLES

    def headings(lo: FloatArray | float, size: int) -> FloatArray:
        return 10.0 ** rng.uniform(np.log10(lo), math.log10(high), size)

    def rounded(values: FloatArray) -> FloatArray:
        return values.astype(dtype).astype(np.float64)

    sign = np.where(rng.uniform(size=n) < 0.5, -1.0, 1.0)
    theta = rounded(sign * headings(low, n))
    x, y = rounded(rng.uniform(-6, 6, n)), rounded(rng.uniform(-6, 6, n))
    g, h = _system(basis, terms, theta)
    fit, fit_condition = stacked_minimum_norm(g, np.stack([x, y], axis=-1))

    # The coefficients a robot at theta holds: fitted at a start heading beyond it, then (half of
    # them) switched once at a heading between the two.
    start = sign * headings(np.abs(theta), n)
    g0, _ = _system(basis, terms, start)
    held, _ = stacked_minimum_norm(g0, np.stack([x, y], axis=-1), condition=False)
    hit = sign * 10.0 ** rng.uniform(np.log10(np.abs(theta)), np.log10(np.abs(start)))
    gh, hh = _system(basis, terms, hit)
    once, _ = _switch_reference(gh, hh, held, condition=False)
    coefficients = rounded(np.where((rng.uniform(size=n) < 0.5)[:, None], held, once))
    switched, switch_condition = _switch_reference(g, h, coefficients)
    return Cases(theta, x, y, fit, fit_condition, coefficients, switched, switch_condition)


def _switch_reference(
    g: FloatArray, h: FloatArray, c: FloatArray, condition: bool = True
) -> tuple[FloatArray, FloatArray]:
    """eq. (6): [G; H] C(k+1) = [G C(k); beta H C(k)] (beta of the example, -5)."""
    beta = _scenario().controller.beta
    matrix = np.concatenate([g, h[:, None, :]], axis=1)
    rhs = np.concatenate(
        [np.einsum("nij,nj->ni", g, c), beta * np.einsum("nj,nj->n", h, c)[:, None]], axis=1
    )
    return stacked_minimum_norm(matrix, rhs, condition)


@functools.cache
def cases(basis: str, terms: int, precision: str) -> Cases:
    return make_cases(basis, terms, precision)


def cancellation(matrix: FloatArray, c: FloatArray) -> FloatArray:
    """How much ``matrix @ c`` cancels, rows scaled to unit norm: the norm of the sums of the
    terms' magnitudes over the norm of the sums."""
    rows = np.linalg.norm(matrix, axis=2)
    sizes = np.einsum("nij,nj->ni", np.abs(matrix), np.abs(c)) / rows
    values = np.abs(np.einsum("nij,nj->ni", matrix, c)) / rows
    return np.asarray(np.linalg.norm(sizes, axis=1) / np.linalg.norm(values, axis=1))


def weighted_error(value: FloatArray, reference: FloatArray, columns: FloatArray) -> FloatArray:
    """``|| (C - C_ref) w || / || C_ref w ||`` with ``w_i`` the norm of column i of the system."""
    return np.asarray(
        np.linalg.norm((value - reference) * columns, axis=1)
        / np.linalg.norm(reference * columns, axis=1)
    )


# -- the C side -----------------------------------------------------------------------------------


def c_fit(lib: ctypes.CDLL, k: Cases, dtype: type) -> tuple[FloatArray, NDArray[np.int32]]:
    n, terms = k.fit.shape
    x, y, theta = (np.ascontiguousarray(v, dtype=dtype) for v in (k.x, k.y, k.theta))
    out = np.zeros((n, terms), dtype=dtype)
    code = np.zeros(n, dtype=np.int32)
    lib.h_fit(n, _p(x), _p(y), _p(theta), _p(out), _p(code))
    return out.astype(np.float64), code


def c_switch(lib: ctypes.CDLL, k: Cases, dtype: type) -> tuple[FloatArray, NDArray[np.int32]]:
    n, terms = k.fit.shape
    theta = np.ascontiguousarray(k.theta, dtype=dtype)
    c = np.ascontiguousarray(k.coefficients, dtype=dtype)
    out = np.zeros((n, terms), dtype=dtype)
    code = np.zeros(n, dtype=np.int32)
    lib.h_switch(n, _p(theta), _p(c), _p(out), _p(code))
    return out.astype(np.float64), code


def c_command(lib: ctypes.CDLL, k: Cases, dtype: type) -> tuple[FloatArray, FloatArray]:
    n = len(k.theta)
    theta = np.ascontiguousarray(k.theta, dtype=dtype)
    c = np.ascontiguousarray(k.coefficients, dtype=dtype)
    u1, u2 = np.zeros(n, dtype=dtype), np.zeros(n, dtype=dtype)
    lib.h_command(n, _p(theta), _p(c), _p(u1), _p(u2))
    return u1.astype(np.float64), u2.astype(np.float64)


def c_position(lib: ctypes.CDLL, k: Cases, dtype: type) -> FloatArray:
    n = len(k.theta)
    theta = np.ascontiguousarray(k.theta, dtype=dtype)
    c = np.ascontiguousarray(k.coefficients, dtype=dtype)
    x, y = np.zeros(n, dtype=dtype), np.zeros(n, dtype=dtype)
    lib.h_position(n, _p(theta), _p(c), _p(x), _p(y))
    return np.stack([x, y], axis=-1).astype(np.float64)


# -- the references themselves --------------------------------------------------------------------


@pytest.mark.parametrize("basis", BASES)
def test_the_stacked_reference_is_the_packages_minimum_norm_solution(basis: str) -> None:
    """Case by case on a sample, the stacked copy agrees with the package's own fit and switch
    (through BesselController) to 1e-13, a tenth of what the C code is held to below: the two
    evaluate G by different routes (scipy's jv order by order for one heading, a recurrence
    for many) and solve R' w = b with different LAPACK calls, so the last digits differ."""
    for terms in (3, 8):
        k = cases(basis, terms, "double")
        controller = BesselController(a=-0.0001, beta=-5.0, terms=terms, basis=basis)
        for i in range(0, SAMPLES, 400):
            g, h = _system(basis, terms, k.theta[i : i + 1])
            columns = np.linalg.norm(np.concatenate([g, h[:, None, :]], axis=1), axis=1)
            fit = controller.fit(k.x[i], k.y[i], k.theta[i])
            switched = controller.switch(k.theta[i], k.coefficients[i])
            assert weighted_error(fit[None], k.fit[i : i + 1], columns)[0] < 1e-13
            assert weighted_error(switched[None], k.switched[i : i + 1], columns)[0] < 1e-13
            solution = minimum_norm_solution(g[0], np.array([k.x[i], k.y[i]]))
            assert solution.condition == pytest.approx(k.fit_condition[i], rel=1e-9)


# -- double: to 1e-12 -----------------------------------------------------------------------------


@pytest.mark.parametrize("terms", TERMS)
@pytest.mark.parametrize("basis", BASES)
def test_double_build_equals_python(builds: Builds, basis: str, terms: int) -> None:
    lib, k = builds[(basis, terms, "double")], cases(basis, terms, "double")
    g, h = _system(basis, terms, k.theta)
    a = _scenario().controller.a

    fit, code = c_fit(lib, k, np.float64)
    assert np.all(code == OK)
    assert weighted_error(fit, k.fit, np.linalg.norm(g, axis=1)).max() <= 1e-12

    switched, code = c_switch(lib, k, np.float64)
    assert np.all(code == OK)
    columns = np.linalg.norm(np.concatenate([g, h[:, None, :]], axis=1), axis=1)
    assert weighted_error(switched, k.switched, columns).max() <= 1e-12

    u1, u2 = c_command(lib, k, np.float64)
    reference = a * np.einsum("nj,nj->n", h, k.coefficients)
    scale = abs(a) * np.einsum("nj,nj->n", np.abs(h), np.abs(k.coefficients))
    assert (np.abs(u1 - reference) / scale).max() <= 1e-12
    assert np.array_equal(u2, a * k.theta)

    position = c_position(lib, k, np.float64)
    reference_x = np.einsum("nij,nj->ni", g, k.coefficients)
    terms_size = np.einsum("nij,nj->ni", np.abs(g), np.abs(k.coefficients))
    assert (np.abs(position - reference_x) / terms_size).max() <= 1e-12


@pytest.mark.parametrize("basis", BASES)
def test_command_is_the_controllers_command(builds: Builds, basis: str) -> None:
    """The vectorised reference above is BesselController.command itself, call by call."""
    terms = 5
    lib, k = builds[(basis, terms, "double")], cases(basis, terms, "double")
    controller = BesselController(a=-0.0001, beta=-5.0, terms=terms, basis=basis)
    u1, u2 = c_command(lib, k, np.float64)
    h = get_basis(basis).velocity_row(k.theta, terms)
    scale = 1e-4 * np.einsum("nj,nj->n", np.abs(h), np.abs(k.coefficients))
    for i in range(0, SAMPLES, 100):
        expected = controller.command(k.theta[i], k.coefficients[i])
        assert abs(u1[i] - expected[0]) <= 1e-12 * scale[i]
        assert u2[i] == expected[1]


# -- float: to 1e-5 where the conditioning allows -------------------------------------------------


@pytest.mark.parametrize("terms", FLOAT_TERMS)
@pytest.mark.parametrize("basis", BASES)
def test_float_build_equals_python_where_conditioning_allows(
    builds: Builds, basis: str, terms: int
) -> None:
    """From :func:`float_heading_floor` up: command, position and the fit to 1e-5 everywhere.

    The switch to 8 kappa gamma u, u = 2^-24 the unit roundoff: kappa is the condition number of
    the equilibrated system (10 to 250 here, flat in the heading), gamma how much its right-hand
    side [G C(k); beta H C(k)] cancels (the sum of its terms' magnitudes over its size: up to
    200 after a switch), so kappa gamma u is the error that rounding C(k) and G to float alone
    causes (measured: at most 4.3 kappa gamma u).  That is 1e-5 wherever 8 kappa gamma u is, and
    up to 2e-4 in the worst 1% of these cases (docs/embedded.md).
    """
    lib, k = builds[(basis, terms, "float")], cases(basis, terms, "float")
    g, h = _system(basis, terms, k.theta)
    a = float(np.float32(_scenario().controller.a))
    u = FLOAT_EPS / 2

    fit, code = c_fit(lib, k, np.float32)
    assert np.all(code == OK)
    assert weighted_error(fit, k.fit, np.linalg.norm(g, axis=1)).max() <= 1e-5

    switched, code = c_switch(lib, k, np.float32)
    assert np.all(code == OK)
    matrix = np.concatenate([g, h[:, None, :]], axis=1)
    error = weighted_error(switched, k.switched, np.linalg.norm(matrix, axis=1))
    bound = 8 * k.switch_condition * np.maximum(1.0, cancellation(matrix, k.coefficients)) * u
    assert np.all(error <= bound)
    assert np.all(error[bound <= 1e-5] <= 1e-5)

    u1, _ = c_command(lib, k, np.float32)
    reference = a * np.einsum("nj,nj->n", h, k.coefficients)
    scale = abs(a) * np.einsum("nj,nj->n", np.abs(h), np.abs(k.coefficients))
    assert (np.abs(u1 - reference) / scale).max() <= 1e-5

    position = c_position(lib, k, np.float32)
    reference_x = np.einsum("nij,nj->ni", g, k.coefficients)
    terms_size = np.einsum("nij,nj->ni", np.abs(g), np.abs(k.coefficients))
    assert (np.abs(position - reference_x) / terms_size).max() <= 1e-5


@pytest.mark.parametrize("terms", FLOAT_TERMS)
def test_float_refuses_headings_below_its_range(builds: Builds, terms: int) -> None:
    """Far below the float range the fit says so (a vanishing column: singular), never garbage."""
    lib = builds[("bessel", terms, "float")]
    theta = np.array([float_heading_floor(terms) / 1e3], dtype=np.float32)
    out = np.zeros(terms, dtype=np.float32)
    code = np.zeros(1, dtype=np.int32)
    one = np.ones(1, dtype=np.float32)
    lib.h_fit(1, _p(one), _p(one), _p(theta), _p(out), _p(code))
    assert code[0] == ERR_SINGULAR


# -- the Bessel functions in C against scipy ------------------------------------------------------


@pytest.mark.parametrize("precision", ("double", "float"))
@pytest.mark.parametrize("terms", (3, 8))
def test_bessel_functions_against_scipy(builds: Builds, terms: int, precision: str) -> None:
    """J_1 .. J_(N+1) over the compiled range (2 pi here), relative to the largest of
    |J_(n-1)|, |J_n|, |J_(n+1)| (near a zero of J_n no method is relatively accurate; its
    neighbours are not small there): a few ulps of double, of float."""
    lib = builds[("bessel", terms, precision)]
    dtype = np.float32 if precision == "float" else np.float64
    lib.h_bessel.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
    x = np.linspace(-2 * np.pi, 2 * np.pi, 10_000).astype(dtype)  # not 0, where J_n = 0
    x = np.concatenate([x, np.geomspace(1e-6, 1.0, 1000).astype(dtype)])
    out = np.zeros((len(x), terms + 1))
    lib.h_bessel(len(x), _p(x), _p(out))
    orders = np.arange(1, terms + 2)
    xx = x.astype(np.float64)[:, None]
    reference = jv(orders, xx)
    scale = np.maximum.reduce(
        [np.abs(jv(orders - 1, xx)), np.abs(reference), np.abs(jv(orders + 1, xx))]
    )
    relative = np.abs(out - reference) / scale
    ulp = 2.0**-52 if precision == "double" else 2.0**-23
    assert relative.max() <= 16 * ulp


# -- errors are return codes ----------------------------------------------------------------------


def test_error_codes(builds: Builds) -> None:
    lib = builds[("bessel", 3, "double")]
    c, held = np.zeros(3), np.ones(3)
    code = np.zeros(1, dtype=np.int32)
    one = np.ones(1)
    for theta, expected in ((0.0, ERR_HEADING), (math.nan, ERR_RANGE), (100.0, ERR_RANGE)):
        heading = np.array([theta])
        lib.h_fit(1, _p(one), _p(one), _p(heading), _p(c), _p(code))
        assert code[0] == expected
        lib.h_switch(1, _p(heading), _p(held), _p(c), _p(code))
        assert code[0] == expected


def test_every_return_code_has_its_name(builds: Builds) -> None:
    """bn_code_name gives each code the name the header defines it by (read from the header)."""
    import re

    lib = builds[("bessel", 3, "double")]
    lib.bn_code_name.restype = ctypes.c_char_p
    lib.bn_code_name.argtypes = [ctypes.c_int]
    header = render(export_spec(_scenario()))["besselnav_ctrl.h"]
    codes = re.findall(
        r"^#define (BN_(?:OK|RUNNING|SWITCHED|ARRIVED|ERR_\w+)) \(?(-?\d+)\)?", header, re.M
    )
    assert len(codes) == 10  # BN_OK and BN_RUNNING share 0
    for name, value in codes:
        shown = lib.bn_code_name(int(value)).decode()
        assert shown == ("BN_OK" if name == "BN_RUNNING" else name)
    assert lib.bn_code_name(7).decode() == "unknown"


def test_a_singular_switch_is_a_return_code_where_python_raises(tmp_path: Path) -> None:
    """Corollary 1 fails for N = 3 at theta = 6.69009 (docs/paper-verification.md): at the double
    nearest the root of det [G; H], Python raises SingularSwitchError and C returns
    BN_ERR_SINGULAR; a thousandth of a radian away both switch, and agree."""
    spec = dataclasses.replace(export_spec(_scenario(), terms=3), theta_max=10.0)
    lib = _build_all({("wide",): spec}, tmp_path)[("wide",)]
    basis = get_basis("bessel")

    def det(theta: float) -> float:
        g, h = basis.position_matrix(theta, 3), basis.velocity_row(theta, 3)
        return float(np.linalg.det(np.vstack([g, h[None, :]])))

    root = brentq(det, 6.6, 6.8, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    controller = BesselController(terms=3)
    c = controller.fit(1.0, 1.0, 7.0)
    out, code = np.zeros(3), np.zeros(1, dtype=np.int32)
    with pytest.raises(SingularSwitchError):
        controller.switch(root, c)
    heading = np.array([root])
    lib.h_switch(1, _p(heading), _p(c), _p(out), _p(code))
    assert code[0] == ERR_SINGULAR
    for theta in (root - 1e-3, root + 1e-3):
        heading = np.array([theta])
        lib.h_switch(1, _p(heading), _p(c), _p(out), _p(code))
        assert code[0] == OK
        expected = controller.switch(theta, c)
        assert np.linalg.norm(out - expected) <= 1e-9 * np.linalg.norm(expected)


# -- the closed loop ------------------------------------------------------------------------------


@functools.cache
def _example_run() -> Any:
    """The sampled engine's run of the example (about 2 s)."""
    return simulate(_scenario())


@pytest.mark.parametrize("precision", ("double", "float"))
def test_closed_loop_in_c_repeats_the_python_sampled_run(tmp_path: Path, precision: str) -> None:
    """examples/paper-diffdrive.toml (4.95 million samples at 50 Hz): the sampled engine's plant
    (the exact arc of each period, the circle's clearance, the ranger's 4 m range) written
    around bn_step in C, since a Python loop would take minutes.  Double: the engine's run
    switches at the same sample, ends at the same sample, within 1e-9 m.  Float: the same switch
    sample, the end within a sample, within 1e-4 m (measured 1.8e-5 m; after the switch the
    coefficients' terms sum to 250 m, and 8 float ulps of that are 2.4e-4 m)."""
    scenario = _scenario()
    spec = export_spec(scenario, precision=precision)
    lib = _build_all({("loop", precision): spec}, tmp_path)[("loop", precision)]
    expected = _example_run()
    assert expected.status == "converged" and len(expected.events) == 1  # what is being repeated

    problem = LocalProblem.from_scenario(scenario)
    circles = np.array([[r.x, r.y, r.radius] for r in problem.regions], dtype=np.float64)
    assert circles.shape == (1, 3)
    lib.h_closed_loop.restype = ctypes.c_long
    lib.h_closed_loop.argtypes = (
        [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
        + [ctypes.c_double] * 3
        + [ctypes.c_long]
        + [ctypes.c_void_p, ctypes.c_int]
        + [ctypes.c_void_p] * 3
    )
    switches = np.zeros(16, dtype=np.int64)
    events, code = ctypes.c_int(0), ctypes.c_int(0)
    final = np.zeros(3)
    (x0, y0), theta0 = problem.start_position, problem.start_theta
    steps = lib.h_closed_loop(
        _p(circles), 1, scenario.sensors.distance.max_range, x0, y0, theta0,
        10 * expected.steps, _p(switches), 16, ctypes.byref(events), _p(final), ctypes.byref(code),
    )  # fmt: skip
    assert code.value == ARRIVED
    rate = scenario.settings.rate
    assert [round(e.t * rate) for e in expected.events] == list(switches[: events.value])
    error = math.hypot(final[0] - expected.final_x, final[1] - expected.final_y)
    if precision == "double":
        assert steps == expected.steps
        assert error <= 1e-9
    else:
        assert abs(steps - expected.steps) <= 1
        assert error <= 1e-4


def _python_loop(lib: ctypes.CDLL, scenario: Any) -> tuple[list[int], int, float, float, int]:
    """The sampled engine's per-sample update (the loop's step, ``besselnav.loop.LoopRun.step``)
    with bn_step in the controller's place: the package's clearance, sensor model and noise
    streams, the exact arc."""
    problem = LocalProblem.from_scenario(scenario)
    settings = scenario.settings
    distance, heading = scenario.sensors.distance, scenario.sensors.heading
    period = 1.0 / settings.rate
    # The draws of sample k depend only on the seed and k: taken for the whole run at once.
    limit = 10 * math.ceil(problem.t_stop * settings.rate)
    draws = {
        stream: SampleNoise(settings.seed, stream, uniform=stream == DROPOUT_STREAM).draws(0, limit)
        for stream in (HEADING_STREAM, DISTANCE_STREAM, DROPOUT_STREAM)
    }
    state = ctypes.create_string_buffer(lib.h_state_size())
    body = np.zeros(2)
    left, right = ctypes.c_double(), ctypes.c_double()
    lib.bn_init.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 3
    lib.bn_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double] + [
        ctypes.c_void_p
    ] * 2
    lib.h_body.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    (x, y), theta = (float(v) for v in problem.start_position), problem.start_theta
    assert lib.bn_init(state, x, y, theta) == OK
    switches, k, code = [], 0, OK
    while abs(theta) > settings.theta_stop:
        draw = heading.noise * float(draws[HEADING_STREAM][k]) if heading.noise else 0.0
        measured = theta + heading.bias + draw
        d = problem.clearance(np.array([[x, y]]))
        normal = draws[DISTANCE_STREAM][k : k + 1] if distance.noise else d
        uniform = draws[DROPOUT_STREAM][k : k + 1] if distance.dropout else d
        reading = float(distance.read(d, normal, uniform)[0])
        code = lib.bn_step(state, measured, reading, ctypes.byref(left), ctypes.byref(right))
        if code < 0:
            break
        if code == SWITCHED:
            switches.append(k)
        lib.h_body(state, _p(body))
        v, turn = float(body[0]), float(body[1])
        half = 0.5 * turn * period
        chord = v * period * (math.sin(half) / half if half else 1.0)
        middle = theta + half
        x, y = x + chord * math.cos(middle), y + chord * math.sin(middle)
        theta += turn * period
        k += 1
    return switches, k, x, y, code


def test_python_loop_driven_by_bn_step_repeats_the_sampled_engine(tmp_path: Path) -> None:
    """The example's robot with a = -0.01 (its wheels saturate and their acceleration limit acts
    after each switch; about 50,000 samples), beta = -0.5 and a noisy ranger that drops a fifth
    of its readings: 20 switches along the obstacle, each decided by the contact rule with its
    hysteresis.  The Python loop around bn_step switches at the engine's samples and ends where
    it does, within 1e-9 m.  (Ideal sensors and the example itself: the loop in C above.)"""
    controller = BesselController(a=-0.01, beta=-0.5, terms=3, basis="bessel")
    ranger = DistanceSensor(noise=0.01, max_range=4.0, dropout=0.2)  # hysteresis 0.05 m
    scenario = dataclasses.replace(
        _scenario(),
        controller=controller,
        sensors=dataclasses.replace(_scenario().sensors, distance=ranger),
    )
    lib = _build_all({("py",): export_spec(scenario)}, tmp_path)[("py",)]
    expected = simulate(scenario)
    assert expected.saturated_fraction and expected.saturated_fraction > 0  # the limits act
    assert len(expected.events) == 20
    switches, steps, x, y, _ = _python_loop(lib, scenario)
    rate = scenario.settings.rate
    assert switches == [round(e.t * rate) for e in expected.events]
    assert steps == expected.steps
    assert math.hypot(x - expected.final_x, y - expected.final_y) <= 1e-9


@pytest.mark.skipif(
    not os.environ.get("BESSELNAV_SLOW"),
    reason="about 5 minutes of Python steps; BESSELNAV_SLOW=1 runs it (the C loop above checks "
    "the same file in CI)",
)
def test_python_loop_on_the_example_file_repeats_the_sampled_engine(tmp_path: Path) -> None:
    """examples/paper-diffdrive.toml itself, 4.95 million samples, each through ctypes: the same
    switch at the same sample, the same number of samples and the end within 1e-9 m."""
    scenario = _scenario()
    lib = _build_all({("py-full",): export_spec(scenario)}, tmp_path)[("py-full",)]
    expected = simulate(scenario)
    switches, steps, x, y, _ = _python_loop(lib, scenario)
    rate = scenario.settings.rate
    assert switches == [round(e.t * rate) for e in expected.events]
    assert steps == expected.steps
    assert math.hypot(x - expected.final_x, y - expected.final_y) <= 1e-9


# -- compiling ------------------------------------------------------------------------------------


def _objects_of(spec: ExportSpec, directory: Path, command: list[str]) -> Path:
    _write(spec, directory)
    for source in ("besselnav_ctrl.c", "example_main.c"):
        done = subprocess.run(
            [*command, "-c", source, "-o", source.replace(".c", ".o")],
            cwd=directory,
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0 and done.stdout + done.stderr == "", done.stderr
    return directory / "besselnav_ctrl.o"


@pytest.mark.parametrize("timing", ("exponential", "time-optimal"))
@pytest.mark.parametrize("precision", ("double", "float"))
def test_the_generated_files_compile_cleanly_and_use_only_the_allowed_functions(
    tmp_path: Path, precision: str, timing: str
) -> None:
    """gcc with -Wconversion (float: every constant and function in float); the object has no
    writable data (no global mutable state; the schedule's arrays are read-only) and calls
    nothing but sqrt, sin, cos, exp, fabs, and asin with the schedule."""
    scenario = _scenario() if timing == "exponential" else _timed_scenario()
    spec = export_spec(scenario, precision=precision, timing=timing)
    obj = _objects_of(spec, tmp_path, [*GCC, "-Wconversion"])
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    kinds = {line.split()[-2]: line.split()[-1] for line in symbols.splitlines() if line.strip()}
    assert not {"B", "b", "D", "d", "C"} & set(kinds), symbols
    undefined = {line.split()[-1] for line in symbols.splitlines() if line.split()[-2] == "U"}
    # gcc merges a sin and a cos of one angle into glibc's (and newlib's) sincos.
    allowed = {"sqrt", "sin", "cos", "exp", "fabs", "sincos"}
    if timing == "time-optimal":
        allowed.add("asin")
        assert "asin" in {name.rstrip("f") for name in undefined}
    if precision == "float":
        allowed = {name + "f" for name in allowed}
    assert undefined <= allowed, undefined


def test_the_example_program_runs(tmp_path: Path) -> None:
    # a = -0.01: 50,000 samples to the goal instead of the example's 5 million
    _write(export_spec(_scenario(), basis="polynomial", a=-0.01, precision="float"), tmp_path)
    done = subprocess.run(["make", "-s", "run"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.startswith("code 2 (BN_ARRIVED) after "), done.stdout


def test_clang_compiles_without_warnings(tmp_path: Path) -> None:
    if shutil.which("clang") is None:
        pytest.skip("clang is not installed")
    for precision in ("double", "float"):
        spec = export_spec(_scenario(), precision=precision)
        _objects_of(spec, tmp_path / precision, ["clang", *GCC[1:], "-Wconversion"])


def test_cortex_m4_compiles_without_warnings(tmp_path: Path) -> None:
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc is not installed (Debian: gcc-arm-none-eabi)")
    timed = export_spec(_timed_scenario(), precision="float", timing="time-optimal")
    builds = [(basis, export_spec(_scenario(), basis=basis, precision="float")) for basis in BASES]
    for name, spec in [*builds, ("time-optimal", timed)]:
        directory = _write(spec, tmp_path / name)
        done = subprocess.run(
            ["arm-none-eabi-gcc", *GCC[1:], *ARM_WARNINGS, *CORTEX_M4, "-c", "besselnav_ctrl.c"],
            cwd=directory,
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 0 and done.stderr == "", done.stderr


# -- the command line -----------------------------------------------------------------------------


def test_export_c_writes_the_four_files(tmp_path: Path) -> None:
    done = run_in_process("export-c", str(EXAMPLE), "--terms", "4", "--out", str(tmp_path / "c"))
    assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in (tmp_path / "c").iterdir() if not p.name.startswith("."))
    assert names == ["Makefile", "besselnav_ctrl.c", "besselnav_ctrl.h", "example_main.c"]
    header = (tmp_path / "c" / "besselnav_ctrl.h").read_text()
    assert "#define BN_TERMS 4\n" in header and "#define BN_A (-0.0001)" in header
    assert "#define BN_WHEEL_RADIUS (0.0525)" in header


def test_export_c_into_its_own_built_directory_replaces_the_build(tmp_path: Path) -> None:
    """After `make`, the objects and program of the Makefile it wrote do not stop a new export;
    they are removed with the files they were built from, and `make` builds the new ones."""
    out = tmp_path / "c"
    args = ["export-c", str(EXAMPLE), "--basis", "polynomial", "--a", "-0.01", "--out", str(out)]
    assert run_in_process(*args).returncode == 0
    built = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    assert {"example", "example_main.o", "besselnav_ctrl.o"} <= {p.name for p in out.iterdir()}
    again = run_in_process(*args[:-2], "--terms", "4", "--out", str(out))
    assert again.returncode == 0, again.stderr
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == ["Makefile", "besselnav_ctrl.c", "besselnav_ctrl.h", "example_main.c"]
    ran = subprocess.run(["make", "-s", "run"], cwd=out, capture_output=True, text=True)
    assert ran.stdout.startswith("code 2 (BN_ARRIVED) after "), ran.stdout + ran.stderr
    # A file the Makefile does not make is still someone else's.
    (out / "notes.txt").write_text("mine")
    refused = run_in_process(*args)
    assert refused.returncode == 2 and "notes.txt" in refused.stderr


def test_the_build_products_are_what_make_clean_removes() -> None:
    from besselnav.embedded.export_c import BUILD_PRODUCTS

    makefile = render(export_spec(_scenario()))["Makefile"]
    (clean,) = [line for line in makefile.splitlines() if line.startswith("\trm -f ")]
    assert sorted(clean.split()[2:]) == sorted(BUILD_PRODUCTS)


def _refused(capsys: pytest.CaptureFixture[str], out: Path, *args: str) -> str:
    """``besselnav export-c ARGS --out OUT`` in this process: exit 2, one line, nothing written."""
    assert cli.main(["export-c", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert not out.exists()
    return err


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--basis", "chebyshev"], "--basis"),
        (["--terms", "2"], "--terms"),
        (["--precision", "half"], "--precision"),
        (["--a", "0.5"], "--a"),
        (["--timing", "fastest"], "--timing"),
        (["--timing", "time-optimal", "--intervals", "8"], "--intervals"),
        (["--timing", "time-optimal", "--intervals", "70000"], "--intervals"),
        (["--intervals", "500"], "--intervals"),
    ],
)
def test_export_c_refuses_bad_options_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], names: str
) -> None:
    assert names in _refused(capsys, tmp_path / "c", str(EXAMPLE), *args)


def test_export_c_names_the_part_of_a_scenario_it_cannot_represent(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "far.toml"
    scenario.write_text(EXAMPLE.read_text().replace("theta = 2.0", "theta = 70.0", 1))
    assert "robot.theta" in _refused(capsys, tmp_path / "c", str(scenario))
    # The re-fit (issue #14) needs a position input the C API does not have.
    refit = tmp_path / "refit.toml"
    text = EXAMPLE.read_text().replace('basis = "bessel"', 'basis = "bessel"\nfeedback = "refit"')
    refit.write_text(text + "\n[sensors.position]\nnoise = 0.01\n")
    assert "controller.feedback" in _refused(capsys, tmp_path / "d", str(refit))
    # bn_step takes the heading as measured: the sampled engine's heading filter is not in C.
    filtered = tmp_path / "filtered.toml"
    marker = "[sensors.heading]"
    assert EXAMPLE.read_text().count(marker) == 1
    text = EXAMPLE.read_text().replace(marker, f'{marker}\nfilter = "kalman"', 1)
    filtered.write_text(text)
    assert "sensors.heading.filter" in _refused(capsys, tmp_path / "e", str(filtered))
    # bn_step switches by eq. (6): the guarded and planned modes are not in C.
    guarded = tmp_path / "guarded.toml"
    guarded.write_text(EXAMPLE.read_text().replace('basis = "bessel"', 'avoidance = "guarded"'))
    assert "controller.avoidance" in _refused(capsys, tmp_path / "f", str(guarded))
    planned = EXAMPLE.parent / "planned-clutter.toml"
    assert 'avoidance = "planned"' in planned.read_text()
    assert "controller.avoidance" in _refused(capsys, tmp_path / "g", str(planned))


# -- the time-optimal schedule (--timing time-optimal, docs/embedded.md) -----------------------

#: The benchmark's limits (docs/timing.md) on a drive whose wheels bind along the paper's example.
BENCH_LIMITS = BodyLimits(
    max_speed=2.0, max_turn_rate=3.0, max_acceleration=4.0, max_turn_acceleration=8.0
)
BENCH_DRIVE = DifferentialDrive(
    wheel_diameter=0.2, track_width=0.5, max_wheel_speed=22.0, max_wheel_acceleration=50.0
)
BENCH_RATE = 20.0  # Hz


@functools.cache
def _timed_scenario() -> Any:
    """The paper's example without its obstacle, at 20 Hz, under the benchmark's limits."""
    base = _scenario()
    return dataclasses.replace(
        base,
        regions=(),
        drive=BENCH_DRIVE,
        limits=BENCH_LIMITS,
        settings=dataclasses.replace(base.settings, rate=BENCH_RATE),
    )


@pytest.fixture(scope="module")
def timed_builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ctypes.CDLL]:
    """The harness for the time-optimal export of :func:`_timed_scenario`, double and float,
    compiled at once (the obstacles are not in the header: one build serves every test)."""
    specs = {
        (precision,): export_spec(_timed_scenario(), precision=precision, timing="time-optimal")
        for precision in ("double", "float")
    }
    built = _build_all(specs, tmp_path_factory.mktemp("timed"))
    return {key[0]: _declare_schedule(lib, key[0]) for key, lib in built.items()}


def _declare_schedule(lib: ctypes.CDLL, precision: str = "double") -> ctypes.CDLL:
    pointer = ctypes.c_void_p
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    lib.h_schedule.argtypes = [ctypes.c_long] + [pointer] * 6
    lib.bn_init.argtypes = [pointer] + [real] * 3
    lib.bn_step.argtypes = [pointer, real, real, pointer, pointer]
    lib.h_body.argtypes = [pointer, pointer]
    lib.h_scheduled.argtypes = [pointer]
    return lib


def c_schedule(
    lib: ctypes.CDLL, theta: FloatArray, previous: FloatArray | None, dtype: type
) -> tuple[FloatArray, ...]:
    """``bn_schedule_rate``, the time at each heading and ``bn_schedule_command``."""
    n = len(theta)
    heading = np.ascontiguousarray(theta, dtype=dtype)
    before = None if previous is None else np.ascontiguousarray(previous, dtype=dtype)
    outs = [np.zeros(n, dtype=dtype) for _ in range(4)]
    lib.h_schedule(n, _p(heading), None if before is None else _p(before), *map(_p, outs))
    return tuple(out.astype(np.float64) for out in outs)


def _headings(schedule: Any, rng: np.random.Generator, n: int) -> FloatArray:
    """Headings over the schedule and a little beyond both ends, dense at its ends and on its
    knots (where the arccos index may land one off)."""
    start = schedule.theta_start
    return np.concatenate(
        [
            rng.uniform(-0.01, start + 0.01, n),
            10.0 ** rng.uniform(-8, 0, n // 4),
            start - 10.0 ** rng.uniform(-8, 0, n // 4),
            schedule.thetas,
        ]
    )


@pytest.mark.parametrize("precision", ("double", "float"))
def test_the_schedule_in_c_is_the_schedules_rate_time_and_held_command(
    timed_builds: dict[str, ctypes.CDLL], precision: str
) -> None:
    """bn_schedule_rate against table_rate, the time against Schedule.time_at and
    bn_schedule_command against Schedule.sample_command (with and without the previous command,
    perturbed so that the change limit acts in about half of the cases), at 14,001 headings
    (the commands at every sixth):
    each to 1e-12 of its limit (or total time) in double; in float to 2e-6 (rate), 1e-6 (time)
    and 1e-4 (commands: a difference of two nearby path lengths and headings over one period,
    in float's 6e-8, divided by 0.05 s)."""
    spec = export_spec(_timed_scenario(), precision=precision, timing="time-optimal")
    assert spec.schedule is not None
    lib = timed_builds[precision]
    schedule, period = spec.schedule.schedule, 1.0 / BENCH_RATE
    dtype = np.float32 if precision == "float" else np.float64
    rng = np.random.default_rng(24)
    theta = _headings(schedule, rng, 8_000).astype(dtype).astype(np.float64)
    # sample_command is not vectorised (0.2 ms a call): the commands at one heading in six.
    sampled = theta[::6]
    mean = np.array([schedule.sample_command(t, period) for t in sampled])
    previous = mean + rng.normal(0.0, 0.3, mean.shape) * (rng.uniform(size=(len(sampled), 1)) < 0.5)
    previous = previous.astype(dtype).astype(np.float64)
    limited = np.array(
        [
            schedule.sample_command(t, period, (p[0], p[1]))
            for t, p in zip(sampled, previous, strict=True)
        ]
    )
    assert np.mean(np.any(np.abs(limited - mean) > 1e-6, axis=1)) > 0.3  # the limit acts

    rate, time, _, _ = c_schedule(lib, theta, None, dtype)
    _, _, u1, u2 = c_schedule(lib, sampled, None, dtype)
    _, _, v1, v2 = c_schedule(lib, sampled, previous, dtype)
    tolerances = (1e-12, 1e-12, 1e-12) if precision == "double" else (2e-6, 1e-6, 1e-4)
    assert np.max(np.abs(rate - table_rate(schedule.table(), theta))) <= tolerances[0] * 3.0
    assert np.max(np.abs(rate - np.abs(schedule.rate_at(theta)))) <= tolerances[0] * 3.0
    assert np.max(np.abs(time - schedule.time_at(theta))) <= tolerances[1] * schedule.total_time
    for got, want in (((u1, u2), mean), ((v1, v2), limited)):
        assert np.max(np.abs(got[0] - want[:, 0])) <= tolerances[2] * 2.0
        assert np.max(np.abs(got[1] - want[:, 1])) <= tolerances[2] * 3.0


def _timed_loop(
    lib: ctypes.CDLL, pose: tuple[float, float, float], samples: int, precision: str = "double"
) -> Any:
    """bn_step at 20 Hz, without obstacles, on the exact arc (unicycle_arc, as the zero-order
    hold test of tests/test_timing.py): the body commands (n, 2) until bn_step stops, the poses
    (n + 1, 3), the last code and whether the schedule was followed."""
    state = ctypes.create_string_buffer(lib.h_state_size())
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    left, right, body = real(), real(), np.zeros(2)
    x, y, theta = pose
    assert lib.bn_init(state, x, y, theta) == OK
    scheduled = bool(lib.h_scheduled(state))
    commands, poses, code = [], [pose], OK
    for _ in range(samples):
        code = lib.bn_step(state, theta, math.inf, ctypes.byref(left), ctypes.byref(right))
        if code != OK:
            break
        lib.h_body(state, _p(body))
        commands.append((float(body[0]), float(body[1])))
        x, y, theta = (float(v) for v in unicycle_arc(x, y, theta, *commands[-1], 1.0 / BENCH_RATE))
        poses.append((x, y, theta))
    return np.array(commands), np.array(poses), code, scheduled


@pytest.mark.parametrize("precision", ("double", "float"))
def test_the_c_loop_on_the_schedule_keeps_every_limit_at_20_hz_and_arrives(
    timed_builds: dict[str, ctypes.CDLL], precision: str
) -> None:
    """The paper's example under the benchmark's limits and the drive: bn_step at 20 Hz keeps
    every speed and every change per period (wheels too; the stop at arrival included) within
    its limit, and stops with BN_ARRIVED at the goal heading in finite time, at the sample the
    Python loop of Schedule.sample_command arrives (tests/test_timing.py's zero-order hold
    test), with the same commands (1e-12 in double, 1e-4 of the limits in float)."""
    scenario = _timed_scenario()
    spec = export_spec(scenario, precision=precision, timing="time-optimal")
    assert spec.schedule is not None
    lib = timed_builds[precision]
    schedule, period = spec.schedule.schedule, 1.0 / BENCH_RATE
    pose = (1.5, -5.0, 2.0)  # the goal is the origin: the goal frame is the world's
    commands, poses, code, scheduled = _timed_loop(lib, pose, 1000, precision)
    assert scheduled and code == ARRIVED
    assert abs(poses[-1, 2]) <= scenario.settings.theta_stop
    samples = len(commands)
    assert samples <= math.ceil(schedule.total_time * BENCH_RATE) + 1  # 4.14 s: 83 samples

    # The Python loop: the held mean command at each heading, on the same plant.
    expected, theta = [], pose[2]
    state = pose
    while abs(theta) > scenario.settings.theta_stop:
        expected.append(schedule.sample_command(theta, period))
        state = tuple(float(v) for v in unicycle_arc(*state, *expected[-1], period))
        theta = state[2]
    tolerance = 1e-12 if precision == "double" else 1e-4
    assert len(expected) == samples
    assert np.max(np.abs(commands - np.array(expected)) / [2.0, 3.0]) <= tolerance

    held = np.vstack([commands, [0.0, 0.0]])  # bn_step's outputs are 0 once it has arrived
    u1, u2 = held.T
    slack = 1 + (1e-9 if precision == "double" else 1e-5)
    assert np.max(np.abs(u1)) <= 2.0 * slack and np.max(np.abs(u2)) <= 3.0 * slack
    assert np.max(np.abs(np.diff(u1))) <= 4.0 * period * slack
    assert np.max(np.abs(np.diff(u2))) <= 8.0 * period * slack
    wheels = np.stack(BENCH_DRIVE.wheel_speeds(u1, u2))
    assert np.max(np.abs(wheels)) <= 22.0 * slack
    assert np.max(np.abs(np.diff(wheels, axis=1))) <= 50.0 * period * slack
    # The limits bind: the schedule is not merely admissible.
    assert np.max(np.abs(u1)) > 2.0 * 0.999 and np.max(np.abs(np.diff(u2))) > 8.0 * period * 0.99
    # On the path: within the arcs' drift of one period's curvature (0.7 mm in Python).
    closed = BesselController(a=-1.0, terms=3).position(poses[:, 2], schedule.coefficients)
    assert np.max(np.hypot(*(closed - poses[:, :2]).T)) < 1e-3


def test_the_schedule_is_used_only_from_its_start_and_until_a_switch(
    timed_builds: dict[str, ctypes.CDLL],
) -> None:
    """From another start the table is not the robot's path's: bn_step drives the paper's law
    (u2 = a theta). With the example's obstacle, the first contact switches (eq. 6) and the
    new segment, whose schedule the export does not have, gets the paper's law too."""
    scenario = dataclasses.replace(_timed_scenario(), regions=_scenario().regions)
    with_obstacle = render(export_spec(scenario, timing="time-optimal"))
    assert with_obstacle == render(export_spec(_timed_scenario(), timing="time-optimal"))
    lib = timed_builds["double"]
    commands, _, _, scheduled = _timed_loop(lib, (1.5, -5.0, 1.9), 3)
    assert not scheduled
    assert commands[0, 1] == pytest.approx(scenario.controller.a * 1.9, rel=1e-12)

    problem = LocalProblem.from_scenario(scenario)
    circle = problem.regions[0]
    state = ctypes.create_string_buffer(lib.h_state_size())
    left, right, body = ctypes.c_double(), ctypes.c_double(), np.zeros(2)
    x, y, theta = 1.5, -5.0, 2.0
    assert lib.bn_init(state, x, y, theta) == OK and lib.h_scheduled(state)
    samples = 0
    while True:
        d = math.hypot(x - circle.x, y - circle.y) - circle.radius
        code = lib.bn_step(state, theta, d, ctypes.byref(left), ctypes.byref(right))
        if code == SWITCHED or samples >= 200:
            break
        assert code == OK and lib.h_scheduled(state)
        lib.h_body(state, _p(body))
        x, y, theta = (float(v) for v in unicycle_arc(x, y, theta, *body, 1.0 / BENCH_RATE))
        samples += 1
    # The contact comes on the schedule (within its 83 samples), and ends it.
    assert code == SWITCHED and 0 < samples < 83 and not lib.h_scheduled(state)


def test_export_c_time_optimal_writes_the_schedule(tmp_path: Path) -> None:
    """--timing time-optimal: a fifth file with the arrays, their size as stated in
    ScheduleTable.size_bytes (here M = 500, float), and `make run` arrives."""
    scenario = tmp_path / "timed.toml"
    text = EXAMPLE.read_text().replace("rate = 50.0", "rate = 20.0")
    scenario.write_text(text.replace("[robot.drive]", _BENCH_TOML + "\n[robot.drive]"))
    out = tmp_path / "c"
    args = ["--timing", "time-optimal", "--intervals", "500", "--precision", "float"]
    done = run_in_process("export-c", str(scenario), *args, "--out", str(out))
    assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == [
        "Makefile", "besselnav_ctrl.c", "besselnav_ctrl.h", "besselnav_schedule.h",
        "example_main.c",
    ]  # fmt: skip
    header = (out / "besselnav_ctrl.h").read_text()
    assert "#define BN_HAS_SCHEDULE 1\n" in header
    assert "#define BN_SCHEDULE_INTERVALS 500\n" in header
    built = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    section = subprocess.run(
        ["objdump", "-h", str(out / "besselnav_ctrl.o")], capture_output=True, text=True
    ).stdout
    rodata = [line.split() for line in section.splitlines() if ".rodata" in line]
    spec = export_spec(
        load_scenario(scenario), precision="float", timing="time-optimal", intervals=500
    )
    assert spec.schedule is not None
    expected = spec.schedule.size_bytes("float")
    assert expected == 4 * (2 * 501 + spec.schedule.path_coefficients.size) + 2 * 501
    assert sum(int(r[2], 16) for r in rodata) >= expected  # the arrays are in read-only data
    ran = subprocess.run(["make", "-s", "run"], cwd=out, capture_output=True, text=True)
    assert ran.stdout.startswith("code 2 (BN_ARRIVED) after "), ran.stdout + ran.stderr


_BENCH_TOML = """[robot.limits]
max_speed = 2.0
max_turn_rate = 3.0
max_acceleration = 4.0
max_turn_acceleration = 8.0
"""


def test_export_c_time_optimal_needs_a_scenario_and_a_speed_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert "--timing" in _refused(capsys, tmp_path / "c", "--timing", "time-optimal")
    # examples/paper.toml has neither [robot.limits] nor a drive: nothing bounds the rate.
    paper = EXAMPLE.parent / "paper.toml"
    assert "[robot" not in paper.read_text().replace("[robot]", "")
    err = _refused(capsys, tmp_path / "d", str(paper), "--timing", "time-optimal")
    assert "robot.limits.max_speed" in err
