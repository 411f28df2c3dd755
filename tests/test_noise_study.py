"""``benchmarks/noise_study.py --merge``: studies of different controllers in one table."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def _study() -> Any:
    spec = importlib.util.spec_from_file_location(
        "noise_study", ROOT / "benchmarks" / "noise_study.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


STUDY = _study()


def written(directory: Path, controllers: dict[str, tuple[int, int]], seed: int = 1) -> Path:
    """A study directory whose every point has ``controllers``' (success, collision) of 10 runs."""
    directory.mkdir()
    counts = {
        name: {"random-circles": {"runs": 10, "success": s, "collision": c}}
        for name, (s, c) in controllers.items()
    }
    study = {
        "cases": 10,
        "suites": ["random-circles"],
        "seed": seed,
        "controllers": list(controllers),
        "points": {"exact": counts, "distance-0.01": counts},
    }
    (directory / "noise-study.json").write_text(json.dumps(study))
    return directory


def test_merged_studies_give_one_table_the_last_study_winning(tmp_path, capsys) -> None:
    first = written(tmp_path / "a", {"dwa": (5, 5), "polar": (1, 9)})
    second = written(tmp_path / "b", {"dwa": (6, 0)})
    out = tmp_path / "merged"
    assert STUDY.main(["--out", str(out), "--merge", str(first), str(second)]) == 0
    table = (out / "noise-study.md").read_text()
    rows = {line.split(" | ")[0].lstrip("| "): line for line in table.splitlines()}
    assert rows["dwa"].endswith("| 60 / 0 | 60 / 0 |")  # from the second study
    assert rows["polar"].endswith("| 10 / 90 | 10 / 90 |")
    assert (out / "noise-study.png").stat().st_size > 0
    other_seed = written(tmp_path / "c", {"rpp": (1, 0)}, seed=2)
    code = STUDY.main(["--out", str(out), "--merge", str(first), str(other_seed)])
    assert code == 2
    assert "--merge: " in capsys.readouterr().err
