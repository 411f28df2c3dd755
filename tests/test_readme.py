"""The README as a new user reads it: every command it shows runs, its Python example prints what
it says it prints, its figure is drawn by the script it names, and its table of commands is the
command line's.

What "runs" means for each kind of command the README shows:

- ``besselnav ...`` (in a code block or inline): run here, in a fresh directory, exit code 0;
- the Quick start's installs and test command: the test command is the one CI runs
  (``.ci/run``), which installs the test extra first; the docs build likewise;
- the rows of the table of commands are usage forms with placeholders (``SCENARIO``, ``--out
  DIR``): each command exists and each option and placeholder is its parser's.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import shlex
from pathlib import Path

import pytest

from helpers import run_in_process

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()
CI = (ROOT / ".ci" / "run").read_text()
INSTALL = "python -m pip install ."
TEST_COMMAND = "python -m pip install '.[test]' && python -m pytest -n auto"
DOCS_COMMAND = "python -m pip install '.[docs]' && sphinx-build -W docs docs/_build/html"
FIGURE_COMMAND = "python docs/figures/readme_figure.py"


def code_blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, re.MULTILINE | re.DOTALL)


def table_rows() -> list[str]:
    """The first cell of each row of the table of commands (a code span)."""
    section = README.split("## Commands", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"^\| `([^`]+)` \|", section, re.MULTILINE)


def inline_commands() -> list[str]:
    """The code spans outside code blocks and the table that a shell would run."""
    prose = re.sub(r"^```.*?^```", "", README, flags=re.MULTILINE | re.DOTALL)
    prose = "\n".join(line for line in prose.splitlines() if not line.startswith("|"))
    spans = re.findall(r"`([^`\n]+)`", prose)
    return [s for s in spans if s.split()[0] in ("besselnav", "python", "pip", "sphinx-build")]


def test_the_quick_start_is_two_commands_install_and_run_and_install_and_test() -> None:
    (block,) = code_blocks("bash")
    first, second = block.strip().splitlines()
    assert first == f"{INSTALL} && besselnav paper"
    assert second == TEST_COMMAND
    # CI runs the second exactly as written (installing the test extra into a fresh venv).
    assert TEST_COMMAND in CI


def test_every_besselnav_command_the_readme_shows_runs(tmp_path) -> None:
    shown = [
        part
        for block in code_blocks("bash")
        for line in block.strip().splitlines()
        for part in line.split(" && ")
    ]
    shown += [c for c in inline_commands() if c.startswith("besselnav ")]
    commands = [c for c in shown if c.startswith("besselnav ")]
    others = {c for c in shown if not c.startswith("besselnav ")}
    # Nothing else is shown in the blocks than the installs and the test command CI runs.
    assert others <= {INSTALL, *TEST_COMMAND.split(" && ")}, others
    assert "besselnav paper" in commands
    for n, command in enumerate(commands):
        where = tmp_path / str(n)
        where.mkdir()
        done = run_in_process(*shlex.split(command)[1:], cwd=where)
        assert done.returncode == 0, f"{command}: {done.stderr}"
        if command == "besselnav paper":
            # What the Quick start says it writes: three figures and summary.json.
            written = {p.name for p in (where / "paper-output").iterdir()}
            figures = {"fig4_approx.png", "fig5_exact.png", "fig_polynomial.png"}
            assert figures | {"summary.json"} <= written


def test_the_other_commands_it_shows_are_run_by_ci_or_below() -> None:
    others = [c for c in inline_commands() if not c.startswith("besselnav ")]
    assert sorted(others) == sorted([DOCS_COMMAND, FIGURE_COMMAND])
    # CI installs the docs extra and builds the site as the README says (quietly).
    assert re.search(
        r"^python -m pip install .*'\.\[docs\]' && sphinx-build -W .*docs docs/_build/html$",
        CI,
        re.MULTILINE,
    )


def test_the_python_example_prints_what_it_says() -> None:
    (example,) = code_blocks("python")
    lines = example.strip().splitlines()
    assert len(lines) <= 10  # the README promises a ten-line example
    said = lines[-1].rsplit("# ", 1)[1]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(example, "README.md", "exec"), {})
    # The paper's Fig. 5: one switch at the region, then the goal; the line as printed.
    assert out.getvalue().strip() == said == "converged 1 1.1e-11 m"


def test_the_figure_is_drawn_by_the_script_it_names(tmp_path) -> None:
    import matplotlib.image

    (figure,) = re.findall(r"^!\[[^\]]*\]\(([^)]+)\)", README, re.MULTILINE)
    assert figure == "docs/figures/readme.png"
    assert f"`{FIGURE_COMMAND}`" in README
    spec = importlib.util.spec_from_file_location("readme_figure", ROOT / FIGURE_COMMAND.split()[1])
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    drawn = tmp_path / "readme.png"
    script.draw(drawn)
    # The committed figure is this script's output: the same size in pixels.
    assert matplotlib.image.imread(drawn).shape == matplotlib.image.imread(ROOT / figure).shape


@pytest.mark.parametrize("usage", table_rows())
def test_each_row_of_the_table_of_commands_is_the_parsers(usage) -> None:
    words = shlex.split(usage.replace("[", " ").replace("]", " "))
    assert words[0] == "besselnav"
    if words[1] == "--version":
        assert run_in_process("--version").stdout.startswith("besselnav ")
        return
    done = run_in_process(words[1], "--help")
    assert done.returncode == 0, done.stderr
    usage_line = " ".join(done.stdout.split("\n\n", 1)[0].split())
    for word in words[2:]:
        if word == "...":
            continue
        if word.startswith("--"):
            assert re.search(rf"{re.escape(word)}\b", done.stdout), (usage, word)
        else:
            assert word.isupper() and word in usage_line, (usage, word, usage_line)


def test_the_table_names_every_command() -> None:
    from besselnav import cli

    parser = cli._parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    listed = {shlex.split(row)[1] for row in table_rows()}
    assert set(commands.choices) | {"--version"} == listed
