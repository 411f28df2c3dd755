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

``--schedule`` measures the time-optimal timing's export instead (``--timing time-optimal``, N = 3:
the paper's example without its obstacle at 20 Hz under the benchmark's limits, 2 m/s, 3 rad/s,
4 m/s^2, 8 rad/s^2, and the drive of tests/test_timing.py), for each precision and for 2000 and
500 intervals:

* the arrays' size in bytes (``ScheduleTable.size_bytes``, and the object's ``.rodata``);
* the code: ``.text`` of ``besselnav_ctrl.o`` (``size -A``) with and without the schedule, for
  x86-64 -O2 and the Cortex-M4 -Os;
* ``bn_schedule_command`` and ``bn_step`` (on the schedule) per call over 1024 headings at equal
  times along the schedule, median of the passes, and ``Schedule.sample_command`` in this process
  over the same headings, with the ratio.

``--cortex-m4`` runs the schedule's C on an emulated Cortex-M4 (``qemu-system-arm -M
mps2-an386``, Debian's ``qemu-system-arm``; bare metal, built with ``arm-none-eabi-gcc`` -Os and
newlib's libm): SysTick under ``-icount shift=0`` (one virtual nanosecond per instruction)
counts the **instructions** of ``bn_schedule_command``, ``bn_step`` (on the schedule) and
``bn_command`` per call over 640 calls, calibrated on a loop of known length.  QEMU is not
cycle-accurate: a second run single-steps 64 calls of ``bn_schedule_command`` with
``-d exec`` and weighs each executed instruction by the Cortex-M4's documented cycle counts
(loads 2, VDIV and VSQRT 14, VMLA/VFMA 3, taken branches 3, ...), an estimate that leaves out
flash wait states and pipeline effects.

Usage::

    python benchmarks/bench_export_c.py [--terms 3] [--repeats 15] [--calls 200000] [--check]
    python benchmarks/bench_export_c.py --accuracy   # errors against Python (the tests' measures)
    python benchmarks/bench_export_c.py --schedule   # the time-optimal schedule's size and time
    python benchmarks/bench_export_c.py --cortex-m4  # its instructions on an emulated Cortex-M4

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


# The schedule's timing program: 1024 headings read from a file (the schedule's, at equal times),
# bn_schedule_command and then bn_step from the schedule's start, per call per pass.
TIMING_SCHEDULE_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "besselnav_ctrl.h"

#define HEADINGS 1024
static volatile bn_real sink;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    static bn_real theta[HEADINGS];
    bn_real u1, u2, left, right, previous[2] = {0, 0};
    long calls = atol(argv[1]), i;
    int repeats = atoi(argv[2]), r;
    FILE *file = fopen(argv[3], "r");
    bn_state s;
    (void)argc;
    for (i = 0; i < HEADINGS; ++i) {
        double value;
        if (file == NULL || fscanf(file, "%lf", &value) != 1) {
            return 1;
        }
        theta[i] = (bn_real)value;
    }
    fclose(file);
    for (r = 0; r < repeats; ++r) {
        double t0 = now(), t1;
        for (i = 0; i < calls; ++i) {
            bn_schedule_command(theta[i % HEADINGS], previous, &u1, &u2);
            sink = u1;
        }
        t1 = now();
        printf("command %.3f\n", (t1 - t0) / (double)calls);
    }
    for (r = 0; r < repeats; ++r) {
        double t0, t1;
        if (bn_init(&s, BN_SCHEDULE_X, BN_SCHEDULE_Y, BN_SCHEDULE_THETA_START) != BN_OK ||
            !s.scheduled) {
            return 1;
        }
        t0 = now();
        for (i = 0; i < calls; ++i) {
            sink = (bn_real)bn_step(&s, theta[i % HEADINGS] + (bn_real)1e-3, (bn_real)1.0, &left,
                                    &right);
        }
        t1 = now();
        printf("step %.3f\n", (t1 - t0) / (double)calls);
    }
    return 0;
}
"""


# The bare-metal Cortex-M4 programs (--cortex-m4): headings.h holds 64 of the schedule's
# headings at equal times.
M4_PROGRAM = r"""
/* Bare-metal Cortex-M4 program for QEMU (mps2-an386): counts with SysTick under -icount
 * how long bn_schedule_command, bn_step and bn_command take, prints by semihosting, exits. */
#include "besselnav_ctrl.h"
#include "headings.h"

#define SYST_CSR (*(volatile unsigned long *)0xE000E010u)
#define SYST_RVR (*(volatile unsigned long *)0xE000E014u)
#define SYST_CVR (*(volatile unsigned long *)0xE000E018u)
#define CPACR (*(volatile unsigned long *)0xE000ED88u)

static long semihost(long op, const void *arg)
{
    register long r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void put(const char *s) { semihost(0x04, s); }

static void put_number(unsigned long v)
{
    char buffer[16];
    int i = 15;
    buffer[i] = 0;
    do {
        buffer[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && i > 0);
    put(buffer + i);
}

static volatile bn_real sink;

static unsigned long ticks(void) { return SYST_CVR; }

#define CALLS 640L

int main(void)
{
    bn_real u1, u2, left, right, previous[2] = {0, 0}, c[BN_TERMS];
    unsigned long t0, t1;
    long i;
    bn_state s;
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enabled, the processor clock */
    while (ticks() == 0u) {
    }
    /* calibration: 10^6 iterations of a 2-instruction loop (subs, bne) */
    t0 = ticks();
    {
        register unsigned long n __asm__("r4") = 1000000u;
        __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
    }
    t1 = ticks();
    put("calibration_2e6_instructions ");
    put_number((t0 - t1) & 0xFFFFFFu);
    /* an empty loop of CALLS: the overhead to subtract */
    t0 = ticks();
    for (i = 0; i < CALLS; ++i) {
        sink = headings[i % 64];
    }
    t1 = ticks();
    put("\nloop ");
    put_number((t0 - t1) & 0xFFFFFFu);
    t0 = ticks();
    for (i = 0; i < CALLS; ++i) {
        bn_schedule_command(headings[i % 64], previous, &u1, &u2);
        sink = u1;
    }
    t1 = ticks();
    put("\nschedule_command ");
    put_number((t0 - t1) & 0xFFFFFFu);
    bn_init(&s, BN_SCHEDULE_X, BN_SCHEDULE_Y, BN_SCHEDULE_THETA_START);
    t0 = ticks();
    for (i = 0; i < CALLS; ++i) {
        sink = (bn_real)bn_step(&s, headings[i % 64] + (bn_real)1e-3, (bn_real)1.0, &left, &right);
    }
    t1 = ticks();
    put("\nstep_scheduled ");
    put_number((t0 - t1) & 0xFFFFFFu);
    put(s.scheduled ? " (scheduled)" : " (NOT scheduled)");
    bn_fit((bn_real)0.3, (bn_real)-1.2, (bn_real)1.0, c);
    t0 = ticks();
    for (i = 0; i < CALLS; ++i) {
        bn_command(headings[i % 64] + (bn_real)1e-3, c, &u1, &u2);
        sink = u1;
    }
    t1 = ticks();
    put("\ncommand ");
    put_number((t0 - t1) & 0xFFFFFFu);
    put("\n");
    semihost(0x18, (const void *)0x20026); /* SYS_EXIT, ADP_Stopped_ApplicationExit */
    return 0;
}

extern unsigned long __bss_start__, __bss_end__, __stack_top;
void reset_handler(void)
{
    unsigned long *p;
    CPACR |= 0xFu << 20; /* the FPU: CP10 and CP11 full access */
    __asm__ volatile("dsb\n isb");
    for (p = &__bss_start__; p < &__bss_end__; ++p) {
        *p = 0;
    }
    main();
    for (;;) {
    }
}

__attribute__((section(".vectors"), used)) static void (*const vectors[])(void) = {
    (void (*)(void))(&__stack_top), reset_handler,
};
"""
M4_TRACE = r"""#include "besselnav_ctrl.h"
#include "headings.h"
#define CPACR (*(volatile unsigned long *)0xE000ED88u)
static volatile bn_real sink;
static long semihost(long op, const void *arg)
{
    register long r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
__attribute__((noinline)) void timed(void)
{
    bn_real u1, u2, previous[2] = {0, 0};
    long i;
    for (i = 0; i < 64; ++i) {
        bn_schedule_command(headings[i], previous, &u1, &u2);
        sink = u1;
    }
}
extern unsigned long __bss_start__, __bss_end__, __stack_top;
void reset_handler(void)
{
    unsigned long *p;
    CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n isb");
    for (p = &__bss_start__; p < &__bss_end__; ++p) *p = 0;
    timed();
    semihost(0x18, (const void *)0x20026);
    for (;;) {}
}
__attribute__((section(".vectors"), used)) static void (*const vectors[])(void) = {
    (void (*)(void))(&__stack_top), reset_handler,
};
"""
M4_LINKER = """MEMORY { RAM (rwx) : ORIGIN = 0x00000000, LENGTH = 4M
         RAM2 (rwx) : ORIGIN = 0x20000000, LENGTH = 4M }
ENTRY(reset_handler)
SECTIONS {
  .vectors : { KEEP(*(.vectors)) } > RAM
  .text : { *(.text*) *(.rodata*) *(.glue_7*) *(.eh_frame*) } > RAM
  .ARM.exidx : { *(.ARM.exidx*) } > RAM
  .data : { *(.data*) } > RAM
  .bss : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); __bss_end__ = .; } > RAM
  end = .;
  __stack_top = ORIGIN(RAM2) + LENGTH(RAM2);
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


def _sections(compiler: str, flags: list[str], directory: Path) -> dict[str, int]:
    """Bytes of ``.text`` and ``.rodata`` of besselnav_ctrl.o built with ``compiler``."""
    obj = directory / f"sections-{compiler}-{'-'.join(f.strip('-') for f in flags)}.o"
    _run([compiler, "-std=c99", *flags, "-c", "besselnav_ctrl.c", "-o", str(obj)], directory)
    size = "arm-none-eabi-size" if compiler.startswith("arm-") else "size"
    sizes = {"text": 0, "rodata": 0}
    for line in _run([size, "-A", str(obj)], directory).splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].isdigit():
            if parts[0].startswith(".text"):
                sizes["text"] += int(parts[1])
            elif parts[0].startswith(".rodata"):
                sizes["rodata"] += int(parts[1])
    return sizes


def timed_scenario() -> Any:
    """The paper's example without its obstacle, at 20 Hz, under the benchmark's limits and the
    drive of tests/test_timing.py (the scenario of tests/test_export_c.py's schedule tests)."""
    import dataclasses

    from besselnav.core.drive import DifferentialDrive
    from besselnav.loop.limits import BodyLimits

    base = load_scenario(EXAMPLE)
    return dataclasses.replace(
        base,
        regions=(),
        drive=DifferentialDrive(
            wheel_diameter=0.2, track_width=0.5, max_wheel_speed=22.0, max_wheel_acceleration=50.0
        ),
        limits=BodyLimits(
            max_speed=2.0, max_turn_rate=3.0, max_acceleration=4.0, max_turn_acceleration=8.0
        ),
        settings=dataclasses.replace(base.settings, rate=20.0),
    )


def measure_schedule(
    precision: str, intervals: int, args: argparse.Namespace, root: Path
) -> dict[str, Any]:
    """The time-optimal export's sizes and times (module docstring)."""
    scenario = timed_scenario()
    spec = export_spec(scenario, precision=precision, timing="time-optimal", intervals=intervals)
    plain = export_spec(scenario, precision=precision)
    assert spec.schedule is not None
    schedule, period = spec.schedule.schedule, spec.schedule.period
    directory = root / f"schedule-{precision}-{intervals}"
    bare = root / f"plain-{precision}-{intervals}"
    for where, which in ((directory, spec), (bare, plain)):
        where.mkdir()
        for name, text in render(which).items():
            (where / name).write_text(text, encoding="utf-8")
    headings = schedule.theta_at(np.linspace(0.0, schedule.total_time, 1024, endpoint=False))
    (directory / "headings.txt").write_text("\n".join(repr(float(t)) for t in headings))
    (directory / "timing.c").write_text(TIMING_SCHEDULE_C, encoding="utf-8")
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic"]
    _run(["gcc", *flags, "-c", "besselnav_ctrl.c"], directory)
    _run(["gcc", *flags, "-o", "timing", "timing.c", "besselnav_ctrl.o", "-lm"], directory)
    output = _run(["./timing", str(args.calls), str(args.repeats), "headings.txt"], directory)
    runs: dict[str, list[float]] = {"command": [], "step": []}
    for line in output.splitlines():
        name, value = line.split()
        runs[name].append(float(value))
    values = [float(t) for t in headings]
    passes = []
    for _ in range(args.python_repeats):
        began = time.thread_time_ns()
        for theta in values:
            schedule.sample_command(theta, period, (0.0, 0.0))
        passes.append((time.thread_time_ns() - began) / len(values))
    python_ns = statistics.median(passes)
    command_ns = statistics.median(runs["command"])
    result: dict[str, Any] = {
        "precision": precision,
        "intervals": intervals,
        "table_bytes": spec.schedule.size_bytes(precision),
        "later_span": spec.schedule.later_span,
        "path_terms": int(spec.schedule.path_coefficients.size),
        "total_time_s": round(schedule.total_time, 4),
        "bn_schedule_command_ns": round(command_ns, 1),
        "bn_step_scheduled_ns": round(statistics.median(runs["step"]), 1),
        "python_sample_command_ns": round(python_ns, 1),
        "speedup": round(python_ns / command_ns, 1),
        "x86_64_O2": _sections("gcc", ["-O2"], directory),
        "x86_64_O2_without_schedule": _sections("gcc", ["-O2"], bare),
    }
    if shutil.which("arm-none-eabi-gcc"):
        result["cortex_m4_Os"] = _sections("arm-none-eabi-gcc", CORTEX_M4, directory)
        result["cortex_m4_Os_without_schedule"] = _sections("arm-none-eabi-gcc", CORTEX_M4, bare)
    return result


def _cycle_estimate(disassembly: str, trace: str, calls: int, start: int) -> dict[str, float]:
    """Instructions and an estimate of Cortex-M4 cycles per call from a single-stepped
    ``-d exec`` trace (one line per executed instruction) and the program's disassembly."""
    import re
    from collections import Counter

    code: dict[int, tuple[str, str, int]] = {}
    for line in disassembly.splitlines():
        found = re.match(r"\s+([0-9a-f]+):\s+((?:[0-9a-f]{4}\s?)+)\s+(\S+)\s*(.*)", line)
        if found:
            size = len(found.group(2).replace(" ", "")) // 2
            code[int(found.group(1), 16)] = (found.group(3), found.group(4), size)
    pcs = [int(m.group(1), 16) for m in re.finditer(r"\[[0-9a-f]+/([0-9a-f]+)/", trace)]
    pcs = pcs[pcs.index(start) :]
    counts: Counter[str] = Counter()
    cycles = 0
    loads = {"vldr", "vstr", "ldr", "str", "ldrb", "strb", "ldrh", "strh", "ldrd", "strd"}
    for k, pc in enumerate(pcs):
        op, operands, size = code.get(pc, ("?", "", 2))
        base = op.split(".")[0]
        taken = k + 1 < len(pcs) and pcs[k + 1] != pc + size
        if base in ("vdiv", "vsqrt"):
            cost = 14
        elif base in ("vmla", "vmls", "vfma", "vfms", "vnmla", "vnmls"):
            cost = 3
        elif base in ("push", "pop", "vpush", "vpop", "ldm", "ldmia", "stm", "stmia", "stmdb"):
            cost = 1 + operands.count(",") + 1
        elif base in loads:
            cost = 2
        elif base in ("sdiv", "udiv"):
            cost = 7
        elif base.startswith("b") or base in ("cbz", "cbnz"):
            cost = 3 if taken else 1
        else:
            cost = 1
        cycles += cost
        counts[base] += 1
    return {
        "instructions_per_call": round(len(pcs) / calls, 1),
        "estimated_cycles_per_call": round(cycles / calls),
        "vdiv_per_call": round(counts["vdiv"] / calls, 1),
        "vsqrt_per_call": round(counts["vsqrt"] / calls, 1),
    }


def measure_cortex_m4(precision: str, intervals: int, root: Path) -> dict[str, Any]:
    """Instructions per call on QEMU's Cortex-M4 (module docstring)."""
    spec = export_spec(
        timed_scenario(), precision=precision, timing="time-optimal", intervals=intervals
    )
    assert spec.schedule is not None
    schedule = spec.schedule.schedule
    directory = root / f"m4-{precision}-{intervals}"
    directory.mkdir()
    for name, text in render(spec).items():
        (directory / name).write_text(text, encoding="utf-8")
    headings = schedule.theta_at(np.linspace(0.0, schedule.total_time, 64, endpoint=False))
    values = ", ".join(repr(float(t)) + "f" for t in headings)
    (directory / "headings.h").write_text(f"static const float headings[64] = {{{values}}};\n")
    (directory / "m4.c").write_text(M4_PROGRAM)
    (directory / "trace.c").write_text(M4_TRACE)
    (directory / "m4.ld").write_text(M4_LINKER)
    gcc = ["arm-none-eabi-gcc", "-std=c99", *CORTEX_M4, "-I", "."]
    link = ["-nostartfiles", "-T", "m4.ld", "--specs=nano.specs", "--specs=nosys.specs"]
    _run([*gcc, "-c", "besselnav_ctrl.c", "-o", "ctrl.o"], directory)
    qemu = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-semihosting"]
    qemu += ["-monitor", "none", "-serial", "none"]
    result: dict[str, Any] = {"precision": precision, "intervals": intervals}
    for program in ("m4", "trace"):
        _run([*gcc, "-c", f"{program}.c", "-o", f"{program}.o"], directory)
        _run([*gcc, *link, f"{program}.o", "ctrl.o", "-lm", "-o", f"{program}.elf"], directory)
    done = subprocess.run(
        [*qemu, "-icount", "shift=0", "-kernel", "m4.elf"],
        cwd=directory, capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    output = done.stdout + done.stderr  # (QEMU 7.2 writes the semihosting console to stderr)
    ticks = {line.split()[0]: int(line.split()[1]) for line in output.splitlines() if line}
    if "(scheduled)" not in output:
        raise RuntimeError(f"bn_step was not on the schedule:\n{output}")
    per_tick = 2e6 / ticks["calibration_2e6_instructions"]  # instructions per SysTick tick
    for name in ("schedule_command", "step_scheduled", "command"):
        # 640 calls, less the loop's own instructions
        result[f"{name}_instructions"] = round((ticks[name] - ticks["loop"]) * per_tick / 640, 1)
    if precision == "float":  # the trace of 64 calls (a double build's would be 30 times longer)
        _run([*qemu, "-singlestep", "-d", "exec,nochain", "-D", "trace.log", "-kernel",
              "trace.elf"], directory)  # fmt: skip
        disassembly = _run(["arm-none-eabi-objdump", "-d", "trace.elf"], directory)
        symbols = _run(["arm-none-eabi-nm", "trace.elf"], directory)
        (start,) = [int(line.split()[0], 16) for line in symbols.splitlines() if " timed" in line]
        trace = (directory / "trace.log").read_text()
        result["trace"] = _cycle_estimate(disassembly, trace, 64, start & ~1)
    return result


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
    parser.add_argument(
        "--schedule", action="store_true", help="the time-optimal schedule's sizes and times"
    )
    parser.add_argument(
        "--cortex-m4", action="store_true", help="the schedule's instructions on QEMU's Cortex-M4"
    )
    args = parser.parse_args(argv)
    if args.cortex_m4:
        with tempfile.TemporaryDirectory() as tmp:
            rows = [
                measure_cortex_m4(precision, intervals, Path(tmp))
                for precision in ("float", "double")
                for intervals in (2000, 500)
            ]
        version = _run(["qemu-system-arm", "--version"], Path(".")).splitlines()[0]
        print(json.dumps({"qemu": version, "results": rows}, indent=2))
        return 0
    if args.schedule:
        with tempfile.TemporaryDirectory() as tmp:
            rows = [
                measure_schedule(precision, intervals, args, Path(tmp))
                for precision in ("double", "float")
                for intervals in (2000, 500)
            ]
        machine = {"platform": platform.platform(), "python": platform.python_version()}
        print(json.dumps({"machine": machine, "results": rows}, indent=2))
        return 0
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
