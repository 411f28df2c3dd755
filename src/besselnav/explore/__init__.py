"""``besselnav explore``: drag the start, the goal and the regions and see the path recomputed.

A local server (:mod:`besselnav.explore.server`, the standard library's ``http.server`` on the
loopback address) and one page shipped in ``static/`` (plain JavaScript and SVG, nothing fetched
from anywhere else, no build step).  The page holds a scenario file's tables; every edit posts
them, the server reads them with the scenario file's reader and answers with the run of
:func:`besselnav.simulate` (:mod:`besselnav.explore.scene`).  See ``docs/explore.md``.
"""

from .scene import SceneError
from .server import MAX_BODY_BYTES, ExploreServer

__all__ = ["MAX_BODY_BYTES", "ExploreServer", "SceneError"]
