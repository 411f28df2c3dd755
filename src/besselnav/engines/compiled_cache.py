"""Keeps numba's on-disk cache of compiled code in step with the sources it was compiled from.

numba stamps each cached function with its own file's modification time only.  A compiled
function that inlines functions or reads constants from other files would stay cached with the
old code after an edit there.  :func:`drop_stale` compares a digest of all the sources a cache
depends on with the one stored beside it, and on a difference drops the cache (recompiled on
first use).  An installed, unedited package pays one hash of a few files.  The batch kernel
(:mod:`.batch._cache`) and the sampled engine's compiled loop (:mod:`.stepwise`) use it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path


def drop_stale(sources: Sequence[Path], cache: Path, stamp: str, prefix: str = "") -> None:
    """Delete the cache files ``cache/<prefix>*.nbi``/``.nbc`` if any of ``sources`` changed
    since the digest in ``cache/<stamp>`` was written (and write the new digest)."""
    digest = hashlib.sha256(b"".join(path.read_bytes() for path in sources)).hexdigest()
    marker = cache / stamp
    try:
        if marker.read_text() == digest:
            return
    except OSError:
        pass  # no stamp yet: whatever is cached may predate it
    try:
        cache.mkdir(exist_ok=True)
        for path in [*cache.glob(f"{prefix}*.nbi"), *cache.glob(f"{prefix}*.nbc")]:
            path.unlink(missing_ok=True)
        marker.write_text(digest)
    except OSError:
        # A read-only install: numba caches elsewhere (NUMBA_CACHE_DIR), and sources there
        # change only with a reinstall, which numba's own stamps see.
        pass
