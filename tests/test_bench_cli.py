"""``besselnav bench`` as a user runs it: files written, bad input refused in one line."""

from __future__ import annotations

import json

import pytest

from helpers import HALL_SDF, run_in_process


def test_an_sdf_world_runs_and_writes_every_file(tmp_path) -> None:
    (tmp_path / "hall.sdf").write_text(HALL_SDF)
    out = tmp_path / "out"
    done = run_in_process(
        "bench",
        str(tmp_path / "hall.sdf"),
        "--controllers",
        "polar,dwa",
        "--start",
        "0",
        "0",
        "0",
        "--goal",
        "6",
        "0",
        "--time-limit",
        "30",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert done.returncode == 0, done.stderr
    assert {p.name for p in out.iterdir()} >= {
        "bench.json",
        "bench.csv",
        "bench.md",
        "path_ratio.png",
        "time_ratio.png",
        "gallery.png",
        "chunks",
    }
    data = json.loads((out / "bench.json").read_text())
    assert [r["controller"] for r in data["runs"]] == ["polar", "dwa"]
    assert data["runs"][0]["shortest"] > 6.0  # round the post
    assert "| dwa | " in (out / "bench.md").read_text()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["random-circle", "--controllers", "polar"], "did you mean 'random-circles'"),
        (["random-circles", "--controllers", "polr"], "did you mean 'polar'"),
        (["random-circles", "--max-speed", "0"], "--max-speed: must be > 0"),
        (["random-circles", "--rate", "-5"], "--rate: must be > 0"),
        (["random-circles", "--cases", "0"], "cases"),
        (["random-circles", "--workers", "0"], "--workers"),
        (["WORLD", "--controllers", "polar"], "needs --start"),
        (["WORLD", "--start", "2", "0", "0", "--goal", "6", "0"], "start (2.0, 0.0) lies inside"),
        (["WORLD", "--start", "0", "0", "0", "--goal", "4", "1"], "goal (4.0, 1.0) lies inside"),
        (["random-circles", "--sensing", "sonar"], "--sensing: must be one of oracle, lidar"),
        (["random-circles", "--sensing", "lidar", "--lidar-fov", "0"], "--lidar-fov: must be in"),
        (["random-circles", "--sensing", "lidar", "--lidar-fov", "361"], "--lidar-fov"),
        (["random-circles", "--sensing", "lidar", "--lidar-beams", "0"], "--lidar-beams"),
        (["random-circles", "--sensing", "lidar", "--lidar-noise", "-0.1"], "--lidar-noise"),
        (["random-circles", "--sensing", "lidar", "--lidar-range", "-1"], "--lidar-range"),
        (["random-circles", "--sensing", "lidar", "--odometry", "gps"], "--odometry: must be"),
        (["random-circles", "--latency", "soon"], "--latency: must be measured, none or a time"),
        (["random-circles", "--latency", "-0.01"], "--latency: must be a finite time >= 0 s"),
        (["random-circles", "--noise", "distance=-0.01"], "--noise distance: must be >= 0"),
        (["random-circles", "--noise", "heading=x"], "--noise heading: must be a number >= 0"),
        (["random-circles", "--noise", "drift=0.1"], "--noise: unknown key 'drift'"),
        (["random-circles", "--sensing", "lidar", "--noise", "odometry=0.01"], "--noise: applies"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, arguments, message) -> None:
    (tmp_path / "hall.sdf").write_text(HALL_SDF)
    out = tmp_path / "out"
    arguments = [str(tmp_path / "hall.sdf") if a == "WORLD" else a for a in arguments]
    done = run_in_process("bench", *arguments, "--out", str(out))
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_a_broken_world_file_is_named(tmp_path) -> None:
    (tmp_path / "bad.sdf").write_text("<sdf><world")
    done = run_in_process(
        "bench",
        str(tmp_path / "bad.sdf"),
        "--start",
        "0",
        "0",
        "0",
        "--goal",
        "1",
        "1",
        "--out",
        str(tmp_path / "out"),
    )
    assert done.returncode == 2 and "bad.sdf: not well-formed XML" in done.stderr


def test_a_killed_bench_resumes_to_the_result_of_an_uninterrupted_run(tmp_path) -> None:
    """SIGKILL (no cleanup at all) after the first finished case, then --resume.  Only the
    killed run needs a process of its own."""
    import signal
    import subprocess
    import sys
    import time

    arguments = [
        "bench",
        "cylinder-course",
        "--controllers",
        "polar",
        "--cases",
        "3",
        "--workers",
        "1",
        "--time-limit",
        "15",
        "--quiet",
    ]
    whole = run_in_process(*arguments, "--out", str(tmp_path / "whole"))
    assert whole.returncode == 0, whole.stderr
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, "-m", "besselnav", *arguments, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 600
    while not list((out / "chunks").glob("cylinder-course-*.json")):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert len(list((out / "chunks").glob("cylinder-course-*.json"))) < 3
    resumed = run_in_process(*arguments, "--resume", "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr

    def computed(path) -> list:
        runs = json.loads((path / "bench.json").read_text())["runs"]
        return [{k: v for k, v in r.items() if not k.startswith("compute_us")} for r in runs]

    assert computed(out) == computed(tmp_path / "whole")
