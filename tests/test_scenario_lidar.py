"""Scenario files' ``[sensors.lidar]`` and ``[sensors.odometry]`` (the sampled engine): read and
refused as every other table, and what they change in a run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import besselnav as bn
from besselnav.cli.examples import scenario_path
from besselnav.core.lidar import LaserScanner, Scan
from besselnav.core.obstacles import Circle, RegionSet
from besselnav.core.odometry import OdometryNoise
from besselnav.io.scenario_file import load_scenario
from besselnav.loop.onboard import nearest_return
from helpers import run_in_process

LIDAR = """
[sensors.lidar]
field_of_view = 360.0
beams = 3600
noise = 0.0
offset = [0.0, 0.0]
no_return = "range"
"""


def paper_sampled() -> bn.Scenario:
    scenario = load_scenario(scenario_path(Path("paper")))
    return dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, engine="sampled")
    )


def test_a_scenario_file_reads_its_scanner_and_odometry(tmp_path) -> None:
    text = (
        scenario_path(Path("paper")).read_text()
        + LIDAR
        + """
[sensors.odometry]
translation = 0.02
rotation = 0.0
"""
    )
    path = tmp_path / "lidar.toml"
    path.write_text(text)
    sensors = load_scenario(path).sensors
    assert sensors.lidar == LaserScanner(
        field_of_view=360.0, beams=3600, noise=0.0, no_return="range"
    )
    assert sensors.odometry == OdometryNoise(translation=0.02, rotation=0.0)
    assert sensors.to_dict()["lidar"]["beams"] == 3600
    assert not sensors.ideal


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("[sensors.lidar]\nfield_of_view = 400.0\n", "sensors.lidar.field_of_view: must be in"),
        ("[sensors.lidar]\nbeams = 0\n", "sensors.lidar.beams: must be an integer >= 1"),
        ("[sensors.lidar]\nnoise = -0.01\n", "sensors.lidar.noise: must be >= 0"),
        ("[sensors.lidar]\nmax_range = -3.0\n", "sensors.lidar.max_range: must be > 0"),
        ("[sensors.lidar]\nfov = 90.0\n", "sensors.lidar"),
        ("[sensors.odometry]\ntranslation = -1.0\n", "sensors.odometry.translation"),
    ],
)
def test_bad_tables_are_one_line_exit_2(tmp_path, table: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(scenario_path(Path("paper")).read_text() + "\n" + table)
    done = run_in_process("check", str(path))
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_a_fine_noiseless_scan_reads_what_the_distance_sensor_reads() -> None:
    # The paper's example on the sampled engine: with a 3600-beam noiseless scanner the distance
    # reading is the nearest return (ray casting), not the regions' clearance; the switch falls
    # at the same sample and the run ends where the ideal sensor's does, within a micrometre.
    ideal = bn.simulate(paper_sampled())
    scanner = LaserScanner(field_of_view=360.0, beams=3600, noise=0.0)
    scenario = paper_sampled()
    scanned = bn.simulate(
        dataclasses.replace(scenario, sensors=dataclasses.replace(scenario.sensors, lidar=scanner))
    )
    assert scanned.status == ideal.status == "converged"
    assert [e.theta for e in scanned.events] == pytest.approx([e.theta for e in ideal.events])
    assert abs(scanned.final_distance - ideal.final_distance) < 1e-6


def test_the_nearest_return_never_reads_short_without_noise() -> None:
    # From 0.5 m off a circle: a fine scan's nearest return is the clearance to a micrometre, a
    # coarse one's (beams 10 degrees apart) no shorter.
    world = RegionSet((Circle(2.0, 0.0, 0.5),))
    clearance = 1.0
    for beams, slack in ((36000, 1e-6), (36, 0.05)):
        scanner = LaserScanner(field_of_view=360.0, beams=beams, noise=0.0, yaw=3.0)
        ranges = scanner.true_ranges(world, 0.5, 0.0, 0.0)
        scan = Scan(0, scanner.angles(), ranges, (0.0, 0.0), 30.0)
        assert clearance - 1e-12 <= nearest_return(scan, 0.0) <= clearance + slack


def test_the_planned_mode_on_exact_odometry_is_the_planned_mode_on_the_true_pose() -> None:
    scenario = load_scenario(scenario_path(Path("planned-clutter")))
    # At 20 Hz with a = -0.1 (tests/test_sampled_planned.py's fast planned run).
    controller = dataclasses.replace(scenario.controller, a=-0.1)
    scenario = dataclasses.replace(scenario, controller=controller).replace_settings(
        engine="sampled", rate=20.0
    )
    truth = bn.simulate(scenario)
    exact = OdometryNoise(translation=0.0, rotation=0.0, turn=0.0)
    sensors = dataclasses.replace(scenario.sensors, odometry=exact)
    estimated = bn.simulate(dataclasses.replace(scenario, sensors=sensors))
    assert estimated.status == truth.status
    assert list(estimated.x) == list(truth.x) and list(estimated.y) == list(truth.y)
    drifting = dataclasses.replace(scenario.sensors, odometry=OdometryNoise(translation=0.05))
    drifted = bn.simulate(dataclasses.replace(scenario, sensors=drifting))
    assert list(drifted.x) != list(truth.x)
