"""The arrays the batch kernel's files pass each other (numba takes tuples of arrays).

Their layouts are the kernel's calling convention; :mod:`besselnav.engines.batch` fills them.
"""

from __future__ import annotations

from ...core.basis import FloatArray

#: The regions, goal frame, packed in one array (one reference to count per call, where a tuple
#: of arrays cost a third of an evaluation of the closed form): the numbers of circles, walls
#: and polygons, then each circle as x, y, r, each wall as a point, its unit normal and margin,
#: each polygon as its vertex count, margin and vertices x0, y0, x1, y1, ...
Geometry = FloatArray
#: What all cases share: the grid (descending ``s``); on it, ``G``'s two rows and ``H / a``,
#: ``(3, N, M)``; ``H / a`` at each panel's Gauss nodes ``(M-1, 4, N)``; the panel integrals of
#: ``H / a`` summed from each panel to the grid's end ``(M, N)``; per term and interval, the
#: factors of the speed and acceleration bounds ``(N, M-1)``; ``s_stop``; the depth tolerance;
#: the Gauss-Legendre nodes and weights.
SharedGrid = tuple[
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    FloatArray,
    float,
    float,
    FloatArray,
    FloatArray,
]
#: Per case: its clearance, x, y and speed on the grid, the bounds of its speed and of the
#: speed's slope on each grid interval, then scratch: J_n values, the bisection stack, a bracket.
Workspace = tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray,
]  # fmt: skip
#: Per case, for the fit and the switches: ``[G; H/a]`` (3, N), Householder vectors (N, 3), the
#: coefficients before and after a switch and the right-hand side (3, N + 3), row and column
#: norms (2, N + 3), a triangular factor (3, 3).
Solver = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
