"""Names that moved: the old module path, or the old name, keeps working with a DeprecationWarning
naming the new place.

:data:`MOVED_MODULES` maps every module path the package once had to where its contents are
now; :class:`_MovedModules`, on ``sys.meta_path`` from ``import besselnav`` on, answers an import
of an old path with the new module (``from besselnav.batch import simulate_batch`` is
``besselnav.engines.batch``'s).  :func:`moved` is the same for single names a module gave up, and
:data:`GONE` says what replaced a name that has no one successor.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from collections.abc import Callable, Mapping, Sequence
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


#: Names that have no one successor: ``"module.name"`` -> what replaced it (an access raises
#: AttributeError saying so).
GONE: dict[str, str] = {
    "besselnav.engines.closed_loop.ClosedLoop": (
        "the one-loop redesign split it: the disturbances are besselnav.loop.Disturbed, the "
        "position fixes besselnav.loop.PositionReader, the re-fit "
        "besselnav.controllers.fitted.FittedBessel"
    ),
    "besselnav.bench.sensing.Sensing": (
        "a controller is given besselnav.loop.Readings now (the distance reading is "
        ".distance, the pose .pose, the regions in range .surroundings)"
    ),
    "besselnav.cli.commands.COMPILING": (
        "the sweep's kernel stage is named by besselnav.cli.commands.KERNEL_STAGES"
    ),
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Answers an import of an old module path with the module now holding its contents."""

    def __init__(self) -> None:
        # The new module's own spec, put back after the import machinery gave it the old one.
        self._specs: dict[str, importlib.machinery.ModuleSpec | None] = {}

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
        module = importlib.import_module(new)
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        """The module is the new one, already run: only its own spec is put back (the import
        machinery set ``__spec__`` to the old path's)."""
        old = module.__spec__.name if module.__spec__ is not None else ""
        if old in self._specs:
            module.__spec__ = self._specs.pop(old)


def install() -> None:
    """Put the finder of old module paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
        sys.meta_path.append(_MovedModules())


def moved(old: str, routes: Mapping[str, str], rest: str | None = None) -> Callable[[str], Any]:
    """A module ``__getattr__`` for module ``old``: each name of ``routes`` comes from the module
    it names, any other public name from module ``rest`` (None: no other), with a
    DeprecationWarning that it moved there; a name in :data:`GONE` raises AttributeError saying
    what replaced it."""

    def __getattr__(name: str) -> Any:
        if f"{old}.{name}" in GONE:
            raise AttributeError(f"{old}.{name} is gone: {GONE[f'{old}.{name}']}")
        new = routes.get(name, rest if not name.startswith("_") else None)
        if new is None or not hasattr(importlib.import_module(new), name):
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        warnings.warn(
            f"{old}.{name} moved to {new}.{name}; import it from there",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(new), name)

    return __getattr__
