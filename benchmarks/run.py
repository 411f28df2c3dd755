"""besselnav benchmarks: one entry point, a markdown table on stdout, the figures as JSON.

    python benchmarks/run.py            # the standard set (a few minutes)
    python benchmarks/run.py --quick    # smaller counts, for a smoke test (writes no page)
    python benchmarks/run.py --full     # adds the 10^6-case batch run and its peak memory

Besides the table and ``results.json``, a standard or full run writes the measurements into
``docs/performance.md`` (``--page PATH``; ``--page ''`` writes none): the section between its
two ``MARKERS`` is replaced by the table under the date, the machine and the command that
measured it, and the rest of the page, the other scripts' measurements, is kept.

Every figure is a median over repeated runs; every comparison is a ratio of medians measured in
this same process, so that a loaded machine slows both sides alike.  The accuracy reference for
the paper's example is computed with mpmath, which the test extra installs
(``python -m pip install '.[test]'``).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import besselnav as bn
from besselnav.engines.batch import simulate_batch

HERE = Path(__file__).resolve().parent
PAGE = HERE.parent / "docs" / "performance.md"
#: The lines that bound the section of ``docs/performance.md`` this script writes.
MARKERS = (
    "<!-- benchmarks/run.py writes from here: do not edit by hand -->",
    "<!-- benchmarks/run.py writes up to here -->",
)


def median_seconds(
    run: Callable[[], object], repeats: int, inner: int = 1, warm: bool = True
) -> float:
    """Median wall time of one call, over ``repeats`` timings of ``inner`` calls each."""
    if warm:
        run()  # warm caches and imports
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        for _ in range(inner):
            run()
        times.append((time.perf_counter() - began) / inner)
    return statistics.median(times)


def random_starts(count: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random start poses around the paper's example (the window of its sweep)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.5, 4.0, count), rng.uniform(-5.8, 0.7, count), rng.uniform(-3, 3, count)


def per_case(scenario: bn.Scenario, starts: tuple[np.ndarray, ...]) -> None:
    for x, y, theta in zip(*starts, strict=True):
        try:
            case = dataclasses.replace(scenario, start=bn.Pose(x, y, theta))
        except ValueError:
            continue
        bn.simulate(case)


def paper_reference() -> dict[str, float]:
    """The paper's example computed independently in 40-digit arithmetic (mpmath): the switch
    heading (root of the clearance along ``G(theta) C0``), and the position at ``theta_stop``
    after the switch of eq. (6), each coefficient vector the minimum-norm solution
    ``A' (A A')^-1 b`` (exact enough at this precision)."""
    import mpmath  # installed with the test extra (sympy needs it)

    scenario = bn.paper_scenario()
    controller, circle = scenario.controller, scenario.regions[0]
    n, beta = controller.terms, controller.beta
    with mpmath.workdps(40):

        def system(theta: Any) -> Any:
            rows = mpmath.matrix(3, n)
            cos, sin = mpmath.cos(theta), mpmath.sin(theta)
            for i in range(1, n + 1):
                power = theta ** (i + 1)
                along, across = (
                    power * mpmath.besselj(i, theta),
                    power * mpmath.besselj(i + 1, theta),
                )
                rows[0, i - 1] = cos * along + sin * across  # G, eq. (1)
                rows[1, i - 1] = sin * along - cos * across
                rows[2, i - 1] = (2 * i + 1) * along  # H / a, eq. (3)
            return rows

        def minimum_norm(a: Any, b: Any) -> Any:
            return a.T * mpmath.lu_solve(a * a.T, b)

        start = scenario.start
        g0 = system(mpmath.mpf(start.theta))
        c0 = minimum_norm(g0[0:2, :], mpmath.matrix([start.x, start.y]))

        def clearance(theta: Any) -> Any:
            x = system(theta)[0:2, :] * c0
            return mpmath.hypot(x[0] - circle.x, x[1] - circle.y) - circle.radius

        guess = bn.simulate(scenario).events[0].theta
        hit = mpmath.findroot(
            clearance, (mpmath.mpf(guess) - 1e-6, mpmath.mpf(guess) + 1e-6), solver="anderson"
        )
        m = system(hit)
        rhs = m * c0
        rhs[2] *= beta
        c1 = minimum_norm(m, rhs)
        end = system(mpmath.mpf(scenario.settings.theta_stop))[0:2, :] * c1
        return {"switch_theta": float(hit), "final_x": float(end[0]), "final_y": float(end[1])}


def accuracy(result: bn.SimulationResult, reference: dict[str, float]) -> dict[str, float]:
    return {
        "switch_theta_error_rad": abs(result.events[0].theta - reference["switch_theta"]),
        "final_position_error_m": math.hypot(
            result.final_x - reference["final_x"], result.final_y - reference["final_y"]
        ),
    }


def paper_engines(repeats: int) -> dict[str, Any]:
    """The exact run by the analytic engine and by the ode engine at two tolerances, each timed
    and each compared with the 40-digit reference."""
    reference = paper_reference()
    exact = bn.paper_scenario()
    analytic_time = median_seconds(lambda: bn.simulate(exact), repeats)
    out: dict[str, Any] = {
        "analytic_ms": 1e3 * analytic_time,
        "analytic_accuracy": accuracy(bn.simulate(exact), reference),
        "ode": {},
    }
    for rtol in (1e-11, 1e-13):
        ode = bn.paper_scenario(engine="ode").replace_settings(rtol=rtol, atol=rtol * 1e-2)
        ode_time = median_seconds(lambda o=ode: bn.simulate(o), max(3, repeats // 6))
        out["ode"][f"{rtol:g}"] = {
            "ms": 1e3 * ode_time,
            "speedup": ode_time / analytic_time,
            "accuracy": accuracy(bn.simulate(ode), reference),
        }
    return out


def controller_calls(repeats: int) -> dict[str, Any]:
    controller = bn.BesselController()
    c = controller.fit(1.5, -5.0, 2.0)
    return {
        "command_us": 1e6 * median_seconds(lambda: controller.command(1.3, c), repeats, 2000),
        "fit_us": 1e6 * median_seconds(lambda: controller.fit(1.5, -5.0, 2.0), repeats, 500),
        "switch_us": 1e6 * median_seconds(lambda: controller.switch(1.7, c), repeats, 500),
    }


def batch_throughput(cases: int, per_case_cases: int, ode_cases: int) -> dict[str, Any]:
    scenario = bn.paper_scenario()
    starts = random_starts(cases)
    batch = median_seconds(lambda: simulate_batch(scenario, *starts), 3)
    single_starts = tuple(v[:per_case_cases] for v in starts)
    single = median_seconds(lambda: per_case(scenario, single_starts), 3)
    ode_starts = tuple(v[:ode_cases] for v in starts)
    ode = median_seconds(lambda: per_case(scenario.replace_settings(engine="ode"), ode_starts), 1)
    rates = {
        "batch_cases_per_s": cases / batch,
        "analytic_cases_per_s": per_case_cases / single,
        "ode_cases_per_s": ode_cases / ode,
    }
    rates["batch_over_analytic"] = rates["batch_cases_per_s"] / rates["analytic_cases_per_s"]
    rates["batch_over_ode"] = rates["batch_cases_per_s"] / rates["ode_cases_per_s"]
    return rates


def scaling(repeats: int, case_counts: list[int]) -> dict[str, Any]:
    base = bn.paper_scenario()
    rng = np.random.default_rng(5)
    regions = {}
    for count in (1, 10, 100):
        # The paper's region plus small circles scattered away from the start.
        extra = [
            bn.Circle(float(x), float(y), 0.05)
            for x, y in zip(
                rng.uniform(2.5, 6.0, count - 1), rng.uniform(-6.0, 3.0, count - 1), strict=True
            )
        ]
        scenario = dataclasses.replace(base, regions=(*base.regions, *extra))
        regions[str(count)] = 1e3 * median_seconds(lambda s=scenario: bn.simulate(s), repeats)
    terms = {}
    for n in (3, 4, 6, 8, 10, 12):
        scenario = dataclasses.replace(base, controller=bn.BesselController(terms=n))
        terms[str(n)] = 1e3 * median_seconds(lambda s=scenario: bn.simulate(s), repeats)
    samples = {}
    for n in (100, 1000, 10_000):
        scenario = base.replace_settings(samples=n)
        samples[str(n)] = 1e3 * median_seconds(lambda s=scenario: bn.simulate(s), repeats)
    batch = {}
    for n in case_counts:
        starts = random_starts(n, seed=7)
        big = n > 10**4  # long enough to need no warm-up or repeats
        seconds = median_seconds(
            lambda st=starts: simulate_batch(base, *st), 1 if big else 3, warm=not big
        )
        batch[str(n)] = {"seconds": seconds, "cases_per_s": n / seconds}
    return {"regions_ms": regions, "terms_ms": terms, "samples_ms": samples, "batch": batch}


def peak_memory_mib(cases: int) -> float:
    """Peak resident memory of a fresh process running ``cases`` batch cases, MiB."""
    code = (
        f"import resource, sys; sys.path.insert(0, {str(HERE)!r}); import run, besselnav as bn;"
        "from besselnav.engines.batch import simulate_batch;"
        f"simulate_batch(bn.paper_scenario(), *run.random_starts({cases}));"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(done.stdout.strip())


def paper_command_cold(repeats: int) -> float:
    """``besselnav paper`` start to finish in a fresh process, median seconds."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            began = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "besselnav", "paper", "--out", out],
                check=True,
                capture_output=True,
            )
            times.append(time.perf_counter() - began)
    return statistics.median(times)


def table(results: dict[str, Any]) -> str:
    p, c, b = results["paper"], results["controller"], results["batch"]

    def errors(accuracy: dict[str, float]) -> str:
        return (
            f"{accuracy['switch_theta_error_rad']:.1e} rad, "
            f"{accuracy['final_position_error_m']:.1e} m"
        )

    rows = [
        ("paper example, analytic engine (exact run)", f"{p['analytic_ms']:.2f} ms", "< 5 ms"),
        (
            "its error against 40 digits: switch heading, final position",
            errors(p["analytic_accuracy"]),
            "",
        ),
    ]
    for rtol, ode in p["ode"].items():
        rows += [
            (f"paper example, ode engine (rtol {rtol})", f"{ode['ms']:.1f} ms", ""),
            ("its error against 40 digits", errors(ode["accuracy"]), ""),
            (f"analytic / ode (rtol {rtol}) speed-up", f"{ode['speedup']:.1f} x", ">= 20 x"),
        ]
    rows += [
        ("`command(theta)` per call", f"{c['command_us']:.2f} us", "< 5 us"),
        ("`fit` per call", f"{c['fit_us']:.1f} us", ""),
        ("`switch` per call", f"{c['switch_us']:.1f} us", ""),
        ("batch engine", f"{b['batch_cases_per_s']:,.0f} cases/s", ">= 100,000 cases/s"),
        ("case-by-case analytic engine", f"{b['analytic_cases_per_s']:,.0f} cases/s", ""),
        ("case-by-case ode engine", f"{b['ode_cases_per_s']:,.1f} cases/s", ""),
        ("batch / case-by-case analytic", f"{b['batch_over_analytic']:.1f} x", ""),
        ("batch / ode", f"{b['batch_over_ode']:.0f} x", ">= 1000 x"),
        ("`besselnav paper`, cold", f"{results['paper_command_s']:.2f} s", "< 3 s"),
    ]
    s = results["scaling"]
    rows += [(f"exact run, {k} regions", f"{v:.2f} ms", "") for k, v in s["regions_ms"].items()]
    rows += [(f"exact run, N = {k}", f"{v:.2f} ms", "") for k, v in s["terms_ms"].items()]
    rows += [(f"exact run, {k} samples", f"{v:.2f} ms", "") for k, v in s["samples_ms"].items()]
    rows += [
        (f"batch, {int(k):,} cases", f"{v['seconds']:.2f} s ({v['cases_per_s']:,.0f}/s)", "")
        for k, v in s["batch"].items()
    ]
    if "peak_memory_mib" in results:
        rows.append(
            (
                f"peak memory, {results['peak_memory_cases']:,} batch cases",
                f"{results['peak_memory_mib']:.0f} MiB",
                "< 2048 MiB",
            )
        )
    lines = ["| measure | median | target |", "| --- | --- | --- |"]
    lines += [f"| {a} | {b_} | {t} |" for a, b_, t in rows]
    return "\n".join(lines)


def processor() -> str:
    """The processor's model name where the system tells it (Linux), else the architecture."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def section(results: dict[str, Any]) -> str:
    """The page's generated section: when, where and how it was measured, then the table."""
    m = results["machine"]
    load, end = m.get("load_average"), m.get("load_average_end")
    lines = [
        MARKERS[0],
        "",
        f"Measured {results['date']} by `{results['command']}`, on {m['processor']} "
        f"({m['cpus']} cores, {m['system']}), Python {m['python']}, numpy {m['numpy']}, "
        f"besselnav {m['besselnav']}"
        + (f"; load average (1 minute) {load[0]:.1f} at the start" if load else "")
        + (f", {end[0]:.1f} at the end." if load and end else "."),
        "",
        table(results),
        "",
        MARKERS[1],
    ]
    return "\n".join(lines)


def write_page(results: dict[str, Any], page: Path) -> None:
    """Replace the generated section of ``page`` (a new page holds only it)."""
    generated = section(results)
    if not page.exists():
        page.write_text(f"# Performance\n\n{generated}\n")
        return
    text = page.read_text()
    begin, end = text.find(MARKERS[0]), text.find(MARKERS[1])
    if begin < 0 or end < begin:
        raise SystemExit(f"{page}: no section between the markers {MARKERS} to replace")
    page.write_text(text[:begin] + generated + text[end + len(MARKERS[1]) :])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="smaller counts (a smoke test)")
    parser.add_argument("--full", action="store_true", help="add 10^6 batch cases and memory")
    parser.add_argument("--json", type=Path, default=HERE / "results.json")
    parser.add_argument(
        "--page", type=str, default=None, help=f"the page to write (default {PAGE.name}; '' none)"
    )
    args = parser.parse_args()
    quick = args.quick
    if args.page is None:
        page = None if quick else PAGE  # a smoke test's numbers are not the page's
    else:
        page = Path(args.page) if args.page else None
    repeats = 5 if quick else 30
    results: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": shlex.join(["python", "benchmarks/run.py", *sys.argv[1:]]),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "processor": processor(),
            "system": f"{platform.system()} {platform.machine()}",
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
            "numpy": np.__version__,
            "besselnav": bn.__version__,
        },
        "paper": paper_engines(repeats),
        "controller": controller_calls(5 if quick else 15),
        "batch": batch_throughput(
            2000 if quick else 20_000, 20 if quick else 200, 2 if quick else 10
        ),
        "scaling": scaling(
            3 if quick else 10,
            [1000] if quick else [1000, 10_000, 100_000] + ([1_000_000] if args.full else []),
        ),
        "paper_command_s": paper_command_cold(1 if quick else 3),
    }
    if args.full:
        results["peak_memory_cases"] = 1_000_000
        results["peak_memory_mib"] = peak_memory_mib(1_000_000)
    if hasattr(os, "getloadavg"):  # the machine may have been shared: how much, at the end
        results["machine"]["load_average_end"] = list(os.getloadavg())
    args.json.write_text(json.dumps(results, indent=2) + "\n")
    if page is not None:
        write_page(results, page)
    print(table(results))


if __name__ == "__main__":
    main()
