"""``besselnav check``: a scenario file read as ``run`` reads it, described, never simulated."""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Sequence

from ..core.obstacles import Region
from ..engines import AVOIDANCE, ENGINES
from ..io.scenario_file import load_scenario
from .commands import warn_of_the_goal

#: Above this many regions, ``check`` summarises them (``--verbose`` lists them all).
REGIONS_LISTED = 20


def _describe_regions(regions: Sequence[Region], verbose: bool) -> list[str]:
    if verbose or len(regions) <= REGIONS_LISTED:
        return [f"    [{k}] {r.describe()}" for k, r in enumerate(regions)]
    kinds = Counter(type(r).__name__.lower() for r in regions)
    lines = ["    " + ", ".join(f"{n} {kind}{'s' if n > 1 else ''}" for kind, n in kinds.items())]
    lines += [f"    [{k}] {r.describe()}" for k, r in enumerate(regions[:3])]
    lines.append(f"    ... {len(regions) - 3} more (--verbose lists them all)")
    return lines


def check_scenario(args: argparse.Namespace) -> int:
    """``besselnav check``: read a scenario file as ``run`` reads it and print what it holds and
    its warnings.

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    scenario = load_scenario(args.scenario)
    c, g, s, start = scenario.controller, scenario.goal, scenario.settings, scenario.start
    lines = [
        f"{args.scenario}: valid scenario {scenario.name!r}",
        f"  robot       start ({start.x:g}, {start.y:g}), heading {start.theta:g} rad",
        f"  goal        ({g.x:g}, {g.y:g}), heading {g.theta:g} rad, tolerance {g.tolerance:g} m",
        f"  controller  basis {c.basis.name}, a = {c.a:g} 1/s, beta = {c.beta:g}, N = {c.terms}",
        f"  avoidance   {scenario.avoidance} ({AVOIDANCE[scenario.avoidance].summary})",
        f"  timing      {scenario.timing}",
        f"  simulation  engine {s.engine}, theta_stop {s.theta_stop:g} rad, "
        f"max_switches {s.max_switches}, samples {s.samples}",
        f"  obstacles   {len(scenario.regions)}",
    ]
    lines += _describe_regions(scenario.regions, args.verbose)
    if ENGINES[s.engine].sampled:
        lines.append(f"  sampling    {s.rate:g} Hz, seed {s.seed}")
    if scenario.drive is not None:
        d = scenario.drive
        lines.append(
            f"  drive       wheel diameter {d.wheel_diameter:g} m, track {d.track_width:g} m, "
            f"max wheel speed {d.max_wheel_speed:g} rad/s, "
            f"max wheel acceleration {d.max_wheel_acceleration:g} rad/s^2"
        )
    distance, heading = scenario.sensors.distance, scenario.sensors.heading
    lines.append(
        f"  sensors     distance: noise {distance.noise:g} m, bias {distance.bias:g} m, range "
        f"{distance.max_range:g} m, dropout {distance.dropout:g}; heading: noise "
        f"{heading.noise:g} rad, bias {heading.bias:g} rad, filter {heading.filter}"
        + (f" (process noise {heading.process_noise:g} rad/s^0.5)" if heading.filtered else "")
    )
    print("\n".join(lines))
    warn_of_the_goal(args.scenario, scenario)
    return 0
