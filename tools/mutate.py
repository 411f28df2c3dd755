"""Mutation testing for besselnav's numerical core: which single bugs would the tests miss?

Each mutant is one small change to one module (an operator swapped, a comparison loosened, a
constant moved, a minus dropped, a keyword argument left out, ...).  The module's test selection
(``MODULES`` below) is run against it; a mutant that no test fails on *survived*.  A survivor is
either a hole in the tests or *equivalent* (no input can tell it from the original); the
equivalent ones are listed, with the reason, in ``docs/dev/mutation-log.md`` under their
``id``, and this tool reports them as such.  Anything else that survives is a hole: the exit
code is 1.

Usage (from the repository root, with the project installed with its ``test`` extra)::

    python tools/mutate.py                       # every module in MODULES
    python tools/mutate.py basis hits            # some of them
    python tools/mutate.py --list basis          # the mutants, without running anything
    python tools/mutate.py engines/sampled.py --tests tests/test_sampled.py   # any other module
    python tools/mutate.py hits --log hits.log --skip hits.log   # resumable: skips what ran

``--log`` appends every outcome (id, status, seconds) to a file as it comes; ``--skip`` leaves
out the ids listed in files (the first word of each line), such as an earlier run's log.

Mutants never touch the working tree: each runs against its own temporary copy of
``src/besselnav``, put first on ``sys.path`` (the tool checks that the copy is what the tests
import).  To save the interpreter's start-up and the imports of numpy, scipy, pytest and
hypothesis, which take longer than many mutants' tests, those are imported once, and each mutant
runs in a forked child of this process (POSIX only), at most ``--jobs`` at a time.

numba caches a compiled function under its source file's path, and each mutant's copy has its
own: every mutant would compile the kernels its tests call again.  So each of the ``--jobs``
slots reuses one fixed copy path, and numba's cache (``NUMBA_CACHE_DIR``, one per run) outlives
the copies, unless the mutated module is a source of a kernel (a module using numba or imported
by one, see :func:`feeds_a_kernel`): then every mutant compiles afresh.  numba checks a cached
function against its file's modification time and size, and the copies keep both.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import copy
import hashlib
import importlib
import json
import math
import os
import random
import re
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

TraceFunction = Callable[[FrameType, str, object], Any]

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "src" / "besselnav"
DOCS = ROOT / "docs" / "dev" / "mutation-log.md"

#: The planner's and its certificate's tests, fastest first.
_PLANNING = (
    "tests/test_certificate.py",
    "tests/test_planned.py",
    "tests/test_planned_engine.py",
    "tests/test_reference_planning.py",
)

#: Module -> the tests that must catch its mutants: fast, and the most discriminating first (the
#: run stops at the first failure).  Slow end-to-end tests are left out on purpose; a mutant
#: that only they would catch shows up as a survivor, and gets a fast test of its own.
MODULES: dict[str, tuple[str, ...]] = {
    "core/basis.py": (
        "tests/test_basis.py",
        "tests/test_reference_basis.py",
        "tests/test_controller.py",
    ),
    "core/polynomial.py": (
        "tests/test_polynomial.py::test_position_basis_matches_adaptive_quadrature",
        "tests/test_polynomial.py::test_closed_form_of_the_moments_is_their_integral",
        "tests/test_polynomial.py::test_derivative_of_K_is_phi_along_the_heading",
        "tests/test_polynomial.py::test_K_is_continuous_where_the_implementation_changes_form",
        "tests/test_polynomial.py::test_K_at_tiny_headings_is_its_leading_term",
        "tests/test_polynomial.py::test_velocity_row_is_corollary_2_with_the_factorial",
        "tests/test_polynomial.py::test_slope_bound_bounds_the_true_slope",
        "tests/test_polynomial.py::test_position_model_is_the_motion_of_eq_2",
        "tests/test_polynomial.py::test_switch_matrix_has_rank_3_for_three_terms",
        "tests/test_reference_polynomial.py",
    ),
    "core/switching.py": ("tests/test_controller.py", "tests/test_reference_switching.py"),
    "core/frames.py": (
        "tests/test_scenario.py",
        "tests/test_regions.py",
        "tests/test_reference_regions.py",
        "tests/test_frames.py",
    ),
    "core/obstacles.py": ("tests/test_regions.py", "tests/test_reference_regions.py"),
    "core/hits.py": ("tests/test_hits.py", "tests/test_reference_hits.py"),
    "core/controller.py": ("tests/test_controller.py", "tests/test_reference_switching.py"),
    # The planned mode's certificate and planner (issue #32): the certificate's own tests first.
    "planning/segment.py": _PLANNING,
    "planning/_kernel.py": _PLANNING,
    "planning/planner.py": (
        *_PLANNING,
        "tests/test_reference_planner.py",
        "tests/test_degenerate.py::test_a_start_on_the_goal_turns_there_and_converges",
        "tests/test_invariance.py::test_the_clutter_example_is_planned_the_same_however_it_is_written",
        "tests/test_invariance.py::test_a_polygon_written_as_two_that_touch_is_the_same_region",
        "tests/test_invariance.py::test_a_tie_between_two_routes_goes_to_the_one_passing_on_the_right",
    ),
    "planning/visibility.py": (
        "tests/test_reference_visibility.py",
        "tests/test_bench_shortest.py",
        "tests/test_reference_planning.py::test_a_segment_s_clearance_is_its_lowest_over_dense_samples",
        "tests/test_invariance.py::test_the_route_of_every_writing_of_the_clutter_example_is_the_same",
        "tests/test_invariance.py::test_a_tie_between_two_routes_goes_to_the_one_passing_on_the_right",
        "tests/test_invariance.py::test_a_polygon_written_as_two_that_touch_is_the_same_region",
        "tests/test_degenerate.py::test_a_start_on_the_goal_turns_there_and_converges",
        "tests/test_degenerate.py::test_a_world_with_no_free_route_ends_without_converging",
    ),
    # Its compiled test of segments against circles: the visibility graph's tests.
    "planning/_visibility_kernel.py": (
        "tests/test_reference_visibility.py",
        "tests/test_bench_shortest.py",
        "tests/test_invariance.py::test_the_route_of_every_writing_of_the_clutter_example_is_the_same",
        "tests/test_invariance.py::test_a_tie_between_two_routes_goes_to_the_one_passing_on_the_right",
        "tests/test_degenerate.py::test_a_world_with_no_free_route_ends_without_converging",
    ),
    # The route the planner follows (its growth, corners and samples), which the planner, the
    # benchmark's route-following controllers and the nav2 plugin read.
    "planning/route.py": (
        "tests/test_reference_route.py",
        "tests/test_reference_planner.py",
        "tests/test_invariance.py::test_a_polygon_written_as_two_that_touch_is_the_same_region",
        "tests/test_invariance.py::test_the_route_of_every_writing_of_the_clutter_example_is_the_same",
        "tests/test_bench_routes.py",
        "tests/test_ros_nav2.py",
        "tests/test_degenerate.py::test_a_world_with_no_free_route_ends_without_converging",
    ),
    # The rectangular footprint's clearance, which the loop's collision check judges.
    "loop/footprint.py": ("tests/test_footprint.py",),
    "planning/canonical.py": (
        "tests/test_invariance.py::test_the_route_of_every_writing_of_the_clutter_example_is_the_same",
        "tests/test_invariance.py::test_a_map_has_the_same_clearance_to_the_bit_however_it_is_written",
        "tests/test_invariance.py::test_the_clutter_example_is_planned_the_same_however_it_is_written",
        "tests/test_invariance.py::test_a_polygon_written_clockwise_is_the_same_polygon",
        "tests/test_degenerate.py::test_hundreds_of_regions_on_one_point_run_as_the_outermost_alone",
        "tests/test_reference_planning.py",
        "tests/test_canonical_map.py",
    ),
}

#: A child's exit code when the tests would not import the package copy.
WRONG_PACKAGE = 99

#: Tests too slow to run once per mutant (minutes each on a shared machine).
DESELECT: tuple[str, ...] = (
    "tests/test_regions.py::test_no_missed_hits_no_nan_on_random_scenarios",
)

#: What the tests import, imported once by this process and inherited by every child.
PRELOAD = (
    "numpy",
    "scipy.integrate",
    "scipy.linalg",
    "scipy.optimize",
    "scipy.special",
    "hypothesis",
    "mpmath",
    "sympy",
)

#: Calls whose arguments only shape warnings or messages, or configure a decorator.
QUIET_CALLS = {"errstate", "ParameterError", "lru_cache", "dataclass", "field", "RuntimeError"}

#: Functions swapped for their counterpart (name or attribute).
COUNTERPARTS = {
    "min": "max",
    "max": "min",
    "minimum": "maximum",
    "maximum": "minimum",
    "sin": "cos",
    "cos": "sin",
    "any": "all",
    "all": "any",
    "argmin": "argmax",
    "argmax": "argmin",
    "floor": "ceil",
    "ceil": "floor",
}

BINARY = {
    ast.Add: ast.Sub,
    ast.Sub: ast.Add,
    ast.Mult: ast.Div,
    ast.Div: ast.Mult,
    ast.FloorDiv: ast.Div,
    ast.Mod: ast.FloorDiv,
    ast.Pow: ast.Mult,
    ast.BitAnd: ast.BitOr,
    ast.BitOr: ast.BitAnd,
}
COMPARE = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.Is: ast.IsNot,
    ast.IsNot: ast.Is,
    ast.In: ast.NotIn,
    ast.NotIn: ast.In,
}
SYMBOL = {
    ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "//", ast.Mod: "%",
    ast.Pow: "**", ast.BitAnd: "&", ast.BitOr: "|", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">",
    ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=", ast.Is: "is", ast.IsNot: "is not",
    ast.In: "in", ast.NotIn: "not in", ast.And: "and", ast.Or: "or",
}  # fmt: skip


@dataclass(frozen=True)
class Mutant:
    """One change: the source span ``[start, end)`` (byte offsets) replaced by ``text``."""

    module: str  # path under src/besselnav, e.g. "core/basis.py"
    line: int
    end_line: int
    start: int
    end: int
    text: str
    description: str
    key: str  # stable id: survives edits elsewhere in the module

    def apply(self, source: bytes) -> bytes:
        return source[: self.start] + self.text.encode() + source[self.end :]


def _span(node: ast.AST, line_starts: list[int]) -> tuple[int, int]:
    start = line_starts[node.lineno - 1] + node.col_offset  # type: ignore[attr-defined]
    end = line_starts[node.end_lineno - 1] + node.end_col_offset  # type: ignore[attr-defined]
    return start, end


def _number_changes(value: int | float) -> list[int | float]:
    """``n -> n + 1`` always, ``1 -> 0`` for integers, sign flips and ``1 -> 0`` for floats."""
    if isinstance(value, int):
        changes: list[int | float] = [value + 1]
        return changes + ([0] if value == 1 else [])
    if value == 0.0:
        return [1.0]
    if value == 1.0:
        return [0.0, 2.0, -1.0]
    return [value + 1.0, -value]


def _is_docstring(node: ast.stmt) -> bool:
    return (
        isinstance(node, ast.Expr)
        and isinstance(node.value, ast.Constant)
        and isinstance(node.value.value, str)
    )


def _call_name(node: ast.Call) -> str | None:
    if isinstance(node.func, ast.Name):
        return node.func.id
    if isinstance(node.func, ast.Attribute):
        return node.func.attr
    return None


def _variants(node: ast.AST) -> Iterator[tuple[ast.AST, str]]:
    """Mutated copies of ``node`` (changed at its top level only), each with a description."""

    def changed(**fields: object) -> ast.AST:
        new = copy.deepcopy(node)
        for name, value in fields.items():
            setattr(new, name, value)
        return new

    if isinstance(node, ast.BinOp | ast.AugAssign) and type(node.op) in BINARY:
        new_op = BINARY[type(node.op)]
        yield changed(op=new_op()), f"{SYMBOL[type(node.op)]} -> {SYMBOL[new_op]}"
    elif isinstance(node, ast.Compare):
        for k, op in enumerate(node.ops):
            if type(op) in COMPARE:
                ops = list(node.ops)
                ops[k] = COMPARE[type(op)]()
                yield changed(ops=ops), f"{SYMBOL[type(op)]} -> {SYMBOL[type(ops[k])]}"
    elif isinstance(node, ast.BoolOp):
        other = ast.Or if isinstance(node.op, ast.And) else ast.And
        yield changed(op=other()), f"{SYMBOL[type(node.op)]} -> {SYMBOL[other]}"
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.Not | ast.Invert):
        yield copy.deepcopy(node.operand), f"{ast.unparse(node)} -> {ast.unparse(node.operand)}"
    elif (
        isinstance(node, ast.Constant)
        and isinstance(node.value, int | float)
        and not isinstance(node.value, bool)
    ):
        for value in _number_changes(node.value):
            yield ast.Constant(value), f"{node.value!r} -> {value!r}"
    elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
        yield ast.Constant(not node.value), f"{node.value} -> {not node.value}"
    elif isinstance(node, ast.Attribute) and node.attr == "T":
        yield copy.deepcopy(node.value), "transpose dropped (.T)"
    elif isinstance(node, ast.Call):
        name = _call_name(node)
        if name in COUNTERPARTS:
            func = copy.deepcopy(node.func)
            if isinstance(func, ast.Name):
                func.id = COUNTERPARTS[name]
            else:
                assert isinstance(func, ast.Attribute)
                func.attr = COUNTERPARTS[name]
            yield changed(func=func), f"{name}() -> {COUNTERPARTS[name]}()"
        for k, keyword in enumerate(node.keywords):
            # dtype= only converts types; the checkers, not the tests, are for those.
            if keyword.arg not in (None, "dtype"):
                rest = node.keywords[:k] + node.keywords[k + 1 :]
                yield changed(keywords=rest), f"argument {keyword.arg}= dropped"
    elif isinstance(node, ast.Tuple | ast.List) and isinstance(node.ctx, ast.Load):
        elements = node.elts
        if len(elements) >= 2 and not any(isinstance(e, ast.Starred) for e in elements):
            if not all(isinstance(e, ast.Constant) for e in elements):
                yield changed(elts=[elements[1], elements[0], *elements[2:]]), "first two swapped"
            rows = [e.elts for e in elements if isinstance(e, ast.List | ast.Tuple)]
            if len(rows) == len(elements) and all(len(r) == len(elements) for r in rows):
                columns = [ast.List(list(col), ast.Load()) for col in zip(*rows, strict=True)]
                yield changed(elts=columns), "matrix literal transposed"


class _Collector(ast.NodeVisitor):
    """Every mutable node, skipping docstrings, annotations, decorators, messages and imports."""

    def __init__(self) -> None:
        self.nodes: list[ast.AST] = []
        self.slices: set[int] = set()  # ids of subscript index tuples (not data)

    def generic_visit(self, node: ast.AST) -> None:
        if isinstance(node, ast.Raise | ast.Import | ast.ImportFrom | ast.Assert | ast.JoinedStr):
            return
        if isinstance(node, ast.Call) and _call_name(node) in QUIET_CALLS:
            return
        if isinstance(node, ast.Subscript):
            self.slices.add(id(node.slice))
        if isinstance(node, ast.Tuple) and id(node) in self.slices:
            pass  # an index such as [..., 0, :]: its constants are mutated, not its order
        else:
            self.nodes.append(node)
        for name, value in ast.iter_fields(node):
            if name in ("annotation", "returns", "decorator_list", "type_comment"):
                continue
            children = value if isinstance(value, list) else [value]
            if name == "body" and children and _is_docstring(children[0]):
                children = children[1:]
            for child in children:
                if isinstance(child, ast.AST):
                    self.visit(child)


def mutants(module: str) -> list[Mutant]:
    """All mutants of ``src/besselnav/<module>``, in source order, duplicates removed."""
    source = (PACKAGE / module).read_bytes()
    tree = ast.parse(source)
    line_starts = [0]
    for line in source.splitlines(keepends=True):
        line_starts.append(line_starts[-1] + len(line))
    lines = source.decode().splitlines()
    collector = _Collector()
    collector.visit(tree)
    original = ast.dump(tree)
    seen = {original}
    found: list[Mutant] = []
    counts: dict[str, int] = {}
    for node in collector.nodes:
        if not isinstance(node, ast.expr | ast.stmt):
            continue
        start, end = _span(node, line_starts)
        end_line = node.end_lineno or node.lineno
        for variant, description in _variants(node):
            text = ast.unparse(variant)
            if isinstance(node, ast.expr):
                text = f"({text})"  # keeps the precedence of the surrounding expression
            mutated = Mutant(
                module, node.lineno, end_line, start, end, text, description, ""
            ).apply(source)
            try:
                dump = ast.dump(ast.parse(mutated))
            except SyntaxError:
                continue
            if dump in seen:
                continue
            seen.add(dump)
            # The id hashes the line's text, the column and the change, not the line number.
            where = f"{module}|{lines[node.lineno - 1].strip()}|{node.col_offset}|{description}"
            counts[where] = counts.get(where, 0) + 1
            key = hashlib.sha1(f"{where}|{counts[where]}".encode()).hexdigest()[:8]
            found.append(Mutant(module, node.lineno, end_line, start, end, text, description, key))
    return sorted(found, key=lambda m: (m.start, m.end))


def documented_equivalents() -> dict[str, str]:
    """``id -> the rest of its row`` from the table of equivalent mutants (``DOCS``)."""
    if not DOCS.exists():
        return {}
    rows = re.findall(r"^\| `([0-9a-f]{8})` \|(.*)\|$", DOCS.read_text(), re.MULTILINE)
    return {key: reason.strip() for key, reason in rows}


def feeds_a_kernel(module: str) -> bool:
    """Whether ``module`` uses numba or is imported by a module that does: then a compiled
    kernel may inline its functions or constants, and its cache must not outlive a mutant."""
    target = PACKAGE / module
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        if not any(
            (isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba")
            or (isinstance(node, ast.Import) and any(a.name == "numba" for a in node.names))
            for node in ast.walk(tree)
        ):
            continue
        if path == target:
            return True
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = path.parent
                for _ in range(node.level - 1):
                    base = base.parent
                if node.level == 0:
                    base = PACKAGE.parent
                stem = base.joinpath(*(node.module or "").split("."))
                names = [stem / f"{alias.name}.py" for alias in node.names]
                if target in (stem.with_suffix(".py"), stem / "__init__.py", *names):
                    return True
    return False


@dataclass
class Outcome:
    mutant: Mutant
    status: str  # killed, survived, equivalent, timeout
    seconds: float
    uncovered: bool = False  # no test runs the mutated line


def _pytest_options() -> list[str]:
    # -x stops at the first failure; -o addopts= drops the project's -ra summary.
    return ["-x", "-q", "-p", "no:cacheprovider", "-o", "addopts="]


def _selection(tests: tuple[str, ...]) -> list[str]:
    """The module's tests that exist (a planned file may not yet), minus the slow ones."""
    present = [t for t in tests if (ROOT / t.split("::")[0]).exists()]
    return [*(arg for test in DESELECT for arg in ("--deselect", test)), *present]


class _LineRecorder:
    """A pytest plugin recording, per test, which lines of one file run (``""``: at import)."""

    def __init__(self, filename: str) -> None:
        self.filename = filename
        self.current = ""
        self.lines: dict[str, set[int]] = {}
        self.seconds: dict[str, float] = {}

    def trace(self, frame: FrameType, event: str, arg: object) -> TraceFunction | None:
        if frame.f_code.co_filename != self.filename:
            return None
        if event == "line":
            self.lines.setdefault(self.current, set()).add(frame.f_lineno)
        return self.trace

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: Any, nextitem: Any) -> Iterator[None]:
        self.current, started = item.nodeid, time.monotonic()
        yield
        self.seconds[item.nodeid] = time.monotonic() - started
        self.current = ""


def _child(copy_root: Path, module: str, args: list[str], record: Path | None) -> None:
    """In a forked child: the tests against the package copy in ``copy_root``. Never returns.

    With ``record``, also which test runs which line of ``module``, written there as JSON.
    """
    try:
        os.setpgrp()  # a timeout kills the child's whole group
        sys.path.insert(0, str(copy_root))
        os.chdir(ROOT)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        plugins: list[object] = []
        if record is not None:
            recorder = _LineRecorder(str(copy_root / "besselnav" / module))
            plugins.append(recorder)
            sys.settrace(recorder.trace)
        import besselnav

        if not Path(besselnav.__file__).is_relative_to(copy_root):
            code = WRONG_PACKAGE  # the installed package would be tested, not the mutant
        else:
            code = int(pytest.main(args, plugins=plugins))
        sys.settrace(None)
        if record is not None:
            lines = {test: sorted(found) for test, found in recorder.lines.items()}
            record.write_text(json.dumps({"lines": lines, "seconds": recorder.seconds}))
    except BaseException:  # anything the child raises is a failed run
        code = 3
    os._exit(code)


def _start(
    mutant: Mutant | None,
    module: str,
    args: list[str],
    record: Path | None = None,
    workdir: Path | None = None,
) -> tuple[int, Path]:
    """Fork a child running ``args`` on a fresh copy of the package with ``mutant`` applied, in
    ``workdir`` (emptied first) or a new temporary directory."""
    if workdir is None:
        workdir = Path(tempfile.mkdtemp(prefix="besselnav-mutant-"))
    target = workdir / "besselnav"
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(PACKAGE, target, ignore=shutil.ignore_patterns("__pycache__"))
    if mutant is not None:
        path = target / module
        path.write_bytes(mutant.apply(path.read_bytes()))
    pid = os.fork()
    if pid == 0:
        _child(workdir, module, args, record)
    return pid, workdir


def _stop(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pid, signal.SIGKILL)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)


def _wait(pid: int, timeout: float) -> int | None:
    """The child's exit code, or None if it ran out of time (then it is killed)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        time.sleep(0.05)
    _stop(pid)
    os.waitpid(pid, 0)
    return None


@dataclass(frozen=True)
class Coverage:
    """What the unmutated selection runs: per test, its lines of the module and its duration."""

    lines: dict[str, list[int]]  # "" holds the lines run on import
    seconds: dict[str, float]
    compiled: frozenset[int] = frozenset()  # lines of compiled functions (see compiled_lines)

    def tests_for(self, mutant: Mutant) -> list[str] | None:
        """The tests that run the mutant's lines, fastest first; all of them for a line run on
        import (its effect can reach any test) or compiled by numba (the tracer cannot see it
        run); None when no test runs it."""
        span = set(range(mutant.line, mutant.end_line + 1))
        if span & (set(self.lines.get("", [])) | self.compiled):
            return sorted(self.seconds, key=self.seconds.__getitem__)
        tests = [t for t, lines in self.lines.items() if t and span & set(lines)]
        return sorted(tests, key=self.seconds.__getitem__) or None


def baseline(module: str, args: list[str], workdir: Path | None = None) -> Coverage:
    """The unmutated selection, traced; raises if it fails or imports the wrong package."""
    with tempfile.TemporaryDirectory() as scratch:
        record = Path(scratch) / "lines.json"
        pid, workdir = _start(None, module, args, record, workdir)
        try:
            code = _wait(pid, 3600)
        finally:
            shutil.rmtree(workdir / "besselnav", ignore_errors=True)
        if code == WRONG_PACKAGE:
            raise SystemExit("the tests import an installed besselnav, not the copy on sys.path")
        if code != 0:
            raise SystemExit(f"{module}: the unmutated tests fail (exit {code}): {' '.join(args)}")
        data = json.loads(record.read_text())
    return Coverage(data["lines"], data["seconds"], compiled_lines(module))


def compiled_lines(module: str) -> frozenset[int]:
    """The lines of ``module``'s functions that numba compiles (decorated with ``njit``, ``jit``,
    ``vectorize`` or ``guvectorize``, bare or called): compiled code runs no Python line, so the
    line tracer never sees them run and would call every mutant there untested."""
    compilers = {"njit", "jit", "vectorize", "guvectorize"}
    found: set[int] = set()
    for node in ast.walk(ast.parse((PACKAGE / module).read_bytes())):
        if not isinstance(node, ast.FunctionDef):
            continue
        for decorator in node.decorator_list:
            target = decorator.func if isinstance(decorator, ast.Call) else decorator
            name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
            if name in compilers:
                found.update(range(node.lineno, (node.end_lineno or node.lineno) + 1))
    return frozenset(found)


def run(
    module: str,
    tests: tuple[str, ...],
    jobs: int,
    factor: float,
    keys: set[str] | None = None,
    minutes: float | None = None,
    skip: frozenset[str] = frozenset(),
    log: Path | None = None,
) -> tuple[list[Outcome], int]:
    """Every mutant of ``module`` (or those with an id in ``keys``, less those in ``skip``)
    against the tests of the selection that run its lines; with ``minutes``, only those started
    within that time.  With ``log``, each outcome is appended there as it comes.

    The mutants are taken in a shuffled (but fixed) order, so that a run cut short by
    ``minutes`` has tested a fair sample of the module rather than its first lines.  Returns the
    outcomes and how many mutants were left untested."""
    options = _pytest_options()
    selection = [*options, *_selection(tests)]
    started = time.monotonic()
    scratch = Path(tempfile.mkdtemp(prefix="besselnav-mutants-"))
    slots = [scratch / f"slot{k}" for k in range(jobs)]
    for slot in slots:
        slot.mkdir()
    shared = not feeds_a_kernel(module)
    if shared:  # see the module docstring
        os.environ["NUMBA_CACHE_DIR"] = str(scratch / "numba")
    else:
        os.environ.pop("NUMBA_CACHE_DIR", None)
    try:
        coverage = baseline(module, selection, slots[0])
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    todo = [m for m in mutants(module) if (keys is None or m.key in keys) and m.key not in skip]
    equivalents = documented_equivalents()
    print(f"{module}: {len(todo)} mutants; tests traced in {time.monotonic() - started:.0f} s")
    print(f"  numba's cache {'shared by' if shared else 'fresh for'} each slot's mutants")
    print(f"  pytest {' '.join(selection)}")
    outcomes: list[Outcome] = []
    running: dict[int, tuple[Mutant, Path, float, float]] = {}  # pid: mutant, slot, start, limit
    queue = todo.copy()
    random.Random(0).shuffle(queue)
    stop_at = time.monotonic() + 60.0 * minutes if minutes is not None else math.inf

    def record(mutant: Mutant, status: str, seconds: float, uncovered: bool = False) -> None:
        if status == "survived" and mutant.key in equivalents:
            status = "equivalent"
        outcomes.append(Outcome(mutant, status, seconds, uncovered))
        if log is not None:
            with log.open("a") as file:
                kind = "uncovered" if uncovered else status
                file.write(f"{mutant.key} {kind} {seconds:.1f} {mutant.module}:{mutant.line}\n")
        mark = {"killed": ".", "timeout": "T", "equivalent": "e", "uncovered": "u"}
        print(mark.get(status, "S"), end="\n" if len(outcomes) % 80 == 0 else "", flush=True)

    try:
        while queue or running:
            if time.monotonic() > stop_at:
                queue.clear()
            while queue and len(running) < jobs:
                mutant = queue.pop()
                chosen = coverage.tests_for(mutant)
                if chosen is None:  # no test runs this line: nothing can kill the mutant
                    record(mutant, "survived", 0.0, uncovered=True)
                    continue
                limit = factor * sum(coverage.seconds[t] for t in chosen) + 20.0
                busy = {slot for _m, slot, _b, _l in running.values()}
                slot = next(s for s in slots if s not in busy)
                pid, _ = _start(mutant, module, [*options, *chosen], workdir=slot)
                running[pid] = (mutant, slot, time.monotonic(), limit)
            if not running:
                continue
            pid, status = os.waitpid(-1, os.WNOHANG)
            now = time.monotonic()
            finished: list[tuple[int, int | None]] = []
            if pid in running:
                finished.append((pid, os.waitstatus_to_exitcode(status)))
            for other, (_m, _w, began, limit) in running.items():
                if other != pid and now - began > limit:
                    _stop(other)
                    os.waitpid(other, 0)
                    finished.append((other, None))
            for done, code in finished:
                mutant, _slot, began, _limit = running.pop(done)
                if code is None:
                    record(mutant, "timeout", now - began)
                elif code == 0:
                    record(mutant, "survived", now - began)
                else:  # failed tests, or an error on import (exit 2)
                    record(mutant, "killed", now - began)
            if not finished:
                time.sleep(0.05)
    finally:
        for pid in running:
            _stop(pid)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
        shutil.rmtree(scratch, ignore_errors=True)
    print()
    left = len(todo) - len(outcomes)
    return sorted(outcomes, key=lambda o: (o.mutant.start, o.mutant.end)), left


def describe(mutant: Mutant) -> str:
    source = (PACKAGE / mutant.module).read_bytes()
    before = source[mutant.start : mutant.end].decode()
    before = " ".join(before.split())
    return f"{before} -> {mutant.text}  [{mutant.description}]"


def report(results: dict[str, list[Outcome]], untested: dict[str, int], path: Path) -> None:
    statuses = ("killed", "timeout", "survived", "equivalent")
    lines = [
        "# Mutation report",
        "",
        "| module | mutants | " + " | ".join(statuses) + " | untested |",
        "| --- |" + " ---: |" * (len(statuses) + 2),
    ]
    for module, outcomes in results.items():
        count = [sum(o.status == s for o in outcomes) for s in statuses]
        cells = [len(outcomes) + untested[module], *count, untested[module]]
        lines.append(f"| {module} | " + " | ".join(str(c) for c in cells) + " |")
    for status in ("survived", "equivalent", "timeout"):
        chosen = [o for outcomes in results.values() for o in outcomes if o.status == status]
        if chosen:
            lines += ["", f"## {status}", ""]
            lines += [
                f"- `{o.mutant.key}` {o.mutant.module}:{o.mutant.line}: `{describe(o.mutant)}`"
                + (" (no test runs this line)" if o.uncovered else "")
                for o in chosen
            ]
    path.write_text("\n".join(lines) + "\n")


def _module_path(name: str) -> str:
    """``basis`` -> ``core/basis.py``: a module named as a path under ``src/besselnav``, or by its
    bare name when that is one of MODULES."""
    path = name if name.endswith(".py") else f"{name}.py"
    by_name = [m for m in MODULES if Path(m).name == path]
    return by_name[0] if not (PACKAGE / path).exists() and len(by_name) == 1 else path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help="paths under src/besselnav (default: MODULES)")
    parser.add_argument("--tests", nargs="+", help="tests for a module not in MODULES")
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at once (default 2)")
    parser.add_argument(
        "--timeout-factor", type=float, default=3.0, help="per-mutant limit / unmutated run time"
    )
    parser.add_argument("--report", type=Path, default=Path("mutation-report.md"))
    parser.add_argument("--keys", nargs="+", help="run only the mutants with these ids")
    parser.add_argument(
        "--minutes", type=float, help="per module: start no mutant after this long (a sample)"
    )
    parser.add_argument(
        "--skip", nargs="+", type=Path, default=[], help="files of ids not to run (first word)"
    )
    parser.add_argument("--log", type=Path, help="append each outcome to this file")
    parser.add_argument("--list", action="store_true", help="print the mutants and stop")
    options = parser.parse_args(argv)
    names = [_module_path(m) for m in options.modules] or list(MODULES)
    for name in names:
        if name not in MODULES and not options.tests:
            parser.error(f"{name} is not in MODULES: say which tests cover it with --tests")
        if not (PACKAGE / name).exists():
            parser.error(f"no module src/besselnav/{name}")
    if options.list:
        for name in names:
            for m in mutants(name):
                print(f"{m.key} {name}:{m.line}: {describe(m)}")
        return 0
    # A terminated run still removes its temporary copies (the finally clauses).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    # One BLAS thread per child: the jobs already use the cores.
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, "1")
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"  # a mutant's bytecode must not outlive it
    sys.dont_write_bytecode = True
    # The children inherit these imports instead of repeating them (see the module docstring).
    for heavy in PRELOAD:
        importlib.import_module(heavy)

    if "besselnav" in sys.modules:
        raise SystemExit("besselnav is already imported: the mutants would not be seen")
    skip = frozenset(
        line.split()[0]
        for path in options.skip
        if path.exists()
        for line in path.read_text().splitlines()
        if line.strip() and not line.startswith("#")
    )
    results: dict[str, list[Outcome]] = {}
    untested: dict[str, int] = {}
    for name in names:
        tests = tuple(options.tests) if options.tests else MODULES[name]
        keys = set(options.keys) if options.keys else None
        results[name], untested[name] = run(
            name,
            tests,
            options.jobs,
            options.timeout_factor,
            keys,
            options.minutes,
            skip,
            options.log,
        )
        report(results, untested, options.report)
    print(options.report.read_text())
    holes = sum(o.status == "survived" for outcomes in results.values() for o in outcomes)
    return 1 if holes else 0


if __name__ == "__main__":
    sys.exit(main())
