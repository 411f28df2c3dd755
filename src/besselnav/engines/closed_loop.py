"""Gone: the sampled engine's closed loop was split by the one-loop redesign (issue #23).  The
disturbances are :class:`besselnav.loop.Disturbed`, the position fixes
:class:`besselnav.loop.PositionReader`, the re-fit
:class:`besselnav.controllers.fitted.FittedBessel` (``ClosedLoop`` raises saying so; ``LISTED``
warns)."""

from .._moved import moved

__getattr__ = moved(__name__, {"LISTED": "besselnav.loop.plants"})
