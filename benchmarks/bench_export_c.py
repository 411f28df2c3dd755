"""Speed and size of the generated C controller (``besselnav export-c``) against the Python one.

For ``examples/paper-diffdrive.toml`` and each basis and precision, the script exports the
controller, compiles a small C timing program with it (gcc -O2; the controller in its own object
file, as a robot's build links it) and measures

* ``bn_command`` per call over 1024 headings spread log-uniformly over the run's range
  (``theta_stop .. theta0``), median over ``--repeats`` passes of ``--calls`` calls;
* ``bn_step`` per call, the same way (free running: no contact, the drive's limits checked);
* in this process, ``BesselController.command`` over the same headings (median of repeats),

and reports the ratio Python / C; and the code size (``size``, text bytes) of
``besselnav_ctrl.o`` for x86-64 (-O2 and -Os) and, when ``arm-none-eabi-gcc`` is installed, for a
Cortex-M4 (``-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os``).

Usage::

    python benchmarks/bench_export_c.py [--terms 3] [--repeats 15] [--calls 200000] [--check]
    python benchmarks/bench_export_c.py --accuracy   # errors against Python (the tests' measures)

``--check`` exits with status 1 when a target is missed: at most 200 ns per ``bn_command`` and at
least 20 times faster than Python (double, every basis), at most 4 KB of Cortex-M4 text for the
polynomial basis in float and 8 KB for the Bessel basis (N = 3).  Prints one JSON object.
Times are CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID in C, time.thread_time_ns in
Python), so that a loaded machine's waiting is left out; they remain noisy there (shared caches
and cores): the medians and the ratio are what to read.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from besselnav.core.controller import BesselController
from besselnav.embedded.export_c import export_spec, render
from besselnav.io.scenario_file import load_scenario

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper-diffdrive.toml"
BASES = ("bessel", "polynomial", "small-angle")
CORTEX_M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os"]
TARGET_COMMAND_NS = 200.0
TARGET_SPEEDUP = 20.0
TARGET_TEXT = {"polynomial": 4096, "bessel": 8192}

# The timing program: headings from argv-free constants (the run's range), a volatile sink so the
# calls cannot be optimised away, CLOCK_MONOTONIC around each pass; prints ns per call per pass.
TIMING_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "besselnav_ctrl.h"

#define HEADINGS 1024
static volatile bn_real sink;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t); /* CPU time: the machine may be shared */
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    static bn_real theta[HEADINGS];
    bn_real c[BN_TERMS], u1, u2, left, right;
    long calls = atol(argv[1]), i;
    int repeats = atoi(argv[2]), r;
    double low = log((double)BN_THETA_STOP), high = log((double)BN_START_THETA - BN_GOAL_THETA);
    bn_state s;
    (void)argc;
    for (i = 0; i < HEADINGS; ++i) {
        theta[i] = (bn_real)exp(low + (high - low) * (double)i / (HEADINGS - 1));
    }
    if (bn_fit((bn_real)0.3, (bn_real)-1.2, (bn_real)1.0, c) != BN_OK) {
        return 1;
    }
    for (r = 0; r < repeats; ++r) {
        double t0 = now(), t1;
        for (i = 0; i < calls; ++i) {
            bn_command(theta[i % HEADINGS], c, &u1, &u2);
            sink = u1;
        }
        t1 = now();
        printf("command %.3f\n", (t1 - t0) / (double)calls);
    }
    for (r = 0; r < repeats; ++r) {
        double t0, t1;
        if (bn_init(&s, (bn_real)0.3, (bn_real)-1.2, (bn_real)1.0) != BN_OK) {
            return 1;
        }
        t0 = now();
        for (i = 0; i < calls; ++i) {
            /* headings stay above BN_THETA_STOP, no contact: the free-running step */
            sink = (bn_real)bn_step(&s, theta[i % HEADINGS], (bn_real)1.0, &left, &right);
        }
        t1 = now();
        printf("step %.3f\n", (t1 - t0) / (double)calls);
    }
    return 0;
}
"""


def _run(command: list[str], cwd: Path) -> str:
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stdout}{done.stderr}")
    return done.stdout


def _text_bytes(compiler: str, flags: list[str], directory: Path) -> int:
    obj = directory / f"size-{compiler}-{'-'.join(f.strip('-') for f in flags)}.o"
    _run([compiler, "-std=c99", *flags, "-c", "besselnav_ctrl.c", "-o", str(obj)], directory)
    size = "arm-none-eabi-size" if compiler.startswith("arm-") else "size"
    lines = _run([size, str(obj)], directory).splitlines()
    return int(lines[1].split()[0])


def _python_ns(controller: BesselController, headings: np.ndarray[Any, Any], repeats: int) -> float:
    """Median ns per ``controller.command`` call over the headings, ``repeats`` passes."""
    c = controller.fit(0.3, -1.2, 1.0)
    values = [float(t) for t in headings]
    passes = []
    for _ in range(repeats):
        began = time.thread_time_ns()
        for theta in values:
            controller.command(theta, c)
        passes.append((time.thread_time_ns() - began) / len(values))
    return statistics.median(passes)


def measure(basis: str, precision: str, terms: int, args: argparse.Namespace, root: Path) -> Any:
    scenario = load_scenario(EXAMPLE)
    spec = export_spec(scenario, basis=basis, terms=terms, precision=precision)
    directory = root / f"{basis}-{precision}-{terms}"
    directory.mkdir()
    for name, text in render(spec).items():
        (directory / name).write_text(text, encoding="utf-8")
    (directory / "timing.c").write_text(TIMING_C, encoding="utf-8")
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic"]
    _run(["gcc", *flags, "-c", "besselnav_ctrl.c"], directory)
    _run(["gcc", *flags, "-o", "timing", "timing.c", "besselnav_ctrl.o", "-lm"], directory)
    output = _run(["./timing", str(args.calls), str(args.repeats)], directory)
    runs: dict[str, list[float]] = {"command": [], "step": []}
    for line in output.splitlines():
        name, value = line.split()
        runs[name].append(float(value))

    controller = BesselController(a=spec.a, beta=spec.beta, terms=terms, basis=basis)
    low, high = math.log(spec.theta_stop), math.log(spec.start[2] - spec.goal[2])
    headings = np.exp(np.linspace(low, high, 1024))
    python_ns = _python_ns(controller, headings, args.python_repeats)
    command_ns = statistics.median(runs["command"])
    result: dict[str, Any] = {
        "basis": basis,
        "precision": precision,
        "terms": terms,
        "bn_command_ns": round(command_ns, 1),
        "bn_step_ns": round(statistics.median(runs["step"]), 1),
        "python_command_ns": round(python_ns, 1),
        "speedup": round(python_ns / command_ns, 1),
        "text_x86_64_O2": _text_bytes("gcc", ["-O2"], directory),
        "text_x86_64_Os": _text_bytes("gcc", ["-Os"], directory),
    }
    if shutil.which("arm-none-eabi-gcc"):
        result["text_cortex_m4_Os"] = _text_bytes("arm-none-eabi-gcc", CORTEX_M4, directory)
    return result


def accuracy(root: Path) -> list[dict[str, Any]]:
    """Largest errors of each function of each build against the package, on the test suite's
    10^4 random inputs (tests/test_export_c.py: its references and error measures)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import test_export_c as t  # the suite's references, so that the figures are the tests'

    builds = t.Builds(root)
    rows = []
    for basis in BASES:
        for precision, all_terms in (("double", (3, 8)), ("float", (3, 8))):
            for terms in all_terms:
                lib, k = builds[(basis, terms, precision)], t.cases(basis, terms, precision)
                dtype = np.float32 if precision == "float" else np.float64
                g, h = t._system(basis, terms, k.theta)
                matrix = np.concatenate([g, h[:, None, :]], axis=1)
                fit, _ = t.c_fit(lib, k, dtype)
                switched, _ = t.c_switch(lib, k, dtype)
                u1, _ = t.c_command(lib, k, dtype)
                position = t.c_position(lib, k, dtype)
                switch_error = t.weighted_error(
                    switched, k.switched, np.linalg.norm(matrix, axis=1)
                )
                u_ref = np.einsum("nj,nj->n", h, k.coefficients) * spec_a()
                u_scale = np.einsum("nj,nj->n", np.abs(h), np.abs(k.coefficients)) * abs(spec_a())
                x_ref = np.einsum("nij,nj->ni", g, k.coefficients)
                x_scale = np.einsum("nij,nj->ni", np.abs(g), np.abs(k.coefficients))
                rows.append(
                    {
                        "basis": basis,
                        "precision": precision,
                        "terms": terms,
                        "theta_min": float(np.abs(k.theta).min()),
                        "fit": float(t.weighted_error(fit, k.fit, np.linalg.norm(g, axis=1)).max()),
                        "switch": float(switch_error.max()),
                        "switch_over_1e-5": float((switch_error > 1e-5).mean()),
                        "switch_condition_max": float(k.switch_condition.max()),
                        "command": float((np.abs(u1 - u_ref) / u_scale).max()),
                        "position": float((np.abs(position - x_ref) / x_scale).max()),
                    }
                )
    return rows


def spec_a() -> float:
    return load_scenario(EXAMPLE).controller.a


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--terms", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=15, help="C passes per measurement")
    parser.add_argument("--calls", type=int, default=200_000, help="C calls per pass")
    parser.add_argument("--python-repeats", type=int, default=7, help="Python passes of 1024")
    parser.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    parser.add_argument(
        "--accuracy", action="store_true", help="print the errors against Python instead"
    )
    args = parser.parse_args(argv)
    if args.accuracy:
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(accuracy(Path(tmp)), indent=2))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            measure(basis, precision, args.terms, args, Path(tmp))
            for basis in BASES
            for precision in ("double", "float")
        ]
    missed = []
    for row in rows:
        name = f"{row['basis']} {row['precision']}"
        if row["precision"] == "double" and row["bn_command_ns"] > TARGET_COMMAND_NS:
            missed.append(f"{name}: bn_command {row['bn_command_ns']} ns > {TARGET_COMMAND_NS}")
        if row["precision"] == "double" and row["speedup"] < TARGET_SPEEDUP:
            missed.append(f"{name}: {row['speedup']}x faster than Python < {TARGET_SPEEDUP}x")
        limit = TARGET_TEXT.get(row["basis"])
        text = row.get("text_cortex_m4_Os")
        if limit and row["precision"] == "float" and text is not None and text > limit:
            missed.append(f"{name}: {text} bytes of Cortex-M4 text > {limit}")
    report = {
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "scenario": EXAMPLE.name,
        "cortex_m4": shutil.which("arm-none-eabi-gcc") is not None,
        "results": rows,
        "missed": missed,
    }
    print(json.dumps(report, indent=2))
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    sys.exit(main())
