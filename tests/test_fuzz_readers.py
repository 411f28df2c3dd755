"""The readers fuzzed (issue #32, item 5): scenario files and Gazebo SDF worlds built by
Hypothesis from their own vocabulary, valid files changed a little, and random bytes.

What must hold for every input: the reader returns (a Scenario, an SdfWorld) or raises its own
error (``ScenarioError``, ``SdfError``), one line that starts with the file's path, within
:data:`SECONDS` (a POSIX alarm turns a hang into a failure); ``besselnav check`` (scenarios) and
``besselnav bench`` (SDF worlds) then exit 0 or 2 with no traceback and, on 2, one line naming
the file.  Anything else (another exception, a second line, a hang) fails.  Every refusal the
SDF reader makes is also kept as an explicit test below, with the file that provokes it.
"""

from __future__ import annotations

import copy
import json
import math
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from besselnav.bench.sdf import REACH, SdfError, load_sdf
from besselnav.io.scenario_file import ScenarioError, load_scenario
from helpers import at_most, examples, run_in_process

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
#: No file may take longer than this to be read or refused (s).
SECONDS = 10
FUZZ = settings(
    max_examples=examples(40),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def assert_one_line_naming(error: Exception, path: Path) -> None:
    text = str(error)
    assert text.startswith(f"{path}: "), text
    assert "\n" not in text and "\r" not in text, text


# -- scenario files -----------------------------------------------------------------------------


def toml_value(value: Any) -> str:
    """``value`` as a TOML value: inline tables and arrays, so any nesting is one expression."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    assert isinstance(value, dict)
    return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + "}"


def toml_document(data: dict[str, Any]) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in data.items())


KEYS = [
    "version", "name", "robot", "goal", "controller", "obstacles", "simulation", "sensors",
    "disturbances", "x", "y", "theta", "tolerance", "a", "beta", "terms", "basis", "avoidance",
    "feedback", "shape", "radius", "vertices", "margin", "point", "normal", "engine",
    "theta_stop", "samples", "max_switches", "rate", "seed", "drive", "wheel_diameter",
    "track_width", "distance", "heading", "position", "noise", "bias", "kicks", "t", "dx",
    "slip", "drift", "random_kicks", "max_range", "filter", "depth_tolerance", "rtol", "atol",
]  # fmt: skip
scalars = st.one_of(
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 3, 1e308, -1e308, 5e-324, 1e-300, 0.5, 2.0, -5.0]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(
        ["circle", "polygon", "wall", "bessel", "analytic", "ode", "sampled", "planned", "paper"]
    ),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=6)), inner, max_size=5),
    ),
    max_leaves=25,
)
BASE = {path.name: tomllib.loads(path.read_text()) for path in sorted(EXAMPLES.glob("*.toml"))}


@st.composite
def changed_scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """An example file's contents with a few keys replaced, removed or added at any depth."""
    data = copy.deepcopy(BASE[draw(st.sampled_from(sorted(BASE)))])
    for _ in range(draw(st.integers(1, 4))):
        node: Any = data
        while isinstance(node, dict | list) and node and draw(st.booleans()):
            key = draw(
                st.sampled_from(sorted(node) if isinstance(node, dict) else range(len(node)))
            )
            if not isinstance(node[key], dict | list):
                break
            node = node[key]
        action = draw(st.sampled_from(["replace", "remove", "add"]))
        if isinstance(node, dict):
            if action == "add" or not node:
                node[draw(st.sampled_from(KEYS))] = draw(values)
            else:
                key = draw(st.sampled_from(sorted(node)))
                if action == "remove":
                    del node[key]
                else:
                    node[key] = draw(values)
        elif isinstance(node, list) and node:
            k = draw(st.integers(0, len(node) - 1))
            if action == "remove":
                del node[k]
            else:
                node[k] = draw(values)
    return data


def _read_scenario(path: Path) -> None:
    with at_most(SECONDS):
        try:
            load_scenario(path)
        except ScenarioError as error:
            assert_one_line_naming(error, path)


def _check_cli(path: Path) -> None:
    with at_most(SECONDS):
        done = run_in_process("check", str(path))
    assert done.returncode in (0, 2) and "Traceback" not in done.stderr, done.stderr
    if done.returncode == 2:
        assert done.stderr.count("\n") == 1 and str(path) in done.stderr, done.stderr


@FUZZ
@given(data=changed_scenarios())
def test_a_changed_example_file_is_read_or_refused_in_one_line(
    tmp_path: Path, data: dict[str, Any]
) -> None:
    path = tmp_path / "changed.toml"
    path.write_text(toml_document(data))
    _read_scenario(path)
    _check_cli(path)


@FUZZ
@given(data=st.dictionaries(st.sampled_from(KEYS), values, max_size=8))
def test_a_file_of_the_formats_words_is_read_or_refused_in_one_line(
    tmp_path: Path, data: dict[str, Any]
) -> None:
    path = tmp_path / "words.toml"
    path.write_text(toml_document(data))
    _read_scenario(path)


@FUZZ
@given(
    name=st.sampled_from(sorted(BASE)),
    edits=st.lists(
        st.tuples(st.floats(0, 1), st.integers(0, 3), st.binary(min_size=1, max_size=4)), max_size=6
    ),
)
def test_an_example_file_with_bytes_changed_is_read_or_refused(
    tmp_path: Path, name: str, edits: list[tuple[float, int, bytes]]
) -> None:
    data = bytearray((EXAMPLES / name).read_bytes())
    for where, how, chunk in edits:
        k = int(where * len(data))
        if how == 0:
            data[k:k] = chunk  # insert
        elif how == 1:
            del data[k : k + len(chunk)]
        else:
            data[k : k + len(chunk)] = chunk  # overwrite
    path = tmp_path / "bytes.toml"
    path.write_bytes(bytes(data))
    _read_scenario(path)


@FUZZ
@given(raw=st.binary(max_size=300))
def test_random_bytes_are_refused_as_a_scenario(tmp_path: Path, raw: bytes) -> None:
    path = tmp_path / "random.toml"
    path.write_bytes(raw)
    _read_scenario(path)


# -- SDF worlds ---------------------------------------------------------------------------------


numbers = st.one_of(
    st.floats(-10, 10).map(lambda v: f"{v:.6g}"),
    st.sampled_from(
        ["0", "1", "-1", "nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "1e7", "", "x", "1,2"]
    ),
)


def _text(count: int) -> st.SearchStrategy[str]:
    return st.lists(numbers, min_size=max(0, count - 1), max_size=count + 1).map(" ".join)


pose = st.builds(
    lambda text, attrs: f"<pose{attrs}>{text}</pose>",
    _text(6),
    st.sampled_from(
        [
            "",
            ' degrees="true"',
            ' relative_to="other"',
            ' relative_to="__model__"',
            ' rotation_format="quat_xyzw"',
        ]
    ),
)
geometry = st.one_of(
    st.builds(lambda r: f"<cylinder><radius>{r}</radius><length>1</length></cylinder>", _text(1)),
    st.builds(lambda r: f"<sphere><radius>{r}</radius></sphere>", _text(1)),
    st.builds(lambda s: f"<box><size>{s}</size></box>", _text(3)),
    st.just("<plane><normal>0 0 1</normal></plane>"),
    st.just("<mesh><uri>m.dae</uri></mesh>"),
    st.just(""),
).map(lambda g: f"<geometry>{g}</geometry>")
collision = st.builds(
    lambda p, g: f'<collision name="c">{p}{g}</collision>', st.one_of(st.just(""), pose), geometry
)
link = st.builds(
    lambda p, cs: f'<link name="l">{p}{"".join(cs)}</link>',
    st.one_of(st.just(""), pose),
    st.lists(collision, max_size=3),
)
include = st.builds(
    lambda uri, p, static: f"<include>{uri}{p}{static}</include>",
    st.sampled_from(
        [
            "",
            "<uri>model://ground_plane</uri>",
            "<uri>model://post</uri>",
            "<uri>model://nowhere</uri>",
            "<uri>file://post/model.sdf</uri>",
            "<uri>" + "a" * 400 + "</uri>",
        ]
    ),
    st.one_of(st.just(""), pose),
    st.sampled_from(["", "<static>true</static>", "<static>0</static>"]),
)


def _model(children: list[str], static: str, name: str) -> str:
    return f'<model name="{name}">{static}{"".join(children)}</model>'


models = st.recursive(
    st.builds(
        lambda p, links, static, name: _model([p, *links], static, name),
        st.one_of(st.just(""), pose),
        st.lists(link, max_size=2),
        st.sampled_from(
            ["", "<static>true</static>", "<static>false</static>", "<static>1</static>"]
        ),
        st.sampled_from(["m", "wall&#10;two", "a b", "&lt;x&gt;"]),
    ),
    lambda inner: st.builds(
        lambda kids, static: _model(kids, static, "outer"),
        st.lists(st.one_of(inner, include), min_size=1, max_size=3),
        st.sampled_from(["", "<static>true</static>"]),
    ),
    max_leaves=8,
)
worlds = st.builds(
    lambda head, items, tail: (
        f'{head}<sdf version="1.7"><world name="w">{"".join(items)}</world>{tail}</sdf>'
    ),
    st.sampled_from(['<?xml version="1.0"?>', "", '<?xml version="1.0" encoding="latin-1"?>']),
    st.lists(st.one_of(models, include), max_size=4),
    st.sampled_from(["", '<world name="second"/>']),
)


def _post_model(folder: Path) -> None:
    """``model://post`` next to the world: a static cylinder."""
    post = folder / "post"
    post.mkdir(exist_ok=True)
    (post / "model.config").write_text("<model><sdf>model.sdf</sdf></model>")
    (post / "model.sdf").write_text(
        '<sdf version="1.7"><model name="post"><static>true</static><link name="l">'
        '<collision name="c"><geometry><cylinder><radius>0.1</radius><length>1</length>'
        "</cylinder></geometry></collision></link></model></sdf>"
    )


def _read_sdf(path: Path) -> None:
    with at_most(SECONDS):
        try:
            world = load_sdf(path)
        except SdfError as error:
            # The world's file, or the included model's the problem is in.
            named = (
                path if str(error).startswith(f"{path}: ") else path.parent / "post" / "model.sdf"
            )
            assert_one_line_naming(error, named)
            return
    for region in world.regions:  # what it accepted is a region within reach
        bounds = region.bounds()
        assert bounds is not None and all(abs(b) <= 2 * REACH for b in bounds)


@FUZZ
@given(text=worlds)
def test_an_sdf_world_of_its_own_vocabulary_is_read_or_refused_in_one_line(
    tmp_path: Path, text: str
) -> None:
    _post_model(tmp_path)
    path = tmp_path / "world.sdf"
    path.write_text(text, encoding="latin-1" if "latin-1" in text else "utf-8", errors="replace")
    _read_sdf(path)


@FUZZ
@given(raw=st.binary(max_size=300))
def test_random_bytes_are_refused_as_an_sdf_world(tmp_path: Path, raw: bytes) -> None:
    path = tmp_path / "random.sdf"
    path.write_bytes(raw)
    _read_sdf(path)


# -- every refusal of the SDF reader, one file each -----------------------------------------------


def _world(body: str) -> str:
    return f'<?xml version="1.0"?>\n<sdf version="1.7"><world name="w">{body}</world></sdf>\n'


def _static(geometry_xml: str, pose_xml: str = "<pose>0 0 0 0 0 0</pose>", name: str = "m") -> str:
    return (
        f"<model name='{name}'><static>true</static>{pose_xml}<link name='l'><collision name='c'>"
        f"<geometry>{geometry_xml}</geometry></collision></link></model>"
    )


CYLINDER = "<cylinder><radius>0.2</radius><length>1</length></cylinder>"
REFUSALS = {
    "entities": (
        '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><sdf><world>&a;</world></sdf>',
        "refused: ",
    ),
    "a DTD without entities": ('<!DOCTYPE sdf><sdf><world name="w"/></sdf>', "refused: "),
    "malformed XML": ("<sdf><world name='w'><model", "not well-formed XML"),
    "an unknown encoding": ('<?xml version="1.0" encoding="nonsense"?><sdf/>', "not readable XML"),
    "a root other than sdf": ("<robot/>", "the root element is <robot>, not <sdf>"),
    "no world": ('<sdf version="1.7"/>', "expected one <world>, found 0"),
    "two worlds": (
        '<sdf><world name="a"/><world name="b"/></sdf>',
        "expected one <world>, found 2",
    ),
    "a pose relative to another frame": (
        _world(_static(CYLINDER, '<pose relative_to="x">0 0 0 0 0 0</pose>')),
        "m: pose relative_to 'x' is not supported",
    ),
    "a quaternion pose": (
        _world(_static(CYLINDER, '<pose rotation_format="quat_xyzw">0 0 0 0 0 0 1</pose>')),
        "m: only euler_rpy poses are supported",
    ),
    "a pose of words": (
        _world(_static(CYLINDER, "<pose>0 0 zero 0 0 0</pose>")),
        "is not six numbers",
    ),
    "a pose of three numbers": (
        _world(_static(CYLINDER, "<pose>0 0 0</pose>")),
        "is not six finite",
    ),
    "a pose with nan": (
        _world(_static(CYLINDER, "<pose>nan 0 0 0 0 0</pose>")),
        "is not six finite",
    ),
    "a tilted shape": (
        _world(_static(CYLINDER, "<pose>0 0 0 0.5 0 0</pose>")),
        "m: tilted (roll 0.5",
    ),
    "a negative radius": (
        _world(_static("<cylinder><radius>-1</radius><length>1</length></cylinder>")),
        "m: <radius> must hold 1 positive number(s)",
    ),
    "a box of two sizes": (_world(_static("<box><size>1 1</size></box>")), "<size> must hold 3"),
    "a size beyond reach": (
        _world(_static("<box><size>1e7 1 1</size></box>")),
        "<size> beyond 1e+06 m",
    ),
    "a pose beyond reach": (
        _world(_static(CYLINDER, "<pose>2e6 0 0 0 0 0</pose>")),
        "m: placed beyond 1e+06 m",
    ),
    "a box too thin for an area": (
        _world(_static("<box><size>1e-320 1e-320 1</size></box>")),
        "m: <box> is no region: obstacle.vertices",
    ),
    "two geometries": (
        _world(_static(CYLINDER + "<sphere><radius>1</radius></sphere>")),
        "m: a collision needs exactly one geometry",
    ),
    "a mesh": (
        _world(_static("<mesh><uri>x.dae</uri></mesh>")),
        "m: geometry <mesh> is not supported",
    ),
    "a heightmap": (
        _world(_static("<heightmap><uri>h.png</uri></heightmap>")),
        "geometry <heightmap> is not supported",
    ),
    "an include without a uri": (
        _world("<include><name>x</name></include>"),
        "an <include> without a <uri>",
    ),
    "an include nowhere": (
        _world("<include><uri>model://nowhere</uri></include>"),
        "cannot resolve <include> 'model://nowhere'",
    ),
    "an include of a name too long": (
        _world(f"<include><uri>model://{'a' * 5000}</uri></include>"),
        "cannot resolve <include> 'model://aaa",
    ),
    "models nested too deep": (
        _world("<model name='n'><static>1</static>" * 18 + "</model>" * 18),
        "models nested more than 16 deep",
    ),
}


@pytest.mark.parametrize("name", list(REFUSALS))
def test_each_refusal_of_the_sdf_reader_is_one_line_naming_the_file(
    tmp_path: Path, name: str
) -> None:
    text, message = REFUSALS[name]
    path = tmp_path / "world.sdf"
    path.write_text(text)
    with pytest.raises(SdfError) as error, at_most(SECONDS):
        load_sdf(path)
    assert_one_line_naming(error.value, path)
    assert message in str(error.value), str(error.value)


def test_an_included_file_without_a_model_is_refused_naming_it(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "model.sdf").write_text('<sdf version="1.7"><world name="x"/></sdf>')
    path = tmp_path / "world.sdf"
    path.write_text(_world("<include><uri>model://empty</uri></include>"))
    with pytest.raises(SdfError) as error:
        load_sdf(path)
    assert_one_line_naming(error.value, tmp_path / "empty" / "model.sdf")
    assert "an included file must hold a <model>" in str(error.value)


def test_a_file_that_cannot_be_read_is_refused_naming_it(tmp_path: Path) -> None:
    for path in (tmp_path / "missing.sdf", tmp_path):
        with pytest.raises(SdfError) as error:
            load_sdf(path)
        assert_one_line_naming(error.value, path)
        assert "cannot read" in str(error.value)


def test_a_name_with_a_line_break_is_refused_in_one_line(tmp_path: Path) -> None:
    # A character reference keeps a line break inside an attribute; the message stays one line.
    path = tmp_path / "world.sdf"
    path.write_text(_world(_static("<mesh/>", name="two&#10;lines")))
    with pytest.raises(SdfError) as error:
        load_sdf(path)
    assert_one_line_naming(error.value, path)


@pytest.mark.parametrize("name", ["entities", "a box too thin for an area", "an unknown encoding"])
def test_the_bench_refuses_a_bad_world_in_one_line_before_computing(
    tmp_path: Path, name: str
) -> None:
    path = tmp_path / "world.sdf"
    path.write_text(REFUSALS[name][0])
    done = run_in_process(
        "bench",
        str(path),
        "--start",
        "0",
        "0",
        "0",
        "--goal",
        "3",
        "0",
        "--out",
        str(tmp_path / "out"),
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and str(path) in done.stderr, done.stderr
    assert not (tmp_path / "out").exists()
