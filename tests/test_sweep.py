"""besselnav sweep, end to end, and its bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from besselnav.io.output import MANIFEST
from helpers import run_in_process

EXAMPLES = Path(__file__).parent.parent / "examples"


def test_sweep_on_a_small_grid(tmp_path) -> None:
    completed = run_in_process(
        "sweep", str(EXAMPLES / "paper.toml"), "--grid", "12", "9", "--quiet", cwd=tmp_path
    )
    assert completed.returncode == 0, completed.stderr
    out = tmp_path / "paper-sweep"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST,
        "sweep.json",
        "sweep.npz",
        "sweep.png",
    ]
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["cases"] == 108 and sum(summary["counts"].values()) == 108
    assert summary["settings"]["grid"] == [12, 9] and summary["wall_time"] > 0
    arrays = np.load(out / "sweep.npz")
    assert arrays["switches"].shape == (108,) and arrays["first_switch"].shape == (108, 2)
    assert np.all(arrays["theta"] == 2.0)  # the scenario's heading by default
    window = summary["settings"]["window"]
    assert arrays["x"].min() == pytest.approx(window[0]) and arrays["y"].max() == pytest.approx(
        window[3]
    )


def test_sweep_random_poses_repeat_with_the_seed(tmp_path) -> None:
    for name in ("a", "b"):
        completed = run_in_process(
            "sweep",
            str(EXAMPLES / "paper.toml"),
            "--random",
            "40",
            "--seed",
            "3",
            "--out",
            name,
            cwd=tmp_path,
        )
        assert completed.returncode == 0, completed.stderr
    first, second = (np.load(tmp_path / name / "sweep.npz") for name in ("a", "b"))
    np.testing.assert_array_equal(first["theta"], second["theta"])
    np.testing.assert_array_equal(first["final_distance"], second["final_distance"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--grid", "0", "5"], "--grid NX: must be an integer >= 1"),
        (["--grid", "5", "-1"], "--grid NY: must be an integer >= 1"),
        (["--random", "-5"], "--random: must be an integer >= 1"),
        ([], "sweep: give either --grid NX NY or --random N"),
        (["--grid", "3", "3", "--random", "4"], "sweep: give either"),
    ],
)
def test_sweep_bad_arguments(tmp_path, args, message) -> None:
    completed = run_in_process("sweep", str(EXAMPLES / "paper.toml"), *args, cwd=tmp_path)
    assert completed.returncode == 2
    assert message in completed.stderr and completed.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_sweep_refuses_a_scenario_the_batch_engine_cannot_take(tmp_path) -> None:
    text = (EXAMPLES / "paper.toml").read_text().replace('engine = "analytic"', 'engine = "ode"')
    scenario = tmp_path / "ode.toml"
    scenario.write_text(text)
    completed = run_in_process("sweep", str(scenario), "--grid", "3", "3", cwd=tmp_path)
    assert completed.returncode == 2
    assert "engine: the batch engine is analytic" in completed.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ode.toml"]
