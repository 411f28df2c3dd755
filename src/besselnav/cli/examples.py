"""The example scenario files that ship with besselnav, by name, from any directory.

The package holds the files of the repository's ``examples/`` folder (package data: in the
source tree ``src/besselnav/examples`` is a link to that folder, so that there is one copy of
each file).  A command given ``SCENARIO`` reads a file of that path when there is one; otherwise
a bare name (``paper``, ``paper.toml``) is the example of that name, and so is a path
``examples/NAME.toml`` that does not exist where the command runs (the user guide's paths, outside
a checkout), with a note saying which file was read.  ``besselnav examples`` lists them and
copies them into a directory.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
from collections.abc import Callable
from importlib.resources import files
from pathlib import Path
from typing import Any

#: Where the command copies the examples unless told (so that the guide's ``examples/NAME.toml``
#: paths work from the directory above it).
DEFAULT_COPY = Path("examples")


#: Characters of an example's description in the list.
DESCRIBED = 100


class ExampleError(ValueError):
    """A scenario that is neither a file nor an example's name: one line."""


def examples_directory() -> Path:
    """The directory of the example files installed with the package."""
    return Path(str(files("besselnav").joinpath("examples")))


def example_files() -> dict[str, Path]:
    """Every example, by name (the file's stem), in alphabetical order."""
    directory = examples_directory()
    found = directory.glob("*.toml") if directory.is_dir() else []
    return {path.stem: path for path in sorted(found, key=lambda path: path.stem)}


def scenario_path(given: Path) -> Path:
    """The file a command reads for ``SCENARIO`` = ``given`` (see the module docstring).

    Raises
    ------
    ExampleError
        For a bare name that is neither a file here nor an example, with the closest name.
    """
    if given.exists():
        return given
    known = example_files()
    name = given.name[: -len(".toml")] if given.name.endswith(".toml") else given.name
    bare = given.parent == Path(".")
    if bare and name in known:
        return known[name]
    if given.parent.name == "examples" and given.suffix == ".toml" and name in known:
        print(
            f"besselnav: note: {given} is not here; reading the example of that name that "
            f"ships with besselnav ({known[name]})",
            file=sys.stderr,
        )
        return known[name]
    if bare and given.suffix in ("", ".toml"):
        close = difflib.get_close_matches(name, list(known), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ExampleError(
            f"{given}: no such file, nor an example of that name{hint}; "
            f"examples: {', '.join(known)} (besselnav examples lists them)"
        )
    return given  # a path: load_scenario names it as missing


def describe(path: Path) -> str:
    """The first sentence of the file's opening comment (what the example shows)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    # A sentence ends at a full stop before a capital ("Figs. 4" does not end one).
    end = re.search(r"\.\s+(?=[A-Z])", text)
    sentence = text if end is None else text[: end.start() + 1]
    if len(sentence) <= DESCRIBED:
        return sentence
    return sentence[: sentence.rfind(" ", 0, DESCRIBED - 3)] + " ..."


def add_parser(commands: Any, common: Callable[[argparse.ArgumentParser, str], None]) -> None:
    """Register ``examples`` with the sub-command parsers ``commands``."""
    del common  # it writes no output directory of the usual kind
    examples = commands.add_parser(
        "examples",
        help="list the example scenario files that ship with besselnav, or copy them",
        description="List the example scenarios (every command that takes SCENARIO takes their "
        "names: besselnav run paper), or copy them into DIR to edit them.",
    )
    examples.add_argument(
        "--copy",
        type=Path,
        nargs="?",
        const=DEFAULT_COPY,
        default=None,
        metavar="DIR",
        help=f"copy every example into DIR (default: ./{DEFAULT_COPY}); a file there that "
        "differs from the example is refused unless --force",
    )
    examples.add_argument(
        "--force", action="store_true", help="with --copy: overwrite files that differ"
    )
    examples.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """``besselnav examples``: list the example scenarios that ship with the package, or copy
    them (``--copy [DIR]``).

    Returns
    -------
    int
        0 when done: bad input and failures raise, and :func:`besselnav.cli.main` maps them to
    the exit codes 2 and 1.
    """
    known = example_files()
    if not known:
        raise ExampleError(f"no example files in {examples_directory()}: a broken install?")
    if args.copy is None:
        width = max(len(name) for name in known)
        for name, path in known.items():
            print(f"{name.ljust(width)}  {describe(path)}")
        print(f"({len(known)} files in {examples_directory()}; besselnav examples --copy DIR)")
        return 0
    written = copy_examples(known, args.copy, args.force)
    print(f"copied {len(written)} of {len(known)} examples to {args.copy}" + _same(written, known))
    return 0


def _same(written: list[Path], known: dict[str, Path]) -> str:
    kept = len(known) - len(written)
    return f" ({kept} already there, the same)" if kept else ""


def copy_examples(known: dict[str, Path], directory: Path, force: bool) -> list[Path]:
    """Copy ``known`` into ``directory``; files already there with the same text are left.

    Raises
    ------
    ExampleError
        When ``directory`` cannot be made or written, or holds a file of an example's name with
        other content (an edited copy) and not ``force``; nothing is written then.
    """
    if directory.exists() and not directory.is_dir():
        raise ExampleError(f"--copy: {directory} exists and is not a directory")
    texts = {name: path.read_bytes() for name, path in known.items()}
    targets = {name: directory / path.name for name, path in known.items()}
    differ = [t.name for name, t in targets.items() if t.exists() and t.read_bytes() != texts[name]]
    if differ and not force:
        raise ExampleError(
            f"--copy: {directory} holds {', '.join(differ)} with other content; choose another "
            "directory, or --force to overwrite them"
        )
    todo = [
        name for name, t in targets.items() if not (t.exists() and t.read_bytes() == texts[name])
    ]
    try:
        directory.mkdir(parents=True, exist_ok=True)
        for name in todo:
            temporary = directory / f".{targets[name].name}.{os.getpid()}.partial"
            try:
                temporary.write_bytes(texts[name])
                os.replace(temporary, targets[name])
            except BaseException:  # a full disk or an interrupt: no half-written file left
                temporary.unlink(missing_ok=True)
                raise
    except OSError as error:
        raise ExampleError(f"--copy: cannot write to {directory}: {error.strerror}") from None
    return [targets[name] for name in todo]
