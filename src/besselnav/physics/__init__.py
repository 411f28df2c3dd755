"""Physics plants: robots with mass, wheels, friction and contacts, moved by MuJoCo.

:class:`MujocoPlant` (:mod:`.plant`) is a plant of the loop (:class:`besselnav.loop.Plant`),
registered as ``"mujoco"`` in :data:`besselnav.loop.PLANTS` when this package is imported; the
robots it moves are :data:`ROBOTS` (:mod:`.robots`, their MJCF models under ``models/``); the
world's regions become its static geometry (:mod:`.world`); its sensors (:mod:`.sensors`) read the
wheel encoders and the gyro.  ``docs/physics.md`` says what is modelled and what was measured.

MuJoCo is an optional dependency (the ``physics`` extra): importing this package does not load
it; building a plant does, through :func:`require`, which refuses in one line naming the extra.
"""

from __future__ import annotations

from types import ModuleType

from .. import _validation as check
from ..loop.plants import PLANTS

#: How the physics plant's dependency is installed, from an index and from a checkout.
PHYSICS_EXTRA = "pip install 'besselnav[physics]' (from a checkout: pip install '.[physics]')"


def require() -> ModuleType:
    """The ``mujoco`` module; a ParameterError naming the ``physics`` extra if it is missing."""
    try:
        import mujoco
    except ImportError:  # the physics extra is not installed
        raise check.ParameterError(
            "plant", f"the mujoco plant needs MuJoCo: {PHYSICS_EXTRA}"
        ) from None
    module: ModuleType = mujoco
    return module


def _mujoco_plant(*args: object, **options: object) -> object:
    from .plant import MujocoPlant

    return MujocoPlant(*args, **options)  # type: ignore[arg-type]


PLANTS.setdefault("mujoco", _mujoco_plant)  # type: ignore[arg-type]

from .robots import (  # noqa: E402
    JACKAL,
    PLANT_NAMES,
    ROBOTS,
    TURTLEBOT3,
    PlantSettings,
    RobotModel,
)

__all__ = [
    "JACKAL",
    "PHYSICS_EXTRA",
    "PLANTS",
    "PLANT_NAMES",
    "ROBOTS",
    "TURTLEBOT3",
    "PlantSettings",
    "RobotModel",
    "require",
]
