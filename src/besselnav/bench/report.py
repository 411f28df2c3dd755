"""The benchmark's files: ``bench.json``, ``bench.csv`` (a row a run) and ``bench.md`` (the table).

Figures are drawn by :mod:`besselnav.plots.bench` (matplotlib stays out of the numerical core).
"""

from __future__ import annotations

import csv
import io
import json
from typing import Any

from .controllers import CONTROLLERS

#: Columns of ``bench.csv``, in order (a run's other keys follow).
CSV_COLUMNS = (
    "suite",
    "case",
    "world",
    "density",
    "controller",
    "status",
    "time",
    "path_length",
    "shortest",
    "path_ratio",
    "time_ratio",
    "score",
    "min_clearance",
    "near_share",
    "effort",
    "mean_abs_dv",
    "compute_us_median",
    "compute_us_p99",
    "compute_us_max",
    "deadline_misses",
    "switches",
    "qp_solves",
    "qp_infeasible",
    "final_distance",
    "steps",
)


def bench_json(results: dict[str, Any]) -> str:
    """``bench.json``: settings, runs and summary (no path samples)."""
    public = {k: v for k, v in results.items() if not k.startswith("_")}
    return json.dumps(public, indent=1, allow_nan=False) + "\n"


def bench_csv(results: dict[str, Any]) -> str:
    """``bench.csv``: one row per run, the standard columns (``CSV_COLUMNS``) first and then any
    other key a run has, in name order; a missing value is an empty cell.

    Parameters
    ----------
    results : dict
        The benchmark's results (:func:`besselnav.bench.runner.run_bench`), with ``runs``.

    Returns
    -------
    str
        The CSV text, with its header row.
    """
    runs = results["runs"]
    extra = sorted({k for r in runs for k in r} - set(CSV_COLUMNS) - {"counters"})
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=[*CSV_COLUMNS, *extra], extrasaction="ignore")
    writer.writeheader()
    for run in runs:
        writer.writerow({k: ("" if v is None else v) for k, v in run.items()})
    return out.getvalue()


def _share(value: float | None) -> str:
    if value is None:
        return ""
    text = f"{100 * value:.0f}"
    if text in ("0", "100") and 0.0 < value < 1.0:  # 199 of 200 is not 100 %, 1 of 200 not 0 %
        text = f"{100 * value:.1f}"
    return f"{text} %"


def _number(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _share_interval(interval: list[float] | None) -> str:
    return "" if interval is None else f" [{100 * interval[0]:.0f}, {100 * interval[1]:.0f}]"


def _interval(interval: list[float] | None) -> str:
    return "" if interval is None else f" [{interval[0]:.2f}, {interval[1]:.2f}]"


def _p(value: float | None, significant: bool) -> str:
    if value is None:
        return "-"
    return f"{value:.2g}" + (" *" if significant else "")


def _paired_md(paired: dict[str, Any]) -> list[str]:
    """The paired table: each controller over the cases every controller solved, and its
    tests against the suite's reference controller."""
    lines = [
        "| suite | cases all solved | controller | path ratio | time ratio | score "
        "| time ratio: p | success: p |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for suite, table in paired.items():
        for controller, row in table["controllers"].items():
            reference = controller == table.get("reference")
            lines.append(
                f"| {suite} | {table['cases']} | {controller}{' (reference)' if reference else ''} "
                f"| {_number(row['path_ratio_median'])}{_interval(row['path_ratio_ci'])} "
                f"| {_number(row['time_ratio_median'])}{_interval(row['time_ratio_ci'])} "
                f"| {_number(row['score_mean'], 3)} "
                f"| {_p(row.get('time_ratio_p'), row.get('time_ratio_significant', False))} "
                f"| {_p(row.get('success_p'), row.get('success_significant', False))} |"
            )
    return lines


#: What each sensor gives a controller, in the tables' captions.
_SENSOR_WORDS = {
    "pose": "the true pose",
    "surroundings": "the regions within {range:g} m",
    "distance": "the distance to the nearest region",
    "heading": "the heading",
    "odometry": "wheel odometry",
}


def _given(name: str, sensing_range: float) -> tuple[bool, str]:
    """Whether controller ``name`` is given the map, and what it reads, in words."""
    kind = CONTROLLERS.get(name)
    sensors = tuple(getattr(kind, "sensors", ()))
    words = [_SENSOR_WORDS.get(s, s).format(range=sensing_range) for s in sensors]
    return bool(getattr(kind, "map_given", False)), ", ".join(words) or "nothing"


def _table(summary: dict[str, Any], controllers: list[str]) -> list[str]:
    lines = [
        "| controller | suite | runs | success | collision | timeout | stuck | other "
        "| time to goal [s] | path ratio | time ratio | score | clearance [m] | effort "
        "| mean abs dv/dt [m/s^2] | compute [us/step] |",
        "| --- | --- " + "| ---: " * 14 + "|",
    ]
    for controller in controllers:
        for suite, row in summary[controller].items():
            lines.append(
                f"| {controller} | {suite} | {row['runs']} "
                f"| {_share(row['success'])}{_share_interval(row.get('success_ci'))} "
                f"| {_share(row['collision'])} | {_share(row['timeout'])} "
                f"| {_share(row['stuck'])} | {_share(row['other'])} "
                f"| {_number(row['time_median'], 1)} "
                f"| {_number(row['path_ratio_median'])}{_interval(row.get('path_ratio_ci'))} "
                f"| {_number(row.get('time_ratio_median'))}{_interval(row.get('time_ratio_ci'))} "
                f"| {_number(row.get('score_mean'), 3)} "
                f"| {_number(row.get('clearance_median'), 3)} "
                f"| {_number(row.get('effort_median'), 1)} "
                f"| {_number(row.get('jerk_median'), 2)} "
                f"| {_number(row['compute_us_median'], 0)} |"
            )
    return lines


def _deadlines(summary: dict[str, Any], settings: dict[str, Any]) -> str:
    """One paragraph: how the compute time was treated (``latency``) and, per controller and
    suite, the steps whose compute exceeded the control period and the longest step."""
    period_ms = 1e3 / float(settings["limits"]["rate"])
    latency = settings.get("latency")
    if latency is None:
        treated = "every command acted at once, whatever it cost (--latency none)"
    elif latency == "measured":
        treated = (
            "every command acted from the first sample at or after its measured compute time, "
            "the previous one held until then (--latency measured)"
        )
    else:
        treated = (
            f"every command acted from the first sample at or after {latency:g} s, the previous "
            f"one held until then (--latency {latency:g})"
        )
    parts, unrecorded = [], []
    for controller, suites in summary.items():
        for suite, row in suites.items():
            misses, longest = row.get("deadline_misses"), row.get("compute_us_max")
            if misses is None:
                unrecorded.append(f"{controller} on {suite}")
                continue
            where = f" (in {row['runs_missing']} of {row['runs']} runs)" if misses else ""
            most = f", longest {_number(longest / 1e3, 1)} ms" if longest is not None else ""
            parts.append(f"{controller} on {suite}: {misses}{where}{most}")
    if not parts:
        return ""
    missing = (
        f" Not recorded (runs from before they were measured): {', '.join(unrecorded)}."
        if unrecorded
        else ""
    )
    return (
        f"Compute time: {treated}. Deadline misses, the steps whose compute exceeded the "
        f"{period_ms:g} ms control period, and the longest step (measured on this machine): "
        f"{'; '.join(parts)}.{missing}"
    )


def bench_md(results: dict[str, Any]) -> str:
    """The summary as markdown tables, one for the controllers given the map and one for the
    others, each with a caption that says what every controller in it is given."""
    settings, summary = results["settings"], results["summary"]
    limits = settings["limits"]
    sensing_range = float(limits.get("sensing_range", 5.0))
    given = {name: _given(name, sensing_range) for name in summary}
    sensing = settings.get("sensing")
    if sensing is not None:  # lidar: every controller reads the same scan and estimate
        given = {
            name: (map_given, sensing["description"]) for name, (map_given, _) in given.items()
        }
    parts: list[str] = []
    for map_given, title in ((True, "Map given"), (False, "Map not given")):
        names = [name for name in summary if given[name][0] is map_given]
        if not names:
            continue
        # Controllers that read the same are named together: "a, b: the true pose, ...".
        reads: dict[str, list[str]] = {}
        for name in names:
            reads.setdefault(given[name][1], []).append(name)
        told = "; ".join(f"{', '.join(them)}: {words}" for words, them in reads.items())
        start = "the whole map at the start, and" if map_given else "no map;"
        parts.append(
            f"**{title}.** Each controller is given {start} at each sample: {told}.\n\n"
            + "\n".join(_table(summary, names))
        )
    lines = ["\n\n".join(parts)]
    # A physics plant is named (the kinematic plant's settings do not carry one).
    physics = (
        f" on the {settings['plant']} plant's {settings['robot']} (collision: the body's first "
        "contact; docs/physics.md)"
        if settings.get("plant", "kinematic") != "kinematic"
        else ""
    )
    # A rectangular footprint is named (a disc's settings carry none).
    footprint = settings.get("footprint")
    body = (
        f"; collisions judged by a rectangular footprint {footprint['length']:g} x "
        f"{footprint['width']:g} m about the robot's centre (the regions, grown by the robot "
        "radius for the controllers, are judged less it)"
        if footprint
        else ""
    )
    caption = (
        f"Benchmark of {', '.join(settings['controllers'])} on {', '.join(settings['suites'])} "
        f"({settings['cases']} cases per random suite, seed {settings['seed']}){physics}{body}; "
        "robot radius "
        f"{limits['robot_radius']} m, |v| <= {limits['max_speed']} m/s, "
        f"|omega| <= {limits['max_turn_rate']} rad/s, control at {limits['rate']} Hz, goal "
        f"tolerance {limits['goal_tolerance']} m, time limit {limits['time_limit']} s. Shares "
        "of runs: success (within the goal tolerance before the time limit, no collision), "
        "collision, timeout, stuck (no progress), other (a controller's own stop: bessel's "
        "zeno, precision_lost or stopped away from the goal). Time to goal and path ratio "
        "(path length over the shortest collision-free path) are medians over successes, as "
        "are the time ratio (time to goal over the optimal time t_opt, the shortest path at "
        "the speed limit), the clearance (the run's lowest, m), the effort (the integral of "
        "v^2 + omega^2) and the mean |dv/dt| (how hard it speeds up and brakes); score is the "
        "mean over every run of the BARN Challenge's success x t_opt / clip(t, 2 t_opt, 8 "
        "t_opt), at most 0.5; compute is the median time per control step, measured on this "
        "machine. In brackets: 95 % intervals, Wilson's for a success rate and the "
        "bootstrap's (percentile, 2,000 resamples) for a median."
    )
    deadlines = _deadlines(summary, settings)
    if deadlines:
        caption += "\n\n" + deadlines
    skipped = settings.get("skipped") or []
    note = "" if not skipped else "\n\nSkipped cases:\n" + "\n".join(f"- {s}" for s in skipped)
    paired = results.get("paired")
    if paired:
        left_out = "; ".join(
            f"{suite}: {', '.join(table['left_out'])}"
            for suite, table in paired.items()
            if table["left_out"]
        )
        note += (
            "\n\n" + "\n".join(_paired_md(paired)) + "\n\nPaired: the medians of the path and "
            "time ratios (with their 95 % bootstrap intervals) and the mean score over only the "
            "cases every compared controller solved, so that none is compared on easier cases "
            "than the others. Against the reference (bessel-planned where it is compared), "
            "two-sided p-values: the Wilcoxon signed-rank test of the time ratios over those "
            "cases, and the exact McNemar test of the successes over every case both ran; * "
            "marks a difference significant at 5 % after Holm's correction over the suite's "
            "tests. A controller that solved fewer than half of a suite's cases is "
            "not compared there" + (f" ({left_out})." if left_out else ".")
        )
    return "\n".join(lines) + "\n\n" + caption + note + "\n"
