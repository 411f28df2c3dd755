"""besselnav: Bessel's controller for unicycle-like robots with distance-only obstacle avoidance.

Implements "Unicycle Robot's Navigation Control with Obstacle Avoidance and Asymptotic Stability"
(Roteta Lannes and Garcia, 2024): the closed-form controller (eqs. 1-3), avoidance regions (eq. 4),
the switching law (eq. 6, Theorem 1, Corollary 1) and the small-angle approximation (Corollary 2).

The numerical core imports neither matplotlib nor anything else for plotting; see
:mod:`besselnav.plots.trajectory` for figures.
"""

from ._moved import install as _install_moved_modules
from ._version import __version__
from .core.basis import BESSEL, SMALL_ANGLE, Basis, get_basis
from .core.controller import BesselController
from .core.drive import DifferentialDrive
from .core.frames import Goal, Pose
from .core.obstacles import Circle, Polygon, Region, Wall
from .core.polynomial import POLYNOMIAL, PolynomialBasis
from .core.sensors import DistanceSensor, HeadingSensor, Sensors
from .engines import simulate
from .io.scenario_file import ScenarioError, load_scenario
from .result import SimulationResult, SwitchEvent
from .scenario import Scenario, SimulationSettings
from .studies.comparison import ComparisonResult, compare_controllers, comparison_table
from .studies.paper import paper_scenario

_install_moved_modules()  # old module paths keep working, with a DeprecationWarning

__all__ = [
    "BESSEL",
    "POLYNOMIAL",
    "SMALL_ANGLE",
    "Basis",
    "BesselController",
    "Circle",
    "ComparisonResult",
    "DifferentialDrive",
    "DistanceSensor",
    "Goal",
    "HeadingSensor",
    "Polygon",
    "PolynomialBasis",
    "Pose",
    "Region",
    "Scenario",
    "ScenarioError",
    "Sensors",
    "SimulationResult",
    "SimulationSettings",
    "SwitchEvent",
    "Wall",
    "__version__",
    "compare_controllers",
    "comparison_table",
    "get_basis",
    "load_scenario",
    "paper_scenario",
    "simulate",
]
