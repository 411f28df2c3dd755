"""The documents around the code: the dated performance page and the script that writes it, the
licence, the citation, the changelog, the version the command line reports, and the mutation
log that ``tools/mutate.py`` reads."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest
import yaml  # PyYAML, which dask (the test extra) requires

import besselnav
from helpers import run_in_process

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).parent.parent
PAPER_TITLE = "Unicycle Robot's Navigation Control with Obstacle Avoidance and Asymptotic Stability"


def load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench_run() -> ModuleType:
    return load(ROOT / "benchmarks" / "run.py", "bench_run")


def test_the_performance_page_is_what_run_py_wrote_from_its_results(bench_run) -> None:
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    page = (ROOT / "docs" / "performance.md").read_text()
    assert bench_run.section(results) in page
    # When, where and how: the date, the machine and the command that measured it.
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", results["date"])
    assert results["command"].startswith("python benchmarks/run.py")
    line = f"Measured {results['date']} by `{results['command']}`, on "
    assert line + results["machine"]["processor"] in page


def test_run_py_replaces_only_its_section_of_the_page(bench_run, tmp_path) -> None:
    results = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    begin, end = bench_run.MARKERS
    page = tmp_path / "performance.md"
    page.write_text(f"# Before\n\n{begin}\nold numbers\n{end}\n\n## After\n\nkept\n")
    bench_run.write_page(results, page)
    text = page.read_text()
    assert "old numbers" not in text
    assert text == f"# Before\n\n{bench_run.section(results)}\n\n## After\n\nkept\n"
    # A page without the markers is refused, unchanged, rather than overwritten.
    page.write_text("# Hand-written\n")
    with pytest.raises(SystemExit, match="markers"):
        bench_run.write_page(results, page)
    assert page.read_text() == "# Hand-written\n"


def test_the_licence_is_apache_2_and_the_metadata_says_so() -> None:
    licence = (ROOT / "LICENSE").read_text()
    assert "Apache License" in licence and "Version 2.0, January 2004" in licence
    assert "END OF TERMS AND CONDITIONS" in licence
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "Apache-2.0"
    assert project["license-files"] == ["LICENSE"]


def test_the_citation_cites_the_software_and_the_paper() -> None:
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == besselnav.__version__
    assert cff["license"] == "Apache-2.0"
    paper = cff["preferred-citation"]
    assert paper["type"] == "article" and paper["year"] == 2024
    assert paper["title"] == PAPER_TITLE
    assert [a["family-names"] for a in paper["authors"]] == ["Roteta Lannes", "Garcia"]
    # The package cites the same paper by the same title.
    assert PAPER_TITLE in (besselnav.__doc__ or "")


def test_the_changelog_has_the_version_and_what_is_unreleased() -> None:
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog
    assert f"## [{besselnav.__version__}]" in changelog


def test_version_is_the_installed_distributions() -> None:
    done = run_in_process("--version")
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout == f"besselnav {importlib.metadata.version('besselnav')}\n"


def test_the_mutation_log_is_where_the_tool_reads_its_equivalents() -> None:
    mutate = load(ROOT / "tools" / "mutate.py", "mutate_tool")
    assert mutate.DOCS == ROOT / "docs" / "dev" / "mutation-log.md"
    # The table of equivalent survivors moved with the log, every row of it.
    assert len(mutate.documented_equivalents()) >= 196
    testing = (ROOT / "docs" / "testing.md").read_text()
    assert "dev/mutation-log.md" in testing
    assert "## Equivalent survivors" not in testing


def undocumented() -> list[str]:
    """What the API reference would show bare (docs/api.rst: every public module's page, with
    its public functions and classes and their public methods and properties, as autodoc's
    ``members`` lists them): each public module, top-level function or class, and method of
    such a class, without a docstring.  Overloads and property setters share their function's."""
    import ast

    def shared(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> bool:
        names = {getattr(d, "id", getattr(d, "attr", None)) for d in node.decorator_list}
        return bool(names & {"overload", "setter", "deleter"})

    def public(node: ast.stmt) -> bool:
        kinds = ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef
        return isinstance(node, kinds) and not node.name.startswith("_")

    missing = []
    for path in sorted((ROOT / "src" / "besselnav").rglob("*.py")):
        parts = path.relative_to(ROOT / "src").with_suffix("").parts
        if any(p.startswith("_") and p != "__init__" for p in parts):
            continue
        tree = ast.parse(path.read_text())
        module = ".".join(p for p in parts if p != "__init__")
        if not ast.get_docstring(tree):
            missing.append(module)
        for node in filter(public, tree.body):
            assert isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
            if isinstance(node, ast.ClassDef):
                for member in filter(public, node.body):
                    assert isinstance(member, ast.FunctionDef | ast.AsyncFunctionDef)
                    if not shared(member) and not ast.get_docstring(member):
                        missing.append(f"{module}.{node.name}.{member.name}")
            if not shared(node) and not ast.get_docstring(node):
                missing.append(f"{module}.{node.name}")
    return [name.removeprefix("besselnav.") for name in missing]


def test_every_public_module_function_class_and_method_has_a_docstring() -> None:
    """A module, function, class, method or property of the API reference without a docstring
    would be a bare signature there (or, a member, left out)."""
    assert undocumented() == []


def test_importing_the_main_module_runs_nothing(monkeypatch) -> None:
    """Sphinx's autosummary imports every module of the package, ``besselnav.__main__`` too,
    with sphinx-build's own arguments in ``sys.argv``: the command line must not start."""
    import importlib

    monkeypatch.setattr(sys, "argv", ["sphinx-build", "-W", "docs", "docs/_build/html"])
    monkeypatch.delitem(sys.modules, "besselnav.__main__", raising=False)
    importlib.import_module("besselnav.__main__")  # no SystemExit
