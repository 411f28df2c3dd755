"""Names that moved: the old module keeps them, with a DeprecationWarning naming the new place."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Iterable
from typing import Any


def moved(old: str, new: str, names: Iterable[str] | None = None) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``old`` that gives each of ``names`` (default: every public
    name) from module ``new``, warning (DeprecationWarning) that it moved there."""
    if names is None:
        names = [n for n in vars(importlib.import_module(new)) if not n.startswith("_")]
    known = frozenset(names)

    def __getattr__(name: str) -> Any:
        if name not in known:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        warnings.warn(
            f"{old}.{name} moved to {new}.{name}; import it from there",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(new), name)

    return __getattr__
