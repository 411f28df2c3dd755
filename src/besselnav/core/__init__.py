"""The paper's mathematics, with no engine, file or figure in it.

* :mod:`.basis`, :mod:`.polynomial`: ``G(theta)`` and ``H(theta)`` of eqs. (1) and (3), for the
  Bessel, small-angle and polynomial bases (Corollary 2);
* :mod:`.switching`: the start fit and the switching law, eq. (6) (Theorem 1, Corollary 1);
* :mod:`.controller`: :class:`~.controller.BesselController`, gains, fit, command, switch;
* :mod:`.frames`: poses and the change to the goal's frame;
* :mod:`.obstacles`: the avoidance regions of eq. (4) as signed clearances, and
  :class:`~.obstacles.RegionSet` for many of them; what every region provides in
  :mod:`.region_protocol`, the polygon in :mod:`.polygon`;
* :mod:`.hits`: the certified search for the first point where a path enters a region;
* :mod:`.drive`, :mod:`.sensors`: the robot as hardware: the exact arc of eq. (2), the
  differential drive, and the sensors' noise models;
* :mod:`.timing`: the time-optimal timing of a closed-form segment (how fast the path of
  ``X(theta) = G(theta) C`` can be travelled within a robot's limits; not yet used by the engines);
* :mod:`.rules`, :mod:`.statuses`: the rules every engine decides by (tolerances, precision
  tests, the grid) and every status a run can end with, spelled once.

Nothing here imports anything of the package above it (the import contract in ``pyproject.toml``
holds it), nor matplotlib.
"""
