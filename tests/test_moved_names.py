"""Every module path and name the package once had keeps working, with a DeprecationWarning that
names where it is now (``besselnav._moved``): ``from besselnav.batch import simulate_batch``, the
flat layout's modules, and what the one-loop redesign moved."""

from __future__ import annotations

import importlib
import importlib.util
import json
import sys
import warnings
from pathlib import Path

import pytest

import besselnav
from besselnav._moved import GONE, MOVED_MODULES


@pytest.mark.parametrize(("old", "new"), sorted(MOVED_MODULES.items()))
def test_an_old_module_path_is_the_new_module_with_a_warning(old: str, new: str) -> None:
    sys.modules.pop(old, None)  # an earlier import of the old path would answer without a word
    with pytest.warns(DeprecationWarning, match=rf"^{old} moved to {new}; import it from there$"):
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    sys.modules.pop(old, None)


def test_the_readmes_old_batch_import() -> None:
    sys.modules.pop("besselnav.batch", None)
    with pytest.warns(DeprecationWarning, match="besselnav.batch moved to besselnav.engines.batch"):
        from besselnav.batch import simulate_batch
    from besselnav.engines.batch import simulate_batch as now

    assert simulate_batch is now


@pytest.mark.parametrize(
    ("old", "name", "new"),
    [
        ("besselnav.engines.boundary", "BoundaryRule", "besselnav.avoidance.boundary"),
        ("besselnav.engines.boundary", "Rule", "besselnav.avoidance.boundary"),
        ("besselnav.engines.boundary", "rule_for", "besselnav.engines.modes"),
        (
            "besselnav.bench.controllers.bessel_planned",
            "corrected_to",
            "besselnav.controllers.planned",
        ),
        (
            "besselnav.bench.controllers.bessel_planned",
            "BesselPlanned",
            "besselnav.bench.controllers",
        ),
        (
            "besselnav.bench.controllers.bessel_guarded",
            "BesselGuarded",
            "besselnav.bench.controllers",
        ),
        (
            "besselnav.bench.controllers.bessel_guarded",
            "SPREAD_GROWTH",
            "besselnav.controllers.sensed",
        ),
    ],
)
def test_an_old_name_of_a_module_that_gave_it_up_warns(old: str, name: str, new: str) -> None:
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"^{old}\.{name} moved to {new}\.{name}"):
        value = getattr(module, name)
    assert value is getattr(importlib.import_module(new), name)
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        module.nothing  # noqa: B018


def test_the_public_api_is_where_it_was() -> None:
    from besselnav.engines.batch import simulate_batch

    for name in ("simulate", "Scenario", "BesselController", "Circle", "Polygon", "Wall"):
        assert hasattr(besselnav, name)
    assert set(besselnav.engines.ENGINES) == {"analytic", "ode", "sampled"}
    assert callable(simulate_batch)


_BEFORE = json.loads(
    (Path(__file__).parent / "fixtures" / "public-names-before-redesign.json").read_text()
)


@pytest.mark.parametrize("old", sorted(_BEFORE))
def test_every_public_name_before_the_redesign_is_still_reachable(old: str) -> None:
    """Every module of the package before the one-loop redesign (the fixture:
    ``python tools/public_names.py 51edcc1``) still imports, and each of its public names is
    reachable from it (with a DeprecationWarning where it moved) or raises saying what replaced
    it (``besselnav._moved.GONE``)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = importlib.import_module(old)
        for name in _BEFORE[old]:
            if f"{old}.{name}" in GONE:
                with pytest.raises(AttributeError, match=rf"{old}\.{name} is gone: "):
                    getattr(module, name)
            else:
                assert hasattr(module, name), f"{old}.{name}"


@pytest.mark.parametrize(("old", "new"), sorted(MOVED_MODULES.items()))
def test_an_old_module_path_leaves_the_new_modules_spec_as_it_was(old: str, new: str) -> None:
    """An import of the old path does not leave the new module named by it: a relative import
    inside the new module would warn that ``__package__ != __spec__.parent``."""
    sys.modules.pop(old, None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = importlib.import_module(old)
    assert module.__spec__ is not None and module.__spec__.name == new
    spec = importlib.util.find_spec(new)
    assert spec is not None and spec.name == new
    sys.modules.pop(old, None)


#: Names a module held before it was split for size, and the module that holds them now.
_SPLIT = {
    "besselnav.core.obstacles": {
        "besselnav.core.region_protocol": (
            "SHAPES",
            "Bounds",
            "ParameterKind",
            "R",
            "Region",
            "Shape",
            "register_shape",
        ),
        "besselnav.core.polygon": ("Polygon",),
    },
    "besselnav.loop.run": {
        "besselnav.loop.settings": (
            "DELAY_ROUNDING",
            "REPORT_TOLERANCE",
            "Latency",
            "LoopSettings",
            "check_latency",
            "delay_samples",
        ),
    },
    "besselnav.engines.stepped_run": {"besselnav.engines.sampled_bessel": ("SampledBessel",)},
}


@pytest.mark.parametrize(
    ("old", "name", "new"),
    [
        (old, name, new)
        for old, homes in _SPLIT.items()
        for new, names in homes.items()
        for name in names
    ],
)
def test_a_module_split_for_size_still_gives_every_name_it_held(
    old: str, name: str, new: str
) -> None:
    """The old module stays a home of the names it gave up (the package's own code imports
    them from there): the very object of the new module, and no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)
