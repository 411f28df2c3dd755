"""The example of the paper (Figs. 4 and 5), with the obstacle the paper does not state.

``X(0) = [1.5, -5]``, ``theta(0) = 2``, ``a = -0.0001``, ``beta = -5``, ``N = 3``, goal at the
origin with heading 0.  The paper draws one avoidance region but gives neither its centre nor its
radius; this project uses a circle of radius 0.3 m centred at ``(0.3, -1.2)``, which lies across the
exact controller's path.
"""

from __future__ import annotations

from ..core.controller import BesselController
from ..core.frames import Pose
from ..core.obstacles import Circle
from ..scenario import Scenario, SimulationSettings

#: The paper's start pose: ``X(0) = (1.5, -5)`` m, ``theta(0) = 2`` rad.
PAPER_START = Pose(1.5, -5.0, 2.0)
#: The avoidance region: our choice, as the paper states neither centre nor radius (m).
PAPER_OBSTACLE = Circle(0.3, -1.2, 0.3)
#: Said on every figure of ``besselnav paper``: the region drawn is not the paper's.
OBSTACLE_NOTE = (
    "The avoidance region (radius 0.3 m at (0.3, -1.2)) is besselnav's choice: the paper draws "
    "one but states neither its centre nor its radius."
)


def paper_scenario(basis: str = "bessel", engine: str = "analytic") -> Scenario:
    """The paper's example with the given basis and engine.

    Fig. 5 ("exact") is ``paper_scenario("bessel", "analytic")``; Fig. 4 ("approx") is
    ``paper_scenario("small-angle", "ode")``.

    Parameters
    ----------
    basis : str
        ``"bessel"``, ``"small-angle"`` or ``"polynomial"``.
    engine : str
        A name in :data:`besselnav.engines.ENGINES`.

    Returns
    -------
    Scenario
        ``X(0) = [1.5, -5]``, ``theta(0) = 2``, ``a = -0.0001``, ``beta = -5``, ``N = 3``, the
        goal at the origin, and the example's region.
    """
    return Scenario(
        start=PAPER_START,
        controller=BesselController(a=-0.0001, beta=-5.0, terms=3, basis=basis),
        regions=(PAPER_OBSTACLE,),
        settings=SimulationSettings(engine=engine),
        name=f"paper-{basis}",
    )


#: The runs of ``besselnav paper``: summary key, figure file, basis, engine, figure title.
#: The third is not the paper's: Corollary 2's polynomial speed with its exact position model.
PAPER_RUNS = (
    ("exact", "fig5_exact", "bessel", "analytic", "Fig. 5 (exact)"),
    ("approx", "fig4_approx", "small-angle", "ode", "Fig. 4 (approx)"),
    ("polynomial", "fig_polynomial", "polynomial", "analytic", "Polynomial, exact model"),
)
