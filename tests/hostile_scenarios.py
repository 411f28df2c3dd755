"""Scenario files a careless or hostile user might write: each a name and the file's bytes."""

from __future__ import annotations

import random

PAPER = """version = 1
name = "hostile"

[robot]
x = {x}
y = {y}
theta = {theta}

[goal]
x = {gx}
y = 0.0
tolerance = {tolerance}

[controller]
a = {a}
beta = {beta}
terms = {terms}
basis = "{basis}"

[simulation]
engine = "{engine}"
theta_stop = {theta_stop}
samples = {samples}
{simulation}
{obstacles}
"""

DEFAULTS = {
    "x": "1.5",
    "y": "-5.0",
    "theta": "2.0",
    "gx": "0.0",
    "tolerance": "1e-3",
    "a": "-0.0001",
    "beta": "-5.0",
    "terms": "3",
    "basis": "bessel",
    "engine": "analytic",
    "theta_stop": "1e-4",
    "samples": "200",
    "simulation": "",
    "obstacles": '[[obstacles]]\nshape = "circle"\nx = 0.3\ny = -1.2\nradius = 0.3\n',
}


def scenario(**changes: str) -> bytes:
    return PAPER.format(**{**DEFAULTS, **changes}).encode()


def circles(count: int) -> str:
    # Far from the paper's path (which stays within x in [-1, 2.5], y in [-5.5, 0.5]).
    return "".join(
        f'[[obstacles]]\nshape = "circle"\nx = {20 + 3 * (k % 100)}\ny = {20 + 3 * (k // 100)}\n'
        "radius = 1.0\n"
        for k in range(count)
    )


def hostile_files() -> dict[str, bytes]:
    """Name -> content.  Names say what is hostile about each."""
    tiny = "5e-324"  # the smallest subnormal double
    files = {
        "x-1e308": scenario(x="1e308"),
        "y-minus-1e308": scenario(y="-1e308"),
        "x-1e200": scenario(x="1e200"),
        "x-integer-1e400": scenario(x="1" + "0" * 400),
        "goal-1e308": scenario(gx="1e308"),
        "theta-1e308": scenario(theta="1e308"),
        "theta-1e6": scenario(theta="1e6"),
        "theta-1e30": scenario(theta="1e30"),
        "x-1e100": scenario(x="1e100"),
        "x-1e101": scenario(x="1e101"),
        "x-subnormal": scenario(x=tiny),
        "tolerance-subnormal": scenario(tolerance=tiny),
        "a-subnormal": scenario(a="-" + tiny),
        "a-minus-1e308": scenario(a="-1e308"),
        "beta-subnormal": scenario(beta="-" + tiny),
        "beta-minus-1e308": scenario(beta="-1e308"),
        "theta-stop-subnormal": scenario(theta_stop=tiny),
        "theta-subnormal": scenario(theta=tiny, theta_stop="1e-320"),
        "radius-subnormal": scenario(
            obstacles=f'[[obstacles]]\nshape = "circle"\nx = 0.3\ny = -1.2\nradius = {tiny}\n'
        ),
        "radius-1e308": scenario(
            obstacles='[[obstacles]]\nshape = "circle"\nx = 1e308\ny = 0\nradius = 1e308\n'
        ),
        "x-nan": scenario(x="nan"),
        "theta-inf": scenario(theta="inf"),
        "a-minus-inf": scenario(a="-inf"),
        "radius-inf": scenario(
            obstacles='[[obstacles]]\nshape = "circle"\nx = 0.3\ny = -1.2\nradius = inf\n'
        ),
        "depth-tolerance-subnormal": scenario(simulation=f"depth_tolerance = {tiny}"),
        "samples-huge": scenario(samples="1000000000000"),
        "terms-huge": scenario(terms="100000000"),
        "max-switches-huge": scenario(simulation="max_switches = 9223372036854775807"),
        "binary": bytes(random.Random(1).getrandbits(8) for _ in range(4096)),
        "latin-1": scenario().replace(b'"hostile"', '"h\u00f6stile"'.encode("latin-1")),
        "empty": b"",
        "regions-10000": scenario(obstacles=circles(10_000)),
        "nested-arrays": b"version = 1\nx = " + b"[" * 100_000 + b"]" * 100_000 + b"\n",
        "nested-tables": b"version = 1\n[robot" + b".a" * 20_000 + b"]\nx = 1\n",
        "nested-inline": b"version = 1\nrobot = " + b"{a = " * 20_000 + b"1" + b"}" * 20_000,
    }
    return files
