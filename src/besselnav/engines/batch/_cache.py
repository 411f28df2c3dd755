"""Keeps numba's on-disk cache of the kernel in step with the kernel's sources.

numba stamps each cached function with its own file's modification time only.  The kernel's
functions inline functions and read constants from the other kernel files and from
:mod:`besselnav.core.rules` (and the statuses it reads, :mod:`besselnav.core.statuses`), so an
edit there would leave the functions of the unchanged
files cached with the old code.  Before the kernel is imported, a digest of all those sources
is compared with the one stored beside the cache, and on a difference the cache is dropped
(and recompiled on first use).  An installed, unedited package pays one hash of a few files.
"""

from __future__ import annotations

from pathlib import Path

from ..compiled_cache import drop_stale

_HERE = Path(__file__).resolve().parent
_STAMP = "kernel-sources.sha256"
_NOT_COMPILED = ("__init__.py", "_cache.py")  # plain Python: editing them keeps the cache


def drop_stale_cache() -> None:
    """Delete the cached kernel if any of its sources changed since it was compiled."""
    compiled = [p for p in sorted(_HERE.glob("*.py")) if p.name not in _NOT_COMPILED]
    core = _HERE.parent.parent / "core"
    sources = [*compiled, core / "rules.py", core / "statuses.py"]
    drop_stale(sources, _HERE / "__pycache__", _STAMP)


drop_stale_cache()
