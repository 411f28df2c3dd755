"""Gazebo SDF worlds read as benchmark worlds: hand-made files, and broken ones refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from besselnav.bench.sdf import SdfError, load_sdf
from besselnav.core.obstacles import Circle, Polygon


def cylinder(name: str, pose: str, radius: float, static: str = "true") -> str:
    return f"""
    <model name="{name}">
      <static>{static}</static>
      <pose>{pose}</pose>
      <link name="link">
        <collision name="c"><geometry><cylinder><radius>{radius}</radius>
          <length>1</length></cylinder></geometry></collision>
        <visual name="v"><geometry><cylinder><radius>9</radius><length>1</length></cylinder>
          </geometry></visual>
      </link>
    </model>"""


def world(body: str) -> str:
    return f'<?xml version="1.0"?>\n<sdf version="1.7"><world name="w">{body}</world></sdf>\n'


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_static_cylinders_become_circles_and_the_rest_is_skipped(tmp_path) -> None:
    body = (
        cylinder("post", "1 2 0.5 0 0 0.3", 0.1)
        + cylinder("robot", "0 0 0 0 0 0", 0.3, static="false")
        + "<include><uri>model://ground_plane</uri></include>"
    )
    loaded = load_sdf(write(tmp_path, "w.sdf", world(body)))
    assert loaded.regions == [Circle(1.0, 2.0, 0.1)]  # the collision, not the visual
    assert any("robot" in s for s in loaded.skipped)
    assert any("ground_plane" in s for s in loaded.skipped)


def test_a_box_with_yaw_is_its_turned_rectangle(tmp_path) -> None:
    body = """
    <model name="crate"><static>1</static><pose>2 1 0 0 0 0.5</pose>
      <link name="l"><pose>1 0 0 0 0 0</pose>
        <collision name="c"><pose degrees="true">0 0 0 0 0 30</pose>
          <geometry><box><size>2 1 0.5</size></box></geometry></collision>
      </link>
    </model>"""
    (box,) = load_sdf(write(tmp_path, "w.sdf", world(body))).regions
    assert isinstance(box, Polygon)
    # The link sits 1 m along the model's x axis turned by 0.5 rad; the box turns 0.5 + 30 deg.
    centre = np.array([2 + math.cos(0.5), 1 + math.sin(0.5)])
    yaw = 0.5 + math.radians(30)
    axis_x, axis_y = (
        np.array([math.cos(yaw), math.sin(yaw)]),
        np.array([-math.sin(yaw), math.cos(yaw)]),
    )
    expected = [centre + sx * axis_x + sy * axis_y for sx, sy in ((-1, -0.5), (1, -0.5), (1, 0.5))]
    np.testing.assert_allclose(box.vertices[:3], expected, atol=1e-12)
    assert box.clearance(centre) == pytest.approx(-0.5)


def test_included_and_nested_models_compose_their_poses(tmp_path) -> None:
    model = (
        '<?xml version="1.0"?><sdf version="1.7">'
        + cylinder("inner", "1 0 0 0 0 0", 0.2)
        + "</sdf>"
    )
    write(tmp_path, "models/pillar/model.sdf", model)
    write(
        tmp_path,
        "models/pillar/model.config",
        "<model><name>pillar</name><sdf version='1.7'>model.sdf</sdf></model>",
    )
    body = f"""
    <include><uri>model://pillar</uri><pose>0 0 0 0 0 1.5707963267948966</pose>
      <name>p1</name></include>
    <model name="group"><static>true</static><pose>5 5 0 0 0 0</pose>
      {cylinder("child", "0 -1 0 0 0 0", 0.3)}
    </model>"""
    loaded = load_sdf(write(tmp_path, "w.sdf", world(body)))
    centres = sorted((round(r.x, 9), round(r.y, 9), r.radius) for r in loaded.regions)
    assert centres == [(0.0, 1.0, 0.2), (5.0, 4.0, 0.3)]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<sdf><world name='w'><model", "not well-formed XML"),
        (
            '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;">]>'
            "<sdf><world>&b;</world></sdf>",
            "refused",
        ),
        (world("<include><uri>model://nowhere</uri></include>"), "cannot resolve <include>"),
        (
            world(
                "<model name='m'><static>1</static><link name='l'><collision name='c'><geometry>"
                "<mesh><uri>x.dae</uri></mesh></geometry></collision></link></model>"
            ),
            "m: geometry <mesh> is not supported",
        ),
        (world(cylinder("tilted", "0 0 0 0.5 0 0", 0.1)), "tilted: tilted"),
        (world(cylinder("bad", "0 0 0", 0.1)), "bad: pose '0 0 0' is not six"),
        (world(cylinder("thin", "0 0 0 0 0 0", -1)), "thin: <radius> must hold"),
        ("<robot/>", "the root element is <robot>"),
    ],
)
def test_broken_files_are_refused_in_one_line_naming_the_file(tmp_path, text, message) -> None:
    path = write(tmp_path, "broken.sdf", text)
    with pytest.raises(SdfError) as error:
        load_sdf(path)
    assert str(error.value).startswith(f"{path}") or str(error.value).startswith(str(tmp_path))
    assert message in str(error.value) and "\n" not in str(error.value)
