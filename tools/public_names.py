"""The public names a revision of the package defined, module by module, as JSON: what an import
of that revision could reach, for ``tests/test_moved_names.py`` to hold the package to.

A module's public names are those in its ``__all__`` and those its top level defines (a
function, a class or an assignment, not starting with ``_``); names it imported are not its own.
The revision is read from git (``git show REV:path``), so the package need not be installed at it::

    python tools/public_names.py 51edcc1 > tests/fixtures/public-names-before-redesign.json
"""

from __future__ import annotations

import argparse
import ast
import json
import subprocess
import sys

PACKAGE = "src/besselnav"


def _git(*args: str) -> str:
    return subprocess.run(("git", *args), check=True, capture_output=True, text=True).stdout


def module_name(path: str) -> str:
    """``src/besselnav/engines/batch/__init__.py`` is ``besselnav.engines.batch``."""
    parts = path.removeprefix("src/").removesuffix(".py").split("/")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def public_names(source: str) -> list[str]:
    """The names a module's top level defines, and its ``__all__``, without private ones."""
    names: set[str] = set()
    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        if not isinstance(node, ast.Assign | ast.AnnAssign):
            continue
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        for target in targets:
            if isinstance(target, ast.Name):
                names.add(target.id)
                if target.id == "__all__" and isinstance(node.value, ast.List | ast.Tuple):
                    names.update(
                        e.value
                        for e in node.value.elts
                        if isinstance(e, ast.Constant) and isinstance(e.value, str)
                    )
    return sorted(n for n in names if not n.startswith("_"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("revision")
    args = parser.parse_args(argv)
    files = _git("ls-tree", "-r", "--name-only", args.revision, PACKAGE).split()
    modules = {}
    for path in sorted(f for f in files if f.endswith(".py")):
        name = module_name(path)
        if any(part.startswith("_") and part != "__init__" for part in name.split(".")):
            continue  # a private module: not the package's public surface
        modules[name] = public_names(_git("show", f"{args.revision}:{path}"))
    json.dump(modules, sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
