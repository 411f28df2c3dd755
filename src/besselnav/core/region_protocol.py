"""What the package asks of an avoidance region, and the table of shapes scenario files name.

:class:`Region` is the protocol every region follows: its signed clearance (1-Lipschitz, see
:mod:`besselnav.core.obstacles`), its frame change, its growth, and what figures,
``besselnav check`` and scenario files read of it.  :class:`Shape` gives a class the parts that
follow from its ``SHAPE`` and ``PARAMETERS`` alone; :data:`SHAPES` and :func:`register_shape`
are the one table from a scenario file's ``shape`` to a class.

Apart from the shapes themselves (:mod:`besselnav.core.obstacles`, :mod:`.polygon`) so that a
new shape (``docs/extending.md``) reads here all it must provide and nothing of the package's own
shapes, and so that the shapes' modules import this one, not each other.  Every name here is
importable from :mod:`besselnav.core.obstacles` too, its home before the split.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, Literal, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .basis import FloatArray
from .frames import Goal

#: ``(x_min, x_max, y_min, y_max)``, m.
Bounds = tuple[float, float, float, float]

#: How a scenario file gives each parameter of a region's constructor: ``"number"`` (a float),
#: ``"point"`` (an ``[x, y]`` pair) or ``"points"`` (a list of pairs).
ParameterKind = Literal["number", "point", "points"]


@runtime_checkable
class Region(Protocol):
    """An avoidance region, described by its signed clearance.

    Everything the package asks of a region is here, so that a new shape is one class (see
    ``docs/extending.md``): the engines need only :meth:`clearance` (1-Lipschitz) and
    :meth:`in_goal_frame`; scenario files read ``SHAPE`` and ``PARAMETERS`` (register the class
    with :func:`register_shape`); plots ask :meth:`bounds` and :meth:`outline`; ``check``
    prints :meth:`describe`; the benchmark grows regions by the robot's radius
    (:meth:`grown`).  :class:`Shape` gives the last four from ``SHAPE`` and ``PARAMETERS``.
    """

    #: The value of ``shape`` in scenario files and summaries.
    SHAPE: ClassVar[str]
    #: The constructor's parameters (all keyword arguments), as a scenario file gives them.
    PARAMETERS: ClassVar[Mapping[str, ParameterKind]]

    def clearance(self, points: ArrayLike) -> FloatArray:
        """Signed distance (m) from points ``(..., 2)`` to the boundary; negative inside."""
        ...

    def in_goal_frame(self, goal: Goal) -> Region:
        """The same region expressed in ``goal``'s frame."""
        ...

    def grown(self, by: float) -> Region:
        """The region whose boundary lies ``by`` (m, ``>= 0``) farther out."""
        ...

    def bounds(self) -> Bounds | None:
        """The box holding the region, or None for an unbounded one (a wall)."""
        ...

    def outline(self, reach: float) -> FloatArray | None:
        """Points ``(n, 2)`` of the shape within its margin, for figures: closed (first point
        repeated last) for a bounded shape, a line ``reach`` m long either way for a wall; None
        when the clearance's zero level set is all there is to draw (a circle)."""
        ...

    def describe(self) -> str:
        """One line for people (``besselnav check``)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """``{"shape": SHAPE, parameter: value, ...}``: what a scenario file would hold."""
        ...


class Shape:
    """Defaults for a :class:`Region` from its ``SHAPE`` and ``PARAMETERS``: its dictionary, its
    description, no outline and no bounds.  Subclass it (with the dataclass or not) and write
    the geometry: ``clearance``, ``in_goal_frame``, ``grown`` and, if bounded, ``bounds``."""

    __slots__ = ()
    SHAPE: ClassVar[str]
    PARAMETERS: ClassVar[Mapping[str, ParameterKind]]

    def to_dict(self) -> dict[str, Any]:
        """``{"shape": SHAPE, parameter: value, ...}`` for every name of ``PARAMETERS``, arrays
        and tuples as lists: what a scenario file would hold."""
        values = {name: getattr(self, name) for name in self.PARAMETERS}
        return {"shape": self.SHAPE, **{k: _plain(v) for k, v in values.items()}}

    def describe(self) -> str:
        """One line for people: the shape's name and its parameters (``besselnav check``)."""
        values = self.to_dict()
        del values["shape"]
        return f"{self.SHAPE} " + ", ".join(f"{k} {_short(v)}" for k, v in values.items())

    def bounds(self) -> Bounds | None:
        """None: unbounded unless a subclass says otherwise."""
        return None

    def outline(self, reach: float) -> FloatArray | None:
        """None: nothing to draw but the clearance's zero level set unless a subclass says
        otherwise."""
        return None


R = TypeVar("R", bound=Region)

#: Region classes by their ``SHAPE``: what scenario files can name.
SHAPES: dict[str, type[Region]] = {}


def register_shape(cls: type[R]) -> type[R]:
    """Make ``cls`` readable from scenario files under ``shape = cls.SHAPE`` (a decorator).

    Its ``PARAMETERS`` say how the file gives each constructor argument; those with a default
    in the constructor are optional in the file.
    """
    if not isinstance(getattr(cls, "SHAPE", None), str) or not cls.SHAPE:
        raise TypeError(f"{cls.__name__}: a region class needs a SHAPE name")
    if cls.SHAPE in SHAPES and SHAPES[cls.SHAPE] is not cls:
        raise ValueError(f"shape {cls.SHAPE!r} is already {SHAPES[cls.SHAPE].__name__}")
    SHAPES[cls.SHAPE] = cls
    return cls


def _plain(value: Any) -> Any:
    """A value as JSON holds it: arrays and tuples become lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def _short(value: Any) -> str:
    if isinstance(value, list) and value and isinstance(value[0], list):
        return f"of {len(value)} points"
    if isinstance(value, list):
        return "(" + ", ".join(f"{v:.3g}" for v in value) + ")"
    return f"{value:g}"
