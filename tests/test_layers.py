"""The layers' contract (pyproject.toml, ``[tool.importlinter]``; docs/architecture.md): kept by the
package, and broken, as it must be, by a copy of it whose core imports an engine."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _lint(root: Path, source: Path) -> subprocess.CompletedProcess[str]:
    """``lint-imports`` with the project's contract, on the package under ``source``."""
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.skip("import-linter is not installed (the test extra installs it)")
    return subprocess.run(
        [lint, "--config", str(root / "pyproject.toml"), "--no-cache"],
        capture_output=True,
        text=True,
        cwd=root,
        env={"PYTHONPATH": str(source), "PATH": str(Path(sys.executable).parent)},
        timeout=300,
        check=False,
    )


def test_the_package_keeps_its_layers() -> None:
    done = _lint(ROOT, ROOT / "src")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Contracts: 2 kept, 0 broken." in done.stdout


def test_a_core_module_importing_an_engine_breaks_the_contract(tmp_path: Path) -> None:
    shutil.copytree(ROOT / "src" / "besselnav", tmp_path / "src" / "besselnav")
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    basis = tmp_path / "src" / "besselnav" / "core" / "basis.py"
    basis.write_text(basis.read_text() + "\nfrom ..engines import simulate  # an upward import\n")
    done = _lint(tmp_path, tmp_path / "src")
    assert done.returncode != 0
    assert "Each layer imports only the layers below it BROKEN" in done.stdout
    assert "besselnav.core.basis -> besselnav.engines" in done.stdout
