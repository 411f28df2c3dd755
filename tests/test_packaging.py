"""The Pythons the package claims: pyproject, the README and CI say the same."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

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


@pytest.mark.skipif(
    not os.environ.get("BESSELNAV_SLOW"),
    reason="a wheel and a fresh environment, about two minutes; BESSELNAV_SLOW=1 runs it",
)
def test_a_wheel_built_from_the_checkout_runs_its_examples_and_bench_elsewhere(tmp_path) -> None:
    """`pip wheel .` from a copy of the checkout, installed alone into a fresh environment, and
    the commands that name the examples run from a directory that has none; so does `bench`
    with polar-cbf (its QP solver is a default dependency)."""
    source = tmp_path / "checkout"
    kept = {".git", ".ci-venv", ".ci-venv-oldest", ".venv", "build", "dist", "__pycache__"}
    shutil.copytree(ROOT, source, symlinks=True, ignore=lambda _d, names: kept & set(names))
    python = sys.executable

    def run(*args: str, cwd: Path = tmp_path) -> subprocess.CompletedProcess[str]:
        done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout + done.stderr
        return done

    run(python, "-m", "pip", "wheel", "--no-deps", "-q", ".", "-w", "dist", cwd=source)
    (wheel,) = (source / "dist").glob("besselnav-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        shipped = {Path(n).name for n in archive.namelist() if n.startswith("besselnav/examples/")}
        page = {n for n in archive.namelist() if n.startswith("besselnav/explore/static/")}
    assert shipped == {p.name for p in (ROOT / "examples").glob("*.toml")}
    # besselnav explore's page ships in the package: nothing is fetched at run time.
    static = ROOT / "src" / "besselnav" / "explore" / "static"
    assert page == {f"besselnav/explore/static/{p.name}" for p in static.iterdir()}
    venv = tmp_path / "venv"
    run(python, "-m", "venv", str(venv))
    run(str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    besselnav = str(venv / "bin" / "besselnav")
    assert "paper-diffdrive" in run(besselnav, "examples", cwd=elsewhere).stdout
    run(besselnav, "run", "paper", "--quiet", cwd=elsewhere)
    assert (elsewhere / "paper-run" / "summary.json").exists()
    checked = run(besselnav, "check", "examples/two-circles.toml", cwd=elsewhere)
    assert "valid scenario 'two-circles'" in checked.stdout
    limits = ["--time-limit", "2", "--workers", "1", "--quiet"]
    run(besselnav, "bench", "examples", "--controllers", "polar", *limits, cwd=elsewhere)
    bench = ["bench", "random-circles", "--cases", "1", "--controllers", "polar-cbf"]
    run(besselnav, *bench, *limits, "--out", "cbf", cwd=elsewhere)
