"""The runs the one-loop redesign must keep: what ``tools/loop_fixtures.py`` recorded from the
code before it (``tests/fixtures/loop-runs.json``), run again now.

Each run must match its record: arrays to the bit (the runs are deterministic) and every number
of the summary to 1e-12 (relative, absolute below 1).  The record is the earlier code's output, so
this test shows that a change kept the runs, not that they are right; the rest of the suite says
that.  CI runs the paper's three runs, the sampled engine on every example file, the first cases
of the benchmark's two suites and every probe file (``tests/fixtures/loop-probes``, recorded by
the code before the redesign); ``python tools/loop_fixtures.py check
tests/fixtures/loop-runs.json`` runs all 272.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests" / "fixtures" / "loop-runs.json"
PROBES = ROOT / "tests" / "fixtures" / "loop-probes"
#: Benchmark cases of each suite run in CI (all controllers on each).
CI_BENCH_CASES = 5


def _tool() -> Any:
    spec = importlib.util.spec_from_file_location(
        "loop_fixtures", ROOT / "tools" / "loop_fixtures.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TOOL = _tool()
RECORDED: dict[str, Any] = json.loads(RECORD.read_text())
#: Runs whose record a stated change of the redesign made on purpose (recorded again since):
#: ``sampled/planned-clutter``, refused by the sampled engine before, is a planned run on it now.
#: Runs CI leaves to the tool: key -> why.
LEFT_TO_THE_TOOL: dict[str, str] = {
    "sampled/planned-clutter": "a sampled robot on planned segments at 50 Hz (36 s in Python)",
}


def _runs() -> dict[str, Any]:
    runs = dict(TOOL.paper_runs())
    runs.update(TOOL.example_runs(ROOT / "examples"))
    runs.update(TOOL.bench_runs(cases=CI_BENCH_CASES))
    runs.update(TOOL.probe_runs(PROBES))
    return runs


RUNS = _runs()


def test_the_record_holds_every_run_the_tool_makes() -> None:
    # The CI selection is a subset of the record (a renamed example would drop out silently).
    assert set(RUNS) <= set(RECORDED)
    examples = len(list((ROOT / "examples").glob("*.toml")))
    assert len(RECORDED) == 3 + examples + 2 * 20 * 6 + len(list(PROBES.glob("*.toml")))


@pytest.mark.parametrize("key", sorted(RUNS))
def test_a_run_is_as_recorded(key: str) -> None:
    if key in LEFT_TO_THE_TOOL:
        pytest.skip(LEFT_TO_THE_TOOL[key] + ": python tools/loop_fixtures.py check runs it")
    now = TOOL._plain(RUNS[key]())
    found = TOOL.differences(RECORDED[key], now, key)
    assert not found, "\n".join(found[:12])


def test_the_comparison_sees_a_changed_number_and_a_changed_array() -> None:
    recorded = RECORDED["paper/exact"]
    changed = json.loads(json.dumps(recorded))
    changed["summary"]["path_length"] *= 1 + 1e-9
    assert TOOL.differences(recorded, changed)
    moved = json.loads(json.dumps(recorded))
    moved["arrays"]["x"]["sha256"] = "0" * 64
    moved["arrays"]["x"]["samples"][3] += 1e-9
    assert TOOL.differences(recorded, moved)
    # Other bits are a difference even where the kept samples are the same.
    bits = json.loads(json.dumps(recorded))
    bits["arrays"]["theta"]["sha256"] = "0" * 64
    assert TOOL.differences(recorded, bits)
    within = json.loads(json.dumps(recorded))
    within["summary"]["path_length"] *= 1 + 1e-14
    assert not TOOL.differences(recorded, within)
