"""Names that moved: the old module path, or the old name, keeps working with a DeprecationWarning
naming the new place.

:data:`MOVED_MODULES` maps every module path the package once had to where its contents are
now; :class:`_MovedModules`, on ``sys.meta_path`` from ``import besselnav`` on, answers an import
of an old path with the new module (``from besselnav.batch import simulate_batch`` is
``besselnav.engines.batch``'s).  :func:`moved` is the same for single names a module gave up.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import Any

#: Old module path -> new module path.
MOVED_MODULES: dict[str, str] = {
    # The flat layout before the packages (core, engines, studies, io, plots, cli).
    "besselnav.basis": "besselnav.core.basis",
    "besselnav.controller": "besselnav.core.controller",
    "besselnav.drive": "besselnav.core.drive",
    "besselnav.frames": "besselnav.core.frames",
    "besselnav.hits": "besselnav.core.hits",
    "besselnav.obstacles": "besselnav.core.obstacles",
    "besselnav.polynomial": "besselnav.core.polynomial",
    "besselnav.sensors": "besselnav.core.sensors",
    "besselnav.switching": "besselnav.core.switching",
    "besselnav.batch": "besselnav.engines.batch",
    "besselnav.segment_kernel": "besselnav.engines.batch.hybrid",
    "besselnav.comparison": "besselnav.studies.comparison",
    "besselnav.paper": "besselnav.studies.paper",
    "besselnav.rate_study": "besselnav.studies.rate_study",
    "besselnav.sweep": "besselnav.studies.sweep",
    "besselnav.output": "besselnav.io.output",
    "besselnav.scenario_file": "besselnav.io.scenario_file",
    "besselnav.plotting": "besselnav.plots.trajectory",
    "besselnav.plot_style": "besselnav.plots.style",
    "besselnav.animation": "besselnav.plots.animation",
    "besselnav.comparison_plots": "besselnav.plots.comparison",
    "besselnav.hardware_plots": "besselnav.plots.hardware",
    "besselnav.sweep_plots": "besselnav.plots.sweep",
    "besselnav.bench_plots": "besselnav.plots.bench",
    "besselnav.cli_bench": "besselnav.cli.bench",
    "besselnav.cli_export": "besselnav.cli.export",
    # The one-loop redesign (issue #23).
    "besselnav.engines.rules": "besselnav.core.rules",
    "besselnav.engines.contact": "besselnav.avoidance.contact",
    "besselnav.engines.guarded": "besselnav.avoidance.guarded",
    "besselnav.engines.arcs": "besselnav.loop.collision",
    "besselnav.bench.sensed": "besselnav.avoidance.sensed_map",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Answers an import of an old module path with the module now holding its contents."""

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: types.ModuleType | None = None,
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED_MODULES:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = MOVED_MODULES[spec.name]
        warnings.warn(
            f"{spec.name} moved to {new}; import it from there", DeprecationWarning, stacklevel=2
        )
        return importlib.import_module(new)

    def exec_module(self, module: types.ModuleType) -> None:
        """The module is the new one, already run."""


def install() -> None:
    """Put the finder of old module paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
        sys.meta_path.append(_MovedModules())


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
