"""The Pythons the package claims: pyproject, the README and CI say the same."""

from __future__ import annotations

import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).parent.parent


def test_the_oldest_python_is_claimed_alike_everywhere() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    oldest = re.fullmatch(r">=\s*(3\.\d+)", project["requires-python"])
    assert oldest is not None
    version = oldest.group(1)
    assert f"Programming Language :: Python :: {version}" in project["classifiers"]
    assert f"(Python {version} or newer)" in (ROOT / "README.md").read_text()
    assert f"OLDEST={version}" in (ROOT / ".ci" / "run").read_text()
    # Below 3.11 tomllib is missing: its backport must be a dependency there.
    if tuple(map(int, version.split("."))) < (3, 11):
        assert any(d.startswith("tomli") and "3.11" in d for d in project["dependencies"])


def test_the_readme_test_command_is_the_one_ci_runs() -> None:
    readme = (ROOT / "README.md").read_text()
    command = "python -m pip install '.[test]' && python -m pytest -n auto"
    assert command in readme
    assert command in (ROOT / ".ci" / "run").read_text()
