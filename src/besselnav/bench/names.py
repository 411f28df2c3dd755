"""The benchmark's controller and suite names, without importing them: the command line's
parser lists them, and the controllers import the planner and scipy's solvers, which a command
other than ``bench`` never needs.  :data:`besselnav.bench.controllers.CONTROLLERS` and
:data:`besselnav.bench.suites.BUILT_IN` are keyed by these (tested)."""

from __future__ import annotations

#: Every controller of the benchmark, in the order of its tables.
CONTROLLER_NAMES = (
    "bessel",
    "bessel-guarded",
    "bessel-planned",
    "bessel-lidar",
    "polar",
    "polar-cbf",
    "dwa",
    "mppi",
    "mppi-planned",
    "rpp",
    "dwa-planned",
)
#: Variants run only when named: the Bessel controllers on the paper's exponential timing, for the
#: comparison with their default, the time-optimal one (docs/timing.md).
VARIANT_NAMES = ("bessel-planned-exponential", "bessel-guarded-exponential")
#: The built-in suites (a Gazebo SDF world is given by its path instead).
SUITE_NAMES = ("random-circles", "cylinder-course", "examples")
