"""The rules every engine follows, written once: statuses, when a run stops or has lost
precision, the tolerances behind those tests, and the grid the analytic engines sample.

The numpy engines (:mod:`besselnav.engines.hybrid`, :mod:`~besselnav.engines.analytic`,
:mod:`~besselnav.engines.ode`, :mod:`besselnav.core.hits`) import these names; the batch kernel
(:mod:`besselnav.engines.batch`) compiles the same functions with numba, for which the
module-level numbers here are compile-time constants.  A rule changed here therefore changes in
every engine at once (the kernel recompiles: :mod:`besselnav.engines.batch._cache` watches this
file).  The
functions take and return plain floats and booleans, or numpy arrays where noted, so that numba
can compile them unchanged.
"""

from __future__ import annotations

from typing import Any, overload

import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import NDArray

# The statuses are spelled once, in besselnav.core.statuses; the engines and the batch kernel
# read them here with the rules that decide them.
from ..core.statuses import BATCH_STATUS_NAMES as BATCH_STATUS_NAMES
from ..core.statuses import CASCADE as CASCADE
from ..core.statuses import CONVERGED as CONVERGED
from ..core.statuses import MAX_SWITCHES as MAX_SWITCHES
from ..core.statuses import PRECISION_LOST as PRECISION_LOST
from ..core.statuses import REJECTED as REJECTED
from ..core.statuses import SINGULAR as SINGULAR
from ..core.statuses import STATUS_NAMES as STATUS_NAMES
from ..core.statuses import STOPPED as STOPPED
from ..core.statuses import STUCK as STUCK
from ..core.statuses import TIME_LIMIT as TIME_LIMIT
from ..core.statuses import ZENO as ZENO

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def end_status(final_distance: float, tolerance: float) -> int:
    """Status of a run that reached ``theta_stop``: converged within the goal tolerance (m)."""
    return CONVERGED if final_distance <= tolerance else STOPPED


# -- precision: when double precision no longer resolves the path ---------------------------------

#: Double precision's machine epsilon, ``numpy.finfo(float).eps``.
EPS = 2.220446049250313e-16  # numpy.finfo(float).eps, as a literal that numba folds
#: Units of rounding in one evaluation of the closed form ``G(theta) C`` (Bessel functions and the
#: sum of the terms).
ROUNDING_ULPS = 8
#: Share of the depth tolerance that rounding may take: beyond it a certified hit could be noise.
PRECISION_SHARE = 0.25
#: Brent's tolerances for a boundary hit in ``s = log|theta|`` (absolute, relative), and for a
#: cusp (a zero of the speed), which only splits a quadrature panel.
ROOT_XTOL = 1e-15
#: Brent's relative tolerance for a boundary hit in ``s = log|theta|``.
ROOT_RTOL = 4 * EPS
#: Brent's absolute tolerance for a cusp (a zero of the speed) in ``s = log|theta|``.
CUSP_XTOL = 1e-14


def hit_rounding(speed: float, beta: float, s: float) -> float:
    """How far (m) a switch at a hit at ``s = log|theta|`` is uncertain, for the speed
    ``w = (H/a) C`` there.

    A polished root is known to ``1e-15 + 8 eps |s|``: Brent's method stops within
    ``ROOT_XTOL + 2 ROOT_RTOL |s|`` of it (near double precision's own resolution at
    ``|s| ~ 10``).  The path moves ``|w|`` metres per unit of ``s`` before the switch and
    ``|beta w|`` after it.  After switches at large speeds this exceeds the depth tolerance: the
    engines, each certified, would then follow paths that differ by more than it.
    """
    # The functions here call no other function of this module: numba compiles each on its own.
    return abs(speed) * max(1.0, abs(beta)) * (ROOT_XTOL + 2 * ROOT_RTOL * abs(s))


def position_rounding(magnitude: float) -> float:
    """Rounding (m) to expect in ``X = G(theta) C`` whose terms ``|G_ri C_i|`` sum to
    ``magnitude`` (the larger row's sum).

    After many switches near the goal the terms ``C_i G_i(theta)`` grow far beyond ``X`` and
    cancel; double precision then resolves the path only to a few ulps of their sum.
    """
    return ROUNDING_ULPS * EPS * magnitude


def precision_lost(rounding: float, depth: float) -> bool:
    """True when a rounding of ``rounding`` metres is too coarse for hits ``depth`` deep: a hit
    found at that level could be noise, so the run ends at the last switch it could resolve."""
    return rounding > PRECISION_SHARE * depth


# -- what happens at a boundary hit ---------------------------------------------------------------

#: Not a status: the run goes on, switching by eq. (6) (what :func:`before_switch` and
#: :func:`after_switch` return when nothing ends the run).
SWITCH = -1


def before_switch(switches: int, max_switches: int, hit_uncertainty: float, depth: float) -> int:
    """At a boundary hit, before eq. (6) is solved: :data:`SWITCH`, or the status the run ends
    with instead.

    ``switches`` made so far; ``hit_uncertainty`` (m) is how far the hit's place is unknown
    (:func:`hit_rounding` for a polished root; 0 for a sampled robot, which switches where it
    measured the contact).  A switch at a place not resolved to the depth tolerance would make
    everything after it depend on the last bits of the root.
    """
    if switches >= max_switches:
        return MAX_SWITCHES
    if hit_uncertainty > PRECISION_SHARE * depth:  # precision_lost(), inlined for numba
        return PRECISION_LOST
    return SWITCH


def after_switch(rounding_after: float, depth: float) -> int:
    """After eq. (6): :data:`SWITCH` (the new ``C`` stands), or ``PRECISION_LOST`` when the
    closed form with the new ``C`` is rounded by ``rounding_after`` (m, :func:`position_rounding`)
    beyond what hits ``depth`` deep can be certified against."""
    return PRECISION_LOST if rounding_after > PRECISION_SHARE * depth else SWITCH


# -- the certified hit search (besselnav.core.hits and its compiled twin) -------------------------


@overload
def entering(d_a: float, d_b: float, depth: float) -> bool: ...
@overload
def entering(d_a: FloatArray, d_b: FloatArray, depth: float) -> BoolArray: ...
def entering(d_a: Any, d_b: Any, depth: float) -> Any:
    """Whether an interval with end clearances ``d_a, d_b`` holds a hit (elementwise for arrays).

    It ends on or inside a boundary having started outside, or ends deeper than ``depth``
    (possible only where the path starts on a boundary).
    """
    return (d_b <= 0.0) & ((d_a > 0.0) | (d_b <= -depth))


@overload
def certified(d_a: float, d_b: float, reach: float, depth: float) -> bool: ...
@overload
def certified(d_a: FloatArray, d_b: FloatArray, reach: FloatArray, depth: float) -> BoolArray: ...
def certified(d_a: Any, d_b: Any, reach: Any, depth: float) -> Any:
    """Whether no hit deeper than ``depth`` fits in an interval with end clearances ``d_a, d_b``
    along which the path can travel at most ``reach`` metres (speed bound times width).

    The clearance is 1-Lipschitz in the position, so it stays above ``(d_a + d_b - reach) / 2``.
    """
    return 0.5 * (d_a + d_b - reach) > -depth


#: Bisection levels before a search gives up (case-by-case) or hands a case on (batch kernel).
MAX_LEVELS = 200
#: Most geometric refinement points closing in on a start or a root.
MAX_PIECES = 60

# -- the sampling grid and quadrature of the analytic engines ------------------------------------

#: Spacing of the sample grid in ``s = log|theta|``; both analytic engines sample its multiples.
GRID_SPACING = 0.05
#: Gauss-Legendre points per panel of the path-length quadrature, and the rule's nodes and weights
#: on ``[-1, 1]``.
PANEL_POINTS = 4
PANEL_NODES, PANEL_WEIGHTS = leggauss(PANEL_POINTS)
#: ``|x|`` up to which ``J_n`` (``n >= 2``) comes from its power series, which loses less than a
#: digit there; above, from a recurrence.
SERIES_LIMIT = 4.0

# -- linear algebra: when a system for C is singular ---------------------------------------------

#: The equilibrated condition number at which the start fit or a switch is singular
#: (:func:`besselnav.core.switching.minimum_norm_solution` raises).
SINGULAR_CONDITION = 1e13
#: The batch kernel's margins around it: below the first a system is certainly regular, above
#: the second certainly singular; in between, and wherever its estimate is in doubt, the case
#: goes to the case-by-case engine.
KERNEL_REGULAR = SINGULAR_CONDITION / 100
#: Condition estimate above which the batch kernel takes a switch to be certainly singular.
KERNEL_SINGULAR = SINGULAR_CONDITION * 100

#: Absolute tolerance (s) of a hit's time in the ode engine's dense output.
ODE_ROOT_TOLERANCE = 1e-12
